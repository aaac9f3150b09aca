#!/bin/bash
# session 14 job 2 (code at the clone's HEAD, table = job1's): (A) the near misses again with the near-miss
# refinement; (B) every failed row with an untried solved source 1 grid step away
set -u
cd /tmp/gaits-table/clone14b
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job2 start $(date -u +%T) code $(git log -1 --format=%h)"
/usr/bin/time -f "job2A: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --points "6,0.8,4.3;6.5,0.8,4.3" --again --attempts 1 --max-distance 1 --workers 2
echo "job2A rc=$? $(date -u +%T)"
P=$(PYTHONPATH=. python /tmp/gaits-table/points.py results/gaits/kneed)
echo "job2B points: $P"
/usr/bin/time -f "job2B: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --points "$P" --max-distance 1 --attempts 4 --workers 2
echo "job2B rc=$? end $(date -u +%T)"
