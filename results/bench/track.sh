#!/usr/bin/env bash
# How results/bench/track.{json,md} were made (session 16): the last command of results/track/kp-turn/job3.sh,
# python -m bench.track, run in one track-slot job (18:54:04-18:55:13 UTC of 2026-12-16, 1:08 wall, 64.3 s user CPU,
# load 3.2-4.8 on the 2 shared cores) from a clone of 314c218 (with ce4af9b's walker option step_turn, off by
# default: bit-identical), its own package first on the path. Session 14's run (e7ceea3) is in git
# history: git show b5e77ac:results/bench/track.md.
# usage: bash results/bench/track.sh   (writes the clone's results/bench/track.{json,md}; copy them here)
set -euo pipefail
C=/tmp/track-kp/bench-clone
rm -rf $C && git clone -q /work/main $C && cd $C && git checkout -q 314c218
export PYTHONPATH=$C OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
PY=/work/main/.venv/bin/python
echo "code $(git rev-parse HEAD)"; date -u +%T; uptime
$PY -m bench.track
date -u +%T; uptime
