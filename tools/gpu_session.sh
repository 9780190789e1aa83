#!/usr/bin/env bash
# One device session in two calls after the Warp upload (carry .devwarp/b, then .devbase + .devdata):
#   bash tools/gpu_session.sh install tests        CUDA test suite (issues 12, 13, 14, 16)
#   bash tools/gpu_session.sh shear compare frame table  N = 8000 shear timing (issue 14), old vs new
#                                                  engine (issues 12, 16), the ch8 table on the
#                                                  carried N = 8000 structures (.devdata/ch8)
#   fma drift big ch8gen ch8table: fuse_fp cost (.devfma = this tree with FMA contraction on),
#   CPU-GPU drift, the 2e7 row, ch8 structures (JOBS=...) into /root/ch8, the ch8 table on them
#   locality: a 1e6-particle BD run with and without the in-run re-sort (issue 16, ~200 s)
#   rebuild: dem_step at 8 000 and 1e6 with each rebuild kernel timed; vem, bd15: the thesis-scale
#   protocol times of issue 16 (VEM N_S = 8000, N_V = 4000 --quick; BD 15 mV thesis recipe);
#   rebuild-prev: the same with the tree in .devprev (before a change); pprof: kernels per protocol
#   step (benchmarks/protocol_profile.py), pprof-prev the same with .devprev, pprof-256 / rebuild-256
#   the same with Warp's default 256 threads per block (WARPGEL_BLOCK_DIM); bdprof, vemprof: the
#   bd15 and vem runs under cProfile (host time by function); ncu: Nsight Compute sections of the step's
#   kernels at NSIZE (default 1e6); etests: the engine's CUDA tests of the rebuild
#   rebuild-rNN / pprof-rNN (NN = 64, 72, 80, ...): the same with WARPGEL_MAX_REGISTERS=NN, the register
#   cap of the heavy step kernels (kernels/regcap.py); compare with rebuild / pprof in the same call
#   pprof-nofuse: pprof with WARPGEL_FUSE_TERMS=0 (the DLVO gather apart from the Brownian step);
#   pprof-gel: the BD step once coagulated to BD_Z = 4.5 bonds per particle (the run's later part);
#   tests-loops: the CUDA suite with WARPGEL_DEVICE_LOOPS=1 (every run and relaxation as device loops);
#   vem-loops: the vem run with WARPGEL_DEVICE_LOOPS=1 (relaxations as device loops, engine/loops.py), after vem
# Every step writes its result under $OUT as it finishes.
set -u
OUT=${OUT:-out}; mkdir -p "$OUT"
export PYTHONPATH=/tmp/site WARP_CACHE_PATH=/tmp/wc MPLBACKEND=Agg PYTHONUNBUFFERED=1
quiet() { grep -v '^Warp\|^Module'; }
# dem_as TAG STEPS [VAR=VALUE ...]: dem_step at RSIZES into rebuild$TAG.{json,log}, with the variables set
dem_as() { local tag=$1 steps=$2; shift 2
  env "$@" timeout ${T_REBUILD:-150} python3 benchmarks/dem_step.py --device cuda --sizes ${RSIZES:-8000 1000000} \
    --steps "$steps" --json "$OUT/rebuild$tag.json" 2>&1 | quiet >> "$OUT/rebuild$tag.log"; }
# pprof_as TAG [VAR=VALUE ...]: protocol_profile.py into pprof$TAG.{json,log}
pprof_as() { local tag=$1; shift
  env "$@" timeout ${T_PPROF:-150} python3 benchmarks/protocol_profile.py --device cuda --json "$OUT/pprof$tag.json" \
    2>&1 | quiet > "$OUT/pprof$tag.log"; }
