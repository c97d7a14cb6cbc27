"""CITF: the paper's full model (section "Trajectory Prediction Model") and its ablations.

Shapes: B targets, N agent slots (0 = target), H history steps, F future steps, M modes.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from citf_core.model.config import CITFConfig
from citf_core.model.decoder import MultimodalDecoder
from citf_core.model.gru_pair import paired_gru, pairing_on
from citf_core.model.inputs import check_inputs, step_validity, zero_invalid
from citf_core.model.layers import mlp
from citf_core.model.leanformer import Leanformer, MeanPoolInteraction
from citf_core.model.maneuver_context import window_pairs
from citf_core.model.normalization import InputNormalizer, Normalization
from citf_core.model.prediction import PredictionTensors
from citf_core.model.prior import VelocityPrior
from citf_core.model.priority import PriorityEncoder, priority_inputs
from citf_core.model.safety import BehaviourProfiling, SafetyAssessment


class CITF(nn.Module):
    """Raw Batch tensors -> PredictionTensors (mu (B, M, F, 2), sigma, rho, probabilities)."""

    def __init__(self, config: CITFConfig, normalization: Normalization | None = None) -> None:
        super().__init__()
        self.config = config
        self.history_steps = config.history_steps
        self.relative_priority = config.relative_priority
        self.agent_history = config.agent_history
        self.heads_read_neighbours = config.heads_read_neighbours  # pair inputs for the heads
        self.normalizer = InputNormalizer(normalization or Normalization())
        c = config
        self._build_form_modules(c)
        self.behaviour = BehaviourProfiling(c) if c.use_behaviour else None
        self.embed_safety = mlp(c.encoder_dim, c.stream_dim) if c.use_safety else None
        self.embed_behaviour = mlp(c.encoder_dim, c.stream_dim) if c.use_behaviour else None
        self.embed_priority = mlp(c.encoder_dim, c.stream_dim)
        q_streams = int(c.use_safety) + int(c.use_behaviour)
        lean = c.use_interaction
        self.gru_q = (
            nn.GRU(q_streams * c.stream_dim, c.lean_dim, batch_first=True)
            if lean and q_streams
            else None
        )
        k_width = (1 + int(c.use_safety)) * c.stream_dim
        self.gru_k = nn.GRU(k_width, c.lean_dim, batch_first=True) if lean else None
        # with both GRUs (so with safety), the target's streams [safety, (behaviour,)]
        # priority feed them as one input: L_q reads all but priority, L_k safety and
        # priority (see paired_gru); empty where there is no pair
        width = c.stream_dim
        both = self.gru_q is not None and self.gru_k is not None
        self.q_columns = list(range(q_streams * width)) if both else []
        self.k_columns = (
            list(range(width)) + [q_streams * width + i for i in range(width)] if both else []
        )
        self.pool = None if lean else MeanPoolInteraction(c)
        self.decoder = MultimodalDecoder(c)
        self.prior = VelocityPrior(c.future_steps, c.dt_s) if c.velocity_prior else None

    def _build_form_modules(self, c: CITFConfig) -> None:
        """The modules that depend on the input form: here those of the target-centric
        windows (the scene-centric subclass builds its own)."""
        self.safety = SafetyAssessment(c) if c.use_safety else None
        self.priority = PriorityEncoder(c)
        self.leanformer = Leanformer(c) if c.use_interaction else None

    def _priority_inputs(self, kinematics: Tensor, standardised: Tensor, valid: Tensor) -> Tensor:
        """Raw and standardised kinematics (B, N, H, 6) -> eq. 30's LSTM inputs
        (B, N, H, 12 or 18): [h_bar_i (standardised p, v, a) ‖] S_i ‖ P_i0, zero at
        unobserved steps."""
        raw = priority_inputs(kinematics, valid, self.relative_priority)
        pooled = self.normalizer.priority(raw, self.relative_priority)
        if self.agent_history:
            pooled = torch.cat([standardised, pooled], dim=-1)
        return zero_invalid(pooled, valid)

    def _streams(
        self,
        kinematics: Tensor,
        standardised: Tensor,
        safety: Tensor,
        behaviour: Tensor,
        valid: Tensor,
    ) -> list[Tensor]:
        """MLP-embedded [safety, behaviour,] priority streams, each (B, N, H, stream_dim)."""
        streams: list[Tensor] = []
        if self.safety is not None and self.embed_safety is not None:
            o_safety = self.safety(safety, kinematics[..., 0:2], valid)
            streams.append(self.embed_safety(o_safety))
            if self.behaviour is not None and self.embed_behaviour is not None:
                o_behaviour = self.behaviour(behaviour, o_safety, valid)
                streams.append(self.embed_behaviour(o_behaviour))
        pooled = self._priority_inputs(kinematics, standardised, valid)
        streams.append(self.embed_priority(self.priority(pooled, valid)))
        return streams

    def _extra_tokens(self, streams: list[Tensor]) -> tuple[Tensor | None, Tensor | None]:
        """L_q = GRU(safety ‖ behaviour), L_k = GRU(safety ‖ priority) of the target (eq. 34),
        each (B, H, d_z) or None when its streams are ablated.

        Eqs. 33-34 carry no agent index; they are computed for the target, the agent being
        predicted, and added (eq. 33) to the query and key inputs of every agent's token at
        the same step, so every key is read in the light of the target's own state. A GRU per
        agent would cost about 3 ms of a 10 ms budget for 32 targets on 2 CPU cores. With
        both, on CPU, the two GRUs run as one (:func:`paired_gru`, the same recurrences).
        """
        l_q: Tensor | None = None
        l_k: Tensor | None = None
        # on CPU only: its GRU runs step by step; cuDNN's fuses the steps and wants the
        # modules' own flattened weights
        paired = streams[0].device.type == "cpu"
        if not torch.jit.is_scripting():  # an eager model runs them apart in grus_apart()
            paired = paired and pairing_on()
        if paired and self.gru_q is not None and self.gru_k is not None:
            target = torch.cat([s[:, 0] for s in streams], dim=-1)
            q, k = self.gru_q, self.gru_k
            q_weights = [q.weight_ih_l0, q.weight_hh_l0, q.bias_ih_l0, q.bias_hh_l0]
            k_weights = [k.weight_ih_l0, k.weight_hh_l0, k.bias_ih_l0, k.bias_hh_l0]
            # mypy types nn.GRU's weight attributes as Tensor | Module
            return paired_gru(target, q_weights, self.q_columns, k_weights, self.k_columns)  # type: ignore[arg-type]
        if self.gru_q is not None:
            l_q, _ = self.gru_q(torch.cat([s[:, 0] for s in streams[:-1]], dim=-1))
        if self.gru_k is not None:
            parts = [streams[0], streams[-1]] if len(streams) > 1 else streams
            l_k, _ = self.gru_k(torch.cat([s[:, 0] for s in parts], dim=-1))
        return l_q, l_k

    def forward(
        self,
        kinematics: Tensor,
        safety: Tensor,
        behaviour: Tensor,
        agent_mask: Tensor,
        history_mask: Tensor,
    ) -> PredictionTensors:
        check_inputs(kinematics, safety, behaviour, self.history_steps)
        valid = step_validity(agent_mask, history_mask)
        raw_kin = zero_invalid(kinematics, valid)  # raw metres for the GCN's radius graph
        std_kin = self.normalizer.kinematics(raw_kin)  # h_bar_i and the target's own track
        streams = self._streams(
            raw_kin,
            std_kin,
            zero_invalid(self.normalizer.safety(safety), valid),
            zero_invalid(self.normalizer.behaviour(behaviour), valid),
            valid,
        )
        tokens = torch.cat(streams, dim=-1)  # eq. 32: O, (B, N, H, d_z)
        if self.leanformer is not None:
            l_q, l_k = self._extra_tokens(streams)
            o_bar = self.leanformer(tokens, l_q, l_k, valid, agent_mask)
        elif self.pool is not None:
            o_bar = self.pool(tokens, agent_mask)
        else:
            raise RuntimeError("CITF needs an interaction module or its Model D replacement")
        pair: Tensor | None = None
        pair_defined: Tensor | None = None
        if self.heads_read_neighbours:
            raw_pair, pair_defined = window_pairs(raw_kin, valid)
            pair = self.normalizer.pair(raw_pair, True)
        target_std = zero_invalid(std_kin[:, :1], valid[:, :1])[:, 0]
        out = self.decoder(o_bar, target_std, pair, pair_defined)
        if self.prior is None:
            return out
        mu = out.mu_m + self.prior(raw_kin)
        return PredictionTensors(
            mu, out.sigma_m, out.rho, out.mode_prob, out.lateral_prob, out.longitudinal_prob
        )
