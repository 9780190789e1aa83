#!/usr/bin/env bash
# Device step for issue 13 (reliability), ~2 min on one GPU: the reliability suite and the CUDA
# tests on a CUDA machine, the messages a CUDA run prints (no Warp start-up lines; a CUDA device
# that does not exist is one line), and a VEM checkpoint / resume on CUDA (bit-identical to the
# uninterrupted run). Results under $OUT.
set -u
OUT=${OUT:-out}; mkdir -p "$OUT"
export PYTHONUNBUFFERED=1 WARP_CACHE_PATH=/tmp/wc MPLBACKEND=Agg PYTHONPATH=$PWD${PYTHONPATH:+:$PYTHONPATH}
OUT=$(realpath "$OUT")
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
timeout ${T_TESTS:-240} python3 -m pytest -q -p no:cacheprovider -m "cuda or not slow" tests/reliability \
  tests/engine/test_neighbors.py tests/protocols/test_cuda.py 2>&1 | tail -8 | tee "$OUT/tests.log"
W=$(mktemp -d); cd "$W"
python3 -m warpgel info > info.out 2> info.err; echo "info rc $? stderr lines $(wc -l < info.err)" | tee "$OUT/messages.log"
python3 -m warpgel generate vem --ns 60 -o v.h5 --device cuda:99 --no-progress 2> e.err
echo "cuda:99 rc $? stderr: $(cat e.err)" | tee -a "$OUT/messages.log"
ARGS="--ns 300 --n 0.5 --r-v0 2.5e-9 --q-max 0.35 --device cuda --seed 3 --no-progress"
python3 -m warpgel generate vem $ARGS -o ref.h5 > ref.log 2>&1
python3 -m warpgel generate vem $ARGS --checkpoint ck.h5 --checkpoint-every 5 --wall-limit 0 -o part.h5 > p.log 2>&1
echo "paused rc $? ($(tail -1 p.log))" | tee -a "$OUT/messages.log"
python3 -m warpgel generate vem --resume ck.h5 --device cuda --no-progress -o res.h5 > r.log 2>&1
python3 - <<'PY' 2>&1 | tee -a "$OUT/messages.log"
import numpy as np, os, stat
from warpgel.io import hdf5
a, b = hdf5.read_structure("ref.h5"), hdf5.read_structure("res.h5")
print("resume bit-identical on CUDA:", np.array_equal(a.positions, b.positions), "mode", oct(stat.S_IMODE(os.stat("res.h5").st_mode)))
print("temporaries left:", [f for f in os.listdir(".") if f.endswith(".tmp")])
PY
