"""Train the SAC deck stabiliser over many sea states at once: `python train.py --sea rough`.

Writes a run folder (default runs/stabiliser-<sea>-<time>): config.json, metrics.csv,
log.txt, checkpoint.npz (every two minutes, and on Ctrl-C once the epoch in flight is
logged; `--resume DIR` continues it exactly, row for row and bit for bit, also after a kill,
which loses at most the time since the last checkpoint), policy.npz (the
exported actor, numpy-only inference), and learning_curve.png (efficacy against wall time, redrawn
at every checkpoint and at the end; matplotlib is a main dependency; a run that cannot import it
says it skipped the figure, and why). A tqdm bar on stderr counts the epochs with an ETA where
stderr is a terminal (`--quiet`: never); stdout and log.txt carry one line per epoch. It sizes
itself to the machine: thousands of envs on a GPU, a small batch that finishes in minutes on a CPU.
Bad input exits with status 2 and one `train.py: ...` line, before anything is written: among it
a flag given with --resume that differs from the run's recorded setting, and a checkpoint or
config.json that this version of the code would not continue exactly. A write that fails
mid-run (a full disk, a read-only folder) exits with status 1 and one line; the last good
checkpoint stays. (The lander joins later.)
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import os
import signal
import sys
import threading
import time
from typing import IO, TYPE_CHECKING

from tqdm import tqdm

from agents.atomic_file import fault_point, prepare_folder, write_atomically
from nest_mjx.cli import SENSOR_SUITE_NAMES, OneLineParser, finite_float, positive_float, positive_int, seed

if TYPE_CHECKING:  # jax-heavy: imported once the input is known to be good
    from agents.sac_train import SACTrainConfig

SEAS = ("calm", "moderate", "rough", "mixed")
CPU_MAX_ENVS = 192  # XLA:CPU hangs in a wider batched mjx.step (docs/xla_cpu_batch_hang.py)
SAC_DIAGNOSTICS = ("alpha", "entropy", "q_mean", "critic_loss")  # logged per epoch beside the env metrics
# Discount: a 2-step horizon. The Nest answers a rate command within ~3 control steps (the
# legs' 60 ms lag), the reward is dense, and the memoryless policy cannot exploit wave
# prediction further ahead, so longer horizons mostly add variance to Q. Chosen on the
# training efficacy (random training seas, not the evaluation trials) of the CPU default
# run, two seeds each: 0.95: 78/76 %, 0.9: 82/81 %, 0.8: 85/84 %, 0.7: 88/86 %, 0.5: 89/88 %,
# 0.3: 88/86.5 % (BENCHMARKS.md).
GAMMA = 0.5
# 60 s episodes at the 50 Hz control rate: every episode starts from sensor power-on, and
# the stabilised Nest needs 20-40 s to settle after it (bench/cold_start.py), so most of what the agent sees is
# the aligned plant it will run on, with the cold start still in every episode.
EPISODE_STEPS = 3000
CHECKPOINT_SECONDS = 120.0  # default wall time between checkpoints (the replay buffer makes them large)
RECORDED_FLAGS = ("sea", "envs", "steps", "seed", "sensors")  # what a run keeps; with --resume they may only repeat it


def _parser() -> OneLineParser:
    parser = OneLineParser(prog="train.py", description=__doc__.splitlines()[0])
    parser.add_argument("--sea", choices=SEAS, help="sea-state band to train on (default rough)")
    parser.add_argument("--envs", type=positive_int, help="parallel envs (default: 1024 on a GPU, 32 on a CPU)")
    parser.add_argument("--steps", type=positive_int, help="env transitions in all (default: sized to the machine)")
    parser.add_argument("--seed", type=seed, help="(default 0)")
    parser.add_argument("--out", help="run folder (default runs/stabiliser-<sea>-<time>)")
    parser.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its checkpoint")
    parser.add_argument("--max-minutes", type=positive_float, metavar="M",
                        help="stop after the epoch that passes M minutes of wall time, checkpointed and exported")
    parser.add_argument("--sensors", choices=SENSOR_SUITE_NAMES,
                        help="the simulator's sensor suite (default as-built; --resume keeps the run's own)")
    parser.add_argument("--checkpoint-every", type=finite_float, default=CHECKPOINT_SECONDS, metavar="S",
                        help=f"seconds of wall time between checkpoints (default {CHECKPOINT_SECONDS:g}; 0: every epoch)")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress bar (it goes to stderr, and only where stderr is a terminal)")
    return parser


def _settings(args: argparse.Namespace, parser: OneLineParser) -> tuple[dict, str]:
    """The run's settings and folder: from the old run on --resume, else from the flags and the machine."""
    if args.resume:
        config_path = os.path.join(args.resume, "config.json")
        if not os.path.isfile(config_path) or not os.path.isfile(os.path.join(args.resume, "checkpoint.npz")):
            parser.error(f"--resume {args.resume!r} holds no config.json and checkpoint.npz to continue from")
        with open(config_path, encoding="utf-8") as f:
            recorded = json.load(f)
        recorded.setdefault("sensors", "as-built")  # a run from before --sensors: the only suite then
        for flag in RECORDED_FLAGS:  # silently ignored otherwise: the run goes on with its own
            given = getattr(args, flag)
            if given is not None and given != recorded[flag]:
                parser.error(f"--{flag} {given}: the run in {args.resume!r} trains with {recorded[flag]!r} "
                             "(--resume keeps the run's settings)")
        if args.out and os.path.abspath(args.out) != os.path.abspath(args.resume):
            parser.error(f"--out {args.out!r}: --resume continues the run in {args.resume!r}, in place")
        return recorded, args.resume
    import jax

    gpu = jax.devices()[0].platform == "gpu"
    envs = args.envs or (1024 if gpu else 32)
    if not gpu and envs > CPU_MAX_ENVS:
        parser.error(f"--envs {envs}: on a CPU at most {CPU_MAX_ENVS} (XLA:CPU hangs in a wider batched mjx.step; "
                     "docs/xla_cpu_batch_hang.py)")
    steps = args.steps or (envs * 25_000 if gpu else 40_000)
    if steps < envs:
        parser.error(f"--steps {steps} is less than one step of {envs} envs")
    sea = args.sea or "rough"
    folder = args.out or os.path.join("runs", f"stabiliser-{sea}-{time.strftime('%Y%m%d-%H%M%S')}")
    if os.path.exists(os.path.join(folder, "checkpoint.npz")):
        parser.error(f"{folder!r} already holds a run; use --resume {folder} or another --out")
    settings = {"sea": sea, "envs": envs, "steps": steps, "seed": args.seed or 0, "episode_steps": EPISODE_STEPS,
                "sensors": args.sensors or "as-built", "device": jax.devices()[0].device_kind}
    return settings, folder


