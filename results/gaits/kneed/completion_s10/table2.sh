#!/bin/bash
# session 10, slot table, job 2 (02:57-03:42), on /tmp/gaits-table/kw (the completed copy):
# (a) frozen clone: the crashed row dropped (its evidence is in jobs/table.err and the
#     commit message) and recomputed by --complete with the judge's zero-period guards;
# (c) HEAD clone (/tmp/gaits-table/head, taken at the job's start): the touch retry stage
#     python -m problems.gaits.table_touch, 2 workers;
# (b) my test files' durations before (61b0182) and after (HEAD clone), side by side.
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
. /work/main/.venv/bin/activate
L=/tmp/gaits-table/jobs
at() { date -u -d "2026-12-16 $1" +%s; }
( while true; do echo "$(date -u +%T) $(cut -d' ' -f1-3 /proc/loadavg)"; sleep 30; done ) > $L/load2.log 2>&1 &
mon=$!
staged() {  # name, SIGINT time, 2nd SIGINT time, TERM time, dir, command...
  local name=$1 ti=$(at $2) ti2=$(at $3) tt=$(at $4) dir=$5; shift 5
  echo "== $(date -u +%T) stage $name: $*"
  ( cd $dir && exec /usr/bin/time -f "TIME $name wall %e s user %U s sys %S s" "$@" ) 2>>$L/table2.err &
  local py=$! stage=0 pid
  while kill -0 $py 2>/dev/null; do
    now=$(date -u +%s); pid=$(pgrep -P $py | head -1)
    if [ $stage -eq 0 ] && [ $now -ge $ti ]; then echo "== $(date -u +%T) SIGINT"; kill -INT $pid; stage=1; fi
    if [ $stage -le 1 ] && [ $now -ge $ti2 ]; then echo "== $(date -u +%T) 2nd SIGINT"; kill -INT $pid; stage=2; fi
    if [ $stage -le 2 ] && [ $now -ge $tt ]; then echo "== $(date -u +%T) SIGTERM"; kill -TERM $pid; stage=3; fi
    sleep 2
  done
  wait $py; echo "== $(date -u +%T) stage $name exit $? load $(cut -d' ' -f1-3 /proc/loadavg)"
}
rm -rf /tmp/gaits-table/head /tmp/gaits-table/before
git clone -q /work/main /tmp/gaits-table/head && git -C /tmp/gaits-table/head log --oneline -1
git clone -q /work/main /tmp/gaits-table/before && git -C /tmp/gaits-table/before checkout -q 61b0182
cp -a /tmp/gaits-table/kw /tmp/gaits-table/kw_after_completion
python $L/drop_crash.py /tmp/gaits-table/kw
staged A 03:02:00 03:03:00 03:03:40 /tmp/gaits-table/code python -m problems.gait_table --model kneed --workers 2 \
    --no-progress --no-report --out /tmp/gaits-table/kw --complete
cp -a /tmp/gaits-table/kw /tmp/gaits-table/kw_before_touch
staged T 03:21:00 03:23:00 03:23:40 /tmp/gaits-table/head python -m problems.gaits.table_touch /tmp/gaits-table/kw --workers 2
cp -a /tmp/gaits-table/kw /tmp/gaits-table/kw_after_touch
rm -rf /tmp/gaits-table/R && mkdir -p /tmp/gaits-table/R && cp -a /tmp/gaits-table/kw /tmp/gaits-table/R/kneed
staged R 03:28:30 03:29:00 03:29:20 /tmp/gaits-table/head python -m problems.gait_table --model kneed --report-only --out /tmp/gaits-table/R/kneed
BEFORE="test_gaits_table_complete.py test_gaits_table_journal.py test_gaits_table_report.py test_gaits_table_start.py test_gaits_table_time.py test_gaits_table_verdicts.py test_gaits_table_version.py test_committed_gait_files.py test_committed_kw_table.py test_committed_table_tex.py test_cli_gait_table.py test_table_schedule.py test_gaits_touch.py test_gaits_cheap_failures.py"
AFTER="$BEFORE test_gaits_table_touch.py test_gaits_judge_contact.py"
echo "== $(date -u +%T) stage D: durations before/after side by side"
( cd /tmp/gaits-table/before/tests/gaits && cd ../.. && timeout 660 python -m pytest -q -p no:cacheprovider --durations=0 $(for f in $BEFORE; do echo tests/gaits/$f; done) > $L/durations_before.txt 2>&1 ) &
b=$!
( cd /tmp/gaits-table/head && timeout 660 python -m pytest -q -p no:cacheprovider --durations=0 $(for f in $AFTER; do echo tests/gaits/$f; done) > $L/durations_after.txt 2>&1 ) &
a=$!
wait $b; echo "before exit $?"; wait $a; echo "after exit $?"
kill $mon
echo "== $(date -u +%T) done"
