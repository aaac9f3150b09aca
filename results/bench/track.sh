#!/usr/bin/env bash
# One track-slot job (session 14): python -m bench.track, then python -m problems.track.floors, at the
# keypoint defaults of ba52bbb (pre-swing 0.1 s, ground term), from a clone of e7ceea3 (= ba52bbb's tracker;
# e7ceea3 only renames the bench's timing note). Outputs copied to results/bench/track.{json,md} and
# results/track/floors/floors.json.
set -euo pipefail
C=/tmp/track-kp/s14/bclone
rm -rf $C && git clone -q /work/main $C && cd $C && git checkout -q e7ceea3
export PYTHONPATH=$C OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
PY=/work/main/.venv/bin/python
echo "code $(git rev-parse HEAD)"; date -u +%T; uptime
$PY -m bench.track
date -u +%T; uptime
$PY -m problems.track.floors --out results/track/floors
date -u +%T; uptime
