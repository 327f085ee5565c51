#!/usr/bin/env bash
# A GPU session's work as named stages, logged to OUT/session.log; every file they write is
# packed into OUT/results.tgz (the device tool returns at most 8 files).
# A device call lasts at most 600 s: `train tune trials1000` with 2 training minutes (195 + 200 +
# 4 x 110 s at most) needs a second call for what is left; the archive keeps what finished.
# Usage (device machine): bash bench/gpu_session.sh OUT TRAIN_MINUTES STAGE...
#   stages: sim fft sweepsmall coldstart tune train residualgrid lander paper trials1000 ideal landingbench missions
#           decks degrade brax suite extreme notebooks warpinstall warpsim backendtrain guidancegrid cpupeer padblind
#           landerrun
set -u
root=$1
out=$root/work  # packed into $root/results.tgz at the end, then removed
minutes=$2
shift 2
stages=${*:-coldstart tune train}
mkdir -p "$out"
log="$out/session.log"
policy="$out/mixed/policy.npz"
[ -f "$policy" ] || policy=weights/stabiliser.npz
controllers="locked pid feedforward pid_ff sac"
train_flags=${TRAIN_FLAGS:-}  # (env TRAIN_FLAGS) more train.py flags for the stabiliser, e.g. "--base pid_ff"
active=${ACTIVE:-sac pid_ff feedforward pid}  # (env ACTIVE overrides) every run reports its own deck tilt, so locked's table adds nothing at 1000
step() {  # step SECONDS NAME CMD... : run one stage under a time limit, logged
    local limit=$1 name=$2; shift 2
    echo "=== $name ($(date +%T), limit ${limit} s)" | tee -a "$log"
    timeout "$limit" "$@" 2>&1 | grep -v "^Failed to import \(mujoco_\)\?warp:" | tee -a "$log"
    echo "=== $name exit ${PIPESTATUS[0]}" | tee -a "$log"
    pack
}
pack() { tar czf "$root/results.tgz" -C "$out" . && cp "$log" "$root/session.log"; }  # after every stage: a call cut short keeps what it did
weights() { [ "$1" = sac ] && echo "--weights $policy"; }
train_stabiliser() {  # train_stabiliser NAME FOLDER FLAGS... : the stabiliser on mixed seas for TRAIN_MINUTES, checkpoint dropped
    local name=$1 folder=$2; shift 2
    step "$(awk "BEGIN {print int(60 * $minutes + 75)}")" "$name" python3 train.py --agent stabiliser --sea mixed \
        --max-minutes "$minutes" --out "$folder" "$@"
    rm -f "$folder/checkpoint.npz" "$folder/log.txt"
}
nvidia-smi -L | tee -a "$log"
git log -1 --format='commit %H' 2>/dev/null | tee -a "$log"
python3 -c "import jax; print(jax.__version__, jax.devices())" 2>&1 | tee -a "$log"
for stage in $stages; do
    case $stage in
        sim) step 110 sim_bench python3 bench/sim_bench.py --batches 1 4096 16384 --steps 25 --json "$out/sim_bench.json" ;;
        fft) step 60 fft_fused python3 bench/fft_fused_bench.py --no-sweep --batches 4096 --steps 50 --json "$out/fft_fused.json" ;;
        sweepsmall) step 170 fft_sweep_small python3 bench/fft_fused_bench.py --sweep small --batches 4096 16384 --json "$out/fft_sweep.json" ;;
        coldstart) step 100 cold_start python3 bench/cold_start.py --seas 96 --controllers pid feedforward --json "$out/cold_start.json" ;;
        tune)
            step 420 tune_baselines python3 bench/tune_baselines.py --grid full --write
            cp nest_mjx/control/tuned_gains.json "$out/" 2>/dev/null
            cp -r bench/results/tune-baselines "$out/" 2>/dev/null ;;
        train)
            train_stabiliser train "$out/mixed" $train_flags
            policy="$out/mixed/policy.npz" ;;
        lander)
            step "$(awk "BEGIN {print int(60 * $minutes + 150)}")" lander python3 train.py --agent lander --stabiliser "$policy" --sea rough --max-minutes "$minutes" --out "$out/lander"
            rm -f "$out/lander/checkpoint.npz" ;;
        residualgrid)  # issue 11: SAC as a residual on pid_ff at each reach of RESIDUAL_SCALES (default "0.1 0.5"), trained
            # TRAIN_MINUTES each (TRAIN_FLAGS="--steps N" matches another run's transitions), then 1000 trials each;
            # bench/residual_scale.py pairs them with pid_ff's record
            for s in ${RESIDUAL_SCALES:-0.1 0.5}; do
                train_stabiliser "train_residual_$s" "$out/residual_$s" --base pid_ff --residual-scale "$s" $train_flags
                step 110 "trials1000_residual_$s" python3 eval.py --controller sac --weights "$out/residual_$s/policy.npz" \
                    --trials 1000 --mission off --json "$out/trials1000_residual_$s.json"
            done ;;
        paper)
            for c in $controllers; do
                step 90 "paper_$c" python3 eval.py --controller "$c" $(weights "$c") --trials paper --mission off --json "$out/paper_$c.json"
            done ;;
        trials1000)
            for c in $active; do
                step 110 "trials1000_$c" python3 eval.py --controller "$c" $(weights "$c") --trials 1000 --mission off --json "$out/trials1000_$c.json"
            done ;;
        ideal)
            for c in $active; do
                step 120 "ideal1000_$c" python3 eval.py --controller "$c" $(weights "$c") --sensors ideal --trials 1000 --mission off --json "$out/ideal1000_$c.json"
            done ;;
        landingbench)  # issue 13: nest_landing decisions/s (env LANDING_BATCHES; ~1 min of compile each on an H200)
            # under each of LANDING_BACKENDS (default auto: Warp where warpinstall ran)
            step 560 landing_bench env XLA_PYTHON_CLIENT_PREALLOCATE=false python3 bench/landing_bench.py \
                --batches ${LANDING_BATCHES:-1024 4096} --backends ${LANDING_BACKENDS:-auto} --json "$out/landing_bench.json" ;;
        missions)  # issue 14: the whole mission over MISSION_TRIALS (default 200) per sea state on the SAC deck, the
            # shipped lander and the two references (the shipped lander's took 185 s with compile on one H200)
            for l in learned classical scripted; do
                lander=$([ "$l" = learned ] && echo weights/lander.npz || echo "$l")
                step 290 "missions_$l" env XLA_PYTHON_CLIENT_PREALLOCATE=false python3 eval.py --controller sac \
                    --trials "${MISSION_TRIALS:-200}" --lander "$lander" --quiet --json "$out/mission_$l.json"
            done ;;
        landerrun)  # issue 14: a lander trained as the shipped one (weights/README.md) plus LANDER_FLAGS (e.g. "--memory
            # frames") to its last epoch, in the ignored runs/lander_run: each call on one warm machine resumes it from
            # its checkpoint (every 30 s), so give every call the whole 600 s; once its checkpoint says finished,
            # MISSION_TRIALS (default 1000) trials per sea state on the SAC deck, in a call of their own
            run=runs/lander_run
            finished() { python3 -c "import sys; from agents.core.checkpoint import checkpoint_extra as e; \
sys.exit(0 if e('$run/checkpoint.npz').get('finished') else 1)" 2>/dev/null; }
            if [ ! -f "$run/checkpoint.npz" ]; then
                step 560 lander_run env XLA_PYTHON_CLIENT_PREALLOCATE=false python3 train.py --agent lander --sea mixed \
                    ${LANDER_FLAGS:-} --checkpoint-every 30 --out "$run" --quiet
            elif ! finished; then
                step 560 lander_run_resume env XLA_PYTHON_CLIENT_PREALLOCATE=false python3 train.py --resume "$run" \
                    --checkpoint-every 30 --quiet
            fi
            cp "$run"/config.json "$run"/metrics.csv "$run"/learning_curve.png "$run"/policy.npz "$run"/log.txt "$out/" 2>/dev/null
            if finished && [ ! -f runs/lander_run_missions.json ]; then
                step 560 lander_run_missions env XLA_PYTHON_CLIENT_PREALLOCATE=false python3 eval.py --controller sac \
                    --trials "${MISSION_TRIALS:-1000}" --lander "$run/policy.npz" --quiet --json runs/lander_run_missions.json
            fi
            cp runs/lander_run_missions.json "$out/" 2>/dev/null ;;
        decks)  # issues 13, 14: each of DECK_LANDERS (default "scripted classical"; "learned" is weights/lander.npz) on
            # every baseline deck, MISSION_TRIALS per sea state; four evaluations at once (their compiles are CPU-bound
            # and only outcomes are kept, no timing), each logged to OUT/deck_C_L.log
            for c in locked pid feedforward pid_ff; do for l in ${DECK_LANDERS:-scripted classical}; do echo "$c $l"; done; done |
                step 590 decks xargs -P 4 -L 1 bash -c 'lander=$([ "$3" = learned ] && echo weights/lander.npz || echo "$3");
                    XLA_PYTHON_CLIENT_PREALLOCATE=false python3 eval.py --controller "$2" --trials "$0" --lander "$lander" \
                    --quiet --json "$1/deck_$2_$3.json" > "$1/deck_$2_$3.log" 2>&1; echo "$2 $3 exit $?"' \
                    "${MISSION_TRIALS:-200}" "$out" ;;
        degrade)  # issue 14: the shipped lander with one modality forced out, MISSION_TRIALS per sea state
            for m in visual thermal lidar; do
                step 290 "degrade_$m" env XLA_PYTHON_CLIENT_PREALLOCATE=false python3 eval.py --controller sac \
                    --trials "${MISSION_TRIALS:-200}" --degrade "$m" --quiet --json "$out/degrade_$m.json"
            done ;;
        brax)  # issue 16: Brax's own SAC beside ours on nest_stabiliser (~7-8 min; its policies scored later on the CPU)
            step 590 brax_peer python3 bench/brax_sac_peer.py --json "$out/brax_peer.json" ;;
        suite)  # issue 16: bench/run.py's stages (env SUITE_STAGES), kept in the ignored runs/suite so that a later call
            # on the warm machine resumes them; a copy comes back in the archive
            step 590 suite python3 bench/run.py --out runs/suite --stages ${SUITE_STAGES:-waves sim env train}
            cp -r runs/suite "$out/" 2>/dev/null ;;
        notebooks)  # issue 15: the notebooks at NOTEBOOK_SIZE (default full), executed copies in OUT/notebooks; needs
            # bench/notebook-wheels.txt's wheels in .whl (fetch-wheels.sh, see bench/execute_notebooks.py)
            step 590 notebooks env NEST_MJX_NOTEBOOK_SIZE="${NOTEBOOK_SIZE:-full}" XLA_PYTHON_CLIENT_PREALLOCATE=false \
                python3 bench/execute_notebooks.py --out "$out/notebooks" notebooks/*.ipynb ;;
        guidancegrid)  # issue 14: a reference lander's FAST_BEYOND over GUIDANCE_VALUES on MISSION_TRIALS rough trials
            # (default 1000), SAC deck (bench/guidance_grid.py; writes its record after every value); GRID_LANDER scripted
            # (default) or classical; the default grid brackets the shipped 0.1 (bench/results/h100-guidance-grid's
            # best for the scripted lander); there 4 values took a 340 s call, 3 a 301 s one
            step 590 guidance_grid env XLA_PYTHON_CLIENT_PREALLOCATE=false python3 bench/guidance_grid.py \
                --per-sea 1000 --first "${MISSION_TRIALS:-1000}" --controller sac --weights "$policy" \
                --lander "${GRID_LANDER:-scripted}" --values ${GUIDANCE_VALUES:-0.05 0.15 0.25 0.5} \
                --json "$out/guidance_grid_${GRID_LANDER:-scripted}.json" ;;
        padblind)  # issue 14: the scripted lander blind to the pad's motion beside itself, MISSION_TRIALS (default 1000)
            # rough trials, SAC deck (bench/pad_motion_blind.py: is the pad's unseen sway what fails a memoryless lander?)
            step 590 pad_motion_blind env XLA_PYTHON_CLIENT_PREALLOCATE=false python3 bench/pad_motion_blind.py \
                --first "${MISSION_TRIALS:-1000}" --controller sac --weights "$policy" --json "$out/pad_motion_blind.json" ;;
        warpinstall)  # issue 16: warp-lang into /tmp/site from the pieces earlier calls stashed (bench/warp_wheel.sh)
            step 60 warp_install bash bench/warp_wheel.sh install ;;
        backendtrain)  # issue 16: the stabiliser's training run (as train) under each of BACKENDS (default "jax warp";
            # warp needs warpinstall first), each in OUT/train_B
            for b in ${BACKENDS:-jax warp}; do train_stabiliser "train_$b" "$out/train_$b" --backend "$b" $train_flags; done ;;
        warpsim)  # issue 16: the simulator under MJX's Warp backend beside its JAX one (env WARP_BATCHES); warp-lang
            # comes in pieces over earlier calls (bench/warp_wheel.sh: each call begins with its stash)
            step 60 warp_install bash bench/warp_wheel.sh install
            step 560 sim_bench_warp python3 bench/sim_bench.py --batches ${WARP_BATCHES:-4096 16384} --steps 25 \
                --backends jax warp --json "$out/sim_bench_warp.json" ;;
        cpupeer)  # issue 16: MuJoCo's C engine on the host's cores beside ours on its GPU at PEER_BATCHES; numba and
            # llvmlite come in pieces: here `WARP_PIECES=.peer bash bench/warp_wheel.sh pieces NUMBA.whl LLVMLITE.whl`
            # (prints each call's carry), there every call first `WARP_PIECES=.peer WARP_STASH=/tmp/peer bash
            # bench/warp_wheel.sh stash`
            step 60 peer_install env WARP_PIECES=.peer WARP_STASH=/tmp/peer bash bench/warp_wheel.sh install
            step 200 sim_bench_peer python3 bench/sim_bench.py --batches ${PEER_BATCHES:-1 16 64 256 1024 4096} \
                --steps 25 --json "$out/sim_bench_peer.json"
            step 500 cpu_mujoco_peer python3 bench/cpu_mujoco_peer.py --batches ${PEER_BATCHES:-1 16 64 256 1024 4096} \
                --seconds 5 --ours "$out/sim_bench_peer.json" --json "$out/cpu_mujoco_peer.json" ;;
        extreme)  # issue 17: one simulated hour per condition and controller, all 48 trials in one scan
            step 560 extreme python3 bench/extreme_seas.py --seconds 3600 --weights "$policy" --json "$out/extreme_seas.json" ;;
        *) echo "unknown stage $stage" | tee -a "$log" ;;
    esac
done
pack && rm -rf "$out"
