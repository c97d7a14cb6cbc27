"""JSON for responses: orjson (responses hold ~40k floats, and their path points arrive
as pre-rendered ``orjson.Fragment`` text that only orjson can embed)."""

from __future__ import annotations

from typing import Any

import orjson
from fastapi.responses import Response


def dumps(obj: Any) -> str:
    """``obj`` as JSON text."""
    return orjson.dumps(obj).decode()


def json_response(obj: Any, status_code: int = 200) -> Response:
    """An application/json response of ``obj``."""
    return Response(orjson.dumps(obj), status_code=status_code, media_type="application/json")
