#!/usr/bin/env bash
# The CUDA compiler tools of scripts/cuda_compile_check.py from pip wheels (no GPU, no driver):
# numba-cuda with NVVM, NVRTC and ptxas 12.9 into $SITE (default /tmp/cudaenv), without its own
# numba/numpy/llvmlite (the environment's are used), and cuobjdump into $TOOLS (/tmp/cudatools).
set -euo pipefail
SITE=${SITE:-/tmp/cudaenv}
TOOLS=${TOOLS:-/tmp/cudatools}
python3 -m pip install -q --target "$SITE" "numba-cuda[cu12]==0.30.*"
rm -rf "$SITE"/numba "$SITE"/numba-*.dist-info "$SITE"/numpy "$SITE"/numpy-*.dist-info \
    "$SITE"/numpy.libs "$SITE"/llvmlite "$SITE"/llvmlite-*.dist-info
mkdir -p "$TOOLS"
tmp=$(mktemp -d)
python3 -m pip download -q --no-deps -d "$tmp" nvidia-cuda-cuobjdump
for w in "$tmp"/*.whl; do python3 -m zipfile -e "$w" "$TOOLS"; done
chmod +x "$TOOLS"/nvidia/cu*/bin/*
rm -rf "$tmp"
ls "$SITE"/nvidia/cuda_nvcc/bin/ptxas "$TOOLS"/nvidia/cu*/bin/cuobjdump
