"""The training loop: Adam, warm-restart cosine schedule, checkpoints, resume, DDP."""

from __future__ import annotations

import csv
import json
import sys
import time
from pathlib import Path
from typing import Any

import torch
from torch import nn
from torch.nn.parallel import DistributedDataParallel
from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn
from tqdm import tqdm

from citf_core.errors import one_line
from citf_core.evaluation import evaluate_batches
from citf_core.features.config import FeatureConfig
from citf_core.model.checkpoint import save_checkpoint
from citf_core.model.config import CITFConfig
from citf_core.model.inputs import predict, step_validity, wants_scene
from citf_core.model.normalization import fit_normalization
from citf_core.model.registry import CITF_KINDS, build_model, model_config
from citf_core.model.scene_normalization import fit_scene_normalization
from citf_core.sampling.shards import SampleTensors
from citf_core.training.config import TrainConfig
from citf_core.training.distributed import World, all_mean, shard
from citf_core.training.loss import MultiTaskLoss

STATE_FILE, LAST_FILE, BEST_FILE, METRICS_FILE = "state.pt", "last.pt", "best.pt", "metrics.csv"
SUMMARY_FILE = "summary.json"
LOG_INTERVAL_S = 30.0  # off a terminal: one progress line per interval
RUN_FILES = (STATE_FILE, LAST_FILE, BEST_FILE, METRICS_FILE, SUMMARY_FILE)  # what a run writes


def new_model(
    cfg: TrainConfig,
    model_config: dict[str, Any],
    train: SampleTensors,
    ttc_max_s: float = FeatureConfig().ttc_max_s,
) -> nn.Module:
    """A fresh model of cfg.model whose input statistics are fit on training samples;
    ttc_max_s: the samples' feature configuration (the ttc transform divides by it)."""
    g = torch.Generator().manual_seed(cfg.seed)
    idx = torch.randperm(len(train), generator=g)[: cfg.normalization_samples]
    config = dict(model_config)
    if cfg.model in CITF_KINDS:
        config = CITFConfig.ablation(cfg.ablation, **config).to_dict()
    if cfg.model == "citf-scene":
        stats = fit_scene_normalization(train.scene_batch(torch.sort(idx).values), ttc_max_s)
    else:
        b = train.batch(idx)
        valid = step_validity(b.agent_mask, b.history_mask)
        stats = fit_normalization(b.kinematics, b.safety, b.behaviour, valid, ttc_max_s=ttc_max_s)
    torch.manual_seed(cfg.seed)
    return build_model(cfg.model, config, stats)


def optimizer(model: nn.Module, loss: nn.Module, cfg: TrainConfig) -> torch.optim.Optimizer:
    """Adam over the model and the loss weights; with cfg.weight_decay, AdamW decays the
    model's matrices only (biases, norms and the loss's log-variances are not penalised)."""
    if cfg.weight_decay == 0:
        return torch.optim.Adam([*model.parameters(), *loss.parameters()], lr=cfg.lr_max)
    decayed = [p for p in model.parameters() if p.ndim >= 2]
    kept = [p for p in model.parameters() if p.ndim < 2] + list(loss.parameters())
    groups: list[dict[str, Any]] = [{"params": decayed}, {"params": kept, "weight_decay": 0.0}]
    return torch.optim.AdamW(groups, lr=cfg.lr_max, weight_decay=cfg.weight_decay)


