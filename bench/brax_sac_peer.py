"""Brax's own SAC beside ours on `nest_stabiliser`, in one process on one device: speed, learning, final policies.

    python bench/brax_sac_peer.py [--envs N] [--steps N | --minutes M] [--sea mixed] [--seed 0]
                                  [--trainers ours brax] [--cold-start mask|store] [--precision networks|everything]
                                  [--stock-brax] [--thresholds 85 90] [--smooth 10] [--no-breakdown]
                                  [--paper] [--paper-duration 60] [--json FILE]

Both trainers step the env train.py builds for `--agent stabiliser --sea mixed` (`make_training_env`:
6000-step episodes, fresh-sea auto-reset, staggered first episodes) with train.py's SAC settings for
the env count (`train.stabiliser_recipe`). Ours runs as train.py runs it, `--steps` transitions or
`--minutes` of wall time (stopping after the epoch past it, compile included, as `--max-minutes`);
Brax's `sac.train` then runs as many transitions. It gets an identity `wrap_env_fn`, so it steps the
same env rather than its own `AutoResetWrapper` (which would replay each env's first sea;
`wrap_env=False` would do the same, but Brax 0.14.2's train() then fails on an unbound `rng`), and a
one-step stand-in for its evaluator (`_NoEval`). Its networks are sized like ours (`brax_networks`)
and their matmuls run in full float32 (`jax.default_matmul_precision("highest")` around their
apply functions, as ours set HIGHEST per call; `--precision everything` puts the whole run,
simulator included, under it). train() takes neither an initial alpha nor a target entropy: both
are patched to ours (`matched_brax`; `--stock-brax`: Brax's 1.0 and -action_size / 2).

Learning is measured alike for both by `EfficacyTap`, the outermost wrapper: it sums the step
metrics train.py's efficacy reads over the valid transitions and hands them to the host every
train.py epoch (steps_per_epoch batched steps) through jax.debug.callback, where they are
stamped with the time; for ours each window is its epoch (the record keeps the largest
difference). `train_s` leaves compilation out (the tracing, lowering and XLA compile durations
JAX reports through jax.monitoring), `wall_s` keeps it. Per threshold: the first window at or
above it (bench/run.py's rule for train.py's epochs), in wall and train seconds, and the first
trailing efficacy over `--smooth` windows at or above it, in train seconds. `--no-breakdown`
skips timing the parts apart (env step, updates, replay insert + normaliser); `--paper` scores
both final policies on the paper's 15 trials, side by side in one run (the stabiliser alone,
`--paper-duration` s after the 40 s warm-up, as `eval.py --mission off`). `--json FILE` also
writes the two policies beside it (FILE's stem + `_ours.npz`, `_brax.npz`).

What cannot be made equal is listed in `UNEQUAL` (printed, and in the record).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import math
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs.base import Env, State, Wrapper

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from timing import timed  # noqa: E402  (bench/ is on sys.path when run as a script)
from eval import git_commit, policy_stabiliser  # noqa: E402
from train import EPISODE_STEPS, default_size, stabiliser_recipe  # noqa: E402
from nest_mjx.evaluation.metrics import efficacy_pct  # noqa: E402

UNEQUAL = (
    "cold start: ours stores no transition from a state in the 40 s after sensor power-on (info['cold_start']) and "
    "leaves it out of the normaliser, so its first update waits for the first 40 s (2000 batched steps) and then "
    "warmup_steps stored transitions; Brax stores every transition and normalises every observation. --cold-start "
    "mask (default): those transitions read as truncated, which Brax's critic loss ignores (its actor and alpha "
    "losses and its normaliser still see them, and they take their share of every batch), and Brax's prefill "
    "(min_replay_size) spans the 40 s and the warm-up, so it first updates about when ours does; --cold-start "
    "store: as Brax ships, learning from every transition after a prefill of warmup_steps",
    "warm-up: ours acts uniformly at random (zero rates in the cold start) until it learns; Brax's prefill acts "
    "with its untrained policy's samples",
    "actor head: ours has a mean and a log-std head (init x0.01, log-std squashed into [-5, 2]); Brax one output "
    "layer (LeCun init) split into the mean and softplus(.) + 0.001 as the std",
    "update order: ours critic, actor against the new critic, then alpha; Brax alpha, critic, then actor against "
    "the critic before this step. Alpha loss: ours -log_alpha (log pi + target), Brax alpha (-log pi - target)",
    "time limit: ours bootstraps a truncated transition from its true last observation; Brax's critic ignores it",
    "non-finite physics: ours drops the transition; Brax stores it (reward 0, discount 0)",
    "epochs: ours syncs with the host after every epoch (train.py's loop); Brax runs all training as one program",
)
TAP_KEYS = ("nest_tilt_deg", "deck_tilt_deg", "below_1deg", "scored")  # the env metrics train.py's row reads
COMPILE_EVENTS = ("/jax/core/compile/jaxpr_trace_duration", "/jax/core/compile/jaxpr_to_mlir_module_duration",
                  "/jax/core/compile/backend_compile_duration")
_compile_s = [0.0]  # compilation seconds so far in this process


def _on_event(event: str, duration: float, **_: Any) -> None:
    if event in COMPILE_EVENTS:
        _compile_s[0] += duration


jax.monitoring.register_event_duration_secs_listener(_on_event)


def _restore_device_put_replicated() -> None:
    """Brax 0.14.2's SAC calls jax.device_put_replicated, which JAX 0.10 took out of its namespace: JAX's own
    function put back (where it is gone too, a stack on a leading device axis, which pmap shards)."""
    if "device_put_replicated" in vars(jax):
        return
    try:
        from jax._src.api import device_put_replicated
    except ImportError:
        def device_put_replicated(x: Any, devices: list) -> Any:
            return jax.tree.map(lambda a: jnp.stack([jnp.asarray(a)] * len(devices)), x)
    jax.device_put_replicated = device_put_replicated


# --- the env both trainers step -----------------------------------------------------------------------------------
class EfficacyTap(Wrapper):
    """Batched: sums TAP_KEYS, the valid count and the reward over valid transitions, and every `every` batched steps
    calls `sink(step, sums)` on the host (jax.debug.callback), then starts the sums afresh."""

    def __init__(self, env: Env, every: int, sink: Callable[[np.ndarray, np.ndarray], None]) -> None:
        super().__init__(env)
        self.every, self.sink = every, sink

    def reset(self, rng: jax.Array) -> State:
        state = self.env.reset(rng)
        zeros = {"tap": jnp.zeros(len(TAP_KEYS) + 2), "tap_step": jnp.zeros((), jnp.int32)}
        return state.replace(info=state.info | zeros)

    def step(self, state: State, action: jax.Array) -> State:
        info = dict(state.info)
        tap, count = info.pop("tap"), info.pop("tap_step") + 1
        state = self.env.step(state.replace(info=info), action)
        finite = jnp.isfinite(state.reward) & jnp.all(jnp.isfinite(state.obs), -1) & jnp.all(
            jnp.isfinite(state.info["last_obs"]), -1)
        valid = finite & ~state.info["nonfinite"]  # agents.sac.train's validity, as far as the env shows it
        masked = lambda x: jnp.sum(jnp.where(valid, x, 0.0))  # noqa: E731
        tap = tap + jnp.stack([*(masked(state.metrics[k]) for k in TAP_KEYS), masked(1.0), masked(state.reward)])

        def flush(tap: jax.Array) -> jax.Array:
            jax.debug.callback(self.sink, count, tap)
            return jnp.zeros_like(tap)

        tap = jax.lax.cond(count % self.every == 0, flush, lambda t: t, tap)
        return state.replace(info=state.info | {"tap": tap, "tap_step": count})


class ColdStartMask(Wrapper):
    """Batched: a transition from a cold-start state (info['cold_start']) reads as truncated, which Brax's critic loss
    leaves out (`--cold-start mask`)."""

    def step(self, state: State, action: jax.Array) -> State:
        cold = state.info["cold_start"].astype(jnp.float32)
        state = self.env.step(state, action)
        return state.replace(info=state.info | {"truncation": jnp.maximum(state.info["truncation"], cold)})


class _NoEval(Env):
    """A one-step stand-in for Brax's evaluator (learning is read from the training stream, the final policies on the
    paper trials), so it compiles in a blink instead of compiling the simulator again."""

    def __init__(self, obs_size: int, action_size: int) -> None:
        self._sizes = (obs_size, action_size)

    observation_size = property(lambda self: self._sizes[0])
    action_size = property(lambda self: self._sizes[1])
    backend = property(lambda self: "none")

    def reset(self, rng: jax.Array) -> State:
        zero = jnp.zeros(rng.shape[:-1])
        return State(None, jnp.zeros(rng.shape[:-1] + (self._sizes[0],)), zero, zero, {}, {"steps": zero})

    def step(self, state: State, action: jax.Array) -> State:
        return state.replace(done=jnp.ones_like(state.done), info={"steps": state.info["steps"] + 1})


class Curve:
    """The tap's windows as the host receives them: (host time, compile seconds so far, batched step, sums)."""

    def __init__(self) -> None:
        self.windows: list[tuple[float, float, int, np.ndarray]] = []
        self.begin()

    def __call__(self, step: np.ndarray, sums: np.ndarray) -> None:
        self.windows.append((time.perf_counter(), _compile_s[0], int(step), np.asarray(sums, np.float64)))

    def begin(self) -> None:
        self.start, self.compile0 = time.perf_counter(), _compile_s[0]


