#!/usr/bin/env bash
# smooth-feet session 14: one whole corpus case with one measured Weights option, in the smooth slot.
# usage (from /work/main): /work/coord/bin/slot smooth smooth-feet LOG -- bash results/smooth_feet/e826a78/lever_job.sh CASE NAME=VALUE TAG
# Runs results/smooth_feet/53f68c3/lever_case.py in a git clone of e826a78 (/tmp/smooth-feet/clone), one thread,
# beside the committed default row (results/smooth/53f68c3-60hz/clips/CASE.json as committed at 0638bf7; pelvis-relative
# energy unchanged at e826a78, whose corpus run copies these rows),
# and pickles the result to /tmp/smooth-feet/CASE_TAG.pkl for timeline.py (no solve).
set -eu
case=$1; weight=$2; tag=$3
main=/work/main
cd /tmp/smooth-feet/clone
git log --oneline -1
git -C "$main" show 0638bf7:results/smooth/53f68c3-60hz/clips/$case.json > "/tmp/smooth-feet/default_$case.json"
OPENBLAS_NUM_THREADS=1 PYTHONPATH=. /usr/bin/time -v "$main/.venv/bin/python" "$main/results/smooth_feet/53f68c3/lever_case.py" "$case" \
  --default "/tmp/smooth-feet/default_$case.json" --weight "$weight" --pickle "/tmp/smooth-feet/${case}_${tag}.pkl"
