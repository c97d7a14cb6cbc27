"""Service settings: environment variables with the prefix ``CITF_`` (e.g. CITF_PORT)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

from service.tenants import KeyEntry


class ServiceSettings(BaseSettings):
    """Everything ``citf serve`` and :func:`service.app.create_app` can be told.

    Times in seconds unless the name says otherwise; invalid values stop the start.
    """

    model_config = SettingsConfigDict(env_prefix="CITF_", protected_namespaces=(), extra="ignore")

    model_path: Path = Path("models/citf-default")
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    max_sessions: int = Field(256, ge=1)
    session_ttl_s: float = Field(60.0, gt=0)
    session_evict_idle_s: float = Field(2.0, ge=0)
    max_vehicles: int = Field(200, ge=1, le=10_000)
    max_history_points: int = Field(200, ge=1)
    max_body_bytes: int = Field(2_000_000, ge=1024)
    max_gap_s: float = Field(1.0, gt=0, le=10.0)
    max_batch: int = Field(64, ge=1)
    # 0: no added wait; jobs that queue while a forward runs still share the next batch
    max_wait_ms: float = Field(0.0, ge=0, le=1000)
    queue_size: int = Field(64, ge=1)
    retry_after_s: int = Field(1, ge=1)
    torch_threads: int = Field(1, ge=1, le=256)
    # Row chunks of a batch run as parallel TorchScript tasks (inter-op, one join per
    # forward); 1 runs each batch in one piece. Under runtime "onnx": a batch of several
    # sessions' scenes runs as this many groups of scenes on single-thread sessions in
    # parallel, one scene on a session of this many intra-op threads. See
    # docs/performance.md.
    inference_parts: int = Field(2, ge=1, le=64)
    # What runs the model: "onnx" (model.onnx in ONNX Runtime: citf export --onnx),
    # "torchscript" (model.ts), or "auto": onnx where the export has it (the faster one,
    # docs/performance.md), else torchscript.
    runtime: Literal["auto", "torchscript", "onnx"] = "auto"
    warmup: bool = True
    log_level: Literal["critical", "error", "warning", "info", "debug"] = "info"
    # Behind a load balancer: answers carry ``X-Replica: <name>`` (empty: no header).
    replica_name: str = Field("", max_length=64, pattern=r"^[A-Za-z0-9._:-]*$")
    # Tenants (docs/service.md, "Security model"): API keys as SHA-256 hashes, from a JSON
    # file re-read when it changes and/or this variable's JSON list; none: the open mode.
    api_keys_file: Path | None = None
    api_keys: Annotated[list[KeyEntry], NoDecode] = []
    require_keys: bool = False  # refuse to start in the open mode
    key_max_sessions: int = Field(32, ge=1)  # per tenant, unless its entry says
    key_rate_per_s: float = Field(100.0, gt=0)  # requests and stream messages per tenant
    key_burst_s: float = Field(2.0, gt=0)  # seconds of the rate a tenant may spend at once
    # Browser origins a WebSocket may come from (a request without Origin is not a browser's)
    ws_origins: Annotated[list[str], NoDecode] = []  # comma-separated; * allows any
    # A request whose expected wait for the model exceeds this is refused (503) at once
    deadline_ms: float = Field(200.0, gt=0, le=60_000)

    @field_validator("log_level", mode="before")
    @classmethod
    def _lower(cls, value: object) -> object:
        return value.lower() if isinstance(value, str) else value

    @field_validator("api_keys", mode="before")
    @classmethod
    def _key_list(cls, value: object) -> object:
        """The environment gives a JSON list (the key file's form)."""
        if not isinstance(value, str):
            return value
        try:
            return json.loads(value) if value.strip() else []
        except json.JSONDecodeError as exc:
            raise ValueError(f"not a JSON list of keys: {exc}") from exc

    @field_validator("ws_origins", mode="before")
    @classmethod
    def _comma_list(cls, value: object) -> object:
        if isinstance(value, str):
            return [part.strip().rstrip("/") for part in value.split(",") if part.strip()]
        return value

    @field_validator("model_path")
    @classmethod
    def _not_empty(cls, value: Path) -> Path:
        if not str(value).strip():
            raise ValueError("model_path must not be empty")
        return value

    @model_validator(mode="after")
    def _keys_if_required(self) -> ServiceSettings:
        if self.require_keys and self.api_keys_file is None and not self.api_keys:
            raise ValueError("require_keys is set but neither api_keys_file nor api_keys is")
        return self
