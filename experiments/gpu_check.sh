#!/usr/bin/env bash
# The GPU check in one go, on a machine with a CUDA GPU: the CUDA tests (tests/test_cuda.py) and the GPU
# benchmark (experiments/bench.py --device cuda), every log and table written to one folder ($WORK) and, after each
# step, copied to $OUT as three files: summary.md (at the end), gpu_check.log and gpu_check.tar.gz (all of $WORK).
#
#   bash experiments/gpu_check.sh                          # writes ./gpu_out, or the folder $OUT
#   DEVICE=cpu bash experiments/gpu_check.sh               # the same steps on the CPU, tiny sizes: a check of
#                                                          # the script itself (the CUDA tests are skipped)
#
# It runs from the checkout, without installing the project (PYTHONPATH): the machine's Python needs torch (with
# triton on a GPU), numpy, pytest; the wheels in .whl/ (experiments/gpu_wheels.sh: Hydra, OmegaConf,
# pytorch_mppi) are installed into /tmp/site first when present. The whole script keeps to a time budget (BUDGET
# seconds, default 470: about 8 minutes on one H100 with cold compiler caches); the benchmark's rows are ordered
# by how much they matter (the acrobot at the target sizes first), and a row that would start after the budget is
# listed as skipped. Exit status: 0 when the tests passed and every step ran.
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-./gpu_out}
DEVICE=${DEVICE:-cuda}
PY=${PY:-python3}
BUDGET=${BUDGET:-470}
WORK=${WORK:-/tmp/gpu_check_work}  # every file as it is made; $OUT holds at most three (see pack)
rm -rf "$WORK"
mkdir -p "$OUT" "$WORK"
export PYTHONUNBUFFERED=1 MPLBACKEND=Agg
export TORCH_MPPI_CACHE_DIR=${TORCH_MPPI_CACHE_DIR:-/tmp/torch_mppi_gpu_check_cache}
export TORCHINDUCTOR_CACHE_DIR=${TORCHINDUCTOR_CACHE_DIR:-/tmp/torchinductor_gpu_check}
START=$SECONDS
STATUS=0
log() { echo "[gpu_check +$((SECONDS - START))s] $*" | tee -a "$WORK/gpu_check.log"; }
pack() {  # $OUT: the log, the summary once written, and every file of $WORK in one archive (a copy that comes back
  # from a machine returning few files holds everything; renewed after each step, so a cut-short run keeps its part)
  cp "$WORK/gpu_check.log" "$OUT/" 2>/dev/null
  [ -f "$WORK/summary.md" ] && cp "$WORK/summary.md" "$OUT/"
  tar -czf "$OUT/gpu_check.tar.gz" -C "$WORK" . 2>/dev/null
}
left() { echo $((BUDGET - (SECONDS - START))); }
step() {  # step NAME SECONDS COMMAND...: the command under a time limit, its output in $WORK/NAME.log
  local name=$1 limit=$2
  shift 2
  if [ "$limit" -lt 15 ]; then
    log "$name: skipped (${limit}s of the budget left)"
    STATUS=1
    return
  fi
  log "$name: start (limit ${limit}s): $*"
  timeout --kill-after=10 "$limit" "$@" > "$WORK/$name.log" 2>&1
  local rc=$?
  tail -n 40 "$WORK/$name.log"
  log "$name: exit $rc"
  [ "$rc" -eq 0 ] || STATUS=1
  pack
}

