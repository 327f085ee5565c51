"""The whole mission: the sea and the stabiliser warm up as the stabiliser trials do, then the UAV approaches and lands.

A mission trial is one sea state (wind speed, direction, seed, as in `trials`: the seed
fixes the wave phases, the vessel's sensor noise and, folded with `MISSION_STREAM`, the
UAV's start, power-on, degradation draw and render noise). It runs in three stages:
1. warm-up: `sim.reset` from still water with the trial's sensor keys and `warmup_s` of
   the stabiliser, as `trials.rollout_metrics` warms up (the UAV waits parked, held at
   rest at `envs.landing.PARKED`, motors off, unjudged, as in the env's own reset);
2. launch: `NestLandingEnv.launch` on the warmed-up sea: the start drawn relative to the
   pad's pose (`uav.task.sample_start`), the UAV placed and powered on, the degradation
   drawn, the judge started, the first frame rendered;
3. flight: `NestLandingEnv.step`, one 10 Hz decision at a time, the lander choosing each
   action, until every trial's outcome is decided (at most the task's 90 s time-out plus
   the 2 s settle check).
The tilt metrics cover the mission: ground truth sampled after every decision from the
launch until the outcome is decided (2 s after touchdown for a landing), the same
columns as the stabiliser-only window (mean deck and Nest tilt, share below 1 deg),
sampled at 10 Hz where that window samples every 50 Hz control step (the env's step is one
decision; the waves' periods are seconds, so the means differ by sampling noise only).

Why the env itself (`mission_env`: a `NestLandingEnv` with `warmup_s` = the trials'
warm-up) rather than a second loop of its pieces: the launch and the flight are the env's
own `launch` and `step`, the ones a lander trains on, so the judge, the sensors, the
degradations and the action mapping are one code path for training and evaluation, and a
change to the env reaches both. Only the env's `reset` is not used: it draws a sea from a
band and settles the hull on it, where a trial's sea is the plan's and its warm-up the
stabiliser trials' (so `--mission off` and on meet the same seas, from the same seeds).

The landers are a small protocol (`Lander`), in JAX and batched over the trials:
`init(n) -> memory` and `act(obs, memory) -> (action ids (n,) int32, memory)`, where
`obs` is the env's observation dict with a leading trial axis (`rgb`, `thermal`,
`lidar`, `mask`, `nav`); a lander with `privileged = True` (the scripted reference alone)
also gets the env's ground truth as `obs["truth"]`. The references: `ScriptedLander`
(`control.landers.scripted_lander`, the upper reference on ground truth) and
`ClassicalLander` (`control.landers.sensor_lander`, thermal marker and LiDAR); a learned
lander is an object with the same two methods (eval.py: `agents.inference.load_lander`,
`agents.jax_policy.JaxLander`).

`--degrade` forces one modality out of every trial: the render suite's draw for that
modality drops it every episode (`forced_suite`: mask bit 0, the image zeros), the others
drawn as the suite says; the judge's "marker in view" stays geometric, as in training.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, Callable, Mapping, Protocol

import jax
import jax.numpy as jnp
import numpy as np
from brax.envs.base import State

from nest_mjx.control.landers import FAST_BEYOND, scripted_lander, sensor_lander, sensor_lander_init
from nest_mjx.control.stabilisers import Stabiliser, observe
from nest_mjx.envs.landing import PARKED, NestLandingEnv
from nest_mjx.sensors.settling import WARMUP_S
from nest_mjx.evaluation.trajectory import LandingFrame, Trajectory, trial_frame
from nest_mjx.evaluation.trials import chunks, sea_states, trial_start
from nest_mjx.sharding import place
from nest_mjx.rendering import MODALITIES, RENDER_SUITES, RenderConfig, RenderSuite
from nest_mjx.sensors.suite import SENSOR_SUITES, SensorSuite
from nest_mjx.sim.simulator import SimConfig, SimState
from nest_mjx.uav.outcome import LandingOutcome
from nest_mjx.uav.task import LandingTask

MISSION_STREAM = 0x1A4D  # folded into a trial's sea key to seed its launch
#: `--degrade` name -> the modality forced out (`rendering.MODALITIES`); "visual" is the RGB camera.
DEGRADE_MODALITY: dict[str, str | None] = {"none": None, "visual": "rgb", "thermal": "thermal", "lidar": "lidar"}
FLY_CHUNK = 10  # decisions per compiled call (1 s of flight): between calls the host checks for all-done
#: Missions per compiled run on a CPU. The XLA:CPU hang of `trials.CPU_CHUNK` reaches far smaller batches with the
#: UAV, its sensors and a stabiliser on board: 48 missions in one run hung (every thread idle; eval.py --controller
#: sac --trials 16 --lander scripted, jaxlib 0.10.2, 2 cores, three tries), 32 ran on the pid_ff and SAC decks.
MISSION_CPU_CHUNK = 32
#: The landing task every mission figure is measured on (a test may shorten its start box).
TASK = LandingTask()
RENDER_SUITE = "as-built"  # nominal sensor noise, no faults but the forced one


class Lander(Protocol):
    """A lander for the mission, batched over n trials, in JAX (both methods are traced inside jit).

    `init(n)` is the memory before the first decision (a pytree with a leading n axis, or
    `()`); `act(obs, memory)` maps the observation dict (leading n axis; see the module
    docstring) to `(action ids (n,) int32, memory)`. A lander whose `privileged` attribute
    is true also finds the env's ground truth in `obs["truth"]` (a reference, never a
    deployable lander).
    """

    def init(self, n: int) -> Any: ...

    def act(self, obs: Mapping[str, Any], memory: Any) -> tuple[jax.Array, Any]: ...


@dataclasses.dataclass(frozen=True)
class ScriptedLander:
    """`control.landers.scripted_lander` on the env's ground truth: the upper reference, not a deployable lander
    (`fast_beyond`: its guidance's switch to coarse moves, m). The switch rides in the memory, not the compiled
    program (it is left out of the hash), so that a grid over it (`bench/guidance_grid.py`) compiles the flight once."""

    privileged = True
    fast_beyond: float = dataclasses.field(default=FAST_BEYOND, compare=False)

    def init(self, n: int) -> jax.Array:
        return jnp.full(n, self.fast_beyond, jnp.float32)

    def act(self, obs: Mapping[str, Any], memory: jax.Array) -> tuple[jax.Array, jax.Array]:
        return jax.vmap(scripted_lander)(obs["truth"], memory), memory


@dataclasses.dataclass(frozen=True)
class ClassicalLander:
    """`control.landers.sensor_lander`: the heated marker in the thermal image, the LiDAR's height, `dt` s apart
    (`fast_beyond`: its guidance's switch, carried in the memory beside the lander's own, as `ScriptedLander`'s)."""

    dt: float
    render: RenderConfig
    fast_beyond: float = dataclasses.field(default=FAST_BEYOND, compare=False)

    def init(self, n: int) -> tuple[Any, jax.Array]:
        return jax.vmap(lambda _: sensor_lander_init())(jnp.arange(n)), jnp.full(n, self.fast_beyond, jnp.float32)

    def act(self, obs: Mapping[str, Any], memory: tuple[Any, jax.Array]) -> tuple[jax.Array, tuple[Any, jax.Array]]:
        sensed, switch = memory
        action, sensed = jax.vmap(lambda o, m, f: sensor_lander(o, m, self.dt, self.render, f))(obs, sensed, switch)
        return action, (sensed, switch)


def reference_lander(name: str, env: NestLandingEnv) -> Lander:
    """The reference lander `scripted` or `classical` for `env`."""
    if name == "scripted":
        return ScriptedLander()
    if name == "classical":
        return ClassicalLander(1.0 / env.task.decision_hz, env.render)
    raise ValueError(f"unknown reference lander {name!r}; choose scripted or classical")


def forced_suite(degrade: str, base: RenderSuite = RENDER_SUITES[RENDER_SUITE]) -> RenderSuite:
    """`base` with the modality `DEGRADE_MODALITY[degrade]` dropped in every episode (`none`: `base` itself)."""
    if degrade not in DEGRADE_MODALITY:
        raise ValueError(f"unknown degradation {degrade!r}; choose one of {tuple(DEGRADE_MODALITY)}")
    out = DEGRADE_MODALITY[degrade]
    faults = dict(zip(MODALITIES, base.faults(), strict=True))
    if out is not None and faults[out] is not None:
        faults[out] = dataclasses.replace(faults[out], p_dropped=1.0)
    return RenderSuite(**faults)


def mission_env(
    stabiliser: str | tuple[Stabiliser, Any, Any],
    sensors: str | SensorSuite = "as-built",
    degrade: str = "none",
    warmup_s: float = WARMUP_S,
    task: LandingTask | None = None,
    backend: str = "auto",
) -> NestLandingEnv:
    """The landing env of a mission: the stabiliser (a baseline's name or `(fn, params, memory)`), the simulator's
    sensor suite (a `SENSOR_SUITES` name or the suite itself), the forced degradation, the trials' warm-up, `task`
    (default `TASK`) and the MJX backend (`SimConfig.backend`); by name, built once."""
    task = TASK if task is None else task
    if isinstance(stabiliser, str):
        return _named_env(stabiliser, sensors, degrade, float(warmup_s), task, backend)
    return _env(stabiliser, sensors, degrade, warmup_s, task, backend)


def _env(stabiliser, sensors: str | SensorSuite, degrade: str, warmup_s: float, task: LandingTask,
         backend: str) -> NestLandingEnv:
    suite = SENSOR_SUITES[sensors] if isinstance(sensors, str) else sensors
    return NestLandingEnv(stabiliser=stabiliser, task=task, suite=forced_suite(degrade),
                          config=SimConfig(sensors=suite, backend=backend), warmup_s=warmup_s)


_named_env = functools.lru_cache(maxsize=8)(_env)


# --- the three stages ---------------------------------------------------------------------------
@functools.partial(jax.jit, static_argnames=("env",))
def warm_up(env: NestLandingEnv, sea) -> tuple[SimState, Any, jax.Array]:
    """Every trial from still water through the env's warm-up under its stabiliser, as the stabiliser trials
    warm up, the UAV parked: (batched state, stabiliser memory, whether the physics went non-finite)."""
    sim = env.sim
    fn, params, memory = env.stabiliser
    n = sea.wind_speed.shape[0]
    state = trial_start(sim, sea)
    park = jax.vmap(lambda d: env.layout.place(d, jnp.asarray(PARKED, jnp.float32), jnp.zeros(())))
    state = state._replace(data=park(state.data))  # held there at rest until the launch (`UavPayload`)
    memory = jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + jnp.shape(x)), memory)
    act = jax.vmap(fn, in_axes=(None, 0, 0))

    def one(carry, _):
        state, memory, bad = carry
        command, memory = act(params, observe(sim, state), memory)
        state = sim.step(state, command)
        return (state, memory, bad | state.nonfinite), None

    (state, memory, bad), _ = jax.lax.scan(one, (state, memory, jnp.zeros(n, bool)), None, length=env.warmup_steps)
    return state, memory, bad


