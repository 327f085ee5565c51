"""Train the SAC deck stabiliser and then the lander on the deck it holds level: `python train.py --sea rough`.

`--agent stabiliser|lander|all` (default all). `all` trains the stabiliser, then the lander
on it, in one run folder (default runs/<sea>-<time>) holding a complete run folder for each,
stabiliser/ and lander/; `--resume` of it continues whichever is unfinished. `--agent lander`
lands on `--stabiliser PATH` (default the shipped weights/stabiliser.npz); `--memory latent` gives the
lander the previous decision's latent as one more token, `--memory frames` the previous
decision's images beside the new ones (default off: the shipped lander's; BENCHMARKS.md,
"A memory for the lander"). Each agent's run
folder (default runs/<agent>-<sea>-<time>): config.json, metrics.csv,
log.txt, checkpoint.npz (every two minutes, and on Ctrl-C once the epoch in flight is
logged; `--resume DIR` continues it exactly, row for row and bit for bit, also after a kill,
which loses at most the time since the last checkpoint), policy.npz (the
exported policy, numpy-only inference: the stabiliser's actor or the lander's Transformer), and
learning_curve.png (against wall time: the stabiliser's efficacy; the lander's landing success,
centre distance, mission time, final distance to the pad and teacher agreement; redrawn at every checkpoint
and at the end; matplotlib is a main dependency; a run that cannot import it
says it skipped the figure, and why). A tqdm bar on stderr counts the epochs with an ETA where
stderr is a terminal (`--quiet`: never); stdout and log.txt carry one line per epoch. It sizes
itself to the machine: thousands of envs on a GPU, a small batch that finishes in minutes on a CPU.
Bad input exits with status 2 and one `train.py: ...` line, before anything is written: among it
a flag given with --resume that differs from the run's recorded setting, and a checkpoint or
config.json that this version of the code would not continue exactly. A write that fails
mid-run (a full disk, a read-only folder) exits with status 1 and one line; the last good
checkpoint stays. `--envs`, `--steps`, `--seed` and `--max-minutes` apply to each agent trained.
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
from collections.abc import Callable
from typing import IO, Any, NamedTuple

from tqdm import tqdm

from agents.core.atomic_file import fault_point, prepare_folder, write_atomically
from agents.lander_inference import MEMORY_KINDS, LanderSpec
from nest_mjx.cli import (BACKEND_HELP, BACKEND_NAMES, RESIDUAL_BASES, SENSOR_SUITE_NAMES, OneLineParser, finite_float,
                          import_mjx_quietly, nonnegative_float, positive_float, positive_int, residual_scale, seed,
                          use_compilation_cache)


# --- what each agent's run needs: its default size, its trainer, its logged row and its export -----------------
# One generic loop (`_train`: progress, checkpoints, exact resume, the learning curve) runs over a `Recipe`,
# built from the run's recorded settings alone, so a resumed run rebuilds exactly the trainer that wrote the checkpoint.
AGENTS = ("stabiliser", "lander")
#: Envs an agent may train on a CPU: XLA:CPU hangs in a wider batched step (docs/xla_cpu_batch_hang.py), and with the
#: UAV, its sensors and the deck's stabiliser on board far sooner (48 landing envs hung, 32 ran: 2 cores, jaxlib 0.10.2;
#: `mission.MISSION_CPU_CHUNK` likewise).
CPU_MAX_ENVS = {"stabiliser": 192, "lander": 32}
SAC_DIAGNOSTICS = ("alpha", "entropy", "q_mean", "critic_loss")  # logged per epoch beside the env metrics
# Discount: a 2-step horizon. The Nest answers a rate command within ~3 control steps (the
# legs' 60 ms lag), the reward is dense, and the memoryless policy cannot exploit wave
# prediction further ahead, so longer horizons mostly add variance to Q. Chosen on the
# training efficacy (random training seas, not the evaluation trials) of the CPU default
# run, two seeds each: 0.95: 78/76 %, 0.9: 82/81 %, 0.8: 85/84 %, 0.7: 88/86 %, 0.5: 89/88 %,
# 0.3: 88/86.5 % (BENCHMARKS.md).
GAMMA = 0.5
# 120 s episodes at the 50 Hz control rate: each starts from sensor power-on, and the agent learns only from the
# 80 s after the trials' warm-up (nest_stabiliser's info["cold_start"]), so a longer episode wastes less of its
# simulation on the filters' alignment.
EPISODE_STEPS = 6000
LANDER_SUITE = "degraded"  # the lander trains with every degradation drawn per episode (dropouts 10 % per modality)
IMITATION_SHARE = 0.6  # of the run's transitions over which the teacher's weight falls to its floor (agents.ppo.loss)
# The floor: 0.1 for a GPU-sized batch; 1 (no decay) below 256 envs, where the returns of so few envs are too noisy
# a gradient to hold a policy on their own (CPU, 8 envs, the short test task: the greedy distance to the pad after
# 4 s fell from 5.02 m to 2.13 m with the weight held at 1; with it falling to 0, 16 envs lost the teacher's 73 %
# agreement again: agents/ppo/loss.py).


class Recipe(NamedTuple):
    """One agent's training run as train.py drives it."""

    agent: str
    config: Any  # the trainer's config dataclass (recorded in config.json; a resume must rebuild the same)
    init_fn: Callable
    epoch_fn: Callable
    row: Callable[[dict, float], dict]  # (host metrics, epoch seconds) -> the logged row's agent columns
    line: Callable[[dict], str]  # the row's agent part of the progress line
    export: Callable[[Any], Any]  # loop state -> policy object with .save(path)
    headline: tuple[str, str]  # (row column, label) shown on the progress bar
    curve: tuple[tuple[str, str], ...]  # (row column, axis label) per panel of learning_curve.png


