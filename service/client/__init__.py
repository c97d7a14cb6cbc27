"""A client of the prediction service, as an AV stack would be (``citf replay``).

It speaks HTTP (httpx) or WebSocket (websockets) and imports neither FastAPI nor
``citf_core``: recordings come in as plain arrays (:class:`Recording`), so the same code
drives the replay command, the load benchmark and the operations tests.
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
