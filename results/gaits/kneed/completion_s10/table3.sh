#!/bin/bash
# session 10, slot table, job 3: the touch retry stage again with 3896b23 (only the sequence that
# converged, the whole budget) on the rows still eligible, then the report of the table.
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
. /work/main/.venv/bin/activate
L=/tmp/gaits-table/jobs
at() { date -u -d "2026-12-16 $1" +%s; }
( while true; do echo "$(date -u +%T) $(cut -d' ' -f1-3 /proc/loadavg)"; sleep 30; done ) > $L/load3.log 2>&1 &
mon=$!
staged() {  # name, SIGINT time, 2nd SIGINT time, TERM time, dir, command...
  local name=$1 ti=$(at $2) ti2=$(at $3) tt=$(at $4) dir=$5; shift 5
  echo "== $(date -u +%T) stage $name: $*"
  ( cd $dir && exec /usr/bin/time -f "TIME $name wall %e s user %U s sys %S s" "$@" ) 2>>$L/table3.err &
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
rm -rf /tmp/gaits-table/head3 && git clone -q /work/main /tmp/gaits-table/head3 && git -C /tmp/gaits-table/head3 log --oneline -1
cp -a /tmp/gaits-table/kw /tmp/gaits-table/kw_before_touch2
staged T 03:23:00 03:25:00 03:25:40 /tmp/gaits-table/head3 python -m problems.gaits.table_touch /tmp/gaits-table/kw --workers 2
rm -rf /tmp/gaits-table/R && mkdir -p /tmp/gaits-table/R && cp -a /tmp/gaits-table/kw /tmp/gaits-table/R/kneed
staged R 03:33:30 03:34:00 03:34:20 /tmp/gaits-table/head3 python -m problems.gait_table --model kneed --report-only --out /tmp/gaits-table/R/kneed
kill $mon
echo "== $(date -u +%T) done"
