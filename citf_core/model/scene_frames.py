"""Frames of the scene-centric model: each vehicle's own frame, and pairs seen by a target.

Shapes: V vehicles, H history steps, B targets, S = 1 + K slots per target (slot 0 the
target itself, then its neighbours). Inputs are scene-frame kinematics (x, y, vx, vy, ax,
ay), zero where unobserved. A target's own frame is the window sampler's target frame, so
``own_frame`` of a target equals slot 0 of its window, and ``pair_kinematics`` equals the
window's P_i0 (eq. 29): agent minus target, in the target's frame.
"""

from __future__ import annotations

import torch
from torch import Tensor
from torch.nn import functional


def rotate_all(x: Tensor, cos: Tensor, sin: Tensor) -> Tensor:
    """(..., 6) (p, v, a) vectors rotated by -heading: cos, sin broadcast to x[..., 0]."""
    parts = []
    for i in range(3):
        vx, vy = x[..., 2 * i], x[..., 2 * i + 1]
        parts.append(torch.stack([cos * vx + sin * vy, cos * vy - sin * vx], dim=-1))
    return torch.cat(parts, dim=-1)


def own_frame(kinematics: Tensor, heading_rad: Tensor, valid: Tensor) -> Tensor:
    """(V, H, 6) scene frame -> (V, H, 6) each vehicle's own frame (origin at its current
    position, x along its heading), zero where ``valid`` (V, H) is False."""
    now = kinematics[:, -1:, :2]
    shifted = torch.cat([kinematics[..., :2] - now, kinematics[..., 2:]], dim=-1)
    out = rotate_all(shifted, torch.cos(heading_rad)[:, None], torch.sin(heading_rad)[:, None])
    return torch.where(valid[..., None], out, torch.zeros_like(out))


def target_slots(targets: Tensor, neighbors: Tensor) -> tuple[Tensor, Tensor]:
    """(B,) targets and (V, K) neighbour rows -> rows (B, S) (padding clamped to row 0)
    and slot_ok (B, S) bool."""
    rows = torch.cat([targets[:, None], neighbors[targets]], dim=1)
    ok = rows >= 0
    return rows.clamp(min=0), ok


def pair_kinematics(
    kinematics: Tensor,
    heading_rad: Tensor,
    valid: Tensor,
    rows: Tensor,
    slot_ok: Tensor,
    relative: bool,
) -> tuple[Tensor, Tensor]:
    """Each slot's kinematics seen from its target: (B, S, H, 6), and where it is defined
    (B, S, H) bool. ``relative``: slot minus target at the same step (eq. 29's P_i0), zero
    unless both are observed; else the slot's own (p, v, a) in the target's frame (ablation
    Model C), zero where the slot is unobserved."""
    steps = pair_steps(kinematics, heading_rad, valid, rows, relative)
    return slot_major(steps, valid, rows, slot_ok, relative)


def slot_major(
    steps: Tensor, valid: Tensor, rows: Tensor, slot_ok: Tensor, relative: bool
) -> tuple[Tensor, Tensor]:
    """:func:`pair_steps`' (H, B * S, 6) -> :func:`pair_kinematics`' pair (B, S, H, 6),
    zero where undefined, and where it is defined (B, S, H)."""
    b, s = rows.shape
    defined = valid[rows] & slot_ok[:, :, None]
    if relative:
        defined = defined & valid[rows[:, 0]][:, None, :]
    pair = steps.transpose(0, 1).reshape(b, s, steps.shape[0], -1)
    return torch.where(defined[..., None], pair, torch.zeros_like(pair)), defined


def pair_steps(
    kinematics: Tensor, heading_rad: Tensor, valid: Tensor, rows: Tensor, relative: bool
) -> Tensor:
    """``pair_kinematics`` step-major, (H, N, 6) with N = B * S the slots of every target in
    order, wherever the slot is observed; elsewhere undefined (finite), for a caller that
    masks those steps itself. Step-major, so that each broadcast repeats a per-slot operand
    over the leading axis: ONNX Runtime is slow where one repeats over a middle axis."""
    s = rows.shape[1]
    flat = rows.reshape(-1)
    target_of = rows[:, :1].expand(-1, s).reshape(-1)  # (N,): the target of every slot
    by_step = kinematics.transpose(0, 1)  # (H, V, 6)
    kin = torch.index_select(by_step, 1, flat)  # (H, N, 6)
    if relative:
        observed = valid.t()  # (H, V)
        both = observed[:, flat] & observed[:, target_of]
        diff = kin - torch.index_select(by_step, 1, target_of)
        shifted = torch.where(both[..., None], diff, torch.zeros_like(diff))
    else:  # the target's current position; velocity and acceleration keep their origin
        origin = functional.pad(kinematics[target_of, -1, :2], (0, 4))  # (N, 6)
        shifted = kin - origin
    heading = heading_rad[target_of]
    return rotate_all(shifted, torch.cos(heading), torch.sin(heading))


def first_differences(x: Tensor, valid: Tensor) -> Tensor:
    """S_i of eq. 28: (V, H, C) -> (V, H, C) x_t - x_{t-1}, zero at the first step and
    wherever either step is unobserved."""
    step_ok = (valid[:, 1:] & valid[:, :-1])[..., None]
    diff = torch.where(step_ok, x[:, 1:] - x[:, :-1], torch.zeros_like(x[:, 1:]))
    return torch.cat([torch.zeros_like(x[:, :1]), diff], dim=1)
