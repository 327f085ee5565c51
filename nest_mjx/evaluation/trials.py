"""Stabiliser trials: many sea states in parallel, a warm-up then a scored window, ground-truth tilt metrics.

A trial is one sea state (wind speed, direction, seed: the seed fixes the wave phases
and the sensor noise, so every controller meets the same seas) run for `warmup_s`
(not scored: the vessel settles into the waves from its still-water start) and then
`scored_s`, over which the mean deck tilt, mean Nest tilt and the share of time the
Nest is below 1 deg are taken from ground truth (never from the sensors), and so are
the stop hits: a leg arriving at an end of its stroke (within `STOP_MARGIN_M`), counted
on arrival with the leg's speed then, and counted again only once it has been back over
`STOP_REARM_M` from the end (a leg resting at the stop jitters across any one line). The
drivers clip the legs' targets to the stroke (`nest_mjx.nest.leg_drivers`), so a hit is the
stabiliser asking for more than the Nest can give, and its speed what an end stop would
have to take.
"""

from __future__ import annotations

import functools
from typing import Any, Callable

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh

from nest_mjx.sim.simulator import SimState, Simulator
from nest_mjx.control.stabilisers import Stabiliser, baseline, observe
from nest_mjx.sensors.settling import WARMUP_S
from nest_mjx.evaluation.trajectory import Trajectory, trial_frame
from nest_mjx.sharding import data_mesh, place
from waves import SeaState
from waves.sea_state import FETCH_M
from waves.spectra import eckv_omega_c_from_fetch

CONTROLLERS = ("locked", "pid", "feedforward", "pid_ff", "sac")
#: A leg within this of either end of its stroke is at the stop (1 % of the 0.10 m half stroke); it arrives again
#: after having been further than STOP_REARM_M from both ends (5 %). Chosen, not tuned.
STOP_MARGIN_M, STOP_REARM_M = 1e-3, 5e-3


@functools.lru_cache(maxsize=1)
def default_simulator() -> Simulator:
    """The simulator with default settings, built once per process."""
    return Simulator()


SENSOR_STREAM = 0x5E50  # folded into a trial's sea key to seed its sensors
#: XLA:CPU in jaxlib 0.10 deadlocks in a batched `mjx.step` somewhere between 192 and 256
#: envs (every thread idle, the result never arrives; docs/xla_cpu_batch_hang.py): CPU trials
#: run in chunks below that (and train.py refuses more than 192 envs on a CPU).
CPU_CHUNK = 128


def sea_states(wind_speed: np.ndarray, wind_direction_deg: np.ndarray, seeds: np.ndarray,
               omega_c: np.ndarray | None = None) -> SeaState:
    """The trials' ECKV sea states, wave phases from integer seeds: fetch-limited (`waves.sea_state.FETCH_M`), or
    of the inverse wave age `omega_c` where given."""
    wind = np.asarray(wind_speed, np.float32)
    return SeaState(
        wind_speed=jnp.asarray(wind),
        wind_direction=jnp.deg2rad(jnp.asarray(wind_direction_deg, jnp.float32)),
        omega_c=(eckv_omega_c_from_fetch(jnp.asarray(wind), FETCH_M) if omega_c is None
                 else jnp.broadcast_to(jnp.asarray(omega_c, jnp.float32), wind.shape)),
        key=jax.vmap(jax.random.PRNGKey)(jnp.asarray(seeds, jnp.uint32)),
    )


def trial_start(sim: Simulator, sea: SeaState) -> SimState:
    """Every trial at sensor power-on, its sensors seeded from its own sea key (`SENSOR_STREAM`): the same noise and
    biases for every controller, batch and mission."""
    return sim.reset(jax.vmap(lambda k: jax.random.fold_in(k, SENSOR_STREAM))(sea.key), sea)


