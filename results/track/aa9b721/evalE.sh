#!/usr/bin/env bash
set -euo pipefail
cd /tmp/track-kp/s13/clone
export PYTHONPATH=/tmp/track-kp/s13/clone OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
PY=/work/main/.venv/bin/python
OUT=/tmp/track-kp/s13/eval
echo "code $(git rev-parse HEAD)"; date -u +%T
/usr/bin/time -v $PY -m problems.track.evaluation --out $OUT --particles 300 --sweep 250 300 1000 2000 5000 --no-video --keep-paths
date -u +%T
