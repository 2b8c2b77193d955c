#!/usr/bin/env bash
# Set up geodesic-transfer in ./.venv on a fresh machine (Python 3.11+).
# torch is installed first and pinned: an unpinned torch pulls a multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet "torch==2.13.0"
.venv/bin/python -m pip install --quiet -e ".[test]"
echo "geodesic-transfer installed in .venv ($(.venv/bin/python -c 'import torch; print("torch", torch.__version__)'))"
