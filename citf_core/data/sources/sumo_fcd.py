"""SUMO floating-car data (``--fcd-output`` as Parquet or CSV) to the canonical table.

Conventions (see ``docs/data.md``):

* columns as SUMO writes them: ``timestep_time, vehicle_id, vehicle_x, vehicle_y,
  vehicle_angle, vehicle_speed, vehicle_type, vehicle_lane`` and, with
  ``--fcd-output.acceleration``, ``vehicle_acceleration``; CSV may use ``;`` or ``,``.
* ``vehicle_angle`` is in degrees *clockwise from north*: ``heading = pi/2 - radians``.
* ``vehicle_x, vehicle_y`` is the *front bumper* centre: the centre lies ``length / 2``
  behind it along the heading. FCD has no sizes, so they come from the vType
  definitions (:func:`read_vtype_sizes`).
* ``vehicle_speed`` and ``vehicle_acceleration`` are along the heading; without the
  acceleration column it is derived from positions by the shared rule.
* string ids become track numbers 0, 1, ... in the order tracks finish (then by string
  id); a vehicle that leaves and comes back (a teleport) continues under a new number,
  so every track is gap-free.
* ``lane_id`` from an explicit map of SUMO lane ids (``edge_index``), e.g. built from the
  net by :func:`lane_ids_from_net` (1 = leftmost); internal junction lanes and lanes not
  in the map are ``<NA>``.

Streaming: FCD is written time step by time step, so a vehicle missing from the latest
complete time step read so far has finished; finished tracks are converted and yielded, and only
the vehicles still driving are kept in memory.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from citf_core.data.kinematics import derive_kinematics, track_bounds, wrap_angle
from citf_core.data.sources.base import TrackSource, require_columns

FCD_COLUMNS = (
    "timestep_time", "vehicle_id", "vehicle_x", "vehicle_y", "vehicle_angle",
    "vehicle_speed", "vehicle_type", "vehicle_lane",
)  # fmt: skip
# SUMO's built-in passenger type, used when a vType gives no size (sumo.dlr.de, vType).
SUMO_DEFAULT_SIZE_M = (5.0, 1.8)


def read_vtype_sizes(xml_path: Path) -> dict[str, tuple[float, float]]:
    """``{vType id: (length_m, width_m)}`` from the ``<vType>`` elements of a SUMO XML."""
    sizes: dict[str, tuple[float, float]] = {"DEFAULT_VEHTYPE": SUMO_DEFAULT_SIZE_M}
    for vtype in ET.parse(xml_path).getroot().iter("vType"):
        length, width = vtype.get("length"), vtype.get("width")
        if (length is None or width is None) and vtype.get("vClass") not in (None, "passenger"):
            raise ValueError(f"{xml_path}: vType {vtype.get('id')} needs explicit length and width")
        sizes[str(vtype.get("id"))] = (
            float(length or SUMO_DEFAULT_SIZE_M[0]),
            float(width or SUMO_DEFAULT_SIZE_M[1]),
        )
    return sizes


def lane_ids_from_net(net_path: Path) -> dict[str, int]:
    """``{SUMO lane id: lane}`` with lane 1 = leftmost of its edge (SUMO index 0 = right)."""
    import sumolib  # the 'sim' extra; only needed for this helper

    net = sumolib.net.readNet(str(net_path))
    return {
        lane.getID(): edge.getLaneNumber() - lane.getIndex()
        for edge in net.getEdges()
        for lane in edge.getLanes()
    }


class SumoFcdSource(TrackSource):
    """Adapter for one SUMO FCD file; ``vtype_sizes`` and ``lane_ids`` as above."""

    format_name = "sumo"

    def __init__(
        self,
        vtype_sizes: Mapping[str, tuple[float, float]] | None = None,
        lane_ids: Mapping[str, int] | None = None,
        recording: str | None = None,
        progress: bool = False,
        batch_rows: int = 1_000_000,
    ) -> None:
        super().__init__(progress)
        self.vtype_sizes = dict(vtype_sizes or {"DEFAULT_VEHTYPE": SUMO_DEFAULT_SIZE_M})
        self.lane_ids = dict(lane_ids or {})
        self.recording = recording
        self.batch_rows = batch_rows
        self._next_number = 0

    def iter_tables(self, path: Path) -> Iterator[pd.DataFrame]:
        """Canonical tables of the vehicles that finish within each batch of rows."""
        path = Path(path)
        recording = self.recording or path.stem
        pending = pd.DataFrame()
        t_prev = -np.inf
        for batch in _read_batches(path, self.batch_rows):
            t_prev = _check_time_order(batch, t_prev, self.report.rows_in, path)
            batch = batch.dropna(subset=["vehicle_id"])  # empty time steps have no vehicle
            self.report.rows_in += len(batch)
            pending = pd.concat([pending, batch], ignore_index=True) if len(pending) else batch
            if len(pending) == 0:
                continue
            done = _finished(pending)
            if done.any():
                yield self._convert(pending.loc[done], recording)
                pending = pending.loc[~done].reset_index(drop=True)
        if self.report.rows_in == 0:
            raise ValueError(f"{path}: no vehicle rows in the FCD")
        if len(pending):
            yield self._convert(pending, recording)

    def _convert(self, fcd: pd.DataFrame, recording: str) -> pd.DataFrame:
        fcd = fcd.sort_values(["vehicle_id", "timestep_time"], kind="stable").reset_index(drop=True)
        t = fcd["timestep_time"].to_numpy(dtype=np.float64)
        ids = self._track_numbers(fcd["vehicle_id"].astype(str).to_numpy(), t)
        heading = wrap_angle(np.pi / 2 - np.radians(fcd["vehicle_angle"].to_numpy(np.float64)))
        types = fcd["vehicle_type"].astype(str).to_numpy()
        unknown = sorted(set(types) - set(self.vtype_sizes))
        if unknown:
            raise ValueError(f"no length/width for SUMO vType(s) {', '.join(unknown)}")
        length = np.array([self.vtype_sizes[v][0] for v in types])
        width = np.array([self.vtype_sizes[v][1] for v in types])
        speed = fcd["vehicle_speed"].to_numpy(dtype=np.float64)
        cos, sin = np.cos(heading), np.sin(heading)
        df = pd.DataFrame(
            {
                "recording": recording, "t": t, "vehicle_id": ids,
                "x": fcd["vehicle_x"].to_numpy(np.float64) - length / 2 * cos,
                "y": fcd["vehicle_y"].to_numpy(np.float64) - length / 2 * sin,
                "vx": speed * cos, "vy": speed * sin, "ax": 0.0, "ay": 0.0,
                "heading": heading, "length": length, "width": width,
                "lane_id": pd.array([self.lane_ids.get(s) for s in fcd["vehicle_lane"].astype(str)],
                                    dtype="Int64"),
                "vehicle_class": types,
            }
        )  # fmt: skip
        df = df.sort_values(["vehicle_id", "t"], kind="stable").reset_index(drop=True)
        acc = fcd.get("vehicle_acceleration")
        if acc is not None:
            acc_sorted = acc.to_numpy(np.float64)[np.argsort(ids, kind="stable")]
            df["ax"], df["ay"] = (
                acc_sorted * np.cos(df["heading"]),
                acc_sorted * np.sin(df["heading"]),
            )
        else:
            df = _derive_acceleration(df)
        return self.finish(df)

    def _track_numbers(self, ids: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Integer track ids, shape ``(N,)``, for rows sorted by (string id, time).

        A track starts at a new string id or a time gap (a teleport); numbers continue
        across batches, so they are unique within the file.
        """
        steps = np.diff(t)
        dt = float(np.median(steps[steps > 0])) if (steps > 0).any() else 1.0
        new = np.ones(len(ids), dtype=bool)
        new[1:] = (ids[1:] != ids[:-1]) | (steps > 1.5 * dt)
        numbers = self._next_number + np.arange(int(new.sum()), dtype=np.int64)
        self._next_number += len(numbers)
        return numbers[np.cumsum(new) - 1]


