"""Scene-centric CITF: every vehicle encoded once per tick, all targets in one pass.

Shapes: V vehicles, H history steps, K neighbours, B targets, S = 1 + K slots, F future
steps, M modes. Inputs are the raw tensors of :class:`citf_core.scene.SceneBatch`; the
output is :class:`PredictionTensors` in each target's own frame, as CITF's.

What runs per vehicle (in its own frame, shared by every target that sees it): the
standardisation, the safety encoder on the scene graph (eqs. 11-15), driver behaviour
profiling (eqs. 26-27), the priority LSTM on the vehicle's own h_bar_i and S_i (eqs. 28,
30-31) and the stream embeddings (eq. 32). What runs per target: the GRUs of eq. 34 on
its own streams, the Leanformer (eqs. 33-38) with the pair features P_ij (eq. 29) of its
K neighbours seen from it, and the decoder (eqs. 39-40). docs/model.md maps every
equation.
"""

from __future__ import annotations

import torch
from torch import Tensor

from citf_core.batch import N_KINEMATICS
from citf_core.model.citf import CITF
from citf_core.model.config import CITFConfig
from citf_core.model.inputs import check_scene_inputs, zero_invalid
from citf_core.model.normalization import Normalization
from citf_core.model.prediction import PredictionTensors
from citf_core.model.priority import PriorityEncoder
from citf_core.model.scene_encoders import SceneSafetyAssessment
from citf_core.model.scene_frames import (
    first_differences,
    own_frame,
    pair_steps,
    slot_major,
    target_slots,
)
from citf_core.model.scene_interaction import SceneLeanformer


class SceneCITF(CITF):
    """Raw SceneBatch tensors -> PredictionTensors (mu (B, M, F, 2), ...); the layers of
    CITF, with the safety encoder, the priority inputs and the Leanformer made shareable
    (module docstring)."""

    def __init__(self, config: CITFConfig, normalization: Normalization | None = None) -> None:
        super().__init__(config, normalization)
        self.input_form = "scene"  # what callers build for it (citf_core.model.inputs)

    def _build_form_modules(self, c: CITFConfig) -> None:
        """The shareable safety encoder, priority LSTM and Leanformer instead of CITF's."""
        self.safety = None
        self.leanformer = None
        self.vehicle_safety = SceneSafetyAssessment(c) if c.use_safety else None
        width = (2 if c.agent_history else 1) * N_KINEMATICS  # [h_bar ‖] S; P is a pair term
        self.priority = PriorityEncoder(c, width)
        self.scene_leanformer = SceneLeanformer(c) if c.use_interaction else None

    def _vehicle_streams(
        self,
        raw: Tensor,
        own: Tensor,
        safety: Tensor,
        behaviour: Tensor,
        valid: Tensor,
        neighbors: Tensor,
    ) -> list[Tensor]:
        """MLP-embedded [safety, behaviour,] priority streams of every vehicle, each
        (V, H, stream_dim); raw scene-frame and own-frame kinematics (V, H, 6)."""
        streams: list[Tensor] = []
        if self.vehicle_safety is not None and self.embed_safety is not None:
            o_safety = self.vehicle_safety.encode(safety, raw[..., 0:2], valid, neighbors)
            streams.append(self.embed_safety(o_safety))
            if self.behaviour is not None and self.embed_behaviour is not None:
                o_behaviour = self.behaviour(behaviour[None], o_safety[None], valid[None])[0]
                streams.append(self.embed_behaviour(o_behaviour))
        steps = self.normalizer.own_steps(first_differences(own, valid))
        if self.agent_history:
            steps = torch.cat([self.normalizer.kinematics(own), steps], dim=-1)
        pooled = zero_invalid(steps, valid)
        streams.append(self.embed_priority(self.priority(pooled[None], valid[None])[0]))
        return streams

    # a scene rather than windows: the inputs differ from CITF's, the layers are CITF's
    def forward(  # type: ignore[override]
        self,
        kinematics: Tensor,
        safety: Tensor,
        behaviour: Tensor,
        history_mask: Tensor,
        vehicle_heading_rad: Tensor,
        neighbors: Tensor,
        targets: Tensor,
    ) -> PredictionTensors:
        check_scene_inputs(
            kinematics,
            safety,
            behaviour,
            history_mask,
            vehicle_heading_rad,
            neighbors,
            targets,
            self.history_steps,
        )
        return self.predict_checked(
            kinematics, safety, behaviour, history_mask, vehicle_heading_rad, neighbors, targets
        )

    def predict_checked(
        self,
        kinematics: Tensor,
        safety: Tensor,
        behaviour: Tensor,
        history_mask: Tensor,
        vehicle_heading_rad: Tensor,
        neighbors: Tensor,
        targets: Tensor,
    ) -> PredictionTensors:
        """``forward`` on inputs already checked by :func:`check_scene_inputs` (its
        data-dependent checks cannot be part of a ``torch.export`` graph)."""
        valid = history_mask
        raw = zero_invalid(kinematics, valid)
        own = own_frame(raw, vehicle_heading_rad, valid)
        streams = self._vehicle_streams(
            raw,
            own,
            zero_invalid(self.normalizer.safety(safety), valid),
            zero_invalid(self.normalizer.behaviour(behaviour), valid),
            valid,
            neighbors,
        )
        tokens = torch.cat(streams, dim=-1)  # eq. 32: O of every vehicle, (V, H, d_z)
        rows, slot_ok = target_slots(targets, neighbors)
        steps = torch.zeros(0)
        if self.scene_leanformer is not None:
            steps = pair_steps(raw, vehicle_heading_rad, valid, rows, self.relative_priority)
            l_q, l_k = self._extra_tokens([s[targets][:, None] for s in streams])
            o_bar = self.scene_leanformer(
                tokens,
                rows,
                slot_ok,
                steps,
                self.normalizer.pair_scale(self.relative_priority),
                valid,
                l_q,
                l_k,
            )
        elif self.pool is not None:
            o_bar = self.pool(tokens[rows], slot_ok)
        else:
            raise RuntimeError("CITF needs an interaction module or its Model D replacement")
        own_target = own[targets]  # (B, H, 6): the target's track in its own frame
        std_target = zero_invalid(self.normalizer.kinematics(own_target), valid[targets])
        if self.heads_read_neighbours:  # the heads read the neighbours (slots 1..K)
            if self.scene_leanformer is None or not self.relative_priority:
                steps = pair_steps(raw, vehicle_heading_rad, valid, rows, True)
            pair, pair_ok = slot_major(steps, valid, rows, slot_ok, True)
            scaled = self.normalizer.pair(pair[:, 1:], True)
            out = self.decoder(o_bar, std_target, scaled, pair_ok[:, 1:])
        else:
            out = self.decoder(o_bar, std_target)
        if self.prior is None:
            return out
        mu = out.mu_m + self.prior(own_target[:, None])
        return PredictionTensors(
            mu, out.sigma_m, out.rho, out.mode_prob, out.lateral_prob, out.longitudinal_prob
        )
