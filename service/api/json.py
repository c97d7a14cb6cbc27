"""Fast JSON responses: orjson when installed (responses hold ~40k floats), else stdlib."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from fastapi.responses import JSONResponse, Response

try:
    import orjson

    def dumps(obj: Any) -> str:
        return orjson.dumps(obj).decode()

    def _orjson_response(obj: Any) -> Response:
        return Response(orjson.dumps(obj), media_type="application/json")

    JSON_RESPONSE: Callable[[Any], Response] = _orjson_response
except ImportError:  # pragma: no cover - depends on the environment

    def dumps(obj: Any) -> str:
        return json.dumps(obj, allow_nan=False)

    JSON_RESPONSE = JSONResponse
