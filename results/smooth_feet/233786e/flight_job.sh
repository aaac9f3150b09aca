#!/usr/bin/env bash
# smooth-feet session 16: pelvis-relative corpus cases from the ballistic (flying) start, in the smooth slot.
# usage (from /work/main): /work/coord/bin/slot smooth smooth-feet LOG -- bash results/smooth_feet/233786e/flight_job.sh CLONE CASE:CUTOFF[:NAME=VALUE] ...
# CLONE: a git clone of the main tree (job 1: 4e60694; its smoother code is 8eca87a's: `git diff --stat 8eca87a 4e60694 -- problems dynamics ocp`
# lists the CLI, evaluation, accel_where, metrics' start-row fill option and docstrings of gap_fill / lengths);
# one thread; the default column is the clone's own corpus run (CLONE/results/smooth/*-60hz/clips/CASE.json, the one
# run kept: 8eca87a-60hz in the 4e60694 clone of jobs 1-4; job 4 read the main tree's copy, removed by e74ecd6 mid-job:
# n/a there); results pickled to
# /tmp/smooth-feet/CASE_flightCUTOFF[_NAME=VALUE].pkl.
set -eu
clone=$1; shift
main=/work/main
cd "$clone"
clips=$(ls -d results/smooth/*-60hz/clips | head -1)
git log --oneline -1
for spec in "$@"; do
  IFS=: read -r case cutoff weight <<< "$spec"
  extra=(); tag="flight$cutoff"
  if [ -n "${weight:-}" ]; then extra=(--weight "$weight"); tag="${tag}_$weight"; fi
  echo "== $spec $(date -u +%H:%M:%S)"
  OPENBLAS_NUM_THREADS=1 PYTHONPATH=. /usr/bin/time -f "whole command: %e s wall, %U s user" "$main/.venv/bin/python" \
    "$main/results/smooth_feet/233786e/flight_case.py" "$case" --cutoff "$cutoff" "${extra[@]}" \
    --default "$clips/$case.json" --pickle "/tmp/smooth-feet/${case}_${tag}.pkl"
done
echo "== end $(date -u +%H:%M:%S)"
