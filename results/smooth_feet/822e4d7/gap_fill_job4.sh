#!/usr/bin/env bash
# smooth-feet session 15, job 4 (smooth slot): gap_fill_job.sh on the last two relative cases, then the
# start planes of deepmimic_jump-global with and without the fill (start_tilt_gapfill.py, two fits, no solve).
# usage (from /work/main): /work/coord/bin/slot smooth smooth-feet LOG -- bash results/smooth_feet/822e4d7/gap_fill_job4.sh CLONE
set -eu
clone=$1
main=/work/main
bash "$main/results/smooth_feet/822e4d7/gap_fill_job.sh" "$clone" deepmimic_jump-relative opensim_gait2354_walk-relative
cd "$clone"
OPENBLAS_NUM_THREADS=1 PYTHONPATH=. "$main/.venv/bin/python" "$main/results/smooth_feet/822e4d7/start_tilt_gapfill.py" \
  "$main/results/smooth/822e4d7-60hz" deepmimic_jump-global /tmp/smooth-feet/deepmimic_jump-global_gapfill.pkl
echo "== end $(date -u +%H:%M:%S)"
