#!/bin/bash
# session 16 job 1 (slot table): 5/1.0/-2.15 from 5/1.0/0 (the one untried one-step source), then one ladder (--new 1)
# for every other unsolved row from its nearest solved source it was never laddered from, at most 2.5 weighted grid
# steps away (two-step sources: a speed/step diagonal or two steps along one axis = 2, a slope step and a speed or
# step one = 2.5; ladder_s16/untried.py results/gaits/kneed 2.5 lists them), --refine-below inf --refinements 3;
# not the 8 rows gaits-nlp's relaxed-damper chains reached (results/bench/gaits_chain.md: they need an active damper
# or do not walk even relaxed): those go last (job 2). Clone of 875195f.
cd "${1:-/tmp/gaits-table/clone16}"
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "job1 start $(date -u +%T) code $(git log -1 --format=%h)"
PYTHONPATH=. python results/gaits/kneed/ladder_s16/untried.py results/gaits/kneed 2.5 | grep -v " \[\]$"
POINTS="5,1,-2.15;3,1,0;3,1,-2.15;4,1,-2.15;4.5,1,-2.15;3.5,0.9,-4.3;3.5,1,-4.3;4.5,0.9,-4.3;4.5,1,-4.3;5,0.8,-4.3;5,0.9,-4.3;5,1,-4.3;5.5,0.9,-4.3;5.5,1,-4.3;6,0.9,-4.3;6,1,-4.3"
/usr/bin/time -f "job1: %e s wall, %U+%S s CPU" python -m problems.gaits.table_ladder results/gaits/kneed --points "$POINTS" --new 1 --max-distance 2.5 --refine-below inf --refinements 3 --workers 2
echo "job1 rc=$? $(date -u +%T)"
