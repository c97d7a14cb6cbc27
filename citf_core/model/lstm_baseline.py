"""CS-LSTM-style vanilla encoder-decoder with maneuver-conditioned modes (a learned peer).

Like CS-LSTM (Deo and Trivedi, 2018) without its social pooling: an LSTM encodes the
target's own history; two heads give lateral and longitudinal maneuver probabilities; the
decoder LSTM runs once per maneuver with the one-hot maneuver appended to the encoding,
all 9 maneuvers batched into one call. Shapes: B targets, H history, F future, M = 9.
"""

# No `from __future__ import annotations`: TorchScript reads the buffer annotation below.
import torch
from torch import Tensor, nn

from citf_core.batch import N_KINEMATICS
from citf_core.model.config import LSTMBaselineConfig
from citf_core.model.inputs import check_inputs, step_validity, zero_invalid
from citf_core.model.layers import gaussian_params, mlp
from citf_core.model.normalization import InputNormalizer, Normalization
from citf_core.model.prediction import PredictionTensors
from citf_core.model.prior import VelocityPrior


def maneuver_codes() -> Tensor:
    """(9, 6): one-hot lateral ‖ one-hot longitudinal, mode m = 3 * lateral + longitudinal."""
    eye = torch.eye(3)
    return torch.cat([eye.repeat_interleave(3, dim=0), eye.repeat(3, 1)], dim=1)


class LSTMBaseline(nn.Module):
    """Raw Batch tensors -> PredictionTensors with M = 9."""

    codes: torch.Tensor

    def __init__(
        self, config: LSTMBaselineConfig, normalization: Normalization | None = None
    ) -> None:
        super().__init__()
        self.config = config
        self.history_steps = config.history_steps
        self.future_steps = config.future_steps
        self.mu_scale_m = float(config.mu_scale_m)
        self.normalizer = InputNormalizer(normalization or Normalization())
        self.embed = mlp(N_KINEMATICS, config.embed_dim)
        self.encoder = nn.LSTM(config.embed_dim, config.encoder_dim, batch_first=True)
        self.lateral = nn.Linear(config.encoder_dim, 3)
        self.longitudinal = nn.Linear(config.encoder_dim, 3)
        self.decoder = nn.LSTM(config.encoder_dim + 6, config.decoder_dim, batch_first=True)
        self.head = nn.Linear(config.decoder_dim, 5)
        self.register_buffer("codes", maneuver_codes())
        self.prior = (
            VelocityPrior(config.future_steps, config.dt_s) if config.velocity_prior else None
        )

    def forward(
        self,
        kinematics: Tensor,
        safety: Tensor,
        behaviour: Tensor,
        agent_mask: Tensor,
        history_mask: Tensor,
    ) -> PredictionTensors:
        check_inputs(kinematics, safety, behaviour, self.history_steps)
        valid = step_validity(agent_mask, history_mask)[:, :1]
        target = zero_invalid(self.normalizer.kinematics(kinematics[:, :1]), valid)[:, 0]
        _, (h_n, _) = self.encoder(self.embed(target))
        enc = h_n[-1]  # (B, encoder_dim)
        b, m, f = enc.shape[0], self.codes.shape[0], self.future_steps
        lat = torch.softmax(self.lateral(enc), dim=-1)
        lon = torch.softmax(self.longitudinal(enc), dim=-1)
        conditioned = torch.cat(
            [enc[:, None].expand(-1, m, -1), self.codes[None].expand(b, -1, -1)], dim=-1
        )
        steps = conditioned.reshape(b * m, 1, -1).expand(-1, f, -1).contiguous()
        hidden, _ = self.decoder(steps)  # (B * M, F, decoder_dim)
        mu, sigma, rho = gaussian_params(self.head(hidden).reshape(b, m, f, 5), self.mu_scale_m)
        if self.prior is not None:
            mu = mu + self.prior(zero_invalid(kinematics[:, :1], valid))  # reads the target only
        modes = (lat[:, :, None] * lon[:, None, :]).reshape(b, m)
        return PredictionTensors(mu, sigma, rho, modes, lat, lon)
