#!/bin/bash
# session 15 job 1 (slot table): the near misses and the rows whose optimum refines with a deeper mesh level
# (--refinements 3: 54 -> 81 -> 122 -> 183 intervals), from any solved source 1 grid step away; clone of 308e58b
cd /tmp/gaits-table/clone15
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job1 start $(date -u +%T) code $(git log -1 --format=%h)"
/usr/bin/time -f "job1: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --points "7,1,4.3;7,0.5,4.3;4,0.9,-2.15;6.5,1,4.3;3,0.9,4.3" --again --attempts 1 --max-distance 1 --refine-below inf --refinements 3 --workers 2
echo "job1 rc=$? $(date -u +%T)"
