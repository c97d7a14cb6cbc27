"""JSON for responses: orjson, the one writer (the path points arrive as pre-rendered
``orjson.Fragment`` text, which only orjson can embed)."""

from __future__ import annotations

from typing import Any

import orjson
from fastapi.responses import Response


def dumps(obj: Any) -> str:
    """``obj`` as JSON text."""
    return orjson.dumps(obj).decode()


def json_response(obj: Any) -> Response:
    """An application/json response (200) of ``obj``."""
    return Response(orjson.dumps(obj), media_type="application/json")
