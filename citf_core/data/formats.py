"""The native data formats, one adapter each in :mod:`citf_core.data.sources`.

Apart from the adapters (which import pandas) so that the CLI lists them without loading it.
"""

NATIVE_FORMATS = ("ngsim", "highd", "commonroad", "sumo", "i80-carfollowing")
