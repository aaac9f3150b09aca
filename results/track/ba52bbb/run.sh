#!/usr/bin/env bash
# The committed keypoint evaluation at the session-14 defaults (code ba52bbb: pre-swing 0.1 s, ground_sd 0.03),
# in stages (one track-slot job each): bash run.sh main | seeds | sweep N... | report
set -euo pipefail
C=/tmp/track-kp/s14/clone
O=/tmp/track-kp/s14/out
if [ ! -d $C ]; then git clone -q /work/main $C; fi
cd $C && git checkout -q ba52bbb
export PYTHONPATH=$C OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
PY=/work/main/.venv/bin/python
echo "code $(git rev-parse HEAD) stage $*"; date -u +%T; uptime
case $1 in
  main) $PY -m problems.track.evaluation --out $O --particles 300 --sweep 300 --no-video --keep-paths ;;
  seeds) shift; for S in 1 2 3; do
           $PY -m problems.track.evaluation --out $O/seed$S --particles 300 --occlusion-only --seed $S --keep-paths
           date -u +%T; done
         if [ $# -gt 0 ]; then  # sweep counts run in the same job
           $PY -m problems.track.evaluation --out $O --particles 300 --sweep "$@" --no-video --keep-paths; fi ;;
  sweep) shift; $PY -m problems.track.evaluation --out $O --particles 300 --sweep "$@" --no-video --keep-paths ;;
  report) shift; $PY -m problems.track.evaluation --out $O --particles 300 --sweep "$@" --no-video --report-only ;;
esac
date -u +%T; uptime
