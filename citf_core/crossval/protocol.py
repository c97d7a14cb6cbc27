"""What a cross-validation compares: the protocol (domains, folds, bootstrap) and the
recipe (model, data, training stages) it judges, both read from JSON."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from citf_core.data.derived import DERIVED_KINDS
from citf_core.model.registry import TRAINABLE_KINDS
from citf_core.training.config import TrainConfig

PHYSICS_KINDS = ("cv", "ca", "idm")
ENSEMBLE = "ensemble"  # a recipe's model: its members' fold models, combined
RUN_RECIPE_FILE = "recipe.json"  # what marks a folder as a cross-validation run
REAL = "real"  # a stage's data entry: the fold's training recordings of every domain
SELECTIONS = ("best", "last")


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(f"{path}: must hold a JSON object")
    return data


def _known_keys(data: dict[str, Any], allowed: set[str], where: str) -> None:
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ValueError(f"{where}: unknown keys {unknown} (allowed: {sorted(allowed)})")


def is_cv_run(spec: str | Path) -> bool:
    """Whether ``spec`` is the folder of a ``citf cv`` run (its fold models can be scored
    again, e.g. on windows with missing frames)."""
    return Path(spec).is_dir() and (Path(spec) / RUN_RECIPE_FILE).is_file()


def _derived_kinds(derived: Any, mirror: Any, path: Path) -> tuple[str, ...]:
    """A recipe file's ``derived`` list, with ``"mirror": true`` as another way to say it."""
    if not isinstance(mirror, bool):
        raise ValueError(f"{path}: mirror must be true or false")
    if not isinstance(derived, list) or not all(isinstance(k, str) for k in derived):
        raise ValueError(f"{path}: derived must be a list of names")
    return tuple(derived) + (("mirror",) if mirror and "mirror" not in derived else ())


@dataclass(frozen=True)
class Domain:
    """One domain (highway, urban): samples folders whose every split is used, and the
    regex whose first capture group is a recording's group."""

    name: str
    samples: tuple[Path, ...]
    group_regex: str

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[A-Za-z0-9_-]+", self.name):
            raise ValueError(f"domain name {self.name!r}: letters, digits, _ and - only")
        if not self.samples:
            raise ValueError(f"domain {self.name}: no samples folders")
        try:
            re.compile(self.group_regex)
        except re.error as exc:
            raise ValueError(f"domain {self.name}: group_regex is not a regex: {exc}") from None


@dataclass(frozen=True)
class Protocol:
    """Domains, k folds per domain, and a bootstrap of ``draws`` over recordings giving
    ``level`` intervals (seeded: the same data gives the same intervals)."""

    domains: tuple[Domain, ...]
    folds: int = 5
    draws: int = 2000
    level: float = 0.9
    seed: int = 0

    def __post_init__(self) -> None:
        if not self.domains:
            raise ValueError("the protocol names no domain")
        names = [d.name for d in self.domains]
        if len(set(names)) != len(names):
            raise ValueError(f"domain names repeat: {names}")
        if self.folds < 2:
            raise ValueError(f"folds must be at least 2, got {self.folds}")
        if self.draws < 100:
            raise ValueError(f"draws must be at least 100, got {self.draws}")
        if not 0 < self.level < 1:
            raise ValueError(f"level must be in (0, 1), got {self.level}")

    @staticmethod
    def from_file(path: Path, folds: int | None = None) -> Protocol:
        """The protocol of a JSON file; relative samples paths are relative to the current
        folder (the repository root, as in the Makefile)."""
        data = _read_json(path)
        _known_keys(data, {"domains", "folds", "draws", "level", "seed"}, str(path))
        raw = data.pop("domains", None)
        if not isinstance(raw, dict) or not raw:
            raise ValueError(f"{path}: 'domains' must map names to {{samples, group_regex}}")
        domains = []
        for name, spec in raw.items():
            if not isinstance(spec, dict):
                raise ValueError(f"{path}: domain {name} must be an object")
            _known_keys(spec, {"samples", "group_regex"}, f"{path}: domain {name}")
            samples = spec.get("samples")
            if isinstance(samples, str):
                samples = [samples]
            if not isinstance(samples, list) or not all(isinstance(s, str) for s in samples):
                raise ValueError(f"{path}: domain {name}: samples must be a list of folders")
            if not isinstance(spec.get("group_regex"), str):
                raise ValueError(f"{path}: domain {name}: group_regex must be a string")
            domains.append(Domain(name, tuple(Path(s) for s in samples), spec["group_regex"]))
        if folds is not None:
            data["folds"] = folds
        return Protocol(tuple(domains), **data)

    def to_dict(self) -> dict[str, Any]:
        return {
            "domains": {
                d.name: {"samples": [str(s) for s in d.samples], "group_regex": d.group_regex}
                for d in self.domains
            },
            "folds": self.folds,
            "draws": self.draws,
            "level": self.level,
            "seed": self.seed,
        }


@dataclass(frozen=True)
class Stage:
    """One training stage: its data (``"real"`` = the fold's training recordings, or a
    samples folder used whole, e.g. simulation or I-80) and TrainConfig fields (with an
    optional model_config). Each stage after the first starts from the one before."""

    data: tuple[str, ...]
    train: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.data:
            raise ValueError("a stage needs data")
        TrainConfig.from_dict(self.train)  # refuses unknown keys and wrong types now

    @property
    def uses_folds(self) -> bool:
        return REAL in self.data