def default_size(agent: str, gpu: bool) -> tuple[int, Callable[[int], int]]:
    """(default envs, envs -> default transitions) of an agent on a GPU or a CPU."""
    if agent == "stabiliser":
        return (1024, lambda envs: envs * 25_000) if gpu else (32, lambda envs: 96_000)  # CPU: 3000 steps an env, 20 s past the 40 s warm-up
    return (2048, lambda envs: envs * 2_400) if gpu else (16, lambda envs: 20_480)


def stabiliser_recipe(settings: dict) -> Recipe:
    """The SAC deck stabiliser on `nest_stabiliser` (settings: sea, envs, steps, seed, episode_steps, sensors,
    learn_after, base, residual_scale)."""
    import jax

    from agents.export import actor_policy
    from agents.sac.learner import SACConfig
    from agents.sac.train import SACTrainConfig, make_train
    from nest_mjx.control.stabilisers import linear_form
    from nest_mjx.envs.stabiliser import RESIDUAL_SCALE, make_training_env
    from nest_mjx.sensors.settling import WARMUP_S
    from nest_mjx.sensors.suite import SENSOR_SUITES
    from nest_mjx.sharding import divisible
    from nest_mjx.sim.simulator import SimConfig

    envs = settings["envs"]
    wide = envs >= 256  # a GPU-sized batch: one env step feeds several large-batch updates
    batch = 1024 if wide else 256
    config = SACTrainConfig(
        num_envs=envs,
        total_env_steps=settings["steps"],
        warmup_steps=min(10 * envs * 10, settings["steps"] // 10),
        updates_per_step=4 if wide else 8,
        steps_per_update=1,
        # rows (capacity + the scratch row) that split evenly over the devices; on one device, as given
        buffer_capacity=divisible(max(min(2_000_000, settings["steps"]), 2 * batch) + 1, jax.device_count()) - 1,
        steps_per_epoch=max(10, min(100, 50_000 // envs)) // 2 * 2,
        seed=settings["seed"],
        sac=SACConfig(batch_size=batch, init_alpha=0.1, gamma=GAMMA),
    )
    base = None if settings["base"] == "none" else settings["base"]
    sim_config = SimConfig(sensors=SENSOR_SUITES[settings["sensors"]], backend=settings.get("backend", "auto"))
    env = make_training_env(settings["sea"], settings["episode_steps"], sim_config,
                            learn_after_s=settings["learn_after"], base=base,
                            residual_scale=settings.get("residual_scale", RESIDUAL_SCALE))  # none without a base
    init_fn, epoch_fn = make_train(env, config)

    def row(m: dict, elapsed: float) -> dict:
        scored = m["env/scored"]  # the share of the epoch's steps past the warm-up after power-on, as the trials score
        deck, nest, below = (m[f"env/{k}"] / scored if scored > 0 else math.nan
                             for k in ("deck_tilt_deg", "nest_tilt_deg", "below_1deg"))
        return {
            "steps_per_s": config.env_steps_per_epoch / elapsed,
            "efficacy_pct": 100.0 * (1.0 - nest / deck) if deck > 0 else math.nan,
            "below_1deg_pct": 100.0 * below, "nest_tilt_deg": nest, "deck_tilt_deg": deck, "scored_pct": 100.0 * scored,
            "reward": m["reward"], "nonfinite_total": int(m["nonfinite_total"]), **{k: m[k] for k in SAC_DIAGNOSTICS},
        }

    def line(r: dict) -> str:
        scored = (f"efficacy {r['efficacy_pct']:.1f} %  below 1 deg {r['below_1deg_pct']:.1f} %  Nest {r['nest_tilt_deg']:.3f} deg"
                  if r["scored_pct"] > 0 else f"efficacy n/a (no env {WARMUP_S:g} s past power-on yet)")
        return (f"{scored}  non-finite {r['nonfinite_total']}  alpha {r['alpha']:.2g}  entropy {r['entropy']:.2f}  "
                f"Q {r['q_mean']:.1f}")

    def export(state: Any) -> Any:
        ts = state.train_state
        if base is None:
            return actor_policy(ts.actor, ts.normalizer, config.sac.activation, config.sac.obs_clip)
        scale = env.unwrapped.residual_scale
        return actor_policy(ts.actor, ts.normalizer, config.sac.activation, config.sac.obs_clip, -scale, scale,
                            linear_form(base, env.unwrapped.sim))

    return Recipe("stabiliser", config, init_fn, epoch_fn, row, line, export, ("efficacy_pct", "efficacy"),
                  (("efficacy_pct", "training efficacy (%)"),))


def lander_recipe(settings: dict) -> Recipe:
    """The PPO lander on `nest_landing` over the deck the stabiliser file `settings["stabiliser"]` holds level."""
    from agents.export import lander_policy
    from agents.ppo.fusion import FusionConfig
    from agents.inference import Policy
    from agents.ppo.loss import PPOConfig
    from eval import policy_stabiliser
    from agents.ppo.train import PPOTrainConfig, make_train
    from nest_mjx.envs.autoreset import LandingAutoReset
    from nest_mjx.envs.landing import NestLandingEnv
    from nest_mjx.sim.simulator import SimConfig

    envs = settings["envs"]
    wide = envs >= 256
    rollout = 16
    config = PPOTrainConfig(
        num_envs=envs, rollout_steps=rollout, total_env_steps=settings["steps"], seed=settings["seed"],
        ppo=PPOConfig(minibatches=8 if wide else 4, imitation_steps=max(1, int(IMITATION_SHARE * settings["steps"])),
                      imitation_floor=0.1 if wide else 1.0,
                      fusion=FusionConfig(spec=LanderSpec(memory=MEMORY_FLAGS.index(settings["memory"])))),
    )
    stabiliser = policy_stabiliser(Policy.load(settings["stabiliser"]))
    env = LandingAutoReset(NestLandingEnv(sea=settings["sea"], stabiliser=stabiliser, suite=settings["suite"],
                                          config=SimConfig(backend=settings.get("backend", "auto"))))
    init_fn, epoch_fn = make_train(env, config)

    def row(m: dict, elapsed: float) -> dict:
        return {
            "steps_per_s": config.env_steps_per_epoch / elapsed, "episodes": int(m["episodes"]),
            "landed_pct": m["landed_pct"], "final_distance_m": m["final_distance_m"],
            "center_distance_m": m["center_distance_m"], "mission_time_s": m["mission_time_s"],
            "reward": m["reward"], "entropy": m["entropy"], "teacher_agreement": m["teacher_agreement"],
            "imitation_weight": m["imitation_weight"], "nonfinite_total": int(m["nonfinite_total"]),
        }

    def line(r: dict) -> str:
        return (f"landed {r['landed_pct']:.0f} % of {r['episodes']}  final distance {r['final_distance_m']:.2f} m  "
                f"centre {r['center_distance_m']:.2f} m  time {r['mission_time_s']:.1f} s  "
                f"teacher {100 * r['teacher_agreement']:.0f} %  entropy {r['entropy']:.2f}  non-finite {r['nonfinite_total']}")

    return Recipe("lander", config, init_fn, epoch_fn, row, line,
                  lambda state: lander_policy(state.params, state.nav_norm, config.ppo.fusion),
                  ("landed_pct", "landed"),
                  (("landed_pct", "landed (%)"), ("center_distance_m", "centre distance (m)"),
                   ("mission_time_s", "mission time (s)"), ("final_distance_m", "final distance to the pad (m)"),
                   ("teacher_agreement", "agrees with the teacher")))


RECIPES = {"stabiliser": stabiliser_recipe, "lander": lander_recipe}


SEAS = ("calm", "moderate", "rough", "mixed")
CHECKPOINT_SECONDS = 120.0  # default wall time between checkpoints (the replay buffer makes them large)
#: a run keeps them; --resume may only repeat them
RECORDED_FLAGS = ("sea", "envs", "steps", "seed", "sensors", "learn_after", "base", "residual_scale", "stabiliser",
                  "memory")
ROOT = os.path.dirname(os.path.abspath(__file__))
SHIPPED_STABILISER = os.path.join(ROOT, "weights", "stabiliser.npz")
AGENT_CHOICES = (*AGENTS, "all")
MEMORY_FLAGS = ("off", *MEMORY_KINDS[1:])  # --memory, in the order of LanderSpec.memory


def _parser() -> OneLineParser:
    parser = OneLineParser(prog="train.py", description=__doc__.splitlines()[0])
    parser.add_argument("--agent", choices=AGENT_CHOICES, help="what to train (default all: the stabiliser, then the "
                        "lander on it; --resume keeps the run's own)")
    parser.add_argument("--stabiliser", metavar="PATH", help="the lander lands on this stabiliser policy file (--agent "
                        "lander; default weights/stabiliser.npz)")
    parser.add_argument("--sea", choices=SEAS, help="sea-state band to train on (default rough)")
    parser.add_argument("--envs", type=positive_int, help="parallel envs (default: stabiliser 1024 on a GPU, 32 on a CPU; "
                        "lander 2048 and 16; on a CPU at most 192 and 32)")
    parser.add_argument("--steps", type=positive_int, help="env transitions in all (default: sized to the machine)")
    parser.add_argument("--seed", type=seed, help="(default 0)")
    parser.add_argument("--out", help="run folder (default runs/<agent>-<sea>-<time>, runs/<sea>-<time> for all)")
    parser.add_argument("--resume", metavar="DIR", help="continue the run in DIR from its checkpoint")
    parser.add_argument("--max-minutes", type=positive_float, metavar="M",
                        help="stop after the epoch that passes M minutes of wall time, checkpointed and exported")
    parser.add_argument("--sensors", choices=SENSOR_SUITE_NAMES,
                        help="the simulator's sensor suite (default as-built; --resume keeps the run's own)")
    parser.add_argument("--learn-after", type=nonnegative_float, metavar="S",
                        help="the stabiliser learns only from steps S s or more after its sensors' power-on (default "
                        "40, the trials' warm-up; --resume keeps the run's own)")
    parser.add_argument("--base", choices=("none", *RESIDUAL_BASES),
                        help="the stabiliser learns a residual on this tuned baseline's command (default none: it "
                        "commands the platform itself; --resume keeps the run's own)")
    parser.add_argument("--residual-scale", type=residual_scale, metavar="S",
                        help="with --base: the residual's reach, its action in [-1, 1] times S added to the base's "
                        "command in [-1, 1] (default 0.25, nest_mjx.envs.stabiliser.RESIDUAL_SCALE; --resume keeps "
                        "the run's own)")
    parser.add_argument("--memory", choices=MEMORY_FLAGS,
                        help="the lander's memory: latent, the previous decision's latent as one more token; frames, "
                        "the previous decision's images beside the new ones (default off; --resume keeps the run's own)")
    parser.add_argument("--backend", choices=BACKEND_NAMES, help=BACKEND_HELP)
    parser.add_argument("--checkpoint-every", type=finite_float, default=CHECKPOINT_SECONDS, metavar="S",
                        help=f"seconds of wall time between checkpoints (default {CHECKPOINT_SECONDS:g}; 0: every epoch)")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress bar (it goes to stderr, and only where stderr is a terminal)")
    return parser


def _settings(args: argparse.Namespace, parser: OneLineParser) -> tuple[dict, str]:
    """A single-agent run's settings and folder: from the old run on --resume, else from the flags and the machine."""
    if args.resume:
        return _recorded(args.resume, args, parser), args.resume
    agent = args.agent or "stabiliser"
    sea = args.sea or "rough"
    folder = args.out or os.path.join("runs", f"{agent}-{sea}-{time.strftime('%Y%m%d-%H%M%S')}")
    return _new_settings(agent, args, parser, folder, args.stabiliser or SHIPPED_STABILISER), folder


def _recorded(folder: str, args: argparse.Namespace, parser: OneLineParser) -> dict:
    """The settings in an agent's run folder, refusing flags that differ from them."""
    config_path = os.path.join(folder, "config.json")
    if not os.path.isfile(config_path) or not os.path.isfile(os.path.join(folder, "checkpoint.npz")):
        parser.error(f"--resume {args.resume!r} holds no config.json and checkpoint.npz to continue from")
    with open(config_path, encoding="utf-8") as f:
        recorded = json.load(f)
    recorded.setdefault("agent", "stabiliser")  # a run from before --agent: the stabiliser's
    if recorded["agent"] == "lander":
        recorded.setdefault("memory", "off")  # a run from before --memory: memoryless, the only lander then
        if recorded["memory"] == "on":
            recorded["memory"] = "latent"  # a run from before --memory frames: "on" was the latent memory
    if recorded["agent"] == "stabiliser":
        recorded.setdefault("sensors", "as-built")  # a run from before --sensors: the only suite then
        recorded.setdefault("learn_after", 0.0)  # a run from before --learn-after learned from every step
        recorded.setdefault("base", "none")  # a run from before --base commanded the platform itself
        if recorded["base"] != "none":
            from nest_mjx.envs.stabiliser import RESIDUAL_SCALE

            recorded.setdefault("residual_scale", RESIDUAL_SCALE)  # a residual from before --residual-scale: that reach
    import jax

    recorded.setdefault("backend", "jax")  # a run from before --backend: MJX's JAX implementation, the only one then
    if args.backend is not None and _backend(args.backend, parser) != recorded["backend"]:
        parser.error(f"--backend {args.backend}: the run in {args.resume!r} steps with {recorded['backend']!r} "
                     "(--resume keeps the run's settings)")
    if recorded.setdefault("devices", 1) != jax.device_count():  # its envs and replay rows split over that many
        parser.error(f"--resume {args.resume!r}: the run trains on {recorded['devices']} devices and JAX sees "
                     f"{jax.device_count()}; resume it on {recorded['devices']} (CUDA_VISIBLE_DEVICES)")
    for flag in RECORDED_FLAGS:  # silently ignored otherwise: the run goes on with its own
        given = getattr(args, flag)
        if flag == "memory" and recorded["agent"] == "stabiliser" and os.path.abspath(folder) != os.path.abspath(args.resume):
            continue  # the lander's, given to a resumed `all`: its lander's folder checks it
        if given is not None and given != recorded.get(flag):
            name = flag.replace("_", "-")
            why = f"trains with {recorded[flag]!r}" if flag in recorded else f"({recorded['agent']}) takes no --{name}"
            parser.error(f"--{name} {given}: the run in {args.resume!r} {why} (--resume keeps the run's settings)")
    return recorded


def _new_settings(agent: str, args: argparse.Namespace, parser: OneLineParser, folder: str, stabiliser: str) -> dict:
    """A new run's settings for one agent, sized to the machine unless the flags say otherwise."""
    import jax

    gpu = jax.devices()[0].platform == "gpu"
    default_envs, default_steps = default_size(agent, gpu)
    envs = args.envs or default_envs
    if not gpu and envs > CPU_MAX_ENVS[agent]:
        parser.error(f"--envs {envs}: the {agent} on a CPU at most {CPU_MAX_ENVS[agent]} (XLA:CPU hangs in a wider "
                     "batched step; docs/xla_cpu_batch_hang.py)")
    if envs % jax.device_count():
        parser.error(f"--envs {envs}: the envs must split evenly over the {jax.device_count()} devices")
    steps = args.steps or default_steps(envs)
    if steps < envs:
        parser.error(f"--steps {steps} is less than one step of {envs} envs")
    _check_new_folder(folder, parser)
    common = {"agent": agent, "sea": args.sea or "rough", "envs": envs, "steps": steps, "seed": args.seed or 0,
              "devices": jax.device_count(), "backend": _backend(args.backend or "auto", parser)}
    if agent == "stabiliser":
        from nest_mjx.envs.stabiliser import RESIDUAL_SCALE
        from nest_mjx.sensors.settling import WARMUP_S

        learn_after = WARMUP_S if args.learn_after is None else args.learn_after
        residual = {"residual_scale": args.residual_scale or RESIDUAL_SCALE} if args.base not in (None, "none") else {}
        return common | residual | {"episode_steps": EPISODE_STEPS, "sensors": args.sensors or "as-built",
                                    "learn_after": learn_after, "base": args.base or "none",
                                    "device": jax.devices()[0].device_kind}
    return common | {"stabiliser": stabiliser, "suite": LANDER_SUITE, "memory": args.memory or "off",
                     "device": jax.devices()[0].device_kind}


def _backend(name: str, parser: OneLineParser) -> str:
    """The MJX implementation `--backend name` runs ("auto" resolved), or a one-line error where it is not installed."""
    from nest_mjx.sim.config import resolve_backend

    try:
        return resolve_backend(name)
    except ValueError as err:
        parser.error(f"--backend {name}: {err}")


def _check_new_folder(folder: str, parser: OneLineParser) -> None:
    """Refuse a new run's folder where it holds a run already or lies under a file (it could never be made)."""
    if os.path.exists(os.path.join(folder, "checkpoint.npz")):
        parser.error(f"{folder!r} already holds a run; use --resume {folder} or another --out")
    above = os.path.abspath(folder)
    while not os.path.exists(above):
        above = os.path.dirname(above)
    if not os.path.isdir(above):
        parser.error(f"the run folder {folder!r} cannot be made: {above!r} is a file")


def _plan(args: argparse.Namespace, parser: OneLineParser) -> list[tuple[dict, str, bool]]:
    """(settings, folder, resumed) of every agent run this call trains, in order."""
    if args.resume and args.out and os.path.abspath(args.out) != os.path.abspath(args.resume):
        parser.error(f"--out {args.out!r}: --resume continues the run in {args.resume!r}, in place")
    if args.stabiliser and args.agent in (None, "all", "stabiliser") and not (args.resume and args.agent is None):
        parser.error(f"--stabiliser {args.stabiliser!r} is for --agent lander (all trains its own stabiliser)")
    if args.sensors and args.agent == "lander":
        parser.error(f"--sensors {args.sensors} is the stabiliser's sensor suite; the lander trains with as-built sensors")
    if args.learn_after is not None and args.agent == "lander":
        parser.error(f"--learn-after {args.learn_after:g} is the stabiliser's; the lander learns from every decision")
    if args.base is not None and args.agent == "lander":
        parser.error(f"--base {args.base} is the stabiliser's; the lander lands on --stabiliser's policy file")
    if args.memory is not None and args.agent == "stabiliser":
        parser.error(f"--memory {args.memory} is the lander's; the stabiliser is an MLP on each observation")
    if args.residual_scale is not None and args.agent == "lander":
        parser.error(f"--residual-scale {args.residual_scale:g} is the stabiliser's residual's reach")
    if args.residual_scale is not None and not args.resume and args.base in (None, "none"):
        parser.error(f"--residual-scale {args.residual_scale:g} scales a residual: it needs --base (e.g. --base pid_ff)")
    if args.resume and os.path.isfile(os.path.join(args.resume, "config.json")):  # a single agent's run
        settings, folder = _settings(args, parser)
        if args.agent not in (None, settings["agent"]):
            parser.error(f"--agent {args.agent}: the run in {args.resume!r} trains the {settings['agent']}")
        return [(settings, folder, True)]
    if args.agent in ("stabiliser", "lander"):
        if args.resume:
            parser.error(f"--resume {args.resume!r} holds no config.json and checkpoint.npz to continue from")
        settings, folder = _settings(args, parser)
        if args.agent == "lander":
            _check_stabiliser(settings["stabiliser"], parser)
        return [(settings, folder, False)]
    parent = args.resume or args.out or os.path.join("runs", f"{args.sea or 'rough'}-{time.strftime('%Y%m%d-%H%M%S')}")
    if args.resume and not any(os.path.isfile(os.path.join(parent, a, "config.json")) for a in AGENTS):
        parser.error(f"--resume {args.resume!r} holds no config.json and checkpoint.npz to continue from")
    if not args.resume:
        _check_new_folder(parent, parser)  # a single agent's run, or a file: not the parent of a new one
    plan = []
    for agent in AGENTS:
        folder = os.path.join(parent, agent)
        if args.resume and os.path.isfile(os.path.join(folder, "config.json")):
            settings = _recorded(folder, args, parser)
            if not _finished(os.path.join(folder, "checkpoint.npz")):
                plan.append((settings, folder, True))
        else:
            stabiliser = os.path.join(parent, "stabiliser", "policy.npz")
            plan.append((_new_settings(agent, args, parser, folder, stabiliser), folder, False))
    return plan


def _finished(checkpoint: str) -> bool:
    """Whether the checkpoint is the last of its run (its final save, or the stop at --max-minutes)."""
    from agents.core.checkpoint import checkpoint_extra

    try:
        return bool(checkpoint_extra(checkpoint).get("finished", False))
    except (OSError, ValueError):
        return False


def _check_stabiliser(path: str, parser: OneLineParser) -> None:
    """Refuse a --stabiliser that is not a stabiliser policy file (eval.py's check)."""
    from eval import _load_policy

    _load_policy(parser, path, "--stabiliser")


def _code_differences(recorded: dict, config: object) -> list[str]:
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


STABILISER_CURVE = (("efficacy_pct", "training efficacy (%)"),)


def _plot(rows: list[dict], folder: str, curve: tuple[tuple[str, str], ...] = STABILISER_CURVE,
          title: str = "SAC deck stabiliser") -> str | None:
    """Write learning_curve.png (a panel per (column, label) of `curve` against wall time); or, where matplotlib
    cannot be imported, write nothing and return why."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as err:
        return f"learning_curve.png skipped: matplotlib cannot be imported ({err}); pip install matplotlib"
    fig, axes = plt.subplots(len(curve), 1, figsize=(6, 1.5 + 2.5 * len(curve)), sharex=True, squeeze=False)
    for ax, (column, label) in zip(axes[:, 0], curve):
        ax.plot([r["wall_s"] for r in rows], [r[column] for r in rows], marker=".")  # sparse: epochs without an ending
        ax.set_ylabel(label)
    axes[-1, 0].set_xlabel("wall time (s)")
    axes[0, 0].set_title(title)
    fig.tight_layout()
    write_atomically(os.path.join(folder, "learning_curve.png"), lambda f: fig.savefig(f, format="png", dpi=100), "wb")
    plt.close(fig)
    return None


TITLES = {"stabiliser": "SAC deck stabiliser", "lander": "PPO lander (multimodal Transformer)"}


def main(argv: list[str] | None = None) -> int:
    """Parse, plan, then train every planned agent run in order; exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.checkpoint_every < 0:
        parser.error(f"--checkpoint-every {args.checkpoint_every:g}: expected seconds >= 0")
    from nest_mjx.sharding import initialize_distributed

    use_compilation_cache()
    import_mjx_quietly()
    initialize_distributed()  # a multi-host launch (README): every host's devices join one mesh
    plan = _plan(args, parser)
    if not plan:
        print(f"train.py: every agent of the run in {args.resume!r} has finished; nothing to continue")
        return 0
    for settings, folder, resumed in plan:
        status = _train(settings, folder, resumed, args, parser)
        if status:
            return status
    return 0


def _recipe(settings: dict, folder: str, resumed: bool, parser: OneLineParser) -> Recipe:
    """The agent's trainer from its settings; a setting or a code change that cannot train (exactly) is refused."""
    from nest_mjx.sensors.suite import SENSOR_SUITES

    if settings["agent"] not in RECIPES:
        parser.error(f"agent {settings['agent']!r} (config.json) is not one of {AGENTS}")
    if settings["agent"] == "stabiliser" and settings["sensors"] not in SENSOR_SUITES:
        parser.error(f"sensors {settings['sensors']!r} (config.json) is not in nest_mjx.sensors.suite.SENSOR_SUITES "
                     f"{tuple(SENSOR_SUITES)}")
    if settings["agent"] == "lander" and os.path.isfile(settings["stabiliser"]):
        _check_stabiliser(settings["stabiliser"], parser)
    recipe = RECIPES[settings["agent"]](settings)
    differences = _code_differences(settings.get("train_config", {}), recipe.config) if resumed else []
    if differences:
        parser.error(f"--resume {folder!r}: config.json was written by another version of the code, which "
                     f"trained with other settings ({'; '.join(differences)}); it cannot continue exactly")
    return recipe


def _learning_note(settings: dict) -> str | None:
    """A note where a stabiliser run is too short for any env to pass --learn-after (it would learn nothing)."""
    if settings["agent"] != "stabiliser":
        return None
    from nest_mjx.sim.simulator import SimConfig

    seconds = settings["steps"] // settings["envs"] * SimConfig().control_dt
    if seconds > settings["learn_after"]:
        return None
    return (f"note: each env runs {seconds:g} s, never past --learn-after {settings['learn_after']:g} s after power-on: "
            "the stabiliser will learn nothing (more --steps, fewer --envs or a smaller --learn-after)")


def _train(settings: dict, folder: str, resumed: bool, args: argparse.Namespace, parser: OneLineParser) -> int:
    """One agent's run: build, restore on resume, train with progress and checkpoints, export; exit status."""
    import jax

    from agents.core.checkpoint import load_checkpoint, save_checkpoint

    start = time.perf_counter()
    recipe = _recipe(settings, folder, resumed, parser)
    config = recipe.config
    key = jax.random.PRNGKey(settings["seed"])
    checkpoint = os.path.join(folder, "checkpoint.npz")
    rows: list[dict] = []
    if not resumed:
        state = recipe.init_fn(key)
    else:  # the checkpoint is the whole state: the initial state's shapes suffice, its program is not compiled
        try:
            state, extra = load_checkpoint(checkpoint, jax.eval_shape(recipe.init_fn, key))
        except (OSError, ValueError) as err:  # a torn file, or one from another version of the code
            parser.error(f"--resume {folder!r}: {err}")
        rows = extra.get("rows", [])
        saved_steps, logged_steps = int(state.env_steps), (rows[-1]["env_steps"] if rows else 0)
        if saved_steps != logged_steps:  # a checkpoint from before the fix: its state ran ahead of its rows
            parser.error(f"--resume {folder!r}: the checkpoint holds {saved_steps} steps but its metrics end at "
                         f"{logged_steps}; it cannot continue exactly (start a new run)")
    if jax.device_count() > 1:  # data-parallel: the envs and the replay rows split over the devices (nest_mjx.sharding)
        from nest_mjx.sharding import data_mesh, place

        replay = (config.buffer_capacity + 1,) if hasattr(config, "buffer_capacity") else ()  # SAC's rows + scratch row
        state = place(state, data_mesh(), (config.num_envs, *replay))
    try:
        prepare_folder(folder)
        if not resumed:
            write_atomically(os.path.join(folder, "config.json"), lambda f: json.dump(
                settings | {"train_config": dataclasses.asdict(config)}, f, indent=2, default=str))
    except OSError as err:
        parser.error(f"cannot write the run folder: {err}")
    log = open(os.path.join(folder, "log.txt"), "a", encoding="utf-8")

    # Epochs with an ETA on stderr (off with --quiet or where stderr is no terminal); stdout and the log are unchanged.
    bar = tqdm(total=config.num_epochs, initial=len(rows), unit="epoch", desc=f"training the {recipe.agent}",
               file=sys.stderr, disable=True if args.quiet else None, dynamic_ncols=True)

    def say(line: str) -> None:
        tqdm.write(line, file=sys.stdout)  # clears the bar, prints the line, redraws the bar
        sys.stdout.flush()
        log.write(line + "\n")
        log.flush()

    saved_epochs = len(rows) if resumed else None  # what the checkpoint on disk holds

    def save(finished: bool = False) -> str | None:
        """The checkpoint, metrics.csv, policy.npz and learning_curve.png of the state after the last logged epoch,
        each atomically; returns why the figure was skipped, if it was."""
        nonlocal saved_epochs
        save_checkpoint(checkpoint, state, {"rows": rows, "finished": finished})
        saved_epochs = len(rows)
        if rows:
            write_atomically(os.path.join(folder, "metrics.csv"), lambda f: _write_rows(f, rows))
        write_atomically(os.path.join(folder, "policy.npz"), recipe.export(state).save, "wb")
        return _plot(rows, folder, recipe.curve, TITLES[recipe.agent]) if rows else None

    what = (f"sensors {settings['sensors']}" if recipe.agent == "stabiliser"
            else f"on the stabiliser {settings['stabiliser']}, render suite {settings['suite']}")
    say(f"training the {recipe.agent} on {settings['sea']} seas, {what}: {config.num_envs} envs, "
        f"{config.total_env_steps} transitions, {config.num_epochs} epochs, on {settings['device']} (MJX backend "
        f"{settings.get('backend', 'jax')}); run folder {folder}")
    if (note := _learning_note(settings)) is not None:
        say(note)
    first_epoch = len(rows)
    if resumed:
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
            state, metrics = recipe.epoch_fn(state)
            fault_point("epoch")  # the epoch is in flight here (dispatched, not finished)
            m = {k: v.item() for k, v in jax.device_get(metrics).items()}
            elapsed = time.perf_counter() - tick
            row = {"epoch": epoch + 1, "env_steps": int(m["env_steps"]),
                   "wall_s": (rows[-1]["wall_s"] if rows else 0.0) + elapsed} | recipe.row(m, elapsed)
            rows.append(row)
            bar.update(1)
            column, label = recipe.headline
            bar.set_postfix_str(f"{label} {row[column]:.1f} %", refresh=False)
            eta = (config.num_epochs - epoch - 1) * elapsed
            say(f"epoch {epoch + 1}/{config.num_epochs}  {row['env_steps']} steps  {row['steps_per_s']:.0f} steps/s  "
                f"{recipe.line(row)}  ETA {eta:.0f} s")
            if interrupted:
                break
            if epoch + 1 < config.num_epochs and time.perf_counter() - last_save >= args.checkpoint_every:
                save()
                last_save = time.perf_counter()
            if args.max_minutes and time.perf_counter() - start > 60.0 * args.max_minutes:
                say(f"stopping the {recipe.agent} at the {args.max_minutes:g}-minute limit after {row['env_steps']} steps")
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
        skipped = save(finished=True)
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