@functools.partial(jax.jit, static_argnames=("env",))
def launch(env: NestLandingEnv, sim: SimState, memory: Any, bad: jax.Array, sea) -> State:
    """Every trial's launch on its warmed-up sea (`NestLandingEnv.launch`: start, power-on, degradation draw, judge,
    first render), keyed by its sea key folded with `MISSION_STREAM`."""
    keys = jax.vmap(lambda k: jax.random.fold_in(k, MISSION_STREAM))(sea.key)
    return jax.vmap(env.launch)(sim, memory, bad, keys)


_VERDICT = ("outcome", "center_distance", "mission_time", "touchdown_speed", "settle", "nonfinite")  # the judge's, per trial


def _record_init(state: State) -> dict[str, jax.Array]:
    """What a trial's verdict holds before its first decision."""
    zeros = jnp.zeros(state.done.shape, jnp.float32)
    return {"deck": zeros, "nest": zeros, "below": zeros, "samples": jnp.zeros(state.done.shape, jnp.int32),
            **{k: state.info[k] for k in _VERDICT}}


@functools.partial(jax.jit, static_argnames=("env", "lander", "decisions"))
def fly(env: NestLandingEnv, lander: Lander, state: State, memory: Any, record: dict, decisions: int,
        trace_env: int | jax.Array = 0):
    """`decisions` decisions of every trial: the lander's actions, `NestLandingEnv.step`; the verdicts and the
    mission's tilt sums updated for the trials still undecided before each step. Also returns trial `trace_env`'s
    `(TrialFrame, LandingFrame)` at every decision (always traced: a recorded mission and an unrecorded one are one
    program); its `TrialFrame.actions` is the Nest setpoint's mean roll and pitch rate over the decision over the
    low-level `max_rate`, the stabiliser's mean command (the workspace's bound aside)."""
    privileged = bool(getattr(lander, "privileged", False))
    one_deg = jnp.deg2rad(1.0)
    rate_scale = env.task.decision_hz / env.sim.config.low_level.max_rate  # setpoint change per decision -> command

    def one(carry, _):
        state, memory, record = carry
        obs = state.obs | ({"truth": state.info["truth"]} if privileged else {})
        action, memory = lander.act(obs, memory)
        action = jnp.asarray(action, jnp.int32)
        live = state.done == 0.0
        before = state.pipeline_state.sim.setpoint
        seen = LandingFrame(*(jnp.take(state.obs[k], trace_env, axis=0) for k in ("rgb", "thermal", "lidar", "mask")),
                            action=jnp.take(action, trace_env))
        state = jax.vmap(env.step)(state, action)
        sim = state.pipeline_state.sim
        deck, nest = jax.vmap(env.sim.tilts)(sim)
        rate = rate_scale * jnp.stack([sim.setpoint.roll - before.roll, sim.setpoint.pitch - before.pitch], -1)
        frame = trial_frame(env.sim, sim, rate, (deck, nest), trace_env)
        scored = live & ~state.info["nonfinite"]
        add = lambda x: jnp.where(scored, x, 0.0)  # noqa: E731
        record = {
            "deck": record["deck"] + add(deck), "nest": record["nest"] + add(nest),
            "below": record["below"] + add((nest < one_deg).astype(jnp.float32)),
            "samples": record["samples"] + scored.astype(jnp.int32),
            **{k: jnp.where(live.reshape(live.shape + (1,) * (record[k].ndim - 1)), state.info[k], record[k])
               for k in _VERDICT},
        }
        return (state, memory, record), (frame, seen)

    (state, memory, record), frames = jax.lax.scan(one, (state, memory, record), None, length=decisions)
    return state, memory, record, frames


