#!/usr/bin/env bash
# Session 15: the sweep's 5000-particle point at the session-14 defaults, from a clone of CODE (argument,
# default HEAD of /work/main), resumed from ba52bbb's stages (OUT seeded with its cases and paths).
# First the 250 point is re-run at CODE into a scratch copy and compared with ba52bbb's to the digit
# (the keypoint path unchanged since ba52bbb), then 5000. One track-slot job: bash sweep5000.sh [CODE]
set -euo pipefail
S=/tmp/track-kp/s15
C=$S/clone
O=$S/out
CODE=${1:-$(git -C /work/main rev-parse HEAD)}
if [ ! -d $C ]; then git clone -q /work/main $C; fi
cd $C && git checkout -q "$CODE"
export PYTHONPATH=$C OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
PY=/work/main/.venv/bin/python
R=$C/results/track/ba52bbb
echo "code $(git rev-parse HEAD)"; date -u +%T; uptime
if [ ! -d $O ]; then mkdir -p $O && cp -r $R/cases $R/paths $O/; fi
# identity check: the 250 point again at CODE (scratch copy without it)
rm -rf $S/check && mkdir -p $S/check && cp -r $R/cases $S/check/ && rm $S/check/cases/sweep_250.json
$PY -m problems.track.evaluation --out $S/check --particles 300 --sweep 250 --no-video --keep-paths
$PY - "$R" "$S/check" <<'PY'
import json, sys
import numpy as np
a, b = (json.load(open(f"{d}/cases/sweep_250.json")) for d in sys.argv[1:3])
keys = ("abs_per_frame", "rel_per_frame", "filter_rel_per_frame")
diff = {k: float(np.max(np.abs(np.asarray(a[k], float) - np.asarray(b[k], float)))) for k in keys}
print("250 at CODE vs ba52bbb, max |diff| per key:", diff, "abs/rel mm", a["abs_mm"], b["abs_mm"], a["rel_mm"], b["rel_mm"])
pa, pb = (np.load(f"{d}/paths/walk_keypoints_anthropomorphic_250_s0.npz") for d in sys.argv[1:3])
print("paths max |diff|:", {k: float(np.max(np.abs(pa[k] - pb[k]))) for k in pa.files if pa[k].dtype.kind == "f"})
PY
date -u +%T; uptime
$PY -m problems.track.evaluation --out $O --particles 300 --sweep 5000 --no-video --keep-paths
date -u +%T; uptime
