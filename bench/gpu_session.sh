#!/usr/bin/env bash
# One GPU session in one call: simulator and wave benchmarks, a time-boxed training run,
# and the trained policy's paper trials. Results land under $1 (default $OUT).
# Usage (device machine): bash bench/gpu_session.sh [OUT] [TRAIN_MINUTES]
set -u
out=${1:-$OUT}
minutes=${2:-5}
mkdir -p "$out"
log="$out/session.log"
step() {  # step SECONDS NAME CMD... : run one stage under a time limit, logged
    local limit=$1 name=$2; shift 2
    echo "=== $name ($(date +%T), limit ${limit} s)" | tee -a "$log"
    timeout "$limit" "$@" 2>&1 | grep -v -i "warp" | tee -a "$log"
    echo "=== $name exit ${PIPESTATUS[0]}" | tee -a "$log"
}
nvidia-smi -L | tee -a "$log"
python3 -c "import jax; print(jax.__version__, jax.devices())" 2>&1 | tee -a "$log"
step 110 sim_bench python3 bench/sim_bench.py --batches 1 4096 16384 --steps 25 --json "$out/sim_bench.json"
step 60 fft_fused python3 bench/fft_fused_bench.py --no-sweep --batches 4096 --steps 50
step $((60 * minutes + 40)) train python3 train.py --sea mixed --max-minutes "$minutes" --out "$out/mixed"
rm -f "$out/mixed/checkpoint.npz"
step 90 eval_sac python3 eval.py --controller sac --weights "$out/mixed/policy.npz" --trials paper --json "$out/eval_sac.json"
