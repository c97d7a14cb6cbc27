"""``citf data samples``: training / evaluation samples from canonical track tables."""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from citf_cli.errors import CliError
from citf_cli.progress import Progress
from citf_core.errors import one_line
from citf_core.io import atomic_path

if TYPE_CHECKING:
    import pandas as pd

    from citf_core.sampling.pipeline import Derive, SplitRule


def add_samples(sub: Any) -> None:
    """Register ``citf data samples``."""
    p = sub.add_parser(
        "samples",
        help="cut canonical tables into model samples (3 s history, 5 s future at 5 Hz)",
        description=(
            "Resample canonical track tables to the model grid, compute the spec features "
            "over each whole scene, and write sharded samples (target-centric inputs of the "
            "target and its nearest neighbours, the future, maneuver labels) per split, "
            "with a manifest of the configuration and the counts."
        ),
    )
    p.add_argument("inputs", type=Path, nargs="+", metavar="INPUT", help="canonical tables")
    p.add_argument("--out", type=Path, required=True, help="output folder (replaced)")
    p.add_argument("--stride", type=int, default=5, help="grid steps between windows")
    p.add_argument("--max-neighbors", type=int, default=8, help="K neighbours per target")
    p.add_argument(
        "--neighbor-ahead-scale",
        type=float,
        default=1.0,
        help="count a vehicle ahead of the target this many times nearer when choosing its "
        "neighbours (default 1: plain distance)",
    )
    p.add_argument(
        "--neighbor-lateral-scale",
        type=float,
        default=1.0,
        help="count the part of a distance across the target's heading this many times "
        "when choosing its neighbours (default 1; above 1 its own and next lanes first)",
    )
    p.add_argument(
        "--split-by",
        default="track",
        help="track (default), recording, or none (all in train: for citf cv's folds)",
    )
    p.add_argument("--group-regex", default=None, help="recording group = first capture group")
    p.add_argument("--val-groups", default="", help="comma-separated groups for val")
    p.add_argument("--test-groups", default="", help="comma-separated groups for test")
    p.add_argument("--fraction", type=float, default=1.0, help="keep this share of training")
    p.add_argument("--drop-frames", type=int, default=None, help="missing-data set: 3, 5 or 8")
    p.add_argument(
        "--segment-m",
        type=float,
        default=None,
        help="cut each recording into scenes of this length along x (long simulated roads)",
    )
    p.add_argument(
        "--mirror",
        action="store_true",
        help="add a left-right mirrored copy of every training track's windows to train",
    )
    p.add_argument(
        "--smooth",
        action="store_true",
        help="add a copy of every recording with Savitzky-Golay-smoothed tracks to train",
    )
    p.add_argument(
        "--thin",
        type=float,
        default=None,
        metavar="KEEP",
        help="add a copy of every recording keeping this share of its vehicles to train",
    )
    p.add_argument(
        "--short-history",
        type=float,
        default=None,
        metavar="SECONDS",
        help="add to train the windows of every training track seen for at least this long "
        "but less than the history (young tracks, whose futures are long)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(handler=run_samples)


def _recordings(paths: list[Path], segment_m: float | None) -> Iterator[tuple[str, pd.DataFrame]]:
    from citf_core.data.table import iter_recordings
    from citf_core.sampling.pipeline import road_segments

    for path in paths:
        empty = True
        try:
            for name, part in iter_recordings(path):
                empty = False
                if segment_m:
                    yield from road_segments(name, part, segment_m)
                else:
                    yield name, part
        except (ValueError, OSError) as exc:
            raise CliError(f"{path}: {one_line(exc)}") from exc
        if empty:
            raise CliError(f"{path}: the table has no rows")


def _check_replaceable(out: Path, inputs: list[Path]) -> None:
    """CliError unless ``out`` may be replaced by a new samples directory: absent, empty, or
    a samples directory itself (it has a manifest.json), and holding none of the inputs."""
    if not out.exists():
        return
    if not out.is_dir():
        raise CliError(f"--out {out} is a file, not a samples directory")
    if (out / "manifest.json").is_file() or not any(out.iterdir()):
        resolved = out.resolve()
        inside = [p for p in inputs if resolved in p.resolve().parents]
        if inside:
            raise CliError(f"input {inside[0]} lies inside --out {out}, which would be replaced")
        return
    raise CliError(
        f"--out {out} exists and is not a samples directory (no manifest.json); "
        "refusing to replace it"
    )


def _check_written(manifest: dict[str, Any], rule: SplitRule, args: argparse.Namespace) -> None:
    """CliError (and so no ``--out``) when the samples are not what was asked for."""
    found = {rule.group(name) for name in manifest["recordings"]}
    unknown = sorted({*rule.val_groups, *rule.test_groups} - found)
    if unknown:  # a typo would put those scenes in train and leave val or test empty
        raise CliError(
            f"--val-groups / --test-groups name groups no recording is in: {unknown} "
            f"(the inputs' groups: {sorted(found)}); {args.out} was not written"
        )
    if not sum(manifest["counts"].values()):
        raise CliError(
            "no samples: no track of the inputs has a full history and future "
            f"at --stride {args.stride}; {args.out} was not written"
        )


def _derive(args: argparse.Namespace) -> Derive:
    """The derived copies the flags ask for (ValueError for a share outside (0, 1))."""
    from citf_core.sampling.pipeline import SHORT_HISTORY_S, THIN_KEEP, Derive

    flags = {
        "mirror": args.mirror,
        "smooth": args.smooth,
        "thin": args.thin is not None,
        "short": args.short_history is not None,
    }
    kinds = tuple(k for k, on in flags.items() if on)
    if args.thin is not None and not 0 < args.thin < 1:
        raise ValueError(f"--thin must be in (0, 1), got {args.thin}")
    short = SHORT_HISTORY_S if args.short_history is None else args.short_history
    if not short > 0:  # NaN too
        raise ValueError(f"--short-history must be a positive number of seconds, got {short}")
    return Derive(kinds, THIN_KEEP if args.thin is None else args.thin, short)


def run_samples(args: argparse.Namespace) -> int:
    """Handler of ``citf data samples``."""
    from citf_core.features import FeatureConfig
    from citf_core.runtime import limit_blas_threads
    from citf_core.sampling import SamplerConfig
    from citf_core.sampling.missing import DROP_CHOICES
    from citf_core.sampling.pipeline import SplitRule, write_samples

    if args.drop_frames is not None and args.drop_frames not in DROP_CHOICES:
        raise CliError(f"--drop-frames must be one of {DROP_CHOICES}, got {args.drop_frames}")
    if args.segment_m is not None and not args.segment_m > 0:
        raise CliError(f"--segment-m must be positive, got {args.segment_m}")
    if args.stride < 1:
        raise CliError(f"--stride must be at least 1, got {args.stride}")
    for path in args.inputs:
        if not path.is_file():
            raise CliError(f"{path}: no such file")
    _check_replaceable(args.out, args.inputs)
    try:
        sampler = SamplerConfig(
            max_neighbors=args.max_neighbors,
            neighbor_ahead_scale=args.neighbor_ahead_scale,
            neighbor_lateral_scale=args.neighbor_lateral_scale,
        )
        rule = SplitRule(
            by=args.split_by,
            group_regex=args.group_regex,
            val_groups=tuple(g for g in args.val_groups.split(",") if g),
            test_groups=tuple(g for g in args.test_groups.split(",") if g),
            fraction=args.fraction,
        )
        derive = _derive(args)
        if "short" in derive.kinds:
            derive.short_history_steps(sampler)  # a length the grid cannot hold is refused now
    except (ValueError, TypeError) as exc:
        raise CliError(str(exc)) from exc
    limit_blas_threads(1)
    with atomic_path(args.out) as partial:
        try:
            with Progress("samples", "recording", enabled=not args.no_progress, delay_s=2.0) as bar:
                manifest = write_samples(
                    _recordings(args.inputs, args.segment_m),
                    partial,
                    sampler,
                    FeatureConfig(),
                    rule,
                    stride=args.stride,
                    drop_frames=args.drop_frames,
                    progress=bar.update,
                    derive=derive,
                )
        except ValueError as exc:
            raise CliError(one_line(exc)) from exc
        _check_written(manifest, rule, args)
    counts = ", ".join(f"{k} {v}" for k, v in manifest["counts"].items())
    for kind in derive.kinds:
        counts += f"; {manifest['derived'][kind]['train_samples']} of train {kind} copies"
    print(f"wrote {sum(manifest['counts'].values())} samples to {args.out} ({counts})")
    return 0
