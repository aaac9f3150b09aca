#!/bin/bash
# $1 commit, $2 hard end HH:MM:SS
end=$(date -d $2 +%s); left=$(( end - $(date +%s) )); [ $left -gt 240 ] && left=240; [ $left -lt 100 ] && exit 0
rm -rf /tmp/tv9/vwin && git clone -q /work/main /tmp/tv9/vwin && cd /tmp/tv9/vwin && git checkout -q $1 || exit 1
. /work/main/.venv/bin/activate
export OMP_NUM_THREADS=1 PYTHONPATH=/tmp/tv9/vwin
timeout -k 10 -s TERM $left bash -c "python /tmp/tv9/vt.py /tmp/tv9/vt_sole2 sole_sd_px=2 --video /work/shared/data/video/vtest.avi > /tmp/tv9/vt_sole2.log 2>&1; python -m problems.track.real_video --out /tmp/tv9/vt_base --frames 60 --particles 150 --video /work/shared/data/video/vtest.avi > /tmp/tv9/vt_base.log 2>&1"
