# citf prediction service, CPU only.   docker build -f docker/Dockerfile -t citf:0.1.0 .
# (build context: the repository root; docker/compose.yaml does this for you)

# --- build: the project's wheel, nothing else --------------------------------------------
FROM python:3.11.11-slim-bookworm AS build
WORKDIR /src
RUN pip install --no-cache-dir build==1.2.2
COPY pyproject.toml README.md ./
COPY citf_core ./citf_core
COPY citf_cli ./citf_cli
COPY service ./service
RUN python -m build --wheel --outdir /wheels

# --- runtime -----------------------------------------------------------------------------
FROM python:3.11.11-slim-bookworm AS runtime
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
# torch comes first, from the PyTorch CPU index and pinned to the version the project is
# tested with (2.13.0+cpu in .venv). The PyPI wheel for Linux x86_64 is the CUDA build: it
# pulls ~3 GB of nvidia-* wheels this CPU-only service never loads. Installing it first
# means the wheel's "torch>=2.5,<2.14" requirement is already met and pip keeps it.
RUN pip install --index-url https://download.pytorch.org/whl/cpu torch==2.13.0
COPY --from=build /wheels /wheels
RUN pip install "$(ls /wheels/citf-*.whl)[service]" && rm -rf /wheels
# Compile the numba loops (features, path JSON) into the packages' caches now (root can
# write there; the service user then only reads them), so a container starts in seconds.
RUN python -c "from citf_core.features.kernels import compile_kernels; compile_kernels(); \
    from service.path_json import compile_renderer; compile_renderer()"

RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin citf
WORKDIR /app
# Only the model the service serves; no data, no checkpoints, no other models.
COPY --chown=citf:citf models/citf-default /app/models/citf-default
USER citf

ENV CITF_MODEL_PATH=/app/models/citf-default CITF_HOST=0.0.0.0 CITF_PORT=8000
EXPOSE 8000
# Ready = model loaded and inference worker running (503 before, and if the worker died).
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=2).status != 200)"]
CMD ["citf", "serve"]
