#!/bin/bash
# slot 1 (23:25-00:25): COMPLETE the committed KW table df44c21 at its code version
# (clone /tmp/gt9/code = 5190d66 + df44c21's table files + the scheduler-only table_complete
# of 103938f), 2 workers, on a copy /tmp/gt9/kw of results/gaits/kneed.
# Stage A: --complete on slopes -4.3..2.15 (the 13 points without a solved neighbour),
# stage B: --complete on the full grid (the 48 +4.3 points), stage C: --evidence-retry.
# No stage starts after 00:20:00. SIGINT 00:20:00 (in-flight points end), 2nd SIGINT
# 00:23:30 (abandon), SIGTERM 00:24:20; the outer timeout ends everything by 00:25.
cd /tmp/gt9/code && . /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
T_INT=$(date -u -d '2026-12-16 00:20:00' +%s); T_INT2=$(date -u -d '2026-12-16 00:23:30' +%s)
T_TERM=$(date -u -d '2026-12-16 00:24:20' +%s)
L=/tmp/gt9/jobs
echo "code $(git rev-parse --short HEAD)+overlay start $(date -u +%T) load $(cut -d' ' -f1-3 /proc/loadavg)"
( while true; do echo "$(date -u +%T) $(cut -d' ' -f1-3 /proc/loadavg)"; sleep 30; done ) > $L/load.log 2>&1 &
mon=$!
run() {  # stage name, then extra args
  local name=$1; shift
  if [ $(date -u +%s) -ge $T_INT ]; then echo "== $(date -u +%T) stage $name not started (past 00:20)"; return; fi
  echo "== $(date -u +%T) stage $name: $*"
  /usr/bin/time -f "TIME $name wall %e s user %U s sys %S s" python -m problems.gait_table --model kneed --workers 2 \
      --no-progress --no-report --out /tmp/gt9/kw "$@" 2>>$L/table.err &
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
run A --complete --slopes=-4.3:2.15:4
run B --complete
run C --evidence-retry
kill $mon
echo "== $(date -u +%T) done"
