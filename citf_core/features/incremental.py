"""The incremental feature path: one frame in, 23 features per present vehicle out.

This is what the service runs on every 5 Hz grid tick and what the sample maker uses.
Per vehicle it keeps a ring of the last W+1 frames' integer window terms, the running
window sums and the last two centrality vectors; updates are vectorised over the vehicles
of the frame and O(1) per vehicle in the history length. The centralities are computed
once per frame for the whole scene (:func:`citf_core.features.scene.frame_values`).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence

import numpy as np

from citf_core.features.config import FeatureConfig
from citf_core.features.scene import check_kinematics, frame_values
from citf_core.features.window import (
    InstantTerms,
    WindowSpec,
    assemble,
    behaviour_criteria,
    instant_terms,
    window_values,
)

_NEVER = np.iinfo(np.int64).min // 4  # a frame index older than any window


class _Slots:
    """Per-vehicle arrays, one row per slot; rows are reused after a vehicle is forgotten."""

    def __init__(self, capacity: int, ring: int) -> None:
        self.ring_frame = np.full((capacity, ring), _NEVER, dtype=np.int64)
        self.ring_terms = np.zeros((capacity, ring, 3), dtype=np.int64)
        self.sums = np.zeros((capacity, 3), dtype=np.int64)
        self.c_last = np.zeros((capacity, 6))
        self.c_prev = np.zeros((capacity, 6))
        self.f_last = np.full(capacity, _NEVER, dtype=np.int64)
        self.f_prev = np.full(capacity, _NEVER, dtype=np.int64)

    @property
    def capacity(self) -> int:
        return int(self.f_last.shape[0])

    def grown(self) -> _Slots:
        bigger = _Slots(2 * self.capacity, self.ring_frame.shape[1])
        for name, arr in vars(self).items():
            getattr(bigger, name)[: arr.shape[0]] = arr
        return bigger

    def copy(self) -> _Slots:
        twin = object.__new__(_Slots)
        twin.__dict__ = {name: arr.copy() for name, arr in vars(self).items()}
        return twin

    def clear(self, rows: np.ndarray) -> None:
        self.ring_frame[rows] = _NEVER
        self.ring_terms[rows] = 0
        self.sums[rows] = 0
        self.f_last[rows] = _NEVER
        self.f_prev[rows] = _NEVER


class IncrementalFeatures:
    """Sliding-window feature state of one scene (one recording, or one service session).

    ``step`` must be called with strictly increasing integer frame indices on the grid of
    step ``dt_s``; a vehicle absent from a frame simply has no row there.
    """

    def __init__(self, config: FeatureConfig, dt_s: float) -> None:
        self.config = config
        self.spec = WindowSpec.of(config, dt_s)
        self._slots = _Slots(64, self.spec.frames + 1)
        self._slot_of: dict[Hashable, int] = {}
        self._free: list[int] = list(range(self._slots.capacity - 1, -1, -1))
        self.last_frame: int | None = None
        self._steps = 0

    def copy(self) -> IncrementalFeatures:
        """An independent copy (what ``copy.deepcopy`` gives) that shares only the frozen
        config and spec: the service steps a copy per snapshot and keeps the original until
        the snapshot is accepted, and deepcopy's walk cost more than the arrays' copies."""
        twin = object.__new__(IncrementalFeatures)
        twin.__dict__ = {
            **vars(self),
            "_slots": self._slots.copy(),
            "_slot_of": dict(self._slot_of),
            "_free": list(self._free),
        }
        return twin

    @property
    def tracked_ids(self) -> list[Hashable]:
        """Ids of the vehicles whose state is kept (seen within the last window)."""
        return list(self._slot_of)

    def step(
        self,
        frame: int,
        ids: Sequence[Hashable],
        pos_m: np.ndarray,
        vel_mps: np.ndarray,
        acc_mps2: np.ndarray,
    ) -> np.ndarray:
        """Advance to ``frame`` and return the (N, 23) features of the N vehicles given.

        pos_m, vel_mps, acc_mps2: (N, 2) float, world frame, rows in the order of ``ids``.
        Raises ValueError (state unchanged) on a frame not after the last one, duplicate
        ids, non-finite or mis-shaped input, or coincident vehicles.
        """
        pos_m, vel_mps, acc_mps2 = (
            np.asarray(a, dtype=np.float64) for a in (pos_m, vel_mps, acc_mps2)
        )
        self._check_step(frame, ids, pos_m, vel_mps, acc_mps2)
        values = frame_values(ids, pos_m, vel_mps, acc_mps2, frame, self.config)
        terms = instant_terms(values.ttc_s, values.n_neighbors, self.config, self.spec)
        self.last_frame = frame
        rows = self._rows_for(ids)
        sums = self._advance_window(rows, frame, terms)
        tet, tit, cum_degree = window_values(sums[:, 0], sums[:, 1], sums[:, 2], self.spec)
        behaviour = self._advance_centralities(rows, frame, values.centralities(cum_degree))
        self._expire(frame)
        return assemble(values.ttc_s, tet, tit, values.srp, values.drv, behaviour)

    def forget(self, ids: Sequence[Hashable]) -> None:
        """Drop the state of these vehicles (unknown ids are ignored)."""
        rows = [self._slot_of.pop(i) for i in ids if i in self._slot_of]
        if rows:
            self._slots.clear(np.asarray(rows))
            self._free.extend(rows)

    def _check_step(
        self,
        frame: int,
        ids: Sequence[Hashable],
        pos_m: np.ndarray,
        vel_mps: np.ndarray,
        acc_mps2: np.ndarray,
    ) -> None:
        if self.last_frame is not None and frame <= self.last_frame:
            raise ValueError(f"frame {frame} is not after the last frame {self.last_frame}")
        if len(ids) != pos_m.shape[0]:
            raise ValueError(f"{len(ids)} ids but {pos_m.shape[0]} position rows")
        if len(set(ids)) != len(ids):
            seen: set[Hashable] = set()
            for vid in ids:
                if vid in seen:
                    raise ValueError(f"vehicle id {vid} appears twice in frame {frame}")
                seen.add(vid)
        check_kinematics(pos_m, vel_mps, acc_mps2)

    def _rows_for(self, ids: Sequence[Hashable]) -> np.ndarray:
        rows = np.empty(len(ids), dtype=np.int64)
        for k, vid in enumerate(ids):
            row = self._slot_of.get(vid)
            if row is None:
                row = self._new_row()
                self._slot_of[vid] = row
            rows[k] = row
        return rows

    def _new_row(self) -> int:
        if not self._free:
            old = self._slots.capacity
            self._slots = self._slots.grown()
            self._free.extend(range(self._slots.capacity - 1, old - 1, -1))
        return self._free.pop()

    def _advance_window(self, rows: np.ndarray, frame: int, terms: InstantTerms) -> np.ndarray:
        """Add frame's terms, drop expired ones; return the (N, 3) int64 window sums."""
        s, w = self._slots, self.spec.frames
        pos = frame % (w + 1)
        new_terms = np.stack([terms.critical, terms.tit_fixed, terms.degree], axis=1)
        continuing = s.f_last[rows] == frame - 1
        sums = s.sums[rows]
        # A vehicle seen at frame-1 holds exactly the window [frame-1-W, frame-1]: only the
        # cell of frame-1-W (which sits where the new frame goes) can expire.
        expired = continuing & (s.ring_frame[rows, pos] == frame - 1 - w)
        if expired.any():
            sums -= np.where(expired[:, None], s.ring_terms[rows, pos], 0)
        if not continuing.all():
            # Vehicles new or back after a gap: sum the ring cells still inside the window.
            back = rows[~continuing]
            inside = s.ring_frame[back] >= frame - w
            sums[~continuing] = np.where(inside[:, :, None], s.ring_terms[back], 0).sum(axis=1)
        s.ring_frame[rows, pos] = frame
        s.ring_terms[rows, pos] = new_terms
        sums += new_terms
        s.sums[rows] = sums
        return sums

    def _advance_centralities(self, rows: np.ndarray, frame: int, c0: np.ndarray) -> np.ndarray:
        s = self._slots
        has1 = s.f_last[rows] == frame - 1
        has2 = has1 & (s.f_prev[rows] == frame - 2)
        behaviour = behaviour_criteria(
            c0, s.c_last[rows], s.c_prev[rows], has1, has2, self.spec.dt_s
        )
        s.c_prev[rows], s.f_prev[rows] = s.c_last[rows], s.f_last[rows]
        s.c_last[rows], s.f_last[rows] = c0, frame
        return behaviour

    def _expire(self, frame: int) -> None:
        """Forget vehicles unseen for longer than the window (their state no longer matters)."""
        self._steps += 1
        if self._steps % (self.spec.frames + 1):
            return
        horizon = frame - self.spec.frames - 2
        stale = [vid for vid, row in self._slot_of.items() if self._slots.f_last[row] < horizon]
        self.forget(stale)
