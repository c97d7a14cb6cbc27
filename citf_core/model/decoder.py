"""Multimodal decoder (eqs. 39-40): Y = F_theta(F_theta(O_bar)), F_theta = ReLU(MLP(GN(LSTM))).

Reading chosen (see docs/model.md): eq. 39 literally, F_theta over the n history tokens of
O_bar, then F_theta over its output sequence; one linear head maps the last output to the
whole future (F steps x M modes x 5 parameters) and two heads to the maneuvers. No LSTM
runs over the future, and none per mode: a recurrent pass per mode and future step would be
most of the forward pass's time.

**Option (``decoder_layers`` 1):** F_theta once instead of twice, its last output the
summary: the second LSTM over the first's 16 outputs is most of the decoder's cost.

**Choice (maneuver heads):** with ``maneuver_history`` the two maneuver heads read, beside
the decoder's summary, an MLP embedding of the target's own standardised (p, v, a) history
(H x 6 values), as CS-LSTM's heads read the encoding of the target's own track. Reached
only through the fused tokens and two LSTMs, the target's speed changes did not train the
heads within our budgets: every real-recipe CITF without it scored exactly the share of
"constant" on the test windows (docs/model.md has the numbers).

With ``maneuver_neighbors`` they also read :class:`NeighbourContext`'s summary of the
target's neighbours.

**Option (mode head, off by default):** the paper weights mode (M_p, M_v) by P(M_p)
P(M_v), so the most probable path is that of the most probable maneuver. With
``mode_head`` a third head, reading what the maneuver heads read, gives the 9 mode
probabilities itself, trained to name the mode whose path lies nearest the future
(training/loss.py), so that the most probable path is the one expected nearest; the
maneuver probabilities keep their meaning. Screened worse on the highway (docs/results.md).

Shapes: B targets, H history tokens, F future steps, M modes, d the decoder width, K
neighbour slots.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from citf_core.batch import N_KINEMATICS
from citf_core.model.config import CITFConfig
from citf_core.model.layers import TokenGroupNorm, gaussian_params, mlp, uniform_maneuvers
from citf_core.model.maneuver_context import NeighbourContext
from citf_core.model.prediction import PredictionTensors


class FTheta(nn.Module):
    """ReLU(MLP(GN(LSTM(x)))): (B, T, C_in) -> (B, T, d)."""

    def __init__(self, in_dim: int, dim: int, groups: int) -> None:
        super().__init__()
        self.lstm = nn.LSTM(in_dim, dim, batch_first=True)
        self.norm = TokenGroupNorm(groups, dim)
        self.mlp = mlp(dim, dim)  # the MLP's own ReLU is the outer ReLU of eq. 40

    def forward(self, x: Tensor, last_only: bool = False) -> Tensor:
        """``last_only``: GN and MLP act per token, so for the last output alone they can
        skip the other tokens; returns (B, 1, d) then."""
        hidden, _ = self.lstm(x)
        if last_only:
            hidden = hidden[:, -1:]
        return self.mlp(self.norm(hidden))


class MultimodalDecoder(nn.Module):
    """O_bar (B, H, d_z) -> PredictionTensors with M = 9 (or 1 for ablation Model E)."""

    def __init__(self, config: CITFConfig) -> None:
        super().__init__()
        d = config.decoder_dim
        self.future_steps = config.future_steps
        self.n_modes = config.n_modes
        self.mu_scale_m = float(config.mu_scale_m)
        self.first = FTheta(config.lean_dim, d, config.decoder_groups)
        self.second = FTheta(d, d, config.decoder_groups) if config.decoder_layers == 2 else None
        self.head = nn.Linear(d, self.n_modes * self.future_steps * 5)
        ego = config.maneuver_history_dim if config.maneuver_history else 0
        self.ego = (
            mlp(config.history_steps * N_KINEMATICS, ego)
            if config.maneuver_history and config.multimodal
            else None
        )
        around = config.maneuver_neighbor_dim if config.heads_read_neighbours else 0
        self.neighbours = NeighbourContext(around) if config.heads_read_neighbours else None
        self.lateral = nn.Linear(d + ego + around, 3) if config.multimodal else None
        self.longitudinal = nn.Linear(d + ego + around, 3) if config.multimodal else None
        chosen = config.mode_head and config.multimodal
        self.modes = nn.Linear(d + ego + around, config.n_modes) if chosen else None

    def _maneuvers(self, summary: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """(B, d [+ ego]) -> lateral (B, 3), longitudinal (B, 3), modes (B, M): the mode
        head's, else the product of the two."""
        if self.lateral is not None and self.longitudinal is not None:
            lat = torch.softmax(self.lateral(summary), dim=-1)
            lon = torch.softmax(self.longitudinal(summary), dim=-1)
            if self.modes is not None:
                return lat, lon, torch.softmax(self.modes(summary), dim=-1)
            # eq. 2's P(M) with M = (M_p, M_v) factorised; mode m = 3 * lateral + longitudinal
            return lat, lon, (lat[:, :, None] * lon[:, None, :]).reshape(-1, 9)
        lat, lon = uniform_maneuvers(summary.shape[0], summary)
        return lat, lon, torch.ones_like(summary[:, :1])

    def forward(
        self,
        o_bar: Tensor,
        target_history: Tensor,
        pair: Tensor | None = None,
        pair_defined: Tensor | None = None,
    ) -> PredictionTensors:
        """o_bar (B, H, d_z), target_history (B, H, 6) standardised, 0 where unobserved;
        pair (B, K, H, 6) and pair_defined (B, K, H): the neighbours relative to the target,
        scaled (read only with ``maneuver_neighbors``)."""
        b = o_bar.shape[0]
        if self.second is not None:
            summary = self.second(self.first(o_bar), last_only=True)[:, 0]  # (B, d): now
        else:
            summary = self.first(o_bar, last_only=True)[:, 0]
        raw = self.head(summary).reshape(b, self.n_modes, self.future_steps, 5)
        mu, sigma, rho = gaussian_params(raw, self.mu_scale_m)
        heads_in = summary
        if self.ego is not None:
            heads_in = torch.cat([summary, self.ego(target_history.reshape(b, -1))], dim=-1)
        if self.neighbours is not None:
            if pair is None or pair_defined is None:
                raise ValueError("maneuver_neighbors needs the neighbours' pair features")
            heads_in = torch.cat([heads_in, self.neighbours(pair, pair_defined)], dim=-1)
        lat, lon, modes = self._maneuvers(heads_in)
        return PredictionTensors(mu, sigma, rho, modes, lat, lon)