def _check_time_order(batch: pd.DataFrame, t_prev: float, offset: int, path: Path) -> float:
    """The batch's last time; raises if time goes backwards (the streaming relies on it)."""
    t = np.r_[t_prev, batch["timestep_time"].to_numpy(dtype=np.float64)]
    back = np.flatnonzero(np.diff(t) < 0)
    if len(back):
        raise ValueError(
            f"{path}: time goes backwards at data row {offset + int(back[0])} "
            f"({t[back[0]]} s then {t[back[0] + 1]} s); SUMO FCD must be in time order"
        )
    return float(t[-1])


def _finished(pending: pd.DataFrame) -> pd.Series:
    """Rows of vehicles that are missing from the last *complete* time step read.

    A batch may end inside a time step, so the latest step is not trusted; a vehicle
    whose last row is before the step before it has left the network.
    """
    times = np.unique(pending["timestep_time"].to_numpy())
    if len(times) < 2:
        return pd.Series(False, index=pending.index)
    last_seen = pending.groupby("vehicle_id")["timestep_time"].transform("max")
    return last_seen < times[-2]


def _derive_acceleration(df: pd.DataFrame) -> pd.DataFrame:
    dt = float(np.median(np.diff(df["t"].to_numpy()))) if len(df) > 1 else 0.1
    for start, stop in track_bounds(df["recording"].to_numpy(), df["vehicle_id"].to_numpy()):
        k = derive_kinematics(df["x"].to_numpy()[start:stop], df["y"].to_numpy()[start:stop], dt)
        df.loc[start : stop - 1, "ax"] = k.ax_mps2
        df.loc[start : stop - 1, "ay"] = k.ay_mps2
    return df


def _read_batches(path: Path, batch_rows: int) -> Iterator[pd.DataFrame]:
    suffix = path.suffix.lower()
    if suffix == ".parquet":
        parquet = pq.ParquetFile(path)
        require_columns(pd.DataFrame(columns=parquet.schema.names), FCD_COLUMNS, str(path))
        for batch in parquet.iter_batches(batch_size=batch_rows):
            yield batch.to_pandas()
    elif suffix == ".csv":
        with path.open() as fh:
            sep = ";" if ";" in fh.readline() else ","
        for chunk in pd.read_csv(path, sep=sep, chunksize=batch_rows):
            require_columns(chunk, FCD_COLUMNS, str(path))
            yield chunk
    else:
        raise ValueError(f"{path}: SUMO FCD must be .parquet or .csv, not {suffix!r}")
