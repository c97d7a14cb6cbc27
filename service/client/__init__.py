"""The replay tool behind ``citf replay``: recordings streamed as an AV stack would.

Its sessions are :mod:`citf_client`'s (transports, resume after a lost replica); it
imports neither FastAPI nor ``citf_core``: recordings come in as plain arrays
(:class:`Recording`), so the same code drives the replay command, the load benchmark and
the operations tests.
"""

from service.client.recording import Recording, Scene
from service.client.replay import ReplayConfig, ReplayResult, run_replay
from service.client.summary import Summary, summarize

__all__ = [
    "Recording",
    "ReplayConfig",
    "ReplayResult",
    "Scene",
    "Summary",
    "run_replay",
    "summarize",
]