def rollout_metrics(
    sim: Simulator,
    stabiliser: Stabiliser,
    params: Any,
    memory: Any,
    sea: SeaState,
    warmup_steps: int,
    scored_steps: int,
    per_env_params: bool = False,
    trajectory: bool = False,
    trajectory_env: int | jax.Array = 0,
) -> dict[str, Any]:
    """Run every trial; per-trial mean tilts (rad), below-1-deg fraction, non-finite flag.

    Also `command_change_rms`: the rms step-to-step change of the rate command (in its
    [-1, 1] units, over both axes and the scored steps), the actuator activity that SAC's
    reward penalises and that tells a chattering controller from a smooth one; and the
    scored stop hits over the three legs: `stop_hits`, `stop_hit_speed_sum` and `stop_hit_speed_max` (m/s).
    `params` are shared by every env, or one set per env when `per_env_params` (gain sweeps).
    `trajectory` (static) adds `trajectory`: the `TrialFrame` of env `trajectory_env` at every step.
    """
    batch = sea.wind_speed.shape[0]
    state = trial_start(sim, sea)
    memory = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch,) + jnp.shape(x)), memory)
    act = jax.vmap(stabiliser, in_axes=(0 if per_env_params else None, 0, 0))
    one_deg = jnp.deg2rad(1.0)
    nest = sim.config.vessel.nest

    def stop_distance(state):
        legs = jax.vmap(sim.layout.leg_lengths)(state.data)
        return jnp.minimum(legs - nest.leg_min, nest.leg_max - legs)

    def body(carry, i):
        state, memory, sums = carry
        command, memory = act(params, observe(sim, state), memory)
        state = sim.step(state, command)
        deck, nest = jax.vmap(sim.tilts)(state)
        frame = trial_frame(sim, state, command.platform_rate, (deck, nest), trajectory_env) if trajectory else None
        bad = sums["nonfinite"] | state.nonfinite
        scored = (i >= warmup_steps) & ~bad
        add = lambda x: jnp.where(scored, x, 0.0)  # noqa: E731
        distance = stop_distance(state)
        stopped = distance <= STOP_MARGIN_M
        hit = stopped & sums["armed"] & scored[:, None]
        hit_speed = jnp.where(hit, jnp.abs(jax.vmap(sim.layout.leg_speeds)(state.data)), 0.0)
        sums = {
            "deck": sums["deck"] + add(deck),
            "nest": sums["nest"] + add(nest),
            "below": sums["below"] + add((nest < one_deg).astype(jnp.float32)),
            "change": sums["change"] + add(jnp.mean(jnp.square(command.platform_rate - sums["last"]), -1)),
            "last": command.platform_rate,
            "nonfinite": bad,
            "armed": (sums["armed"] & ~stopped) | (distance > STOP_REARM_M),
            "stop_hits": sums["stop_hits"] + jnp.sum(hit, -1),
            "stop_hit_speed_sum": sums["stop_hit_speed_sum"] + jnp.sum(hit_speed, -1),
            "stop_hit_speed_max": jnp.maximum(sums["stop_hit_speed_max"], jnp.max(hit_speed, -1)),
        }
        return (state, memory, sums), frame

    zeros = jnp.zeros(batch, jnp.float32)
    sums = {"deck": zeros, "nest": zeros, "below": zeros, "change": zeros, "last": jnp.zeros((batch, 2), jnp.float32),
            "nonfinite": jnp.zeros(batch, bool), "armed": stop_distance(state) > STOP_MARGIN_M,
            "stop_hits": jnp.zeros(batch, jnp.int32), "stop_hit_speed_sum": zeros, "stop_hit_speed_max": zeros}
    (_, _, sums), frames = jax.lax.scan(body, (state, memory, sums), jnp.arange(warmup_steps + scored_steps))
    out = {
        "mean_deck_tilt": sums["deck"] / scored_steps,
        "mean_nest_tilt": sums["nest"] / scored_steps,
        "below_1deg": sums["below"] / scored_steps,
        "command_change_rms": jnp.sqrt(sums["change"] / scored_steps),
        "nonfinite": sums["nonfinite"],
    } | {k: sums[k] for k in ("stop_hits", "stop_hit_speed_sum", "stop_hit_speed_max")}
    return out | ({"trajectory": frames} if trajectory else {})


#: `rollout_metrics`, compiled once per (simulator, stabiliser, horizon) and shared.
rollout_metrics_jit = jax.jit(
    rollout_metrics,
    static_argnames=("sim", "stabiliser", "warmup_steps", "scored_steps", "per_env_params", "trajectory"),
)


