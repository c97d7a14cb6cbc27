"""Kernel floors: the CITF forward pass's costliest operations, each library kernel (the
reference) against the rewrites a TorchScript model could use instead, interleaved in one run.

    .venv/bin/python bench/kernels.py [--repeats 300] [--targets 16]

One thread (what each half of the service's split forward pass gets) and subnormals
flushed, as in the service. Every operation runs at the shape a forward pass of
``--targets`` targets gives it (9 agent slots x 16 history steps, the default CITF sizes);
16 is one half of a 32-target scene. Also printed: the float32 1024^3 matrix-product peak,
the cost of one TorchScript operation on a one-element tensor (the dispatch floor), and
how many operator calls one scripted forward pass makes (torch.profiler), so that the
fixed part of a pass can be read as calls x floor.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import torch

# bench/ is on sys.path when run as a script
from model import matmul_peak_gflops, median_ms, scene_inputs
from torch import Tensor, nn
from torch.nn import functional

from citf_core.model import CITFConfig, build_model, script_model
from citf_core.model.priority import PriorityEncoder
from citf_core.runtime import flush_subnormals

AGENTS, STEPS = 9, 16


def median_us(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``fn`` in microseconds after a warm-up of a tenth of the runs."""
    return 1e3 * median_ms(fn, repeats, warmup=max(10, repeats // 10))


@torch.jit.script
def lstm_loop(x: Tensor, w_ih: Tensor, w_hh: Tensor, b_ih: Tensor, b_hh: Tensor) -> Tensor:
    """nn.LSTM's recurrence as TorchScript operations: x (S, T, C) -> (S, T, h)."""
    s, steps, c = x.shape
    h4 = w_hh.shape[0]
    hd = h4 // 4
    gx = torch.addmm(b_ih + b_hh, x.transpose(0, 1).reshape(-1, c), w_ih.t())
    gx = gx.reshape(steps, s, h4)
    w = w_hh.t().contiguous()
    h = torch.zeros(s, hd, dtype=x.dtype)
    cell = torch.zeros(s, hd, dtype=x.dtype)
    out = torch.empty(steps, s, hd, dtype=x.dtype)
    for i in range(steps):
        g = torch.addmm(gx[i], h, w)
        gates = torch.sigmoid(g)  # the g gate's sigmoid is computed and not used
        cell = torch.addcmul(
            gates[:, hd : 2 * hd] * cell, gates[:, :hd], torch.tanh(g[:, 2 * hd : 3 * hd])
        )
        h = gates[:, 3 * hd :] * torch.tanh(cell)
        out[i] = h
    return out.transpose(0, 1)


@torch.jit.script
def gru_loop(x: Tensor, w_ih: Tensor, w_hh: Tensor, b_ih: Tensor, b_hh: Tensor) -> Tensor:
    """nn.GRU's recurrence as TorchScript operations: x (S, T, C) -> (S, T, h)."""
    s, steps, c = x.shape
    h3 = w_hh.shape[0]
    hd = h3 // 3
    gx = torch.addmm(b_ih, x.transpose(0, 1).reshape(-1, c), w_ih.t()).reshape(steps, s, h3)
    w = w_hh.t().contiguous()
    h = torch.zeros(s, hd, dtype=x.dtype)
    out = torch.empty(steps, s, hd, dtype=x.dtype)
    for i in range(steps):
        gh = torch.addmm(b_hh, h, w)
        g = gx[i]
        rz = torch.sigmoid(g[:, : 2 * hd] + gh[:, : 2 * hd])
        n = torch.tanh(torch.addcmul(g[:, 2 * hd :], rz[:, :hd], gh[:, 2 * hd :]))
        h = torch.addcmul(n, rz[:, hd:], h - n)
        out[i] = h
    return out.transpose(0, 1)


@torch.jit.script
def attention_bmm(q: Tensor, k: Tensor, v: Tensor, bias: Tensor) -> Tensor:
    """SDPA as baddbmm + softmax + bmm: q (S, h, Tq, d), k, v (S, h, Tk, d), bias
    (S, 1, 1, Tk) -> (S, h, Tq, d)."""
    s, heads, tq, d = q.shape
    tk = k.shape[2]
    scores = torch.baddbmm(
        bias.expand(s, heads, tq, tk).reshape(s * heads, tq, tk),
        q.reshape(s * heads, tq, d),
        k.reshape(s * heads, tk, d).transpose(1, 2),
        alpha=d**-0.5,
    )
    return torch.bmm(torch.softmax(scores, -1), v.reshape(s * heads, tk, d)).reshape(q.shape)


@torch.jit.script
def bias_in_place(x: Tensor, w: Tensor, b: Tensor) -> Tensor:
    """mm, then the bias added in place: the rewrite that avoids addmm's bias copy."""
    return torch.mm(x, w.t()).add_(b)


@torch.jit.script
def hundred_adds(x: Tensor) -> Tensor:
    """100 TorchScript operations on a one-element tensor."""
    for _ in range(100):
        x = x + 1.0
    return x


Row = tuple[str, str, float, float, float]  # operation, variant, us, ratio, max abs diff


def _compare(
    name: str, variants: list[tuple[str, Callable[[], Tensor]]], repeats: int
) -> list[Row]:
    """Time the variants interleaved, one call of each per round (the VM's drift from one
    minute to the next then moves them alike); the first is the reference: "vs first" is
    the median of the per-round ratios, and the difference is against its output."""
    fns = [fn for _, fn in variants]
    for _ in range(max(10, repeats // 10)):
        for fn in fns:
            fn()
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for i, fn in enumerate(fns):
            start = time.perf_counter()
            fn()
            times[i].append(time.perf_counter() - start)
    reference = fns[0]()
    rows: list[Row] = []
    for (label, fn), own in zip(variants, times, strict=True):
        ratio = statistics.median(t / r for t, r in zip(own, times[0], strict=True))
        diff = (fn() - reference).abs().max().item()
        rows.append((name, label, statistics.median(own) * 1e6, ratio, diff))
    return rows


def _without_mkldnn(fn: Callable[[], Tensor]) -> Callable[[], Tensor]:
    def run() -> Tensor:
        torch._C._set_mkldnn_enabled(False)
        try:
            return fn()
        finally:
            torch._C._set_mkldnn_enabled(True)

    return run


def recurrent_rows(kind: str, sequences: int, in_dim: int, hidden: int, repeats: int) -> list[Row]:
    """``kind`` "LSTM" or "GRU": the library module against its TorchScript loop (and, for
    the LSTM, ATen's own cell with oneDNN switched off)."""
    module = (nn.LSTM if kind == "LSTM" else nn.GRU)(in_dim, hidden, batch_first=True)
    x = torch.randn(sequences, STEPS, in_dim)
    w = [module.weight_ih_l0, module.weight_hh_l0, module.bias_ih_l0, module.bias_hh_l0]
    loop = lstm_loop if kind == "LSTM" else gru_loop
    variants: list[tuple[str, Callable[[], Tensor]]] = [
        ("oneDNN (nn.LSTM)" if kind == "LSTM" else "ATen (nn.GRU)", lambda: module(x)[0])
    ]
    if kind == "LSTM":  # the GRU has no oneDNN path: ATen's cell is the library's
        variants.append(("ATen native cell", _without_mkldnn(lambda: module(x)[0])))
    variants.append(("TorchScript loop", lambda: loop(x, *w)))
    return _compare(
        f"{kind} {sequences} seq x {STEPS} steps, {in_dim} -> {hidden}", variants, repeats
    )


def attention_rows(s: int, heads: int, tq: int, tk: int, d: int, repeats: int) -> list[Row]:
    g = torch.Generator().manual_seed(0)
    # the models' q, k, v are head views of one (S, T, heads * d) product: strided
    q = torch.randn(s, tq, heads, d, generator=g).transpose(1, 2)
    k = torch.randn(s, tk, heads, d, generator=g).transpose(1, 2)
    v = torch.randn(s, tk, heads, d, generator=g).transpose(1, 2)
    keep = torch.rand(s, tk, generator=g) > 0.1
    bias = torch.zeros(s, 1, 1, tk).masked_fill(~keep[:, None, None, :], -1e9)
    qc, kc, vc = q.contiguous(), k.contiguous(), v.contiguous()
    name = f"attention S={s}, {heads} heads, {tq} q x {tk} k, d={d}"
    return _compare(
        name,
        [
            ("SDPA", lambda: functional.scaled_dot_product_attention(q, k, v, attn_mask=bias)),
            ("baddbmm+softmax+bmm", lambda: attention_bmm(qc, kc, vc, bias)),
            (
                "  + the copies",
                lambda: attention_bmm(q.contiguous(), k.contiguous(), v.contiguous(), bias),
            ),
        ],
        repeats,
    )


def product_rows(rows: int, in_dim: int, out_dim: int, repeats: int) -> list[Row]:
    x = torch.randn(rows, in_dim)
    linear = nn.Linear(in_dim, out_dim)
    w, b = linear.weight, linear.bias
    return _compare(
        f"token product {rows} x {in_dim} -> {out_dim}",
        [
            ("addmm (functional.linear)", lambda: functional.linear(x, w, b)),
            ("mm + in-place add_", lambda: bias_in_place(x, w, b)),
        ],
        repeats,
    )


def operator_calls(targets: int) -> int:
    """aten operator calls one scripted CITF forward makes, nested calls not counted."""
    model = script_model(build_model("citf").eval())
    inputs = scene_inputs(targets, AGENTS)
    for _ in range(3):
        model(*inputs)
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
        model(*inputs)
    return sum(
        1
        for e in prof.events()
        if e.name.startswith("aten::")
        and (e.cpu_parent is None or not e.cpu_parent.name.startswith("aten::"))
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=300)
    parser.add_argument("--targets", type=int, default=16)
    args = parser.parse_args()
    if args.repeats < 1 or args.targets < 1:
        parser.error("--repeats and --targets must be at least 1")
    torch.set_num_threads(1)
    flush_subnormals()
    c, b = CITFConfig(), args.targets
    seqs, tokens = b * AGENTS, b * AGENTS * STEPS
    priority_width = PriorityEncoder(c).lstm.input_size  # [h_bar ‖] S ‖ P
    with torch.inference_mode():
        peak = matmul_peak_gflops()
        per_op = median_us(lambda: hundred_adds(torch.zeros(1)), args.repeats) / 100
        calls = operator_calls(b)
        rows = (
            recurrent_rows("LSTM", seqs, 2 * c.embed_dim, c.lstm_dim, args.repeats)  # behaviour
            + recurrent_rows("LSTM", seqs, priority_width, c.lstm_dim, args.repeats)  # priority
            + recurrent_rows("LSTM", b, c.lean_dim, c.decoder_dim, args.repeats)
            + recurrent_rows("LSTM", b, c.decoder_dim, c.decoder_dim, args.repeats)
            + recurrent_rows("GRU", b, c.lean_dim, 2 * c.lean_dim, args.repeats)
            + attention_rows(
                seqs, c.encoder_heads, STEPS, STEPS, c.encoder_dim // c.encoder_heads, args.repeats
            )
            + attention_rows(
                b,
                c.lean_heads,
                STEPS,
                AGENTS * c.lean_rank,
                c.lean_dim // c.lean_heads,
                args.repeats,
            )
            + product_rows(tokens, c.gcn_dim, c.gcn_dim, args.repeats)
        )
    print(
        f"torch {torch.__version__}, one thread, {b} targets x {AGENTS} agents x {STEPS} steps; "
        f"float32 1024^3 matmul peak {peak:.0f} GFLOP/s; one TorchScript operation on a "
        f"one-element tensor {per_op:.2f} us; one scripted CITF forward makes {calls} "
        f"operator calls ({calls * per_op / 1e3:.2f} ms at that floor)\n"
    )
    print("| operation | variant | us | vs first | max abs diff |")
    print("|---|---|---:|---:|---:|")
    for name, label, us, ratio, diff in rows:
        print(f"| {name} | {label} | {us:.0f} | {ratio:.2f} | {diff:.1e} |")


if __name__ == "__main__":
    main()
