# citf prediction service, CPU only.   docker build -f docker/Dockerfile -t citf:0.1.0 .
# (build context: the repository root; docker/compose.yaml does this for you)

# The base image by tag and index digest: the digest decides what is pulled, the tag says
# what it is. Refresh both together (docs/deploy.md, "Reproducible images").
ARG PYTHON_IMAGE=python:3.11.11-slim-bookworm@sha256:081075da77b2b55c23c088251026fb69a7b2bf92471e491ff5fd75c192fd38e5

# --- build: the project's wheel, nothing else --------------------------------------------
FROM ${PYTHON_IMAGE} AS build
WORKDIR /src
RUN pip install --no-cache-dir build==1.2.2
COPY pyproject.toml README.md ./
COPY citf_core ./citf_core
COPY citf_cli ./citf_cli
COPY service ./service
RUN python -m build --wheel --outdir /wheels

# --- runtime -----------------------------------------------------------------------------
FROM ${PYTHON_IMAGE} AS runtime
ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
# torch: the CPU build of the version the project is tested with, by URL and SHA-256,
# without its dependencies (they are in the lock). PyPI's Linux x86_64 wheel is the CUDA
# build, which pulls ~3 GB of nvidia-* wheels this CPU-only service never loads.
ARG TORCH_WHEEL=https://download.pytorch.org/whl/cpu/torch-2.13.0%2Bcpu-cp311-cp311-manylinux_2_28_x86_64.whl#sha256=6746dbcbeb526eb61330b76b41ff1b4eb848951103a892eeb080dfa2b264667b
RUN pip install --no-deps "torch @ ${TORCH_WHEEL}"
# Every other dependency at the version and wheel hashes of docker/requirements.lock
# (regenerate with docker/lock.sh), then the project's wheel alone; pip check proves the
# set complete.
COPY docker/requirements.lock /tmp/requirements.lock
RUN pip install --require-hashes --no-deps -r /tmp/requirements.lock && rm /tmp/requirements.lock
COPY --from=build /wheels /wheels
RUN pip install --no-deps /wheels/citf-*.whl && rm -rf /wheels && pip check

# numba's cache must be writable by the user that runs the service: numba skips a cache
# directory it cannot write (the packages' own, root's) for an empty one in the user's
# home, so every new container compiled every kernel again. They are compiled into it
# now, as that user.
RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin citf \
    && install -d -o citf -g citf /var/cache/citf/numba
ENV NUMBA_CACHE_DIR=/var/cache/citf/numba
USER citf
RUN python -c "from citf_core.features.kernels import compile_kernels; compile_kernels(); \
    from service.path_json import compile_renderer; compile_renderer()"

WORKDIR /app
# Only the model the service serves; no data, no checkpoints, no other models.
COPY --chown=citf:citf models/citf-default /app/models/citf-default

ENV CITF_MODEL_PATH=/app/models/citf-default CITF_HOST=0.0.0.0 CITF_PORT=8000
EXPOSE 8000
# Ready = model loaded and inference worker running (503 before, and if the worker died).
HEALTHCHECK --interval=10s --timeout=3s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(urllib.request.urlopen('http://127.0.0.1:8000/readyz', timeout=2).status != 200)"]
CMD ["citf", "serve"]
