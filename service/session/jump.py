"""Whether a vehicle's new position is one its own motion could have reached.

A tracker that teleports a vehicle, swaps two vehicles' ids or gives a gone vehicle's id
to a new one sends a position the track's last position and velocity cannot explain.
Resampled as one track, the jump became a grid path across lanes (a lane change with
p = 1), or a derived speed that refused the whole snapshot. Such an observation starts the
vehicle's track over instead, and only that vehicle's.

The bound, over the time Δt since the track's last observation: with its velocity known
(sent, or derived from earlier positions), the new position's offset from the last one
advanced by that velocity, split along and across the direction of motion, is within
``JUMP_ALONG_M`` along and ``JUMP_ACROSS_M`` across, each plus
``JUMP_MAX_ACCEL_MPS2 · Δt² / 2``. Along is the looser: a frame sent again with a new
timestamp lags by its speed times a tick; across is what a swap with a vehicle in the next
lane changes. The new velocity is not used: a velocity outlier at a consistent position is
bad input, refused as before, not another vehicle. Below ``JUMP_MIN_SPEED_MPS`` the
direction is not defined and the across bound holds both ways. With the velocity not known
yet (one sighting without vx, vy) the position is within
``JUMP_ALONG_M + JUMP_MAX_SPEED_MPS · Δt`` of the last one.
"""

from __future__ import annotations

import math

from service.session.observation import Observation
from service.session.track import VehicleTrack

JUMP_ALONG_M = 6.0  # a position sent again a tick or two late, at highway speed
JUMP_ACROSS_M = 1.5  # a tracker's lateral noise, under half a lane's width
JUMP_MAX_ACCEL_MPS2 = 15.0  # beyond any braking or swerving a road vehicle manages
JUMP_MAX_SPEED_MPS = 100.0  # beyond any road vehicle's speed
JUMP_MIN_SPEED_MPS = 1.0  # slower, the direction of motion is noise


def jumped(obs: Observation, t_s: float, track: VehicleTrack) -> bool:
    """Whether ``obs`` at ``t_s`` is too far from where ``track`` predicts the vehicle
    (see the module docstring); False for a track without an observation yet."""
    if track.last_t_s is None:
        return False
    dt = t_s - track.last_t_s
    x0, y0, vx0, vy0 = track.last_values[0:4].tolist()
    if not track.velocity_known:
        off = math.hypot(obs.x_m - x0, obs.y_m - y0)
        return not off <= JUMP_ALONG_M + JUMP_MAX_SPEED_MPS * dt
    dx, dy = obs.x_m - (x0 + vx0 * dt), obs.y_m - (y0 + vy0 * dt)
    slack = 0.5 * JUMP_MAX_ACCEL_MPS2 * dt * dt
    speed = math.hypot(vx0, vy0)
    if not speed >= JUMP_MIN_SPEED_MPS:
        return not math.hypot(dx, dy) <= JUMP_ACROSS_M + slack
    along, across = (dx * vx0 + dy * vy0) / speed, (dy * vx0 - dx * vy0) / speed
    return not (abs(along) <= JUMP_ALONG_M + slack and abs(across) <= JUMP_ACROSS_M + slack)
