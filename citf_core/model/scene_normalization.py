"""Input statistics of the scene-centric CITF, fit with the frames the model computes.

The same :class:`Normalization` record as the target-centric model's: kinematics are each
vehicle's own-frame (p, v, a) over its observed steps, safety and behaviour every
vehicle's, and ``priority_scale`` the RMS of the own-frame first differences S_i and of
the pair features P_ij of every target's neighbours (relative, and absolute for Model C).
"""

from __future__ import annotations

from citf_core.model.normalization import (
    Normalization,
    masked_rms,
    masked_stats,
    transform_behaviour,
    transform_safety,
)
from citf_core.model.scene_frames import (
    first_differences,
    own_frame,
    pair_kinematics,
    target_slots,
)
from citf_core.scene import SceneBatch


def fit_scene_normalization(batch: SceneBatch, ttc_max_s: float) -> Normalization:
    """Statistics over the observed steps of ``batch``'s vehicles and target pairs."""
    valid = batch.history_mask
    kin = batch.kinematics.double()
    heading = batch.vehicle_heading_rad.double()
    own = own_frame(kin, heading, valid)
    k_mean, k_std = masked_stats(own, valid)
    s_mean, s_std = masked_stats(transform_safety(batch.safety, ttc_max_s), valid)
    b_mean, b_std = masked_stats(transform_behaviour(batch.behaviour), valid)
    step_ok = valid.clone()
    step_ok[:, 0] = False
    step_ok[:, 1:] &= valid[:, :-1]
    scale = masked_rms(first_differences(own, valid), step_ok)
    rows, slot_ok = target_slots(batch.targets, batch.neighbors)
    for relative in (True, False):
        pair, ok = pair_kinematics(kin, heading, valid, rows, slot_ok, relative)
        scale += masked_rms(pair[:, 1:], ok[:, 1:])  # the target's own pair term is 0
    return Normalization(k_mean, k_std, s_mean, s_std, b_mean, b_std, ttc_max_s, scale)