def chunks(n: int, data_parallel: bool = True, cpu_chunk: int | None = None) -> tuple[int, np.ndarray, Mesh | None]:
    """How `n` trials run: (chunk, trial index of every slot, mesh). All at once on an accelerator, `cpu_chunk`
    (default `CPU_CHUNK`) at a time on a CPU, as whole chunks (the last padded with repeats: one compiled shape); with
    several devices (`data_parallel`) a chunk holds a whole share for each and `mesh` splits it over them
    (`nest_mjx.sharding`)."""
    devices = jax.device_count() if data_parallel else 1
    chunk = n if jax.default_backend() != "cpu" else min(n, CPU_CHUNK if cpu_chunk is None else cpu_chunk)
    chunk = -(-chunk // devices) * devices
    return chunk, np.arange(-(-n // chunk) * chunk) % n, data_mesh() if devices > 1 else None


def run_trials(
    controller: str,
    wind_speed: np.ndarray,
    wind_direction_deg: np.ndarray,
    seeds: np.ndarray,
    warmup_s: float = WARMUP_S,
    scored_s: float = 60.0,
    stabiliser: tuple[Stabiliser, Any, Any] | None = None,
    sim: Simulator | None = None,
    trajectory_of: int | None = None,
    progress: Callable[[int], None] | None = None,
    omega_c: np.ndarray | None = None,
    per_env: bool = False,
    data_parallel: bool = True,
) -> dict[str, Any]:
    """Run all trials in parallel with a named baseline, or `stabiliser` = (fn, params, memory).

    `sim` defaults to `default_simulator()`; another one (other sensors, say) asks a what-if.
    Returns per-trial numpy arrays: mean_deck_tilt_deg, mean_nest_tilt_deg, below_1deg_pct, nonfinite, and the stop
    hits: stop_hits_per_min (the three legs together), stop_hit_speed_mean_mps and stop_hit_speed_max_mps (nan where
    none); `omega_c` (per trial) replaces the fetch-limited sea's inverse wave age; `per_env`: the stabiliser's
    params carry one entry per trial on a leading axis (`stabilisers.side_by_side`: several controllers in one run);
    with `trajectory_of` = i (0-based), also `trajectory`: trial i's `Trajectory` (numpy), from the same run.
    `progress(k)` is called as each chunk of trials finishes, with how many of the n it held (a progress bar's update).
    With several devices the trials split over them (`data_parallel`; False runs them all on the first one).
    """
    sim = default_simulator() if sim is None else sim
    stabiliser, params, memory = stabiliser if stabiliser is not None else baseline(controller, sim)
    dt = sim.config.control_dt
    n = len(seeds)
    chunk, padded, mesh = chunks(n, data_parallel)
    outs, recorded = [], {}
    for start in range(0, padded.size, chunk):
        idx = padded[start : start + chunk]
        sea = sea_states(np.asarray(wind_speed)[idx], np.asarray(wind_direction_deg)[idx], np.asarray(seeds)[idx],
                         None if omega_c is None else np.broadcast_to(np.asarray(omega_c), (n,))[idx])
        # Always traced with a trajectory (one env's few floats a step), so that a recorded and an
        # unrecorded evaluation of the same shape share one compilation.
        chunk_params = jax.tree.map(lambda x: np.asarray(x)[idx], params) if per_env else params
        if mesh is not None:  # the trials split over the devices, the shared weights on every one
            sea = place(sea, mesh, (chunk,))
            chunk_params = place(chunk_params, mesh, (chunk,) if per_env else ())
        out = rollout_metrics_jit(sim, stabiliser, chunk_params, memory, sea, round(warmup_s / dt),
                                  round(scored_s / dt), per_env_params=per_env, trajectory=True,
                                  trajectory_env=(trajectory_of or 0) % chunk)
        frames = out.pop("trajectory")
        if trajectory_of is not None and start <= trajectory_of < start + chunk:
            one_sea = jax.tree.map(lambda x: x[trajectory_of - start], sea)
            recorded["trajectory"] = jax.device_get(Trajectory(frames, one_sea, dt))
        outs.append(jax.device_get(out))
        if progress is not None:
            progress(min(chunk, n - start))
    out = {k: np.concatenate([o[k] for o in outs])[:n] for k in outs[0]}
    nonfinite = np.asarray(out["nonfinite"])
    nan_if_bad = lambda x: np.where(nonfinite, np.nan, np.asarray(x, np.float64))  # noqa: E731
    hits = np.asarray(out["stop_hits"])
    nan_if_none = lambda x: nan_if_bad(np.where(hits > 0, x, np.nan))  # noqa: E731
    return {
        "mean_deck_tilt_deg": nan_if_bad(np.degrees(out["mean_deck_tilt"])),
        "mean_nest_tilt_deg": nan_if_bad(np.degrees(out["mean_nest_tilt"])),
        "below_1deg_pct": nan_if_bad(100.0 * out["below_1deg"]),
        "stop_hits_per_min": nan_if_bad(hits / (scored_s / 60.0)),
        "stop_hit_speed_mean_mps": nan_if_none(out["stop_hit_speed_sum"] / np.maximum(hits, 1)),
        "stop_hit_speed_max_mps": nan_if_none(out["stop_hit_speed_max"]),
        "nonfinite": nonfinite,
    } | recorded


__all__ = [
    "CONTROLLERS",
    "CPU_CHUNK",
    "chunks",
    "STOP_MARGIN_M",
    "STOP_REARM_M",
    "default_simulator",
    "rollout_metrics",
    "rollout_metrics_jit",
    "run_trials",
    "sea_states",
    "trial_start",
]
