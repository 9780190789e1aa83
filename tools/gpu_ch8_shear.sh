#!/usr/bin/env bash
# Device step (issue 14): the shear timing at N = 8000 (goal: 10 oscillations under 60 s on an
# H100) and Tables 8.2 / 8.3 + Figs. 8.4 / 8.6 at the thesis size on the GPU, several shear runs
# side by side (P processes). Structures: CH8 (default /tmp/ch8, e.g. from tools/gpu_ch8.sh, or the
# carried N = 8000 files of gpu_results/ch8/ch8); results under $OUT, tarred as they finish.
#   STEP=timing  bash tools/gpu_ch8_shear.sh     one run, the benchmark JSON (~1 min)
#   STEP=table   bash tools/gpu_ch8_shear.sh     the whole table (whatever fits in DEADLINE s)
set -u
OUT=${OUT:-out}; mkdir -p "$OUT"
CH8=${CH8:-/tmp/ch8}
export PYTHONUNBUFFERED=1 WARP_CACHE_PATH=${WARP_CACHE_PATH:-/tmp/wc} MPLBACKEND=Agg
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$OUT/gpu.txt"
first=$(ls "$CH8"/bd_14_s0.h5 "$CH8"/*.h5 2>/dev/null | head -1)
case ${STEP:-timing} in
  timing)
    # the timing: 10 oscillations x 40 000 steps, 5 spheres, 64 samples per oscillation
    timeout ${T_SHEAR:-300} python3 benchmarks/shear_step.py --device cuda --input "$first" --cycles 10 \
      --steps-per-cycle 40000 2>&1 | grep -v '^Warp\|^Module' | tee "$OUT/shear8000.json"
    ;;
  table)
    timeout ${DEADLINE:-560} python3 studies/ch8_table.py --out "$OUT/ch8_shear" --structures "$CH8" \
      --n 8000 --device cuda --jobs ${P:-4} --cycles 10 --steps-per-cycle 40000 2>&1 \
      | grep -v '^Warp\|^Module' | tail -40 | tee "$OUT/ch8_table.log"
    # rerun after a timeout: every finished shear run is kept (DIR/shear/*.h5) and skipped
    tar -cf "$OUT/ch8_shear.tar" -C "$OUT" ch8_shear && ls -la "$OUT"
    ;;
esac