class Trainer:
    """Trains one model on in-memory samples; every epoch writes last.pt and state.pt.

    With cfg.ema_decay the model that is validated and saved is the moving average of the
    weights (``self.kept``); the optimiser steps the live weights.
    """

    def __init__(
        self,
        model: nn.Module,
        cfg: TrainConfig,
        out_dir: Path,
        world: World,
        summary: dict[str, Any],
    ) -> None:
        self.cfg, self.out, self.world, self.summary = cfg, out_dir, world, summary
        self.model = model.to(world.device)
        mode_head = bool(getattr(model_config(model), "mode_head", False))
        self.loss = MultiTaskLoss(cfg.log_var_limit, cfg.maneuver_weight, mode_head)
        self.loss.to(world.device)
        self.opt = optimizer(self.model, self.loss, cfg)
        self.ddp: nn.Module = DistributedDataParallel(self.model) if world.size > 1 else self.model
        self.ema = (
            AveragedModel(
                self.model, multi_avg_fn=get_ema_multi_avg_fn(cfg.ema_decay), use_buffers=True
            )
            if cfg.ema_decay > 0
            else None
        )
        self.epoch, self.step, self.best = 0, 0, float("inf")
        self.sched: torch.optim.lr_scheduler.CosineAnnealingWarmRestarts | None = None
        self.elapsed_s = 0.0
        self.scene = wants_scene(model)  # batches of whole scenes, not of windows

    def resume(self) -> bool:
        """Continue from out_dir/state.pt if it exists; returns whether it did."""
        path = self.out / STATE_FILE
        if not path.exists():
            return False
        try:
            state = torch.load(path, map_location=self.world.device, weights_only=False)
            self.model.load_state_dict(state["model"])
            self.loss.load_state_dict(state["loss"])
            if self.ema is not None:
                self.ema.load_state_dict(state["ema"])
            self.opt.load_state_dict(state["optimizer"])
            self._pending_sched = state["scheduler"]
            self.epoch, self.step, self.best = state["epoch"], state["step"], state["best"]
            self.elapsed_s = state["elapsed_s"]
            torch.set_rng_state(state["rng"])
        except Exception as exc:  # torch.load and load_state_dict raise many types
            # truncated or foreign files, another model's weights: torch's own messages run
            # to many lines and name no file
            first = one_line(exc, first_only=True)
            raise ValueError(
                f"{path}: not a resumable training state of this run's model ({first})"
            ) from exc
        return True

    def fit(self, train: SampleTensors, val: SampleTensors) -> dict[str, Any]:
        """Train until cfg.epochs or the time budget; returns the best validation metrics."""
        steps = max(len(train) // self.world.size // self.cfg.batch_size, 1)
        self.sched = torch.optim.lr_scheduler.CosineAnnealingWarmRestarts(
            self.opt, T_0=self.cfg.restart_epochs * steps, T_mult=2, eta_min=self.cfg.lr_min
        )
        if hasattr(self, "_pending_sched"):
            self.sched.load_state_dict(self._pending_sched)
            # Building the scheduler reset the learning rate to lr_max: put back the one
            # the interrupted run was at.
            for group, lr in zip(self.opt.param_groups, self.sched.get_last_lr(), strict=True):
                group["lr"] = lr
        start = time.monotonic() - self.elapsed_s
        best_metrics: dict[str, Any] = {}
        while self.epoch < self.cfg.epochs and not self._out_of_time(start):
            train_loss = self._epoch(train, steps, start)
            self.epoch += 1
            self.elapsed_s = time.monotonic() - start
            metrics = self._validate(val)
            improved = metrics["ade_m"] < self.best
            self.best = min(self.best, metrics["ade_m"])
            if improved:
                best_metrics = metrics
            self._save(train_loss, metrics, improved)
            self._report(train_loss, metrics, improved)
        return best_metrics or self._best_from_disk()

    def _report(self, train_loss: float, metrics: dict[str, Any], improved: bool) -> None:
        """One line per epoch on stderr: what metrics.csv records, readable in a log."""
        if not self.world.is_main:
            return
        rmse = metrics.get("rmse_m", {}).get("5", float("nan"))
        print(
            f"epoch {self.epoch}/{self.cfg.epochs}: train loss {train_loss:.3f}, "
            f"val ADE {metrics['ade_m']:.3f} m, RMSE 5 s {rmse:.2f} m"
            f"{' (best)' if improved else ''}, {self.elapsed_s:.0f} s",
            file=sys.stderr,
            flush=True,
        )

    def _out_of_time(self, start: float) -> bool:
        budget = self.cfg.time_budget_s
        return bool(budget) and time.monotonic() - start >= budget

    def _epoch(self, train: SampleTensors, steps: int, start: float) -> float:
        self.model.train()
        g = torch.Generator().manual_seed(self.cfg.seed * 1000 + self.epoch)
        perm = train.scene_order(g) if self.scene else torch.randperm(len(train), generator=g)
        order = shard(perm, self.world)
        mse_only = self.epoch < self.cfg.mse_pretrain_epochs
        total, count = 0.0, 0
        # A bar on a terminal; in a log file (no TTY) carriage-return redraws would pile up
        # in one line, so a plain line every LOG_INTERVAL_S instead.
        tty = sys.stderr.isatty()
        bar = tqdm(
            range(steps),
            desc=f"epoch {self.epoch + 1}",
            disable=not (self.world.is_main and tty),
            leave=False,
        )
        logged = time.monotonic()
        for i in bar:
            idx = order[i * self.cfg.batch_size : (i + 1) * self.cfg.batch_size]
            batch = train.batch_for(idx, self.scene).to(self.world.device)
            loss, _ = self.loss(predict(self.ddp, batch), batch, mse_only=mse_only)
            self.opt.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(self.model.parameters(), self.cfg.grad_clip)
            self.opt.step()
            if self.ema is not None:
                self.ema.update_parameters(self.model)
            assert self.sched is not None
            self.sched.step()
            self.step += 1
            total, count = total + float(loss.detach()), count + 1
            postfix = {"loss": f"{total / count:.3f}", "lr": f"{self.sched.get_last_lr()[0]:.1e}"}
            bar.set_postfix(postfix, refresh=False)
            if not tty and self.world.is_main and time.monotonic() - logged >= LOG_INTERVAL_S:
                logged = time.monotonic()
                print(
                    f"epoch {self.epoch + 1}: step {i + 1}/{steps}, loss {postfix['loss']}, "
                    f"lr {postfix['lr']}, {logged - start:.0f} s",
                    file=sys.stderr,
                    flush=True,
                )
            if self._out_of_time(start):
                break
        return all_mean(total / max(count, 1), self.world)

    @property
    def kept(self) -> nn.Module:
        """The model that is validated and saved: the weights' moving average, or them."""
        return self.model if self.ema is None else self.ema.module

    def _validate(self, val: SampleTensors) -> dict[str, Any]:
        size = self.cfg.eval_batch_size
        batches = (
            val.batch_for(slice(i, i + size), self.scene).to(self.world.device)
            for i in range(0, len(val), size)
        )
        return evaluate_batches(self.kept, batches)

    def _save(self, train_loss: float, metrics: dict[str, Any], improved: bool) -> None:
        if not self.world.is_main:
            return
        summary = {
            **self.summary,
            "epochs": self.epoch,
            "steps": self.step,
            "train_s": round(self.elapsed_s, 1),
        }
        save_checkpoint(self.out / LAST_FILE, self.kept, summary, metrics)
        if improved:
            save_checkpoint(self.out / BEST_FILE, self.kept, summary, metrics)
        assert self.sched is not None
        torch.save(
            {
                "model": self.model.state_dict(),
                "loss": self.loss.state_dict(),
                "optimizer": self.opt.state_dict(),
                "scheduler": self.sched.state_dict(),
                "epoch": self.epoch,
                "step": self.step,
                "best": self.best,
                "elapsed_s": self.elapsed_s,
                "rng": torch.get_rng_state(),
                **({} if self.ema is None else {"ema": self.ema.state_dict()}),
            },
            self.out / STATE_FILE,
        )
        self._log_row(train_loss, metrics)

    def _log_row(self, train_loss: float, metrics: dict[str, Any]) -> None:
        path = self.out / METRICS_FILE
        row = {
            "epoch": self.epoch,
            "step": self.step,
            "elapsed_s": round(self.elapsed_s, 1),
            "lr": self.sched.get_last_lr()[0] if self.sched else 0.0,
            "train_loss": train_loss,
            "val_ade_m": metrics["ade_m"],
            "val_fde_m": metrics["fde_m"],
            **{f"val_rmse_{h}s_m": v for h, v in metrics["rmse_m"].items()},
            "val_nll": metrics["nll"],
        }
        new = not path.exists()
        with path.open("a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(row))
            if new:
                writer.writeheader()
            writer.writerow(row)

    def _best_from_disk(self) -> dict[str, Any]:
        from citf_core.model.checkpoint import load_checkpoint

        best = self.out / BEST_FILE
        return load_checkpoint(best).metrics if best.exists() else {}


def write_summary(out_dir: Path, summary: dict[str, Any]) -> None:
    """out_dir/summary.json, the record of what was trained on and how."""
    (out_dir / SUMMARY_FILE).write_text(json.dumps(summary, indent=2) + "\n")
