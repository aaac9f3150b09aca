#!/bin/bash
# session 16 job 2 (slot table): one more two-step ladder (--new 1, --max-distance 2) for 4.5/1.0/-2.15 (job 1's
# ladder of it was lost when 5/1.0/-2.15 hit its hard limit and the workers were ended; fixed in 4b4e80c) and for
# 5/1.0/-2.15 (its next untried source), --safety-s 600 (hard limit 960 s: the session's end), in the clone after job 1
cd "${1:-/tmp/gaits-table/clone16}"
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job2 start $(date -u +%T) code $(git log -1 --format=%h)"
/usr/bin/time -f "job2: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --points "4.5,1,-2.15;5,1,-2.15" --new 1 --max-distance 2 --safety-s 600 --refine-below inf --refinements 3 --workers 2
echo "job2 rc=$? $(date -u +%T)"
