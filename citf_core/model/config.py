"""Typed, frozen configurations of CITF and of the baselines.

Every size of a model lives here, so that a checkpoint or an exported manifest can carry
the configuration and loading rebuilds exactly the same network (nanoGPT style).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

HISTORY_STEPS = 16  # 3 s at 5 Hz, the last one being the current time
FUTURE_STEPS = 25  # 5 s at 5 Hz
DT_S = 0.2

# The paper's ablation variants (Table "Different components of ablation study").
ABLATIONS = {
    "A": {"use_behaviour": False},
    "B": {"use_safety": False, "use_behaviour": False},
    "C": {"relative_priority": False},
    "D": {"use_interaction": False},
    "E": {"multimodal": False},
    "F": {},
}


# CITFConfig fields added after models were trained with the version before them, with
# the value that builds those models: a record without them is such a model (registry's
# fill_added_fields). Any other missing field is refused.
ADDED_CITF_FIELDS: dict[str, Any] = {
    "maneuver_neighbors": False,
    "maneuver_neighbor_dim": 32,
    "mode_head": False,
    "decoder_layers": 2,
}


def _check_positive(config: Any) -> None:
    for f in fields(config):
        value = getattr(config, f.name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        if not math.isfinite(value) or value <= 0:
            raise ValueError(f"{f.name} must be a positive finite number, got {value!r}")


def config_from_dict(cls: type, data: dict[str, Any]) -> Any:
    """Rebuild a config dataclass from ``asdict`` output, refusing unknown keys."""
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"unknown {cls.__name__} fields: {unknown}")
    return cls(**data)


@dataclass(frozen=True)
class CITFConfig:
    """Sizes and switches of CITF; the defaults give 295K parameters (paper: 294.61K).

    The paper gives no widths. The defaults keep the per-agent, per-step encoders narrow
    (they run on B x N x H tokens) and put most parameters in the decoder, which runs once
    per target, so the width costs per target rather than per agent and step.

    The ``use_*``/``relative_priority``/``multimodal`` switches reproduce the paper's
    ablation Models A-E (see :func:`CITFConfig.ablation`).
    """

    history_steps: int = HISTORY_STEPS
    future_steps: int = FUTURE_STEPS
    dt_s: float = DT_S
    graph_radius_m: float = 50.0  # GCN edges, the same r as the feature spec's graph
    gcn_self_weight: float = 1.0  # lambda_A of A~ = A + lambda_A I
    embed_dim: int = 16  # MLP embedding of raw safety / behaviour / priority inputs
    gcn_dim: int = 24
    encoder_dim: int = 24  # output width of the safety, behaviour and priority encoders
    encoder_heads: int = 2
    lstm_dim: int = 24  # behaviour and priority LSTMs
    stream_dim: int = 12  # MLP embedding of each stream before the Leanformer concat
    lean_heads: int = 4
    lean_rank: int = 8  # k: the Linformer projection of the n = history_steps tokens
    decoder_dim: int = 92
    decoder_groups: int = 4
    # F_theta applications of eq. 39: 2 as the paper writes it, or 1 (the decoder's second
    # LSTM is most of its cost; see decoder.py)
    decoder_layers: int = 2
    mu_scale_m: float = 2.0  # output scale of the mean positions (see layers.gaussian_params)
    velocity_prior: bool = True  # predict the residual on p + v t (see prior.py)
    use_safety: bool = True
    use_behaviour: bool = True
    relative_priority: bool = True
    use_interaction: bool = True
    multimodal: bool = True
    # h_bar_i of eq. 30: each agent's own standardised (p, v, a) history as a priority-LSTM
    # input beside S_i and P_i0 (see docs/model.md)
    agent_history: bool = True
    # the maneuver heads also read the target's own standardised history (see decoder.py)
    maneuver_history: bool = True
    maneuver_history_dim: int = 32
    # the maneuver heads also read the neighbours' kinematics relative to the target
    # (see maneuver_context.py)
    maneuver_neighbors: bool = False
    maneuver_neighbor_dim: int = 32
    # the mode probabilities come from their own head, trained to give the mode whose path
    # is nearest the future (else they are the product of the maneuver probabilities;
    # see decoder.py)
    mode_head: bool = False

    def __post_init__(self) -> None:
        _check_positive(self)
        for name in ("encoder_dim", "gcn_dim"):
            if getattr(self, name) % self.encoder_heads:
                raise ValueError(f"{name} must be divisible by encoder_heads")
        if self.stream_dim % self.lean_heads:
            raise ValueError("stream_dim must be divisible by lean_heads (d_z splits into heads)")
        if self.decoder_dim % self.decoder_groups:
            raise ValueError("decoder_dim must be divisible by decoder_groups")
        if self.decoder_layers not in (1, 2):
            raise ValueError(f"decoder_layers must be 1 or 2, got {self.decoder_layers!r}")
        if self.lean_rank > self.history_steps:
            raise ValueError("lean_rank must not exceed history_steps (it is a reduction)")
        if self.use_behaviour and not self.use_safety:
            raise ValueError(
                "use_behaviour requires use_safety: Driver Behaviour Profiling is part of the "
                "Perceived-Safety module and its LSTM takes the safety features (eq. 26)"
            )

    @property
    def n_modes(self) -> int:
        """M: 9 maneuver-conditioned modes, or 1 without the multimodal decoder."""
        return 9 if self.multimodal else 1

    @property
    def heads_read_neighbours(self) -> bool:
        """Whether maneuver heads exist and read the neighbours (``maneuver_neighbors``;
        Model E has no heads, so nothing to read them)."""
        return self.maneuver_neighbors and self.multimodal

    @property
    def lean_dim(self) -> int:
        """d_z: width of the Leanformer tokens, the concat of the active streams."""
        return self.stream_dim * (1 + int(self.use_safety) + int(self.use_behaviour))

    @classmethod
    def ablation(cls, model: str, **overrides: Any) -> CITFConfig:
        """The paper's ablation Model ``A``..``E`` (or ``F``, the full model)."""
        if model not in ABLATIONS:
            raise ValueError(f"unknown ablation model {model!r}; choose from {sorted(ABLATIONS)}")
        return replace(cls(**overrides), **ABLATIONS[model])

    def to_dict(self) -> dict[str, Any]:
        """JSON-able record (checkpoints and manifests)."""
        return asdict(self)