if ls .whl/*.whl > /dev/null 2>&1; then
  log "installing $(ls .whl/*.whl | wc -l) wheels from .whl/ into /tmp/site"
  "$PY" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl/*.whl \
    > "$WORK/install.log" 2>&1 || { log "installing the wheels failed (see install.log)"; STATUS=1; }
  export PYTHONPATH=/tmp/site:$PWD
else
  export PYTHONPATH=$PWD
fi

"$PY" - > "$WORK/environment.txt" 2>&1 << 'EOF'
import os, platform, sys
import torch
print("python", sys.version.split()[0], platform.machine(), "cpus", os.cpu_count())
print("torch", torch.__version__, "cuda", torch.version.cuda, "available", torch.cuda.is_available())
if torch.cuda.is_available():
    print("gpu", torch.cuda.get_device_name(), torch.cuda.get_device_properties(0).total_memory // 2**20, "MiB")
for name in ("triton", "numpy", "pytest", "hydra", "omegaconf", "pytorch_mppi", "hypothesis", "rerun"):
    try:
        module = __import__(name)
        print(name, getattr(module, "__version__", "?"))
    except Exception as exc:  # noqa: BLE001
        print(name, "not importable:", type(exc).__name__)
import torch_mppi
from torch_mppi.inductor import hooks_enabled
print("torch_mppi", torch_mppi.__version__, "private TorchInductor hooks on:", sorted(hooks_enabled()) or "none")
EOF
cat "$WORK/environment.txt"
command -v nvidia-smi > /dev/null && nvidia-smi > "$WORK/nvidia-smi.txt" 2>&1

if [ "$DEVICE" = cuda ]; then
  export TORCH_MPPI_COMPILE_THREADS=${TORCH_MPPI_COMPILE_THREADS:-8}  # Triton kernels compiled in parallel
  TARGETS=(--systems acrobot --gpu-samples 16384 65536)
  MORE=(--systems acrobot --gpu-samples 1024 262144)
  CARTPOLE=(--systems cartpole --gpu-samples 16384 65536)
  EPISODES=(--gpu-episodes 64 --gpu-episode-samples 4096 --batch-duration 1.0)
  TIMING=(--rounds 3 --gpu-seconds 0.2)
else
  TARGETS=(--systems acrobot --gpu-samples 64 --horizon 10)
  MORE=(--systems acrobot --gpu-samples 128 --horizon 10)
  CARTPOLE=(--systems cartpole --gpu-samples 64 --horizon 10)
  EPISODES=(--gpu-episodes 4 --gpu-episode-samples 64 --batch-duration 0.1)
  TIMING=(--rounds 2 --gpu-seconds 0.05 --threads 1)
fi
BENCH=("$PY" experiments/bench.py --device "$DEVICE" "${TIMING[@]}")

# 1. the numbers that matter most: the acrobot's command at the target sizes (also the first sign of life)
step bench_targets $(($(left) * 35 / 100)) "${BENCH[@]}" --only gpu "${TARGETS[@]}" --out "$WORK/bench_targets.md"
# 2. the CUDA tests (skipped without a GPU, with the reason)
step test_cuda $(($(left) - 90)) "$PY" -m pytest -p no:cacheprovider -v -rs --durations=15 tests/test_cuda.py \
  --junitxml "$WORK/test_cuda.xml"
# 3. the other sizes and the cart-pole, then batched episodes, as far as the budget goes
step bench_more $(($(left) - 60)) "${BENCH[@]}" --only gpu "${MORE[@]}" --budget $(($(left) - 100)) \
  --out "$WORK/bench_more.md"
step bench_cartpole $(($(left) - 30)) "${BENCH[@]}" --only gpu "${CARTPOLE[@]}" --budget $(($(left) - 70)) \
  --out "$WORK/bench_cartpole.md"
step bench_episodes $(($(left) - 5)) "${BENCH[@]}" --only gpu_episodes "${EPISODES[@]}" --out "$WORK/bench_episodes.md"

{
  echo "# GPU check ($DEVICE), $((SECONDS - START)) s"
  echo
  cat "$WORK/environment.txt"
  for part in bench_targets bench_more bench_cartpole bench_episodes; do
    [ -f "$WORK/$part.md" ] && { echo; cat "$WORK/$part.md"; }
  done
  echo
  grep -E "passed|failed|error" "$WORK/test_cuda.log" | tail -n 3
} > "$WORK/summary.md"
log "done in $((SECONDS - START)) s, status $STATUS; in $OUT: summary.md, gpu_check.log and every file in gpu_check.tar.gz"
pack
exit $STATUS
