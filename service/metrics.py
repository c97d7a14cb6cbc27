"""Prometheus metrics of one app instance (own registry, so tests can build many apps)."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Gauge, Histogram, Info

# Seconds, from a quarter millisecond to a second: the service's latencies are milliseconds.
LATENCY_BUCKETS_S = (
    0.00025, 0.0005, 0.001, 0.002, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0,
)  # fmt: skip
BATCH_BUCKETS = (1, 2, 4, 8, 16, 32, 64, 128, 256, 512)


class ServiceMetrics:
    """Every metric of the issue; names start with ``citf_``."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        r, b = self.registry, LATENCY_BUCKETS_S
        self.request_seconds = Histogram(
            "citf_request_duration_seconds", "Request latency", ["route", "status"],
            buckets=b, registry=r,
        )  # fmt: skip
        self.feature_seconds = Histogram(
            "citf_feature_update_seconds", "Session update and input building per snapshot",
            buckets=b, registry=r,
        )  # fmt: skip
        self.queue_seconds = Histogram(
            "citf_queue_wait_seconds", "Wait for the inference worker", buckets=b, registry=r
        )
        self.inference_seconds = Histogram(
            "citf_inference_seconds", "Model forward pass per batch", buckets=b, registry=r
        )
        self.batch_size = Histogram(
            "citf_batch_size", "Targets per model batch", buckets=BATCH_BUCKETS, registry=r
        )
        self.requests = Counter("citf_requests", "Requests", ["route"], registry=r)
        self.predictions = Counter("citf_predictions", "Targets predicted by the model", registry=r)
        self.kinematic = Counter(
            "citf_kinematic_predictions",
            "Targets answered by the kinematic fallback (not yet 3 s of history)",
            registry=r,
        )
        self.reused = Counter(
            "citf_reused_predictions",
            "Targets answered from the session's last forward pass (no new grid tick)",
            registry=r,
        )
        self.errors = Counter("citf_errors", "Errors by kind", ["kind"], registry=r)
        self.active_sessions = Gauge("citf_active_sessions", "Live sessions", registry=r)
        self.tracked_vehicles = Gauge("citf_tracked_vehicles", "Vehicles tracked", registry=r)
        self.queue_depth = Gauge("citf_queue_depth", "Jobs in the inference queue", registry=r)
        self.model_info = Info("citf_model", "The loaded model", registry=r)
        # per tenant: the label is the key's configured name, never the key or a session
        self.tenant_requests = Counter(
            "citf_tenant_requests", "Requests and stream messages by tenant and status",
            ["tenant", "status"], registry=r,
        )  # fmt: skip
        self.tenant_sessions = Gauge(
            "citf_tenant_sessions", "Live sessions by tenant", ["tenant"], registry=r
        )
        self.expected_wait = Gauge(
            "citf_expected_wait_seconds", "Admission's expected wait for the model", registry=r
        )

    def observe_batch(self, size: int, inference_s: float) -> None:
        """Called by the inference worker after each forward pass."""
        self.batch_size.observe(size)
        self.inference_seconds.observe(inference_s)