def outcome_names(codes: np.ndarray, nonfinite: np.ndarray) -> list[str | None]:
    """Each trial's `LandingOutcome` as its lower-case name (`report.OUTCOMES`); None where the physics went non-finite."""
    return [None if bad else LandingOutcome(int(c)).name.lower() for c, bad in zip(codes, nonfinite, strict=True)]


def max_decisions(task: LandingTask) -> int:
    """Decisions that decide every outcome: the time-out plus the settle check, and one more."""
    return math.ceil((task.timeout_s + task.settle_s) * task.decision_hz) + 1


class _ByIdentity:
    """A lander that jit cannot hash (it defines `__eq__`), hashed by identity for the compile cache."""

    def __init__(self, lander: Lander) -> None:
        self.lander = lander
        self.privileged = bool(getattr(lander, "privileged", False))

    def init(self, n: int) -> Any:
        return self.lander.init(n)

    def act(self, obs: Mapping[str, Any], memory: Any) -> tuple[jax.Array, Any]:
        return self.lander.act(obs, memory)


def run_missions(
    env: NestLandingEnv,
    lander: Lander,
    wind_speed: np.ndarray,
    wind_direction_deg: np.ndarray,
    seeds: np.ndarray,
    progress: Callable[[int], None] | None = None,
    trajectory_of: int | None = None,
) -> dict[str, Any]:
    """Every trial's mission (in chunks, split over the devices: `trials.chunks`): per-trial numpy arrays.

    The tilt columns of `trials.run_trials` over the mission (`mean_deck_tilt_deg`,
    `mean_nest_tilt_deg`, `below_1deg_pct`, `nonfinite`), and `outcome` (int,
    `LandingOutcome`), `center_distance_m` (pad frame at the settle check; nan without
    one), `time_s` (launch to first contact; nan without one), `touchdown_mps` ((T, 2) the
    speed relative to the pad at first contact, along the pad's normal and across it: what
    a `crashed_touchdown` exceeded; nan without contact), `settle` ((T, 2) the feet touching the
    pad and the UAV's tilt in rad at the settle check; nan without one), `window_s` (the scored mission's
    length). Non-finite trials: nan metrics. `progress(k)`: k more trials decided. With `trajectory_of` = i
    (0-based), also `trajectory`: trial i's flight as a `Trajectory` (numpy; its frames from the launch to the
    outcome, with `landing`), from the same run.
    """
    try:
        hash(lander)
    except TypeError:
        lander = _ByIdentity(lander)
    n = len(seeds)
    chunk, padded, mesh = chunks(n, cpu_chunk=MISSION_CPU_CHUNK)
    limit = max_decisions(env.task)
    outs, recorded = [], {}
    for start in range(0, padded.size, chunk):
        idx = padded[start : start + chunk]
        sea = sea_states(np.asarray(wind_speed)[idx], np.asarray(wind_direction_deg)[idx], np.asarray(seeds)[idx])
        sea = sea if mesh is None else place(sea, mesh, (chunk,))  # the trials split over the devices
        state = launch(env, *warm_up(env, sea), sea)
        memory, record = lander.init(chunk), _record_init(state)
        real = np.arange(chunk) < n - start  # padding repeats trials: not counted twice
        decided = np.zeros(chunk, bool)
        traced = trajectory_of is not None and start <= trajectory_of < start + chunk
        trace_env, flown = (trajectory_of or 0) % chunk, []
        for _ in range(0, limit, FLY_CHUNK):
            done = np.asarray(state.done) > 0
            if progress is not None and np.any(done & ~decided & real):
                progress(int(np.sum(done & ~decided & real)))
            decided = done
            if np.all(done):
                break
            state, memory, record, frames = fly(env, lander, state, memory, record, FLY_CHUNK, trace_env)
            if traced and not done[trace_env]:
                flown.append(jax.device_get(frames))
        if progress is not None and np.any(~decided & real):
            progress(int(np.sum(~decided & real)))
        outs.append(jax.device_get(record))
        if traced:  # the decisions until its outcome was decided (every one scored, or the last before non-finite)
            frames, landing = jax.tree.map(lambda *x: np.concatenate(x)[: int(outs[-1]["samples"][trace_env])], *flown)
            one_sea = jax.device_get(jax.tree.map(lambda x: x[trace_env], sea))
            recorded["trajectory"] = Trajectory(frames, one_sea, 1.0 / env.task.decision_hz,
                                                start_s=env.warmup_steps * env.sim.config.control_dt, landing=landing)
    out = {k: np.concatenate([o[k] for o in outs])[:n] for k in outs[0]}
    nonfinite = np.asarray(out["nonfinite"], bool)
    samples = np.maximum(out["samples"], 1)
    nan_if_bad = lambda x: np.where(nonfinite, np.nan, np.asarray(x, np.float64))  # noqa: E731
    return {
        "mean_deck_tilt_deg": nan_if_bad(np.degrees(out["deck"] / samples)),
        "mean_nest_tilt_deg": nan_if_bad(np.degrees(out["nest"] / samples)),
        "below_1deg_pct": nan_if_bad(100.0 * out["below"] / samples),
        "nonfinite": nonfinite,
        "outcome": np.asarray(out["outcome"], np.int64),
        "center_distance_m": nan_if_bad(out["center_distance"]),
        "time_s": nan_if_bad(out["mission_time"]),
        "touchdown_mps": np.where(nonfinite[:, None], np.nan, np.asarray(out["touchdown_speed"], np.float64)),
        "settle": np.where(nonfinite[:, None], np.nan, np.asarray(out["settle"], np.float64)),
        "window_s": np.asarray(out["samples"], np.float64) / env.task.decision_hz,
    } | recorded


__all__ = [
    "DEGRADE_MODALITY",
    "FLY_CHUNK",
    "MISSION_CPU_CHUNK",
    "MISSION_STREAM",
    "TASK",
    "ClassicalLander",
    "Lander",
    "ScriptedLander",
    "forced_suite",
    "fly",
    "launch",
    "max_decisions",
    "mission_env",
    "outcome_names",
    "reference_lander",
    "run_missions",
    "warm_up",
]
