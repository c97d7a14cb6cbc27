"""Names of derived recordings: augmented copies of a recording, trained on with it.

A derived copy is named ``<recording>~<kind>``, so everything that groups recordings
(folds, splits) can find the original it belongs to, and the samples that hold both can
tell which windows are scored (the originals) and which are only trained on. The
``short`` copy is the recording itself, sampled at the targets whose history is shorter
than the model's window (sampling/maker.py), which the scored windows never are.
"""

from __future__ import annotations

DERIVED_KINDS = ("mirror", "smooth", "thin", "short")
DERIVED_MARK = "~"


def derived_name(recording: str, kind: str) -> str:
    """The name of ``recording``'s copy of ``kind``; ValueError for an unknown kind."""
    if kind not in DERIVED_KINDS:
        raise ValueError(f"derived copies are one of {list(DERIVED_KINDS)}, got {kind!r}")
    return f"{recording}{DERIVED_MARK}{kind}"


def derived_kind(recording: str) -> str:
    """The kind of a derived copy, "" for an original recording."""
    _, mark, kind = recording.rpartition(DERIVED_MARK)
    return kind if mark and kind in DERIVED_KINDS else ""


def original_name(recording: str) -> str:
    """The recording a (possibly) derived one was made from; itself if not derived."""
    kind = derived_kind(recording)
    return recording[: -len(DERIVED_MARK + kind)] if kind else recording


def is_derived(recording: str) -> bool:
    """Whether ``recording`` is a derived copy of another."""
    return bool(derived_kind(recording))
