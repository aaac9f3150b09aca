#!/bin/bash
# session 10, slot table: finish the committed KW table (results/gaits/kneed, computed at
# 5190d66 + overlay, completed in session 9) at its code version: clone /tmp/gaits-table/code
# = 5190d66 + the session-9 overlay + the judge's zero-period guard (6bbfa2b's fix: a crash
# becomes a failed re-simulation, no other verdict changes) + crash_row evidence (72cdef2) +
# table_complete of 503f768 (crash rows re-run by --evidence-retry); 2 workers, on a copy
# /tmp/gaits-table/kw. Stage C: --evidence-retry (10 rows), stage B: --complete (22 points).
# No stage starts after 02:52. SIGINT 02:52:00 (in-flight points end), 2nd SIGINT 02:55:30
# (abandon), SIGTERM 02:56:20; the outer timeout ends everything by 02:57.
cd /tmp/gaits-table/code && . /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
T_INT=$(date -u -d '2026-12-16 02:52:00' +%s); T_INT2=$(date -u -d '2026-12-16 02:55:30' +%s)
T_TERM=$(date -u -d '2026-12-16 02:56:20' +%s)
L=/tmp/gaits-table/jobs
echo "code $(git rev-parse --short HEAD)+overlay start $(date -u +%T) load $(cut -d' ' -f1-3 /proc/loadavg)"
( while true; do echo "$(date -u +%T) $(cut -d' ' -f1-3 /proc/loadavg)"; sleep 30; done ) > $L/load.log 2>&1 &
mon=$!
run() {  # stage name, then extra args
  local name=$1; shift
  if [ $(date -u +%s) -ge $T_INT ]; then echo "== $(date -u +%T) stage $name not started (past 02:52)"; return; fi
  echo "== $(date -u +%T) stage $name: $*"
  /usr/bin/time -f "TIME $name wall %e s user %U s sys %S s" python -m problems.gait_table --model kneed --workers 2 \
      --no-progress --no-report --out /tmp/gaits-table/kw "$@" 2>>$L/table.err &
  local py=$! stage=0 pid
  while kill -0 $py 2>/dev/null; do
    now=$(date -u +%s)
    pid=$(pgrep -P $py -f problems.gait_table | head -1)
    if [ $stage -eq 0 ] && [ $now -ge $T_INT ]; then echo "== $(date -u +%T) SIGINT"; kill -INT $pid; stage=1; fi
    if [ $stage -le 1 ] && [ $now -ge $T_INT2 ]; then echo "== $(date -u +%T) 2nd SIGINT"; kill -INT $pid; stage=2; fi
    if [ $stage -le 2 ] && [ $now -ge $T_TERM ]; then echo "== $(date -u +%T) SIGTERM"; kill -TERM $pid; stage=3; fi
    sleep 2
  done
  wait $py; echo "== $(date -u +%T) stage $name exit $? load $(cut -d' ' -f1-3 /proc/loadavg)"
}
run C --evidence-retry
run B --complete
kill $mon
echo "== $(date -u +%T) done"
