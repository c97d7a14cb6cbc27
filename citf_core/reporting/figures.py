"""PNG figures: RMSE per horizon, and example scenes with the predicted modes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from citf_core.reporting.tables import HORIZONS, PAPER_NGSIM


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def rmse_figure(results: list[dict[str, Any]], out: Path) -> Path:
    """RMSE (m) against the horizon for every result, paper rows dashed."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    x = [int(h) for h in HORIZONS]
    for r in results:
        y = [r["rmse_m"].get(h) or np.nan for h in HORIZONS]
        ax.plot(x, y, marker="o", label=r.get("label", r.get("model")))
    for name, values in PAPER_NGSIM.items():
        ax.plot(x, values, linestyle="--", color="grey", alpha=0.7, label=name)
    return save_rmse_axes(plt, fig, ax, out)


def save_rmse_axes(plt: Any, fig: Any, ax: Any, out: Path) -> Path:
    """Label an RMSE-per-horizon plot, write it to ``out`` (PNG) and close it."""
    ax.set_xlabel("prediction horizon (s)")
    ax.set_ylabel("RMSE (m)")
    return save_axes(plt, fig, ax, out)


def save_axes(plt: Any, fig: Any, ax: Any, out: Path) -> Path:
    """Grid and legend on a labelled plot, written to ``out`` (PNG) and closed."""
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def _ellipse(mu: np.ndarray, sx: float, sy: float, rho: float, n: int = 40) -> np.ndarray:
    """(n, 2) points of the 1-sigma ellipse of a bivariate Gaussian."""
    cov = np.array([[sx * sx, rho * sx * sy], [rho * sx * sy, sy * sy]])
    vals, vecs = np.linalg.eigh(cov)
    a = np.linspace(0, 2 * np.pi, n)
    circle = np.stack([np.cos(a), np.sin(a)], 1) * np.sqrt(np.maximum(vals, 0))
    return mu + circle @ vecs.T


def scene_figure(
    sample: dict[str, np.ndarray], pred: dict[str, np.ndarray], title: str, out: Path
) -> Path:
    """One target in its own frame: neighbours' and target's history, truth, modes, 1-sigma.

    sample: kinematics (N, H, 6), agent_mask (N,), history_mask (N, H), future_xy_m (F, 2),
    future_mask (F,). pred: mu_m (M, F, 2), sigma_m (M, F, 2), rho (M, F), mode_prob (M,).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.2))
    kin, hm = sample["kinematics"], sample["history_mask"]
    for n in np.flatnonzero(sample["agent_mask"])[1:]:
        ax.plot(kin[n, hm[n], 0], kin[n, hm[n], 1], color="0.6", lw=1)
        ax.plot(kin[n, -1, 0], kin[n, -1, 1], "s", color="0.6", ms=4)
    ax.plot(kin[0, :, 0], kin[0, :, 1], color="k", lw=2, label="history")
    fut = sample["future_xy_m"][sample["future_mask"]]
    ax.plot(fut[:, 0], fut[:, 1], color="g", lw=2, label="ground truth")
    order = np.argsort(pred["mode_prob"])[::-1][:3]
    for rank, m in enumerate(order):
        mu = pred["mu_m"][m]
        line = ax.plot(
            mu[:, 0], mu[:, 1], lw=1.5, label=f"{pred['names'][m]} p={pred['mode_prob'][m]:.2f}"
        )[0]
        if rank == 0:
            for f in range(4, mu.shape[0], 5):
                sx, sy = pred["sigma_m"][m, f]
                e = _ellipse(mu[f], float(sx), float(sy), float(pred["rho"][m, f]))
                ax.plot(e[:, 0], e[:, 1], color=line.get_color(), lw=0.6, alpha=0.8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x along heading (m)")
    ax.set_ylabel("y left (m)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
