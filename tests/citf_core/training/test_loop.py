"""Training lowers the loss, checkpoints every epoch and resumes where it stopped."""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from citf_core.model.checkpoint import load_checkpoint
from citf_core.model.inputs import predict
from citf_core.sampling.shards import load_split
from citf_core.training import TrainConfig, Trainer, new_model
from citf_core.training.distributed import World
from citf_core.training.loop import optimizer
from citf_core.training.loss import MultiTaskLoss, nearest_mode
from citf_core.training.run import train_run
from tests.citf_core.training.conftest import TINY_CITF


@pytest.mark.parametrize("kind", ["citf", "lstm"])
def test_a_few_steps_lower_the_loss(samples_dir: Path, kind: str) -> None:
    train = load_split(samples_dir, "train")
    cfg = TrainConfig(model=kind, batch_size=16, seed=1)
    model = new_model(cfg, TINY_CITF if kind == "citf" else {}, train)
    loss_fn = MultiTaskLoss()
    opt = torch.optim.Adam([*model.parameters(), *loss_fn.parameters()], lr=3e-3)
    batch = train.batch(torch.arange(32))
    losses = []
    for _ in range(30):
        loss, _ = loss_fn(predict(model, batch), batch)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.7 * losses[0]


def _cfg(epochs: int) -> TrainConfig:
    return TrainConfig(
        epochs=epochs, batch_size=16, restart_epochs=1, mse_pretrain_epochs=1, seed=3, threads=1
    )


def _assert_resumes_as_if_uninterrupted(
    samples_dir: Path, tmp_path: Path, cfg: TrainConfig
) -> Path:
    """Train cfg.epochs at once and in two runs (one epoch short, then resumed): both
    last.pt agree; returns the resumed run's folder."""
    full = train_run([samples_dir], [samples_dir], tmp_path / "full", cfg, TINY_CITF)
    part = tmp_path / "part"
    short = replace(cfg, epochs=cfg.epochs - 1)
    train_run([samples_dir], [samples_dir], part, short, TINY_CITF)
    with (part / "metrics.csv").open() as f:
        assert [r["epoch"] for r in csv.DictReader(f)] == [str(e + 1) for e in range(short.epochs)]
    resumed = train_run([samples_dir], [samples_dir], part, cfg, TINY_CITF, resume=True)
    assert resumed["resumed"] and resumed["epochs"] == cfg.epochs
    assert resumed["steps"] == full["steps"]
    a = load_checkpoint(tmp_path / "full" / "last.pt").model.state_dict()
    b = load_checkpoint(part / "last.pt").model.state_dict()
    for name in a:
        torch.testing.assert_close(a[name], b[name], rtol=1e-4, atol=1e-5, msg=name)
    return part


def test_run_writes_checkpoints_metrics_and_resumes(samples_dir: Path, tmp_path: Path) -> None:
    part = _assert_resumes_as_if_uninterrupted(samples_dir, tmp_path, _cfg(3))
    assert (part / "best.pt").exists() and (part / "summary.json").exists()


def test_an_ema_run_saves_the_average_and_resumes_it(samples_dir: Path, tmp_path: Path) -> None:
    """last.pt holds e_k = d e_(k-1) + (1 - d) w_k over the live weights w_k of every step
    (e_1 = w_1), not the live weights; an interrupted EMA run resumes to the same average."""
    cfg = replace(_cfg(1), mse_pretrain_epochs=0, ema_decay=0.5)
    train = load_split(samples_dir, "train")
    trainer = Trainer(new_model(cfg, TINY_CITF, train), cfg, tmp_path / "one", World(), {})
    assert trainer.ema is not None
    live: list[torch.Tensor] = []
    update = trainer.ema.update_parameters
    name = "decoder.head.weight"  # trained at every step
    param = trainer.model.get_parameter(name)

    def recording(model: torch.nn.Module) -> None:
        live.append(param.detach().clone())
        update(model)

    trainer.ema.update_parameters = recording  # type: ignore[method-assign]
    trainer.fit(train, load_split(samples_dir, "val"))
    want = live[0]
    for w in live[1:]:
        want = 0.5 * want + 0.5 * w
    saved = load_checkpoint(tmp_path / "one" / "last.pt").model.state_dict()[name]
    torch.testing.assert_close(saved, want)
    assert len(live) > 2 and not torch.allclose(saved, param.detach())

    _assert_resumes_as_if_uninterrupted(samples_dir, tmp_path, replace(cfg, epochs=2))