@dataclass(frozen=True)
class Recipe:
    """What is judged: a physics model, a trainable one with its stages, or a model already
    trained (an exported folder or checkpoint, scored as it is: only on recordings it was
    not trained on is its score a held-out one). ``select``:
    the checkpoint each fold evaluates, the best on an inner validation fold (one of the
    training folds, held out of training) or the last of training on all training folds.
    ``derived``: the kinds of derived copies of the training recordings (mirror, smooth,
    thin) trained on too; the domains' samples folders must hold them (``citf data samples
    --mirror --smooth --thin KEEP``). A recipe file may say ``"mirror": true`` for
    ``"derived": ["mirror"]``. ``train_share``: the share of each domain's training
    recording groups a fold trains on (drawn per fold, seeded; the paper's 25 % data
    experiment), their derived copies with them. A ``model`` that is a cross-validation
    run's folder scores that run's fold models again, each on its own fold; ``model``
    "ensemble" scores, in each fold, the :class:`~citf_core.model.ensemble.Ensemble` of
    the fold models of the runs ``members``."""

    name: str
    model: str
    stages: tuple[Stage, ...] = ()
    select: str = "best"
    train_domains: tuple[str, ...] | None = None
    derived: tuple[str, ...] = ()
    train_share: float = 1.0
    members: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if (self.model == ENSEMBLE) != bool(self.members):
            raise ValueError(
                f"recipe {self.name}: 'members' (cross-validation runs) go with model "
                f"'{ENSEMBLE}', and it needs them"
            )
        for run in self.members:
            if not is_cv_run(run):
                raise ValueError(f"recipe {self.name}: member {run} is not a cross-validation run")
        if len(self.members) == 1:
            raise ValueError(f"recipe {self.name}: an ensemble needs at least two members")
        known = (*PHYSICS_KINDS, *TRAINABLE_KINDS, ENSEMBLE)
        if self.model not in known and not Path(self.model).exists():
            raise ValueError(
                f"recipe {self.name}: model must be one of {list(known)} "
                "or an exported model folder or checkpoint"
            )
        unknown = [k for k in self.derived if k not in DERIVED_KINDS]
        if unknown or len(set(self.derived)) != len(self.derived):
            raise ValueError(
                f"recipe {self.name}: derived must name distinct kinds of {list(DERIVED_KINDS)}, "
                f"got {list(self.derived)}"
            )
        if self.select not in SELECTIONS:
            raise ValueError(f"recipe {self.name}: select must be one of {SELECTIONS}")
        share = self.train_share
        if isinstance(share, bool) or not isinstance(share, int | float) or not 0 < share <= 1:
            raise ValueError(f"recipe {self.name}: train_share must be in (0, 1], got {share!r}")
        if self.trained and not self.stages:
            raise ValueError(f"recipe {self.name}: a {self.model} model needs training stages")
        if not self.trained and self.stages:
            raise ValueError(f"recipe {self.name}: {self.model} is not trained; drop 'stages'")
        if self.trained and not any(s.uses_folds for s in self.stages):
            raise ValueError(f"recipe {self.name}: no stage trains on the folds ('real')")

    @property
    def trained(self) -> bool:
        return self.model in TRAINABLE_KINDS

    @property
    def reuses_run(self) -> bool:
        """Whether the model is a cross-validation run's fold models."""
        return is_cv_run(self.model)

    @staticmethod
    def from_spec(spec: str) -> Recipe:
        """A physics model by name (cv, ca, idm), an exported model folder or checkpoint, or
        a recipe JSON file."""
        if spec in PHYSICS_KINDS:
            return Recipe(spec, spec)
        path = Path(spec)
        if is_cv_run(path):  # the run's own fold models, scored again
            source = _read_json(path / RUN_RECIPE_FILE)
            return Recipe(str(source.get("name", path.name)), str(path))
        if path.is_dir() or path.suffix == ".pt":  # a model trained elsewhere
            return Recipe(path.name, spec)
        if not path.is_file():
            raise ValueError(
                f"recipe {spec!r} is neither one of {list(PHYSICS_KINDS)} nor a recipe file"
            )
        data = _read_json(path)
        _known_keys(
            data,
            {
                "name",
                "model",
                "stages",
                "select",
                "train_domains",
                "mirror",
                "derived",
                "train_share",
                "members",
            },
            str(path),
        )
        stages = []
        for i, raw in enumerate(data.pop("stages", []) or []):
            if not isinstance(raw, dict):
                raise ValueError(f"{path}: stage {i} must be an object")
            _known_keys(raw, {"data", "train"}, f"{path}: stage {i}")
            d = raw.get("data")
            if not isinstance(d, list) or not all(isinstance(x, str) for x in d):
                raise ValueError(f"{path}: stage {i}: data must be a list of strings")
            try:
                stages.append(Stage(tuple(d), dict(raw.get("train") or {})))
            except ValueError as exc:
                raise ValueError(f"{path}: stage {i}: {exc}") from exc
        domains = data.pop("train_domains", None)
        members = data.pop("members", [])
        if not isinstance(members, list) or not all(isinstance(m, str) for m in members):
            raise ValueError(f"{path}: members must be a list of run folders")
        derived = _derived_kinds(data.pop("derived", []), data.pop("mirror", False), path)
        return Recipe(
            name=str(data.pop("name", path.stem)),
            model=str(data.pop("model", "citf")),
            stages=tuple(stages),
            train_domains=None if domains is None else tuple(domains),
            derived=derived,
            members=tuple(members),
            **data,
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "model": self.model,
            "select": self.select,
            "train_domains": None if self.train_domains is None else list(self.train_domains),
            "derived": list(self.derived),
            "train_share": self.train_share,
            "stages": [{"data": list(s.data), "train": s.train} for s in self.stages],
            **({"members": list(self.members)} if self.members else {}),
        }
