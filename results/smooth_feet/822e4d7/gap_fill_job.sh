#!/usr/bin/env bash
# smooth-feet session 15: whole corpus cases with the gap-filled kinematic fit, in the smooth slot.
# usage (from /work/main): /work/coord/bin/slot smooth smooth-feet LOG -- bash results/smooth_feet/822e4d7/gap_fill_job.sh CLONE CASE...
# CLONE: a git clone of the commit measured (the smoother of 822e4d7 plus problems/mocap/gap_fill.py and
# kinematic_fit.py's pose targets); one thread, OPENBLAS_NUM_THREADS=1; results pickled to /tmp/smooth-feet/CASE_gapfill.pkl.
set -eu
clone=$1; shift
main=/work/main
cd "$clone"
git log --oneline -1
for case in "$@"; do
  echo "== $case $(date -u +%H:%M:%S)"
  OPENBLAS_NUM_THREADS=1 PYTHONPATH=. /usr/bin/time -f "whole command: %e s wall, %U s user" "$main/.venv/bin/python" \
    "$main/results/smooth_feet/822e4d7/gap_fill_case.py" "$case" --default "$main/results/smooth/822e4d7-60hz/clips/$case.json" \
    --pickle "/tmp/smooth-feet/${case}_gapfill.pkl"
done
echo "== end $(date -u +%H:%M:%S)"