def test_time_budget_stops_training(samples_dir: Path, tmp_path: Path) -> None:
    cfg = TrainConfig(epochs=1000, batch_size=16, time_budget_s=2.0, threads=1)
    train = load_split(samples_dir, "train")
    trainer = Trainer(new_model(cfg, TINY_CITF, train), cfg, tmp_path, World(), {})
    trainer.fit(train, load_split(samples_dir, "val"))
    assert 1 <= trainer.epoch < 1000


def test_bad_configs_are_rejected(tmp_path: Path) -> None:
    with pytest.raises(ValueError):
        TrainConfig(model="transformer")
    with pytest.raises(ValueError):
        TrainConfig(batch_size=0)
    with pytest.raises(ValueError, match="weight_decay"):
        TrainConfig(weight_decay=-0.1)
    with pytest.raises(ValueError, match="ema_decay"):
        TrainConfig(ema_decay=1.0)
    bad = tmp_path / "c.json"
    bad.write_text('{"learning_rate": 1}')
    with pytest.raises(ValueError, match="unknown training config keys"):
        TrainConfig.from_file(bad)


def test_the_maneuver_weight_scales_the_cross_entropy_alone(samples_dir: Path) -> None:
    train = load_split(samples_dir, "train")
    model = new_model(TrainConfig(), TINY_CITF, train)
    batch = train.batch(torch.arange(16))
    with torch.no_grad():
        pred = predict(model, batch)
        one, parts = MultiTaskLoss()(pred, batch)
        three, _ = MultiTaskLoss(maneuver_weight=3.0)(pred, batch)
    assert parts["ce"] > 0
    torch.testing.assert_close(three - one, torch.tensor(2.0 * parts["ce"]))
    with pytest.raises(ValueError, match="maneuver_weight must be positive"):
        TrainConfig(maneuver_weight=0.0)


def test_a_mode_head_is_trained_toward_the_nearest_path(samples_dir: Path, tmp_path: Path) -> None:
    """With ``mode_head`` the mode probabilities are the head's own, not the product of the
    maneuver probabilities; their cross-entropy against the path of least squared error is
    added to the maneuver cross-entropy, and the Trainer turns it on for such a model."""
    train = load_split(samples_dir, "train")
    model = new_model(TrainConfig(), {**TINY_CITF, "mode_head": True}, train)
    batch = train.batch(torch.arange(16))
    pred = predict(model, batch)
    product = (pred.lateral_prob[:, :, None] * pred.longitudinal_prob[:, None]).reshape(-1, 9)
    assert not torch.allclose(pred.mode_prob, product)
    assert batch.future_xy_m is not None and batch.future_mask is not None
    nearest = nearest_mode(pred, batch)
    for b in range(16):
        seen = batch.future_mask[b]
        errors = [
            float((pred.mu_m[b, m][seen] - batch.future_xy_m[b][seen]).pow(2).sum().detach())
            for m in range(9)
        ]
        assert int(nearest[b]) == min(range(9), key=errors.__getitem__)
    loss, parts = MultiTaskLoss(mode_head=True)(pred, batch)
    _, plain = MultiTaskLoss()(pred, batch)
    want = -torch.log(pred.mode_prob[torch.arange(16), nearest]).mean()
    assert parts["ce_mode"] == pytest.approx(float(want.detach()), rel=1e-5)
    assert parts["ce"] == pytest.approx(plain["ce"] + float(want.detach()), rel=1e-5)
    loss.backward()
    head = model.decoder.modes
    assert head is not None and head.weight.grad is not None
    assert float(head.weight.grad.abs().sum()) > 0
    trainer = Trainer(model, TrainConfig(), tmp_path, World(), {})
    assert trainer.loss.mode_head
    plain_model = new_model(TrainConfig(), TINY_CITF, train)
    assert not Trainer(plain_model, TrainConfig(), tmp_path, World(), {}).loss.mode_head
    assert plain_model.decoder.modes is None