def _train_config(settings: dict) -> SACTrainConfig:
    from agents.sac import SACConfig
    from agents.sac_train import SACTrainConfig

    envs = settings["envs"]
    wide = envs >= 256  # a GPU-sized batch: one env step feeds several large-batch updates
    batch = 1024 if wide else 256
    steps_per_epoch = max(10, min(100, 50_000 // envs)) // 2 * 2
    return SACTrainConfig(
        num_envs=envs,
        total_env_steps=settings["steps"],
        warmup_steps=min(10 * envs * 10, settings["steps"] // 10),
        updates_per_step=4 if wide else 8,
        steps_per_update=1,
        buffer_capacity=max(min(2_000_000, settings["steps"]), 2 * batch),
        steps_per_epoch=steps_per_epoch,
        seed=settings["seed"],
        sac=SACConfig(batch_size=batch, init_alpha=0.1, gamma=GAMMA),
    )


def _code_differences(recorded: dict, config: SACTrainConfig) -> list[str]:
    """`field: recorded -> now` where the training config this code builds differs from the one in config.json.

    Another version of the code (other hyperparameters, another network) would continue a checkpoint
    whose shapes may still fit, and so train a silently different run: such a resume is refused.
    """

    def flat(tree: dict, prefix: str = "") -> dict[str, object]:
        out: dict[str, object] = {}
        for key, value in tree.items():
            out |= flat(value, f"{prefix}{key}.") if isinstance(value, dict) else {f"{prefix}{key}": value}
        return out

    was, now = flat(recorded), flat(json.loads(json.dumps(dataclasses.asdict(config), default=str)))
    return [f"{k}: {was.get(k, 'absent')} -> {now.get(k, 'absent')}" for k in sorted(was.keys() | now.keys())
            if was.get(k, "absent") != now.get(k, "absent")]


def _write_rows(f, rows: list[dict]) -> None:
    writer = csv.DictWriter(f, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)


def _plot(rows: list[dict], folder: str) -> str | None:
    """Write learning_curve.png; or, where matplotlib cannot be imported, write nothing and return why."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as err:
        return f"learning_curve.png skipped: matplotlib cannot be imported ({err}); pip install matplotlib"
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([r["wall_s"] for r in rows], [r["efficacy_pct"] for r in rows])
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("training efficacy (%)")
    ax.set_title("SAC deck stabiliser")
    write_atomically(os.path.join(folder, "learning_curve.png"), lambda f: fig.savefig(f, format="png", dpi=100), "wb")
    plt.close(fig)
    return None


def main(argv: list[str] | None = None) -> int:
    """Parse, build, train with progress and checkpoints, export; exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.checkpoint_every < 0:
        parser.error(f"--checkpoint-every {args.checkpoint_every:g}: expected seconds >= 0")
    settings, folder = _settings(args, parser)

    import jax

    from agents.export import actor_policy
    from agents.sac_train import load_checkpoint, make_train, save_checkpoint
    from nest_mjx.envs.stabiliser import make_training_env
    from nest_mjx.sensors.suite import SENSOR_SUITES
    from nest_mjx.sim.simulator import SimConfig

    if settings["sensors"] not in SENSOR_SUITES:
        parser.error(f"sensors {settings['sensors']!r} (config.json) is not in nest_mjx.sensors.suite.SENSOR_SUITES "
                     f"{tuple(SENSOR_SUITES)}")
    config = _train_config(settings)
    differences = _code_differences(settings.get("train_config", {}), config) if args.resume else []
    if differences:
        parser.error(f"--resume {args.resume!r}: config.json was written by another version of the code, which "
                     f"trained with other settings ({'; '.join(differences)}); it cannot continue exactly")
    sim_config = SimConfig(sensors=SENSOR_SUITES[settings["sensors"]])
    env = make_training_env(settings["sea"], settings["episode_steps"], sim_config)
    start = time.perf_counter()
    init_fn, epoch_fn = make_train(env, config)
    state = init_fn(jax.random.PRNGKey(settings["seed"]))
    checkpoint = os.path.join(folder, "checkpoint.npz")
    rows: list[dict] = []
    if args.resume:
        try:
            state, extra = load_checkpoint(checkpoint, state)
        except (OSError, ValueError) as err:  # a torn file, or one from another version of the code
            parser.error(f"--resume {args.resume!r}: {err}")
        rows = extra.get("rows", [])
        saved_steps, logged_steps = int(state.env_steps), (rows[-1]["env_steps"] if rows else 0)
        if saved_steps != logged_steps:  # a checkpoint from before the fix: its state ran ahead of its rows
            parser.error(f"--resume {args.resume!r}: the checkpoint holds {saved_steps} steps but its metrics end at "
                         f"{logged_steps}; it cannot continue exactly (start a new run)")
    try:
        prepare_folder(folder)
        if not args.resume:
            write_atomically(os.path.join(folder, "config.json"), lambda f: json.dump(
                settings | {"train_config": dataclasses.asdict(config)}, f, indent=2, default=str))
    except OSError as err:
        parser.error(f"cannot write the run folder: {err}")
    log = open(os.path.join(folder, "log.txt"), "a", encoding="utf-8")

    # Epochs with an ETA on stderr (off with --quiet or where stderr is no terminal); stdout and the log are unchanged.
    bar = tqdm(total=config.num_epochs, initial=len(rows), unit="epoch", desc="training", file=sys.stderr,
               disable=True if args.quiet else None, dynamic_ncols=True)

    def say(line: str) -> None:
        tqdm.write(line, file=sys.stdout)  # clears the bar, prints the line, redraws the bar
        sys.stdout.flush()
        log.write(line + "\n")
        log.flush()

    saved_epochs = len(rows) if args.resume else None  # what the checkpoint on disk holds

    def save() -> str | None:
        """The checkpoint, metrics.csv, policy.npz and learning_curve.png of the state after the last logged epoch,
        each atomically; returns why the figure was skipped, if it was."""
        nonlocal saved_epochs
        save_checkpoint(checkpoint, state, {"rows": rows})
        saved_epochs = len(rows)
        if rows:
            write_atomically(os.path.join(folder, "metrics.csv"), lambda f: _write_rows(f, rows))
        policy = actor_policy(state.train_state.actor, state.train_state.normalizer, config.sac.activation,
                              config.sac.obs_clip)
        write_atomically(os.path.join(folder, "policy.npz"), policy.save, "wb")
        return _plot(rows, folder) if rows else None

    say(f"training the stabiliser on {settings['sea']} seas, sensors {settings['sensors']}: {config.num_envs} envs, "
        f"{config.total_env_steps} transitions, {config.num_epochs} epochs, on {settings['device']}; run folder {folder}")
    first_epoch = len(rows)
    if args.resume:
        say(f"resuming after epoch {first_epoch} ({rows[-1]['env_steps'] if rows else 0} steps) from {checkpoint}")
    last_save = time.perf_counter()
    # Ctrl-C only asks to stop: the epoch in flight finishes and is logged, then the checkpoint is
    # saved, so the saved state is always the one after the last row. (Raised mid-epoch, a
    # KeyboardInterrupt left `state` either donated to the running epoch or, as it mostly lands
    # while the host waits for that epoch's metrics, already one epoch ahead of `rows`.) A second
    # Ctrl-C quits at once, leaving the last checkpoint, which is written atomically, as it was.
    interrupted = False

    def request_stop(signum, frame) -> None:
        nonlocal interrupted
        interrupted = True
        signal.signal(signal.SIGINT, previous_handler)
        # os.write, not print: a signal handler may run in the middle of another print.
        os.write(2, b"Ctrl-C: stopping after this epoch, then saving the checkpoint (Ctrl-C again quits unsaved)\n")

    previous_handler = signal.getsignal(signal.SIGINT)
    if previous_handler is None:  # set outside Python: fall back to Python's own
        previous_handler = signal.default_int_handler
    if threading.current_thread() is threading.main_thread():  # signal handlers live in the main thread only
        signal.signal(signal.SIGINT, request_stop)
    try:
        for epoch in range(first_epoch, config.num_epochs):
            tick = time.perf_counter()
            state, metrics = epoch_fn(state)
            fault_point("epoch")  # the epoch is in flight here (dispatched, not finished)
            m = jax.device_get(metrics)
            elapsed = time.perf_counter() - tick
            deck, nest = float(m["env/deck_tilt_deg"]), float(m["env/nest_tilt_deg"])
            row = {
                "epoch": epoch + 1,
                "env_steps": int(m["env_steps"]),
                "wall_s": (rows[-1]["wall_s"] if rows else 0.0) + elapsed,
                "steps_per_s": config.env_steps_per_epoch / elapsed,
                "efficacy_pct": 100.0 * (1.0 - nest / deck) if deck > 0 else math.nan,
                "below_1deg_pct": 100.0 * float(m["env/below_1deg"]),
                "nest_tilt_deg": nest,
                "deck_tilt_deg": deck,
                "reward": float(m["reward"]),
                "nonfinite_total": int(m["nonfinite_total"]),
                **{k: float(m[k]) for k in SAC_DIAGNOSTICS},
            }
            rows.append(row)
            bar.update(1)
            bar.set_postfix_str(f"efficacy {row['efficacy_pct']:.1f} %", refresh=False)
            eta = (config.num_epochs - epoch - 1) * elapsed
            say(f"epoch {epoch + 1}/{config.num_epochs}  {row['env_steps']} steps  {row['steps_per_s']:.0f} steps/s  "
                f"efficacy {row['efficacy_pct']:.1f} %  below 1 deg {row['below_1deg_pct']:.1f} %  "
                f"Nest {nest:.3f} deg  non-finite {row['nonfinite_total']}  alpha {row['alpha']:.2g}  "
                f"entropy {row['entropy']:.2f}  Q {row['q_mean']:.1f}  ETA {eta:.0f} s")
            if interrupted:
                break
            if epoch + 1 < config.num_epochs and time.perf_counter() - last_save >= args.checkpoint_every:
                save()
                last_save = time.perf_counter()
            if args.max_minutes and time.perf_counter() - start > 60.0 * args.max_minutes:
                say(f"stopping at the {args.max_minutes:g}-minute limit after {row['env_steps']} steps")
                break
        if interrupted and len(rows) < config.num_epochs:  # (in the last epoch, a Ctrl-C just lets the run finish)
            save()
            say(f"interrupted after epoch {len(rows)}: checkpoint saved; "
                f"continue with python train.py --resume {folder}")
            log.close()
            return 130
    except KeyboardInterrupt:
        if os.path.isfile(checkpoint):
            say(f"interrupted: not saved; the last checkpoint stands: python train.py --resume {folder}")
        else:
            say("interrupted: not saved, and no checkpoint written yet")
        log.close()
        return 130
    except OSError as err:  # a full disk, a folder made read-only: write_atomically left the old file in place
        return _write_failed(err, folder, saved_epochs, log)
    finally:
        bar.close()
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, previous_handler)
    try:
        skipped = save()
    except OSError as err:
        return _write_failed(err, folder, saved_epochs, log)
    if skipped:
        say(skipped)
    say(f"done in {time.perf_counter() - start:.0f} s (compile included); policy at {os.path.join(folder, 'policy.npz')}")
    log.close()
    return 0


def _write_failed(err: OSError, folder: str, saved_epochs: int | None, log: IO[str]) -> int:
    """Say in one line on stderr what could not be written and which checkpoint stands; exit status 1.

    Only stderr: the log sits on the disk that just failed.
    """
    stands = ("no checkpoint was written yet" if saved_epochs is None else
              f"the checkpoint after epoch {saved_epochs} stands: python train.py --resume {folder}")
    print(f"train.py: {err}; {stands}", file=sys.stderr, flush=True)
    log.close()
    return 1


if __name__ == "__main__":
    sys.exit(main())
