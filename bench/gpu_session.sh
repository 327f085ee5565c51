#!/usr/bin/env bash
# A GPU session's work as named stages (benchmarks, a time-boxed training run, the trained
# policy's trials), all logged to OUT/session.log. A device call lasts at most 600 s, so
# the default set (~1000 s with 4 training minutes) is split over two calls in practice;
# when machines are scarce, `3 train eval sweepsmall eval1000` (~520 s) fits in one.
# Usage (device machine): bash bench/gpu_session.sh OUT TRAIN_MINUTES STAGE...
#   stages: sim fft sweep sweepsmall train eval eval1000 baselines1000   (default: sim fft train eval eval1000 baselines1000)
# The device tool returns at most 8 files: the default stages write 8 (4 of them in OUT/mixed).
set -u
out=$1
minutes=$2
shift 2
stages=${*:-sim fft train eval eval1000 baselines1000}
mkdir -p "$out"
log="$out/session.log"
policy="$out/mixed/policy.npz"
step() {  # step SECONDS NAME CMD... : run one stage under a time limit, logged
    local limit=$1 name=$2; shift 2
    echo "=== $name ($(date +%T), limit ${limit} s)" | tee -a "$log"
    timeout "$limit" "$@" 2>&1 | grep -v "^Failed to import \(mujoco_\)\?warp:" | tee -a "$log"
    echo "=== $name exit ${PIPESTATUS[0]}" | tee -a "$log"
}
nvidia-smi -L | tee -a "$log"
python3 -c "import jax; print(jax.__version__, jax.devices())" 2>&1 | tee -a "$log"
for stage in $stages; do
    case $stage in
        sim) step 110 sim_bench python3 bench/sim_bench.py --batches 1 4096 16384 --steps 25 --json "$out/sim_bench.json" ;;
        fft) step 60 fft_fused python3 bench/fft_fused_bench.py --no-sweep --batches 4096 --steps 50 --json "$out/fft_fused.json" ;;
        sweep) step 300 fft_sweep python3 bench/fft_fused_bench.py --json "$out/fft_sweep.json" ;;
        sweepsmall) step 170 fft_sweep_small python3 bench/fft_fused_bench.py --sweep small --batches 4096 16384 --json "$out/fft_sweep.json" ;;
        train)
            step "$(awk "BEGIN {print int(60 * $minutes + 40)}")" train python3 train.py --sea mixed --max-minutes "$minutes" --out "$out/mixed"
            rm -f "$out/mixed/checkpoint.npz" "$out/mixed/log.txt" ;;  # too big to fetch; session.log holds the log
        eval) step 90 eval_sac python3 eval.py --controller sac --weights "$policy" --trials paper ;;  # table in session.log
        eval1000) step 150 eval_sac_1000 python3 eval.py --controller sac --weights "$policy" --trials 1000 --json "$out/eval_sac_1000.json" ;;
        baselines1000)
            for c in pid feedforward; do
                step 150 "${c}_1000" python3 eval.py --controller "$c" --trials 1000  # tables in session.log
            done ;;
        *) echo "unknown stage $stage" | tee -a "$log" ;;
    esac
done
