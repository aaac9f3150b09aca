#!/bin/bash
# session 15 job 2 (slot table): every failed row with a solved usable source it was never laddered from, 1 grid
# step away (ladder_s15/untried.py results/gaits/kneed 1: the sources; the stage's chooser skips the sources in a
# row's evidence without --again), each such source once (--attempts 10), --refine-below inf --refinements 3;
# in the clone after job 1
cd /tmp/gaits-table/clone15
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job2 start $(date -u +%T) code $(git log -1 --format=%h)"
PYTHONPATH=. python results/gaits/kneed/ladder_s15/untried.py results/gaits/kneed 1
/usr/bin/time -f "job2: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --max-distance 1 --attempts 10 --refine-below inf --refinements 3 --workers 2
echo "job2 rc=$? $(date -u +%T)"
