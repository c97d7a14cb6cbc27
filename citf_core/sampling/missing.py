"""The paper's missing-data test sets: drop history frames, refill them.

Frames t-8 ... t-(7+k) of every agent's history are removed and refilled by linear
interpolation between the nearest kept steps; at the start of the history (k = 8 leaves
no earlier step) positions are extrapolated back at constant velocity from the first kept
step, whose velocity, acceleration and features are held. Features are interpolated like
the kinematics: the scene graph of a dropped frame is unknown to a model at run time too.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from citf_core.sampling.scene import SceneArrays
from citf_core.sampling.window import SampleArrays

DROP_CHOICES = (3, 5, 8)


def dropped_steps(history_steps: int, k: int) -> np.ndarray:
    """History indices of frames t-8 ... t-(7+k) (index H-1 is t)."""
    now = history_steps - 1
    return np.array([now - lag for lag in range(8, 8 + k) if now - lag >= 0], dtype=np.int64)


def refill_frames(
    arrays: list[np.ndarray], mask: np.ndarray, k: int, dt_s: float
) -> tuple[list[np.ndarray], np.ndarray]:
    """Kinematics, safety, behaviour (..., H, C) and mask (..., H) with k frames dropped
    and refilled (see module doc); the inputs are not changed."""
    steps = dropped_steps(mask.shape[-1], k)
    if steps.size == 0:
        return arrays, mask
    lo, hi = int(steps.min()) - 1, int(steps.max()) + 1
    arrays = [a.copy() for a in arrays]
    for arr in arrays:
        for s in steps:
            if lo >= 0:
                w = (s - lo) / (hi - lo)
                arr[..., s, :] = arr[..., lo, :] + w * (arr[..., hi, :] - arr[..., lo, :])
            else:
                arr[..., s, :] = arr[..., hi, :]
    if lo < 0:
        kin = arrays[0]
        for s in steps:
            kin[..., s, 0:2] = kin[..., hi, 0:2] - kin[..., hi, 2:4] * (hi - s) * dt_s
    mask = mask.copy()
    mask[..., steps] = mask[..., [hi]] & (mask[..., [lo]] if lo >= 0 else True)
    return [np.where(mask[..., None], a, 0.0) for a in arrays], mask


def drop_and_refill(inputs: SampleArrays, k: int, dt_s: float) -> SampleArrays:
    """A copy of ``inputs`` with k history frames dropped and refilled (see module doc)."""
    (kinematics, safety, behaviour), mask = refill_frames(
        [inputs.kinematics, inputs.safety, inputs.behaviour], inputs.history_mask, k, dt_s
    )
    return replace(
        inputs, kinematics=kinematics, safety=safety, behaviour=behaviour, history_mask=mask
    )


def drop_and_refill_scene(inputs: SceneArrays, k: int, dt_s: float) -> SceneArrays:
    """:func:`drop_and_refill` of every vehicle of a scene; a target's refilled steps are
    the same as in its window (the scene frame is a translation of the world)."""
    (kinematics, safety, behaviour), mask = refill_frames(
        [inputs.kinematics, inputs.safety, inputs.behaviour], inputs.history_mask, k, dt_s
    )
    return replace(
        inputs, kinematics=kinematics, safety=safety, behaviour=behaviour, history_mask=mask
    )
