#!/bin/bash
# session 16 job 3 (slot table, the session's last minutes): one more untried two-step source (--new 1 --max-distance 2,
# --order direction: speed, step, both, slope last) for 4 middle/fast downhill rows, --safety-s 400 (hard limit 660 s)
cd "${1:-/tmp/gaits-table/clone16}"
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job3 start $(date -u +%T) code $(git log -1 --format=%h)"
/usr/bin/time -f "job3: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --points "5,0.9,-4.3;6,0.9,-4.3;6,1,-4.3;5,1,-2.15" --new 1 --max-distance 2 --order direction --safety-s 400 --refine-below inf --refinements 3 --workers 2
echo "job3 rc=$? $(date -u +%T)"
python -m problems.gaits.table_ladder results/gaits/kneed --summary
