#!/usr/bin/env bash
set -euo pipefail
cd /tmp/track-kp/clone2
export PYTHONPATH=/tmp/track-kp/clone2 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
PY=/work/main/.venv/bin/python
OUT=/tmp/track-kp/s11/eval
echo "code $(git rev-parse HEAD)"; date -u +%T
$PY -m problems.track.evaluation --out $OUT --particles 300 --sweep 250 300 1000 2000 --no-video
date -u +%T
