#!/bin/sh
# Regenerate docker/requirements.lock: every dependency of the image (pyproject.toml's core
# and `service` extra), pinned with the SHA-256 of each of its wheels, resolved for the
# image's CPython 3.11 on Linux x86_64 with the CPU build of torch (the Dockerfile's
# TORCH_WHEEL). torch itself is not in the lock: the Dockerfile installs that wheel by URL
# and hash, then the lock.
#   docker/lock.sh                        torch's metadata from download.pytorch.org
#   TORCH_FROM=DIR docker/lock.sh         offline: DIR holds the same torch wheel
# Needs uv (`pip install uv` into any virtual environment; UV=path/to/uv to name it).
set -eu
cd "$(dirname "$0")/.."
url=$(sed -n 's/^ARG TORCH_WHEEL=//p' docker/Dockerfile)
url=${url%%#*}
override=$(mktemp)
trap 'rm -f "$override"' EXIT
if [ -n "${TORCH_FROM:-}" ]; then
    wheel=$(basename "$url" | sed 's/%2B/+/')
    version=$(echo "$wheel" | cut -d- -f2)
    echo "torch==$version" >"$override"
    set -- --find-links "$TORCH_FROM"
else
    echo "torch @ $url" >"$override"
    set --
fi
"${UV:-uv}" pip compile pyproject.toml --extra service --generate-hashes --no-config \
    --python-version 3.11 --python-platform x86_64-manylinux_2_28 \
    --index-url https://pypi.org/simple "$@" --override "$override" \
    --no-emit-package torch --custom-compile-command docker/lock.sh \
    --output-file docker/requirements.lock
