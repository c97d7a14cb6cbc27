"""One adapter per native data format, all behind :class:`~.base.TrackSource`."""

from citf_core.data.sources.base import ConversionReport, TrackSource

__all__ = ["ConversionReport", "TrackSource"]