@dataclass(frozen=True)
class LSTMBaselineConfig:
    """CS-LSTM-style vanilla encoder-decoder over the target's own history."""

    history_steps: int = HISTORY_STEPS
    future_steps: int = FUTURE_STEPS
    dt_s: float = DT_S
    embed_dim: int = 32
    encoder_dim: int = 32
    decoder_dim: int = 128
    mu_scale_m: float = 2.0  # output scale of the mean positions (see layers.gaussian_params)
    velocity_prior: bool = True  # predict the residual on p + v t (see prior.py)

    def __post_init__(self) -> None:
        _check_positive(self)

    @property
    def n_modes(self) -> int:
        """M = 9, one per (lateral, longitudinal) maneuver."""
        return 9

    def to_dict(self) -> dict[str, Any]:
        """JSON-able record (checkpoints and manifests)."""
        return asdict(self)


@dataclass(frozen=True)
class PhysicsConfig:
    """Constant-velocity / constant-acceleration extrapolation with a fixed spread.

    The spread is not learned: sigma(t) = sigma0_m + sigma_growth_mps * t, only so that
    the Gaussian output (and an NLL) is defined; it is not a calibrated uncertainty.
    """

    history_steps: int = HISTORY_STEPS
    future_steps: int = FUTURE_STEPS
    dt_s: float = DT_S
    sigma0_m: float = 0.3
    sigma_growth_mps: float = 0.6

    def __post_init__(self) -> None:
        _check_positive(self)

    @property
    def n_modes(self) -> int:
        """M = 1."""
        return 1

    def to_dict(self) -> dict[str, Any]:
        """JSON-able record (checkpoints and manifests)."""
        return asdict(self)


@dataclass(frozen=True)
class IDMConfig(PhysicsConfig):
    """Lane following: the Intelligent Driver Model along the target's heading behind the
    nearest vehicle ahead in its lane, the lateral velocity decaying to lane keeping.

    IDM parameters are round passenger-car values near those of Treiber, Hennecke and
    Helbing (2000: T 1.6 s, s0 2 m, a 0.73 m/s², b 1.67 m/s²), not fitted;
    ``vehicle_length_m`` turns centre distances into gaps (the inputs carry no sizes); a
    neighbour is in the lane within ``lane_half_width_m`` of the target's lateral position;
    the desired speed is ``free_speed_factor`` times the highest speed of the target's
    history. The grid and the spread are PhysicsConfig's.
    """

    time_headway_s: float = 1.5
    min_gap_m: float = 2.0
    max_accel_mps2: float = 1.0
    comfort_decel_mps2: float = 1.5
    max_decel_mps2: float = 9.0
    vehicle_length_m: float = 4.5
    lane_half_width_m: float = 1.8
    lateral_decay_s: float = 1.5
    substeps: int = 4
    free_speed_factor: float = 1.0
