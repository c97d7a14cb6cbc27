"""One adapter per native data format, all behind :class:`~.base.TrackSource`."""

from pathlib import Path

from citf_core.data.formats import NATIVE_FORMATS
from citf_core.data.sources.base import ConversionReport, TrackSource


def make_source(
    fmt: str,
    progress: bool = False,
    sumo_vtypes: Path | None = None,
    sumo_net: Path | None = None,
) -> TrackSource:
    """The adapter of a native format; SUMO FCD optionally with its vType file and net."""
    if fmt == "ngsim":
        from citf_core.data.sources.ngsim import NgsimSource

        return NgsimSource(progress=progress)
    if fmt == "highd":
        from citf_core.data.sources.highd import HighdSource

        return HighdSource(progress=progress)
    if fmt == "commonroad":
        from citf_core.data.sources.commonroad import CommonRoadSource

        return CommonRoadSource(progress=progress)
    if fmt == "i80-carfollowing":
        from citf_core.data.sources.i80_carfollowing import I80CarFollowingSource

        return I80CarFollowingSource(progress=progress)
    if fmt == "sumo":
        from citf_core.data.sources.sumo_fcd import (
            SumoFcdSource,
            lane_ids_from_net,
            read_vtype_sizes,
        )

        sizes = read_vtype_sizes(sumo_vtypes) if sumo_vtypes else None
        lanes = lane_ids_from_net(sumo_net) if sumo_net else None
        return SumoFcdSource(sizes, lanes, progress=progress)
    raise ValueError(f"unknown format {fmt!r}; choose from {', '.join(NATIVE_FORMATS)}")


__all__ = ["NATIVE_FORMATS", "ConversionReport", "TrackSource", "make_source"]
