#!/bin/bash
# session 16: counts, report rebuild, failures.md, the ladder-rule bench and the tests that read results/gaits, in the
# clone given as $1 (its table = the new one)
cd "${1:-/tmp/gaits-table/clone16}"
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
echo "final start $(date -u +%T) code $(git log -1 --format=%h)"
python -m problems.gaits.table_ladder results/gaits/kneed --summary
/usr/bin/time -f "report: %e s wall, %U+%S s CPU" python -m problems.gait_table --model kneed --report-only
echo "report rc=$? $(date -u +%T)"
/usr/bin/time -f "failures: %e s wall, %U+%S s CPU" python -m problems.gaits.table_failures results/gaits/kneed > /dev/null
echo "failures rc=$? $(date -u +%T)"
PYTHONHASHSEED=1 python -m problems.gaits.table_failures results/gaits/kneed --out /tmp/gaits-table/failures_seed1.md > /dev/null
PYTHONHASHSEED=2 python -m problems.gaits.table_failures results/gaits/kneed --out /tmp/gaits-table/failures_seed2.md > /dev/null
cmp /tmp/gaits-table/failures_seed1.md /tmp/gaits-table/failures_seed2.md && cmp /tmp/gaits-table/failures_seed1.md results/gaits/kneed/failures.md && echo "failures.md identical under PYTHONHASHSEED 1 and 2"
/usr/bin/time -f "rules bench: %e s wall, %U+%S s CPU" python -m bench.gaits_failures_rules > /dev/null
echo "rules rc=$? $(date -u +%T)"
/usr/bin/time -f "order bench: %e s wall, %U+%S s CPU" python -m bench.gaits_failures_order > /dev/null
echo "order rc=$? $(date -u +%T)"
/usr/bin/time -f "falls tests: %e s wall, %U+%S s CPU" python -m pytest -q -p no:cacheprovider tests/track/test_track_priors_falls.py 2>&1 | tail -4
/usr/bin/time -f "gaits tests: %e s wall, %U+%S s CPU" python -m pytest -q -p no:cacheprovider tests/gaits/test_committed_*.py tests/gaits/test_gaits_table_rules.py tests/gaits/test_gaits_table_starts.py tests/gaits/test_gaits_table_ladder.py tests/gaits/test_gaits_table_near.py tests/gaits/test_gaits_table_touch.py tests/gaits/test_gaits_table_verdicts.py tests/gaits/test_gaits_table_report.py tests/gaits/test_gaits_table_start.py tests/gaits/test_gaits_table_time.py tests/gaits/test_gaits_nearest_start.py tests/gaits/test_gaits_bound_check.py tests/gaits/test_gaits_energy.py tests/gaits/test_gaits_judge_contact.py tests/gaits/test_gaits_stability.py tests/gaits/test_gaits_dominated.py 2>&1 | tail -8
/usr/bin/time -f "main command test: %e s wall, %U+%S s CPU" python -m pytest -q -p no:cacheprovider tests/gaits/test_cli_gaits.py -k main_command 2>&1 | tail -6
echo "tests done $(date -u +%T)"
