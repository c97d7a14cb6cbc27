"""One adapter per native data format, all behind :class:`~.base.TrackSource`."""

from citf_core.data.sources.base import ConversionReport, TrackSource

NATIVE_FORMATS = ("ngsim", "highd", "commonroad", "sumo")


def make_source(fmt: str, progress: bool = False) -> TrackSource:
    """The adapter of a native format (SUMO FCD without vType sizes or lane ids)."""
    if fmt == "ngsim":
        from citf_core.data.sources.ngsim import NgsimSource

        return NgsimSource(progress=progress)
    if fmt == "highd":
        from citf_core.data.sources.highd import HighdSource

        return HighdSource(progress=progress)
    if fmt == "commonroad":
        from citf_core.data.sources.commonroad import CommonRoadSource

        return CommonRoadSource(progress=progress)
    if fmt == "sumo":
        from citf_core.data.sources.sumo_fcd import SumoFcdSource

        return SumoFcdSource(None, None, progress=progress)
    raise ValueError(f"unknown format {fmt!r}; choose from {', '.join(NATIVE_FORMATS)}")


__all__ = ["NATIVE_FORMATS", "ConversionReport", "TrackSource", "make_source"]