# top40 PROF TXT: the 40 functions of a cProfile file with the most own time
top40() { python3 -c "import pstats,sys; pstats.Stats(sys.argv[1]).sort_stats('tottime').print_stats(40)" "$1" > "$2" 2>&1; }
for step in "$@"; do
  t0=$(date +%s)
  case $step in
    install) cp .devwarp/b/part1 /root/warp-stash/ && mkdir -p /tmp/site \
               && cat /root/warp-stash/part0 /root/warp-stash/part1 | tar -xJ -C /tmp/site \
               && python3 -m pip install -q --no-deps --no-build-isolation -e . > "$OUT/pip.log" 2>&1
             nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/gpu.txt" ;;
    tests)   timeout ${T_TESTS:-270} python3 -m pytest -q -m cuda -p no:cacheprovider -rs tests 2>&1 | tail -30 > "$OUT/cuda_tests.log" ;;
    tests-loops) WARPGEL_DEVICE_LOOPS=1 timeout ${T_TESTS:-270} python3 -m pytest -q -m cuda -p no:cacheprovider -rs tests \
               2>&1 | tail -30 > "$OUT/cuda_tests_loops.log" ;;
    shear)   timeout ${T_SHEAR:-120} python3 benchmarks/shear_step.py --device cuda --input .devdata/ch8/bd_14_s0.h5 \
               --cycles 10 --steps-per-cycle 40000 2>&1 | quiet > "$OUT/shear8000.log" ;;
    compare) timeout ${T_COMPARE:-200} python3 benchmarks/engine_compare.py --device cuda --baseline old=.devbase fma=.devfma \
               --sizes ${SIZES:-8000 1000000} --repeat 1 --json "$OUT/compare.json" 2>&1 | quiet > "$OUT/compare.log" ;;
    frame)   timeout ${T_FRAME:-90} python3 benchmarks/rerun_frame.py --device cuda --fetch-only --sizes 1000000 2>&1 | quiet > "$OUT/frame_fetch.log" ;;
    table)   timeout ${T_TABLE:-240} python3 studies/ch8_table.py --out "$OUT/ch8_shear" --structures .devdata/ch8 \
               --n 8000 --device cuda --jobs ${P:-6} --cycles 10 --steps-per-cycle 40000 2>&1 | quiet | tail -40 > "$OUT/ch8_table.log" ;;
    fused)   timeout ${T_FUSED:-150} sh -c 'for f in "" --no-fuse; do python3 benchmarks/dem_step.py --device cuda \
               --sizes ${FSIZES:-1000000} $f; done' 2>&1 | quiet > "$OUT/fused.log" ;;
    fma)     timeout ${T_FMA:-200} python3 benchmarks/engine_compare.py --device cuda --baseline .devfma \
               --sizes ${SIZES:-8000 1000000} --repeat 1 --no-profile --json "$OUT/compare_fma.json" 2>&1 | quiet > "$OUT/compare_fma.log" ;;
    drift)   timeout ${T_DRIFT:-150} python3 benchmarks/cpu_gpu_drift.py --n 2000 --steps ${DRIFT_STEPS:-20000} \
               --json "$OUT/drift.json" 2>&1 | quiet > "$OUT/drift.log" ;;
    locality) timeout ${T_LOC:-280} python3 benchmarks/locality.py --device cuda --n 1000000 --steps ${LOC_STEPS:-20000} \
               --windows 10 --json "$OUT/locality.json" 2>&1 | quiet > "$OUT/locality.log" ;;
    big)     timeout ${T_BIG:-280} python3 benchmarks/engine_compare.py --device cuda --sizes 20000000 --steps 200 \
               --no-profile --timeout 270 --json "$OUT/compare_2e7.json" 2>&1 | quiet > "$OUT/compare_2e7.log" ;;
    rebuild) dem_as "" ${RSTEPS:-1000} ;;
    rebuild-prev) (cd benchmarks && PYTHONPATH=$PWD/../.devprev:/tmp/site python3 -c "import warpgel; print(warpgel.__file__)") > "$OUT/rebuild_prev.log"
             dem_as _prev 300 PYTHONPATH=$PWD/.devprev:/tmp/site ;;
    pprof)   pprof_as "" ;;
    pprof-256) pprof_as _256 WARPGEL_BLOCK_DIM=256 ;;
    rebuild-256) dem_as _256 ${RSTEPS:-1000} WARPGEL_BLOCK_DIM=256 ;;
    pprof-prev) pprof_as _prev PYTHONPATH=$PWD/.devprev:/tmp/site ;;
    rebuild-r*) dem_as _r${step#rebuild-r} ${RSTEPS:-1000} WARPGEL_MAX_REGISTERS=${step#rebuild-r} ;;  # e.g. rebuild-r64
    pprof-nofuse) pprof_as _nofuse WARPGEL_FUSE_TERMS=0 ;;  # the DLVO gather and the Brownian step apart
    pprof-gel) timeout ${T_PPROF:-200} python3 benchmarks/protocol_profile.py --device cuda --protocol bd \
               --bd-z ${BD_Z:-4.5} --json "$OUT/pprof_gel.json" 2>&1 | quiet > "$OUT/pprof_gel.log" ;;
    pprof-r*) pprof_as _r${step#pprof-r} WARPGEL_MAX_REGISTERS=${step#pprof-r} ;;
    bdprof)  timeout ${T_BD:-230} python3 -m cProfile -o "$OUT/bd15.prof" studies/bd_thesis.py --device cuda --preset thesis \
               --psi0 15 --time-cap 0.5 --wall-cap 200 --no-progress 2>&1 | quiet | tail -4 > "$OUT/bdprof.log"
             top40 "$OUT/bd15.prof" "$OUT/bdprof_top.txt" ;;
    vemprof) timeout ${T_VEM:-120} python3 -m cProfile -o "$OUT/vem05.prof" studies/vem_thesis.py --device cuda --quick --n 0.5 \
               2>&1 | quiet | tail -4 > "$OUT/vemprof.log"
             top40 "$OUT/vem05.prof" "$OUT/vemprof_top.txt" ;;
    ncu)     # hardware counters of the step's kernels (Nsight Compute; HOPPER.md: leave the clocks alone)
             # only the kernels of one bonded step (dem_step --profiler-window), not the packing's generation
             timeout ${T_NCU:-240} ncu --clock-control none --profile-from-start off --section SpeedOfLight \
               --section MemoryWorkloadAnalysis --section Occupancy --section LaunchStats --section WarpStateStats \
               python3 benchmarks/dem_step.py --device cuda --profiler-window \
               --sizes ${NSIZE:-1000000} --steps 60 > "$OUT/ncu_${NSIZE:-1000000}${NCU_TAG:-}.txt" 2>&1 ;;
    etests)  timeout ${T_ETESTS:-120} python3 -m pytest -q -m cuda -p no:cacheprovider -rs tests/engine/test_scan.py \
               tests/engine/test_candidates.py tests/engine/test_cuda_determinism.py tests/engine/test_neighbors.py 2>&1 \
               | tail -15 > "$OUT/etests.log" ;;
    vem)     timeout ${T_VEM:-120} python3 studies/vem_thesis.py --device cuda --quick --n 0.5 \
               --json "$OUT/vem05.json" 2>&1 | quiet | tail -20 > "$OUT/vem05.log" ;;
    vem-loops) WARPGEL_DEVICE_LOOPS=1 timeout ${T_VEM:-120} python3 studies/vem_thesis.py --device cuda --quick --n 0.5 \
               --json "$OUT/vem05_loops.json" 2>&1 | quiet | tail -20 > "$OUT/vem05_loops.log"
             python3 -c "import json,sys; a,b=(json.load(open(f)) for f in sys.argv[1:]); k=('q_i','z_i','steps_total'); \
               print('vem vs vem-loops:', [(x, a['runs'][0].get(x), b['runs'][0].get(x)) for x in k])" \
               "$OUT/vem05.json" "$OUT/vem05_loops.json" >> "$OUT/vem05_loops.log" 2>&1 ;;
    bd15)    timeout ${T_BD:-230} python3 studies/bd_thesis.py --device cuda --preset thesis --psi0 15 --time-cap 0.5 \
               --wall-cap 200 --no-progress --json "$OUT/bd15.json" 2>&1 | quiet | tail -16 > "$OUT/bd15.log" ;;
    ch8gen)  mkdir -p /root/ch8 /root/ch8ck   # a carried .devdata/ch8{,ck} (an earlier session's tar) goes on
             for d in ch8 ch8ck; do [ -d .devdata/$d ] && cp -rn .devdata/$d/. /root/$d/; done
             printf "%s\n" ${JOBS:?} | timeout ${T_GEN:-300} xargs -P ${P:-11} -I{} sh -c \
               'python3 studies/ch8_structures.py --device cuda --out /root/ch8 --checkpoint-dir /root/ch8ck --wall-limit '"${WL:-240}"' {} >> "/root/ch8/$(echo {} | tr : _).log" 2>&1'
             grep -h "paused\|->" /root/ch8/*.log > "$OUT/ch8gen.log"
             tar -cf "$OUT/ch8.tar" --exclude='*.tmp' -C /root ch8 ch8ck ;;
    ch8table) timeout ${T_TABLE:-300} python3 studies/ch8_table.py --out /root/ch8_shear --structures ${CH8:-/root/ch8} \
               --n 8000 --device cuda --jobs ${P:-6} --cycles 10 --steps-per-cycle 40000 ${TABLE_ARGS:-} 2>&1 | quiet | tail -40 > "$OUT/ch8_table.log"
             tar -cf "$OUT/ch8_shear.tar" -C /root ch8_shear ;;
  esac
  echo "$step $(( $(date +%s) - t0 )) s" >> "$OUT/steps.log"
done
