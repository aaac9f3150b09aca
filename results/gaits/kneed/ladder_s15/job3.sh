#!/bin/bash
# session 15 job 3 (slot table): every failed row with a solved usable source it was never laddered from, at most
# 1.5 weighted grid steps away (a slope step counts 1.5: the slope neighbours; ladder_s15/untried.py ... 1.5),
# each such source once (--attempts 10), --refine-below inf --refinements 3; clone pulled to cf92e2c after job 2
# (table_near's near-miss loop, 137167d)
cd /tmp/gaits-table/clone15
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job3 start $(date -u +%T) code $(git log -1 --format=%h)"
PYTHONPATH=. python results/gaits/kneed/ladder_s15/untried.py results/gaits/kneed 1.5 | grep -v " \[\]$"
/usr/bin/time -f "job3: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --max-distance 1.5 --attempts 10 --refine-below inf --refinements 3 --workers 2
echo "job3 rc=$? $(date -u +%T)"
