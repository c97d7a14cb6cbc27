"""The online CITF prediction service (see docs/service.md).

``service.session`` holds per-stream state and has no web imports; ``service.inference``
owns the TorchScript model; ``service.api`` is the FastAPI layer; :func:`create_app` is
the factory everything (CLI, tests, benchmark) starts from.
"""