def efficacy(sums: np.ndarray) -> float:
    """train.py's training efficacy (%) of summed tap windows: 1 - Nest tilt / deck tilt over the scored steps."""
    nest, deck = sums[0], sums[1]
    return float(efficacy_pct(deck, nest)) if deck > 0 else math.nan


def _first(points: list[dict], column: str, threshold: float) -> dict | None:
    """The first point whose `column` is at or above `threshold`."""
    return next((p for p in points if p[column] >= threshold), None)


def summarise(name: str, curve: Curve, envs: int, smooth: int, thresholds: tuple[float, ...],
              learning_from: float) -> tuple[dict, list]:
    """(a trainer's flat summary fields, its curve rows): per threshold the first window at or above it (run.py's rule
    for train.py's epochs) in wall and train seconds, and in train seconds the trailing `smooth`-window efficacy's
    first; the steady throughput (per train second) over the second half of the windows from batched step
    `learning_from` on (the window boundary before the first update); the final trailing efficacy."""
    points, sums = [], [w[3] for w in curve.windows]
    for i, (t, compiled, step, window) in enumerate(curve.windows):
        points.append({"trainer": name, "batched_step": step, "transitions": step * envs, "wall_s": t - curve.start,
                       "train_s": t - curve.start - (compiled - curve.compile0), "efficacy_pct": efficacy(window),
                       "trailing_efficacy_pct": efficacy(np.sum(sums[max(0, i - smooth + 1):i + 1], axis=0)),
                       "reward": window[5] / window[4] if window[4] else math.nan})
    row = {}
    for thr in thresholds:
        hit, trailing = _first(points, "efficacy_pct", thr), _first(points, "trailing_efficacy_pct", thr)
        row |= {f"wall_s_to_{thr:g}pct": hit and hit["wall_s"], f"train_s_to_{thr:g}pct": hit and hit["train_s"],
                f"trailing_train_s_to_{thr:g}pct": trailing and trailing["train_s"]}
    learning = [p for p in points if p["batched_step"] >= learning_from]
    late = learning[(len(learning) - 1) // 2:]
    span = late[-1]["train_s"] - late[0]["train_s"] if len(late) > 1 else 0.0
    done = late[-1]["transitions"] - late[0]["transitions"] if late else 0
    row["steady_transitions_per_s"] = done / span if span > 0 else math.nan
    row["final_trailing_efficacy_pct"] = points[-1]["trailing_efficacy_pct"] if points else math.nan
    return row, points


# --- Brax's SAC, sized and set like ours ---------------------------------------------------------------------------
def _highest(fn: Callable) -> Callable:
    """fn traced under jax.default_matmul_precision('highest'): its matmuls in full float32."""

    @functools.wraps(fn)
    def wrapped(*args: Any) -> Any:
        with jax.default_matmul_precision("highest"):
            return fn(*args)

    return wrapped


def brax_networks(actor_hidden: tuple[int, ...], critic_hidden: tuple[int, ...], obs_clip: float) -> Callable:
    """A Brax `network_factory`: our actor and critic widths, ReLU, normalised observations clipped to +-obs_clip,
    full-float32 matmuls."""
    from brax.training import distribution, networks
    from brax.training.agents.sac.networks import SACNetworks
    from flax import linen

    def factory(observation_size: int, action_size: int, preprocess_observations_fn: Callable) -> SACNetworks:
        clip = lambda obs, params: jnp.clip(preprocess_observations_fn(obs, params), -obs_clip, obs_clip)  # noqa: E731
        policy = networks.make_policy_network(2 * action_size, observation_size, clip, actor_hidden, linen.relu)
        q = networks.make_q_network(observation_size, action_size, clip, critic_hidden, linen.relu)
        return SACNetworks(policy_network=networks.FeedForwardNetwork(policy.init, _highest(policy.apply)),
                           q_network=networks.FeedForwardNetwork(q.init, _highest(q.apply)),
                           parametric_action_distribution=distribution.NormalTanhDistribution(event_size=action_size))

    return factory


@contextlib.contextmanager
def matched_brax(init_alpha: float, target_entropy: float) -> Iterator[None]:
    """Brax's sac.train with our initial alpha and target entropy, which it takes no argument for: its state init
    and its loss factory (whose action_size sets only the target entropy, -action_size / 2) patched meanwhile."""
    from brax.training.agents.sac import train as brax_sac

    init, losses = brax_sac._init_training_state, brax_sac.sac_losses.make_losses

    def init_matched(*args: Any, **kwargs: Any) -> Any:
        state = init(*args, **kwargs)
        return state.replace(alpha_params=jnp.full_like(state.alpha_params, math.log(init_alpha)))

    def losses_matched(**kwargs: Any) -> Any:
        return losses(**(kwargs | {"action_size": -2.0 * target_entropy}))

    brax_sac._init_training_state, brax_sac.sac_losses.make_losses = init_matched, losses_matched
    try:
        yield
    finally:
        brax_sac._init_training_state, brax_sac.sac_losses.make_losses = init, losses


def brax_policy(params: tuple, action_dim: int, obs_clip: float) -> Any:
    """Brax's deterministic policy (tanh of the mean half of its output) as our policy file (`agents.inference`)."""
    from agents.inference import Policy

    normalizer, policy = params
    layers = [policy["params"][f"hidden_{i}"] for i in range(len(policy["params"]))]
    weights = [np.asarray(layer["kernel"], np.float32) for layer in layers]
    biases = [np.asarray(layer["bias"], np.float32) for layer in layers]
    weights[-1], biases[-1] = weights[-1][:, :action_dim], biases[-1][:action_dim]
    return Policy.from_parts(weights, biases, "relu", np.asarray(normalizer.mean, np.float32),
                             np.asarray(normalizer.std, np.float32), obs_clip, np.float32(-1.0), np.float32(1.0))


# --- the two runs --------------------------------------------------------------------------------------------------
def make_env(settings: dict, every: int, curve: Curve, cold_mask: bool = False) -> Env:
    """train.py's training env (its own construction), with the tap outermost (and the cold-start mask for Brax)."""
    from nest_mjx.envs.stabiliser import make_training_env
    from nest_mjx.sensors.suite import SENSOR_SUITES
    from nest_mjx.sim.simulator import SimConfig

    sim = SimConfig(sensors=SENSOR_SUITES[settings["sensors"]])
    env = make_training_env(settings["sea"], settings["episode_steps"], sim, learn_after_s=settings["learn_after"])
    env = EfficacyTap(env, every, curve)
    return ColdStartMask(env) if cold_mask else env


def run_ours(settings: dict, recipe: Any, curve: Curve, minutes: float | None) -> tuple[dict, Any]:
    """agents.sac.train as train.py drives it (an epoch, then its metrics on the host; with `minutes`, stopping after
    the epoch that passes them, as train.py --max-minutes): (result, policy)."""
    from agents.sac.train import make_train

    config = recipe.config
    init_fn, epoch_fn = make_train(make_env(settings, config.steps_per_epoch, curve), config)
    curve.begin()
    state = jax.block_until_ready(init_fn(jax.random.PRNGKey(settings["seed"])))
    epochs, learning_from = [], None
    for i in range(config.num_epochs):
        state, metrics = epoch_fn(state)
        m = {k: v.item() for k, v in jax.device_get(metrics).items()}
        epochs.append(recipe.row(m, 1.0)["efficacy_pct"])
        if learning_from is None and m["updates"] > 0:
            learning_from = i * config.steps_per_epoch  # the start of the epoch it began to update in
        if minutes is not None and time.perf_counter() - curve.start > 60.0 * minutes:
            break
    wall = time.perf_counter() - curve.start
    agree = [abs(a - efficacy(w[3])) for a, w in zip(epochs, curve.windows) if math.isfinite(a)]
    return {"wall_s": wall, "compile_s": _compile_s[0] - curve.compile0, "transitions": int(state.env_steps),
            "updates": int(state.updates), "learning_from_batched_step": learning_from,
            "tap_vs_epoch_max_abs_diff_pct": max(agree) if agree else None}, recipe.export(state)


def run_brax(settings: dict, config: Any, curve: Curve, steps: int, min_replay: int, cold_mask: bool,
             stock: bool) -> tuple[dict, Any]:
    """brax.training.agents.sac.train on the same env and settings for `steps` transitions, its first
    `min_replay` without updates: (result, policy in our file format)."""
    from brax.training.agents.sac import train as brax_sac

    _restore_device_put_replicated()
    cfg, n = config.sac, config.num_envs
    env = make_env(settings, config.steps_per_epoch, curve, cold_mask)
    target = cfg.target_entropy if cfg.target_entropy is not None else -float(env.action_size)
    progress: dict = {}
    with contextlib.nullcontext() if stock else matched_brax(cfg.init_alpha, target):
        curve.begin()
        make_policy, params, _ = brax_sac.train(
            env, num_timesteps=steps, episode_length=1, wrap_env_fn=lambda env, **_: env, num_envs=n,
            num_eval_envs=1, eval_env=_NoEval(env.observation_size, env.action_size), num_evals=1,
            learning_rate=cfg.actor_lr, discounting=cfg.gamma, seed=settings["seed"], batch_size=cfg.batch_size,
            normalize_observations=True, tau=cfg.tau, min_replay_size=min_replay,
            max_replay_size=config.buffer_capacity, grad_updates_per_step=config.updates_per_step,
            network_factory=brax_networks(cfg.actor_hidden, cfg.critic_hidden, cfg.obs_clip),
            progress_fn=lambda step, metrics: progress.update(metrics))
        jax.block_until_ready(params)
    wall = time.perf_counter() - curve.start
    prefill = -(-min_replay // n)
    trained = -(-(steps - prefill * n) // n)
    policy = brax_policy(params, env.action_size, cfg.obs_clip)
    obs = np.random.default_rng(0).normal(size=(256, env.observation_size)).astype(np.float32)
    action = np.asarray(make_policy(params, deterministic=True)(jnp.asarray(obs), jax.random.PRNGKey(0))[0])
    return {"wall_s": wall, "compile_s": _compile_s[0] - curve.compile0, "transitions": (prefill + trained) * n,
            "updates": trained * config.updates_per_step,
            "learning_from_batched_step": prefill // config.steps_per_epoch * config.steps_per_epoch,
            "brax_reported_sps": float(progress.get("training/sps", math.nan)),
            "brax_reported_walltime_s": float(progress.get("training/walltime", math.nan)),
            "export_max_abs_action_diff": float(np.max(np.abs(policy(obs) - action)))}, policy


# --- where the time goes --------------------------------------------------------------------------------------------
def breakdown(settings: dict, config: Any, reps: int) -> dict:
    """ms per batched env step of each part alone (best of three, compile excluded): the env step (the same for
    both), each trainer's updates of one step (sampling included) and its replay insert + normaliser update, on a
    full buffer."""
    import optax
    from brax.training import gradients, replay_buffers, types
    from brax.training.acme import running_statistics, specs
    from brax.training.agents.sac import losses as sac_losses

    from agents.core import normalizer
    from agents.sac.replay import Transition, insert, replay_init, sample
    from agents.sac.learner import sac_init, sac_update
    from nest_mjx.envs.stabiliser import make_training_env

    cfg, n, cap, updates = config.sac, config.num_envs, config.buffer_capacity, config.updates_per_step
    obs_dim, act_dim, key = 10, 2, jax.random.PRNGKey(0)
    scan = lambda body, carry: jax.lax.scan(lambda c, _: (body(c), None), carry, None, length=reps)[0]  # noqa: E731
    ms = lambda fn, *args: 1e3 * timed(jax.jit(fn), *args)[1] / reps  # noqa: E731
    noise = lambda shape: jax.random.normal(key, shape)  # noqa: E731
    out = {}

    env = make_training_env(settings["sea"], settings["episode_steps"])
    state = jax.jit(env.reset)(jax.random.split(key, n))
    out["env_step"] = ms(lambda s: scan(lambda s: env.step(s, jnp.zeros((n, act_dim))), s).obs, state)

    example = Transition(jnp.zeros(obs_dim), jnp.zeros(act_dim), jnp.zeros(()), jnp.zeros(obs_dim), jnp.zeros(()))
    buffer = insert(replay_init(example, cap), jax.tree.map(lambda x: noise((cap, *x.shape)), example))
    batch = jax.tree.map(lambda x: noise((n, *x.shape)), example)

    def ours_learn(carry: tuple, buffer: Any) -> tuple:
        ts, k = carry
        for _ in range(updates):
            k, k_sample, k_update = jax.random.split(k, 3)
            ts = sac_update(ts, sample(buffer, k_sample, cfg.batch_size), k_update, cfg)[0]
        return ts, k

    out["ours_updates"] = ms(lambda ts, b: scan(lambda c: ours_learn(c, b), (ts, key))[0].actor,
                             sac_init(key, obs_dim, act_dim, cfg), buffer)
    out["ours_store"] = ms(lambda b, nz, x: scan(lambda c: (insert(c[0], x), normalizer.update(c[1], x.obs)), (b, nz)),
                           buffer, normalizer.normalizer_init(obs_dim), batch)

    factory = brax_networks(cfg.actor_hidden, cfg.critic_hidden, cfg.obs_clip)
    nets = factory(obs_dim, act_dim, running_statistics.normalize)
    alpha_loss, critic_loss, actor_loss = sac_losses.make_losses(nets, 1.0, cfg.gamma, act_dim)
    adam = optax.adam(cfg.actor_lr)
    step_alpha, step_q, step_pi = (gradients.gradient_update_fn(loss, opt, pmap_axis_name=None) for loss, opt in
                                   ((alpha_loss, optax.adam(3e-4)), (critic_loss, adam), (actor_loss, adam)))
    stats = running_statistics.init_state(specs.Array((obs_dim,), jnp.dtype("float32")))
    pi, q, log_alpha = nets.policy_network.init(key), nets.q_network.init(key), jnp.zeros(())
    learner = (pi, q, q, log_alpha, adam.init(pi), adam.init(q), optax.adam(3e-4).init(log_alpha))
    dummy = types.Transition(jnp.zeros(obs_dim), jnp.zeros(act_dim), 0.0, 0.0, jnp.zeros(obs_dim),
                             {"state_extras": {"truncation": 0.0}, "policy_extras": {}})
    queue = replay_buffers.UniformSamplingQueue(cap, dummy, cfg.batch_size * updates)
    rows = lambda m: jax.tree.map(lambda x: noise((m, *jnp.shape(x))), dummy)  # noqa: E731
    full = queue.insert(queue.init(key), rows(cap))

    def sgd_step(carry: tuple, t: Any, stats: Any) -> tuple:  # brax/training/agents/sac/train.py's, less bookkeeping
        (pi, q, q_target, log_alpha, pi_opt, q_opt, alpha_opt), k = carry
        k, k_alpha, k_q, k_pi = jax.random.split(k, 4)
        _, new_log_alpha, alpha_opt = step_alpha(log_alpha, pi, stats, t, k_alpha, optimizer_state=alpha_opt)
        alpha = jnp.exp(log_alpha)
        _, new_q, q_opt = step_q(q, pi, stats, q_target, alpha, t, k_q, optimizer_state=q_opt)
        _, pi, pi_opt = step_pi(pi, stats, q, alpha, t, k_pi, optimizer_state=pi_opt)
        q_target = jax.tree.map(lambda x, y: x * (1 - cfg.tau) + y * cfg.tau, q_target, new_q)
        return ((pi, new_q, q_target, new_log_alpha, pi_opt, q_opt, alpha_opt), k), None

    def brax_learn(carry: tuple, stats: Any) -> tuple:
        learner, buf, k = carry
        buf, t = queue.sample(buf)
        t = jax.tree.map(lambda x: x.reshape((updates, -1) + x.shape[1:]), t)
        (learner, k), _ = jax.lax.scan(lambda c, t: sgd_step(c, t, stats), (learner, k), t)
        return learner, buf, k

    out["brax_updates"] = ms(lambda lr, b, st: scan(lambda c: brax_learn(c, st), (lr, b, key))[0][0],
                             learner, full, stats)
    out["brax_store"] = ms(lambda b, st, x: scan(lambda c: (queue.insert(c[0], x),
                                                           running_statistics.update(c[1], x.observation)), (b, st)),
                           full, stats, rows(n))
    return out


# --- the paper's trials ---------------------------------------------------------------------------------------------
def paper_trials(policies: dict[str, Any], duration: float) -> list[dict]:
    """A row per trainer and sea state: mean Nest tilt, efficacy and time below 1 deg (mean, 95 % CI) over the paper's
    15 trials, every policy on the same seas in one run."""
    from nest_mjx.control.stabilisers import side_by_side
    from nest_mjx.evaluation import report, trials
    from nest_mjx.sensors.settling import WARMUP_S

    plan, names = report.paper_plan(0), list(policies)
    act, memory = side_by_side([policy_stabiliser(policies[name]) for name in names])
    tile = lambda values: np.tile(np.asarray(values), len(names))  # noqa: E731
    k = len(plan)
    out = trials.run_trials("side_by_side", tile(plan.wind_speed), tile(plan.wind_direction_deg), tile(plan.seeds),
                            warmup_s=WARMUP_S, scored_s=duration,
                            stabiliser=(act, np.repeat(np.arange(len(names)), k), memory), per_env=True)
    rows = []
    for i, name in enumerate(names):
        metrics, nonfinite = report.trial_metrics({key: np.asarray(v)[i * k:(i + 1) * k] for key, v in out.items()})
        for sea, summary in report.sea_state_summary(plan, metrics, nonfinite)["sea_states"].items():
            rows.append({"trainer": name, "sea_state": sea, "trials": summary["trials"],
                         "nonfinite_trials": summary["nonfinite_trials"],
                         **{f"{col}{part}": summary[col][key] for col in report.METRICS[1:]
                            for part, key in (("", "mean"), ("_ci95", "ci95_half_width"))}})
    return rows


# --- the record and its tables --------------------------------------------------------------------------------------
def settings_rows(config: Any, cold_start: str, stock: bool, min_replay: int) -> list[dict]:
    """{setting, ours, brax} for every setting the two trainers share or differ in."""
    cfg = config.sac
    target = "-action_dim (-2)" if cfg.target_entropy is None else f"{cfg.target_entropy:g}"
    rows = [
        ("env", "make_training_env (train.py)", "the same object (identity wrap_env_fn)"),
        ("envs", f"{config.num_envs}", f"num_envs={config.num_envs}"),
        ("transitions", "train.py's epochs", "num_timesteps = as many as ours ran"),
        ("actor hidden", f"{cfg.actor_hidden}", f"{cfg.actor_hidden} (network_factory)"),
        ("critics", f"2 x {cfg.critic_hidden}", f"2 x {cfg.critic_hidden}"),
        ("activation", cfg.activation, "relu"),
        ("batch", f"{cfg.batch_size}", f"batch_size={cfg.batch_size}"),
        ("updates per batched step", f"{config.updates_per_step} / {config.steps_per_update}",
         f"grad_updates_per_step={config.updates_per_step}"),
        ("discount", f"{cfg.gamma:g}", f"discounting={cfg.gamma:g}"),
        ("lr actor / critic / alpha", f"{cfg.actor_lr:g} / {cfg.critic_lr:g} / {cfg.alpha_lr:g}",
         f"learning_rate={cfg.actor_lr:g} (both) / 3e-4 (fixed)"),
        ("tau", f"{cfg.tau:g}", f"tau={cfg.tau:g}"),
        ("initial alpha", f"{cfg.init_alpha:g}", "1 (stock)" if stock else f"{cfg.init_alpha:g} (patched)"),
        ("target entropy", target, "-action_size / 2 = -1 (stock)" if stock else f"{target} (patched)"),
        ("replay capacity", f"{config.buffer_capacity}", f"max_replay_size={config.buffer_capacity}"),
        ("first update", f"after the cold start + {config.warmup_steps} stored",
         f"min_replay_size={min_replay} (prefill)"),
        ("warm-up actions", "uniform random (zero in the cold start)", "its untrained policy's samples"),
        ("obs normaliser", f"running mean / std, clip {cfg.obs_clip:g}", f"running_statistics, clip {cfg.obs_clip:g}"),
        ("cold-start transitions", "not stored", {"mask": "stored, critic-masked", "store": "stored"}[cold_start]),
        ("matmuls in the networks", "HIGHEST per call", "default_matmul_precision('highest')"),
        ("grad clipping", f"{cfg.max_grad_norm}", "none"),
        ("Adam", "own, eps 1e-8", "optax.adam, eps 1e-8"),
    ]
    return [{"setting": a, "ours": b, "brax": c} for a, b, c in rows]


def _cell(value: float | None, digits: int = 1) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def print_results(record: dict, thresholds: tuple[float, ...]) -> None:
    """The tables: each trainer's speed and learning, the breakdown, the paper trials."""
    reach = "  ".join(f"{t:g} % at (wall / train / trailing s)" for t in thresholds)
    print("\ntransitions/s and updates/s: over train s (compile left out); steady: the learning phase's second half")
    print(f"trainer  transitions  updates  wall s  compile s  train s  transitions/s  updates/s  steady transitions/s  "
          f"steady updates/s  {reach}  final trailing efficacy %")
    for r in record["trainers"]:
        times = [" / ".join(_cell(r[f"{k}_to_{t:g}pct"]) for k in ("wall_s", "train_s", "trailing_train_s"))
                 for t in thresholds]
        cells = "  ".join(f"{c:>32s}" for c in times)
        print(f"{r['trainer']:7s}  {r['transitions']:11d}  {r['updates']:7d}  {r['wall_s']:6.1f}  "
              f"{r['compile_s']:9.1f}  {r['train_s']:7.1f}  {r['transitions_per_s']:13.0f}  {r['updates_per_s']:9.0f}  "
              f"{r['steady_transitions_per_s']:20.0f}  {r['steady_updates_per_s']:16.0f}  {cells}  "
              f"{r['final_trailing_efficacy_pct']:.1f}")
    if "breakdown" in record:
        print("\nms per batched env step, each part alone  ours     brax")
        for row in record["breakdown"]:
            print(f"{row['part']:40s} {_cell(row.get('ours'), 2):>7s}  {_cell(row.get('brax'), 2):>7s}")
    if "paper" in record:
        print(f"\npaper trials, {record['paper_duration_s']:g} s scored after the warm-up, mean +- 95 % CI")
        print("trainer  sea state  Nest tilt (deg)    efficacy (%)   below 1 deg (%)")
        for r in record["paper"]:
            print(f"{r['trainer']:7s}  {r['sea_state']:9s}  {r['mean_nest_tilt_deg']:.3f} +- "
                  f"{r['mean_nest_tilt_deg_ci95']:.3f}  {r['efficacy_pct']:5.1f} +- {r['efficacy_pct_ci95']:4.1f}  "
                  f"{r['below_1deg_pct']:5.1f} +- {r['below_1deg_pct_ci95']:4.1f}")


def breakdown_rows(parts: dict, trainers: list[dict]) -> list[dict]:
    """The parts timed apart beside each trainer's steady ms per batched step, and what is left of that."""
    named = (("env step (the same env)", "env_step", "env_step"),
             ("SAC updates of one step, sampling incl.", "ours_updates", "brax_updates"),
             ("replay insert + normaliser, full buffer", "ours_store", "brax_store"))
    rows = [{"part": part, "ours": parts[ours], "brax": parts[theirs]} for part, ours, theirs in named]
    steady = {r["trainer"]: 1e3 * r["num_envs"] / r["steady_transitions_per_s"] for r in trainers}
    rows.append({"part": "training, steady (measured)", **steady})
    rows.append({"part": "left: actions, bookkeeping, host syncs",
                 **{k: v - sum(row[k] for row in rows[:3]) for k, v in steady.items()}})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    gpu = jax.devices()[0].platform == "gpu"
    parser.add_argument("--envs", type=int, default=1024 if gpu else 8)
    parser.add_argument("--steps", type=int, help="ours' transitions, rounded up to whole epochs (default: 256 epochs, "
                        "12.6 M at 1024 envs, ~2 min on a GPU, 20000 on a CPU; with --minutes train.py's default)")
    parser.add_argument("--minutes", type=float, help="ours stops after the epoch past M minutes of wall time "
                        "(compile included, as train.py --max-minutes); Brax then runs as many transitions")
    parser.add_argument("--sea", default="mixed", choices=("calm", "moderate", "rough", "mixed"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--trainers", nargs="+", default=["ours", "brax"], choices=("ours", "brax"))
    parser.add_argument("--cold-start", choices=("mask", "store"), default="mask",
                        help="Brax: cold-start transitions stored but left out of the critic loss (mask), or as is")
    parser.add_argument("--precision", choices=("networks", "everything"), default="networks",
                        help="what runs under jax.default_matmul_precision('highest') (default: the networks)")
    parser.add_argument("--stock-brax", action="store_true", help="Brax's own initial alpha and target entropy")
    parser.add_argument("--thresholds", type=float, nargs="+", default=[85.0, 90.0], help="efficacy %% (default 85 90)")
    parser.add_argument("--smooth", type=int, default=10, help="windows of the trailing efficacy (default 10)")
    parser.add_argument("--no-breakdown", action="store_true", help="skip timing the parts apart")
    parser.add_argument("--paper", action="store_true", help="score the final policies on the paper's 15 trials")
    parser.add_argument("--paper-duration", type=float, default=60.0, help="scored seconds per trial (default 60)")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    if args.minutes is not None and args.trainers[0] != "ours":
        parser.error("--minutes sizes Brax's run by ours: list ours first in --trainers (or give --steps)")

    from nest_mjx.sensors.settling import WARMUP_S

    settings = {"agent": "stabiliser", "sea": args.sea, "envs": args.envs, "seed": args.seed, "sensors": "as-built",
                "episode_steps": EPISODE_STEPS, "learn_after": WARMUP_S, "steps": 1}
    epoch = stabiliser_recipe(settings).config.env_steps_per_epoch
    default = default_size("stabiliser", gpu)[1](args.envs) if args.minutes else (256 * epoch if gpu else 20_000)
    settings["steps"] = -(-(args.steps or default) // epoch) * epoch
    recipe = stabiliser_recipe(settings)  # train.py's config for these settings
    config, thresholds = recipe.config, tuple(args.thresholds)
    from nest_mjx.sim.simulator import SimConfig

    cold_steps = round(WARMUP_S / SimConfig().control_dt)  # batched steps before any env leaves the cold start
    min_replay = config.warmup_steps + (cold_steps * config.num_envs if args.cold_start == "mask" else 0)
    commit, dirty = git_commit()
    import brax
    import flax
    import optax

    record: dict = {
        "device": jax.devices()[0].device_kind, "jax": jax.__version__, "brax": brax.__version__,
        "flax": flax.__version__, "optax": optax.__version__, "commit": commit, "commit_dirty": dirty,
        "command": " ".join(["python", *sys.argv]) if argv is None else " ".join(argv),
        "settings": settings | {"minutes": args.minutes, "brax_min_replay_size": min_replay,
                                "cold_start": args.cold_start, "precision": args.precision,
                                "stock_brax": args.stock_brax, "smooth_windows": args.smooth,
                                "window_batched_steps": config.steps_per_epoch},
        "settings_table": settings_rows(config, args.cold_start, args.stock_brax, min_replay), "unequal": list(UNEQUAL),
        "trainers": [], "curve": []}
    print(f"device: {record['device']}; jax {jax.__version__}, brax {brax.__version__}; {config.num_envs} envs, "
          f"{args.sea} seas, ours {'for ' + format(args.minutes, 'g') + ' min, at most ' if args.minutes else ''}"
          f"{settings['steps']} transitions; commit {commit}\n")
    for row in record["settings_table"]:
        print(f"{row['setting']:26s} {row['ours']:34s} {row['brax']}")
    print("\nnot equal:\n" + "\n".join(f"- {line}" for line in UNEQUAL))

    scope = jax.default_matmul_precision("highest") if args.precision == "everything" else contextlib.nullcontext()
    policies, steps = {}, settings["steps"]
    with scope:
        for name in args.trainers:
            curve = Curve()
            if name == "ours":
                result, policies[name] = run_ours(settings, recipe, curve, args.minutes)
                steps = result["transitions"]
            else:
                prefill = min(min_replay, steps - config.num_envs)
                result, policies[name] = run_brax(settings, config, curve, steps, prefill, args.cold_start == "mask",
                                                  args.stock_brax)
            learning_from = result["learning_from_batched_step"]
            fields, points = summarise(name, curve, config.num_envs, args.smooth, thresholds,
                                       math.inf if learning_from is None else learning_from)
            fields["steady_updates_per_s"] = (fields["steady_transitions_per_s"] / config.num_envs
                                              * config.updates_per_step)
            train_s = result["wall_s"] - result["compile_s"]
            record["trainers"].append({"trainer": name, "num_envs": config.num_envs, **result, "train_s": train_s,
                                       "transitions_per_s": result["transitions"] / train_s,
                                       "updates_per_s": result["updates"] / train_s, **fields})
            record["curve"] += points
            print(f"{name}: {result['transitions']} transitions in {result['wall_s']:.1f} s wall "
                  f"({result['compile_s']:.1f} s compiling)", flush=True)
            if args.json:
                policies[name].save(str(args.json.with_name(f"{args.json.stem}_{name}.npz")))
        if not args.no_breakdown:
            parts = breakdown(settings, config, min(config.steps_per_epoch, 20))
            record["breakdown"] = breakdown_rows(parts, [r for r in record["trainers"]
                                                         if math.isfinite(r["steady_transitions_per_s"])])
        if args.paper:
            record["paper"] = paper_trials(policies, args.paper_duration)
            record["paper_duration_s"] = args.paper_duration
    print_results(record, thresholds)
    if args.json:
        args.json.write_text(json.dumps(record, indent=1, default=float) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
