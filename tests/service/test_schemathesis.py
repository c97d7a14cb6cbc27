"""Property test of the OpenAPI schema: no generated request gets a 5xx."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings

schemathesis = pytest.importorskip("schemathesis")


def test_no_generated_request_gets_a_5xx(model_dir, model) -> None:
    from service.app import create_app
    from service.settings import ServiceSettings

    app = create_app(ServiceSettings(model_path=model_dir, warmup=False, max_vehicles=20), model)
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    failures: list[tuple[str, str, int, str]] = []
    calls = 0
    with TestClient(app):  # runs the lifespan: the model's worker is up for every case
        for result in schema.get_all_operations():
            operation = result.ok()

            @settings(max_examples=50, deadline=None, suppress_health_check=list(HealthCheck))
            @given(case=operation.as_strategy())
            def check(case) -> None:
                nonlocal calls
                response = case.call()
                calls += 1
                if response.status_code >= 500:
                    failures.append((case.method, case.path, response.status_code, response.text))

            check()
    assert calls > 100
    assert not failures, failures[:3]


def test_stateful_sequences_following_the_links_never_get_a_5xx(model_dir, model) -> None:
    """schemathesis' state machine chains predict -> get / delete session through the
    OpenAPI links (the answer's session_id), with generated snapshots in between."""
    from service.app import create_app
    from service.settings import ServiceSettings

    app = create_app(ServiceSettings(model_path=model_dir, warmup=False, max_vehicles=20), model)
    openapi = app.openapi()["paths"]["/v1/predict"]["post"]["responses"]["200"]
    assert "content" in openapi and set(openapi["links"]) == {"GetSession", "DeleteSession"}
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    failures: list[tuple[str, int, str]] = []
    linked: list[int] = []

    class Machine(schema.as_state_machine()):  # type: ignore[misc]
        def validate_response(self, response, case, additional_checks=None, **kwargs) -> None:
            if response.status_code >= 500:
                failures.append((case.operation.label, response.status_code, response.text))
            if case.operation.label.endswith("/v1/sessions/{session_id}"):
                linked.append(response.status_code)

        def teardown(self) -> None:
            # every example starts from an empty store: hypothesis replays an example to
            # shrink it, and sessions left by the last one would change its answers
            store = app.state.store
            for owner, session_id in list(store._sessions):
                store.delete(session_id, owner)

    with TestClient(app):
        Machine.run(
            settings=settings(
                max_examples=25,
                stateful_step_count=5,
                deadline=None,
                database=None,
                derandomize=True,
                suppress_health_check=list(HealthCheck),
            )
        )
    assert not failures, failures[:3]
    assert {200, 204} & set(linked), "no sequence followed a link to a live session"