def test_weight_decay_shrinks_matrices_only(samples_dir: Path) -> None:
    """With the gradients zeroed, one AdamW step moves exactly the decayed weights: the
    model's matrices shrink by lr * decay, its biases and the loss weights stay."""
    cfg = TrainConfig(weight_decay=0.1, lr_max=0.01)
    model = new_model(cfg, TINY_CITF, load_split(samples_dir, "train"))
    loss = MultiTaskLoss()
    opt = optimizer(model, loss, cfg)
    params = [*model.parameters(), *loss.parameters()]
    before = [p.detach().clone() for p in params]
    for p in params:
        p.grad = torch.zeros_like(p)
    opt.step()
    for p, old in zip(params, before, strict=True):
        want = old * (1 - 0.01 * 0.1) if p.ndim >= 2 and p is not loss.log_var else old
        torch.testing.assert_close(p.detach(), want)
    assert type(optimizer(model, loss, TrainConfig())) is torch.optim.Adam


def test_init_fine_tunes_from_a_checkpoint(samples_dir: Path, tmp_path: Path) -> None:
    train_run([samples_dir], [samples_dir], tmp_path / "base", _cfg(1), TINY_CITF)
    base = load_checkpoint(tmp_path / "base" / "last.pt").model
    tuned = train_run(
        [samples_dir],
        [samples_dir],
        tmp_path / "tuned",
        _cfg(1),
        {},
        init=tmp_path / "base" / "last.pt",
    )
    assert tuned["init"].endswith("last.pt")
    model = load_checkpoint(tmp_path / "tuned" / "last.pt").model
    assert model.config == base.config  # the architecture of the checkpoint, not the defaults
    assert model.normalizer.stats() == base.normalizer.stats()
    with pytest.raises(ValueError, match="holds a 'citf' model"):
        train_run(
            [samples_dir],
            [samples_dir],
            tmp_path / "x",
            TrainConfig(model="lstm", epochs=1),
            {},
            init=tmp_path / "base" / "last.pt",
        )


def test_init_from_samples_of_another_ttc_cap_is_refused(samples_dir: Path, tmp_path: Path) -> None:
    import json
    import shutil

    train_run([samples_dir], [samples_dir], tmp_path / "base", _cfg(1), TINY_CITF)
    other = tmp_path / "samples-ttc8"
    shutil.copytree(samples_dir, other)
    manifest = json.loads((other / "manifest.json").read_text())
    manifest["features"]["ttc_max_s"] = 8.0
    (other / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(ValueError, match=r"ttc_max_s 10\.0, these have 8\.0"):
        train_run([other], [other], tmp_path / "x", _cfg(1), {}, init=tmp_path / "base" / "last.pt")


def test_off_a_terminal_progress_is_plain_lines(
    samples_dir: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import citf_core.training.loop as loop

    monkeypatch.setattr(loop, "LOG_INTERVAL_S", 0.0)  # a line after every step
    cfg = TrainConfig(epochs=1, batch_size=16, threads=1)
    train = load_split(samples_dir, "train")
    Trainer(new_model(cfg, TINY_CITF, train), cfg, tmp_path, World(), {}).fit(
        train, load_split(samples_dir, "val")
    )
    err = capsys.readouterr().err  # captured: not a terminal
    assert "\r" not in err
    assert "epoch 1: step 1/" in err and "epoch 1/1: train loss" in err
