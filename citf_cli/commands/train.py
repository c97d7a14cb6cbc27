"""``citf train --data DIR --out RUN_DIR``: train CITF or the LSTM baseline on samples."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from citf_cli.errors import CliError
from citf_core.errors import one_line


def register(sub: Any) -> None:
    """Add the ``train`` subcommand."""
    p = sub.add_parser(
        "train",
        help="train a model on prepared samples (checkpoints every epoch, resumable)",
        description=(
            "Train CITF (or the CS-LSTM-style baseline) with Adam, a cosine schedule with warm "
            "restarts from 1e-3 to 1e-5, batch 64 and the multi-task loss (RMSE and NLL "
            "weighted by learned uncertainty, plus maneuver cross-entropy). Writes last.pt and "
            "state.pt every epoch, best.pt on the best validation ADE, metrics.csv and "
            "summary.json. Multi-process with torchrun (DDP; gloo on CPU, NCCL on GPUs)."
        ),
    )
    p.add_argument(
        "--data", type=Path, nargs="+", required=True, help="samples folders (train splits)"
    )
    p.add_argument(
        "--val-data",
        type=Path,
        nargs="+",
        default=None,
        help="folders whose val split validates (default: --data)",
    )
    p.add_argument("--out", type=Path, required=True, help="run folder")
    p.add_argument(
        "--config", type=Path, default=None, help="JSON with TrainConfig fields and model_config"
    )
    p.add_argument("--model", default=None, help="citf (default), citf-scene or lstm")
    p.add_argument("--ablation", default=None, help="CITF variant A..E of the paper, F = full")
    p.add_argument("--epochs", type=int, default=None)
    p.add_argument(
        "--time-budget-min", type=float, default=None, help="stop after this many minutes"
    )
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--threads", type=int, default=None, help="torch threads (0 = torch default)")
    p.add_argument("--resume", action="store_true", help="continue from RUN_DIR/state.pt")
    p.add_argument(
        "--force", action="store_true", help="replace the run a non-empty --out folder holds"
    )
    p.add_argument("--init", type=Path, default=None, help="start from this checkpoint (fine-tune)")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``citf train``."""
    from citf_core.training import TrainConfig
    from citf_core.training.run import train_run

    budget = None if args.time_budget_min is None else args.time_budget_min * 60.0
    try:
        cfg, model_config = TrainConfig.from_file(
            args.config,
            model=args.model,
            ablation=args.ablation,
            epochs=args.epochs,
            time_budget_s=budget,
            seed=args.seed,
            threads=args.threads,
        )
        if args.resume and not (args.out / "state.pt").exists():
            raise ValueError(f"--resume: no {args.out / 'state.pt'} to resume from")
        summary = train_run(
            args.data, args.val_data or args.data, args.out, cfg, model_config, args.resume,
            args.init, replace=args.force,
        )  # fmt: skip
    except (ValueError, TypeError) as exc:
        raise CliError(one_line(exc)) from exc
    best = summary.get("best_val", {})
    print(
        f"trained {summary['epochs']} epochs, {summary['steps']} steps in {summary['train_s']} s; "
        f"best val ADE {best.get('ade_m', float('nan')):.3f} m -> {args.out / 'best.pt'}"
    )
    return 0
