"""What train.py needs of each agent: its default size on this machine, its trainer, its logged row and its export.

`train.py` runs one generic loop (progress, checkpoints, exact resume, the learning
curve) over a `Recipe`: the SAC deck stabiliser (`stabiliser_recipe`) or the PPO lander
on the stabilised deck (`lander_recipe`). A recipe is built from the run's recorded
settings alone, so a resumed run rebuilds exactly the trainer that wrote the checkpoint.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

AGENTS = ("stabiliser", "lander")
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
LANDER_SUITE = "degraded"  # the lander trains with every degradation drawn per episode (dropouts 10 % per modality)
IMITATION_SHARE = 0.6  # of the run's transitions over which the teacher's weight falls to zero (agents.ppo)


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
        return (1024, lambda envs: envs * 25_000) if gpu else (32, lambda envs: 40_000)
    return (2048, lambda envs: envs * 2_400) if gpu else (16, lambda envs: 30_720)


def stabiliser_recipe(settings: dict) -> Recipe:
    """The SAC deck stabiliser on `nest_stabiliser` (settings: sea, envs, steps, seed, episode_steps, sensors)."""
    from agents.export import actor_policy
    from agents.sac import SACConfig
    from agents.sac_train import SACTrainConfig, make_train
    from nest_mjx.envs.stabiliser import make_training_env
    from nest_mjx.sensors.suite import SENSOR_SUITES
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
        buffer_capacity=max(min(2_000_000, settings["steps"]), 2 * batch),
        steps_per_epoch=max(10, min(100, 50_000 // envs)) // 2 * 2,
        seed=settings["seed"],
        sac=SACConfig(batch_size=batch, init_alpha=0.1, gamma=GAMMA),
    )
    env = make_training_env(settings["sea"], settings["episode_steps"], SimConfig(sensors=SENSOR_SUITES[settings["sensors"]]))
    init_fn, epoch_fn = make_train(env, config)

    def row(m: dict, elapsed: float) -> dict:
        deck, nest = m["env/deck_tilt_deg"], m["env/nest_tilt_deg"]
        return {
            "steps_per_s": config.env_steps_per_epoch / elapsed,
            "efficacy_pct": 100.0 * (1.0 - nest / deck) if deck > 0 else math.nan,
            "below_1deg_pct": 100.0 * m["env/below_1deg"], "nest_tilt_deg": nest, "deck_tilt_deg": deck,
            "reward": m["reward"], "nonfinite_total": int(m["nonfinite_total"]), **{k: m[k] for k in SAC_DIAGNOSTICS},
        }

    def line(r: dict) -> str:
        return (f"efficacy {r['efficacy_pct']:.1f} %  below 1 deg {r['below_1deg_pct']:.1f} %  Nest {r['nest_tilt_deg']:.3f} deg  "
                f"non-finite {r['nonfinite_total']}  alpha {r['alpha']:.2g}  entropy {r['entropy']:.2f}  Q {r['q_mean']:.1f}")

    def export(state: Any) -> Any:
        ts = state.train_state
        return actor_policy(ts.actor, ts.normalizer, config.sac.activation, config.sac.obs_clip)

    return Recipe("stabiliser", config, init_fn, epoch_fn, row, line, export, ("efficacy_pct", "efficacy"),
                  (("efficacy_pct", "training efficacy (%)"),))


def lander_recipe(settings: dict) -> Recipe:
    """The PPO lander on `nest_landing` over the deck the stabiliser file `settings["stabiliser"]` holds level."""
    from agents.export import lander_policy
    from agents.inference import Policy
    from agents.jax_policy import policy_stabiliser
    from agents.ppo import PPOConfig
    from agents.ppo_train import PPOTrainConfig, make_train
    from nest_mjx.envs.autoreset import LandingAutoReset
    from nest_mjx.envs.landing import NestLandingEnv

    envs = settings["envs"]
    wide = envs >= 256
    rollout = 16
    config = PPOTrainConfig(
        num_envs=envs, rollout_steps=rollout, total_env_steps=settings["steps"], seed=settings["seed"],
        ppo=PPOConfig(minibatches=8 if wide else 4, imitation_steps=max(1, int(IMITATION_SHARE * settings["steps"]))),
    )
    stabiliser = policy_stabiliser(Policy.load(settings["stabiliser"]))
    env = LandingAutoReset(NestLandingEnv(sea=settings["sea"], stabiliser=stabiliser, suite=settings["suite"]))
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
                   ("mission_time_s", "mission time (s)")))


RECIPES = {"stabiliser": stabiliser_recipe, "lander": lander_recipe}

__all__ = ["AGENTS", "CPU_MAX_ENVS", "EPISODE_STEPS", "GAMMA", "LANDER_SUITE", "RECIPES", "Recipe", "default_size"]
