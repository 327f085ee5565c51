"""The stabiliser interface and its baselines: locked, reactive PID, model-based feedforward, PID + rate feedforward.

A stabiliser is a pure function `(params, obs, memory) -> (Command, memory)`: `params`
are its gains (or a policy's weights), `memory` a small pytree of its own (an integrator
for the PID, nothing for the others), so a trained policy slots in the same way and
gain sweeps can vmap over `params`. They all act through the interface the SAC agent uses:
roll- and pitch-rate commands in [-1, 1] (times `LowLevelParams.max_rate`), integrated
by the simulator into the deck-relative setpoint.

The observation is the paper's: vessel roll, pitch and rates; platform (world) roll,
pitch and rates; platform roll and pitch errors = setpoint minus the deck-relative
attitude measured by the leg encoders through forward kinematics. The baselines also
read the setpoint itself (which the simulator holds; a policy sees it only through the
error).

The baselines' default gains are read from `tuned_gains.json` beside this file, which
`bench/tune_baselines.py --grid full --write` writes from the winners of its full grid on
seas and seeds the evaluation never sees: the tuner's output is the single source of
truth (`tests/test_tuning.py` holds the defaults to it). While that file says
`"provisional": true`, its values were not chosen by a committed full grid yet.
"""

from __future__ import annotations

import functools
import json
from importlib import resources
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from nest_mjx.rotations import mat_from_rpy, rpy_from_mat
from nest_mjx.sim.simulator import Command, SimState, Simulator


class StabiliserObs(NamedTuple):
    """One env's stabiliser observation (rad, rad/s)."""

    vessel_rp: jax.Array  # (2,)
    vessel_rates: jax.Array  # (2,)
    platform_rp: jax.Array  # (2,)
    platform_rates: jax.Array  # (2,)
    error: jax.Array  # (2,) setpoint - encoder-measured deck-relative attitude
    setpoint: jax.Array  # (2,) deck-relative setpoint (not part of the policy's vector)

    def vector(self) -> jax.Array:
        """The paper's 10-component observation."""
        return jnp.concatenate([getattr(self, name) for name in VECTOR_FIELDS])

    @classmethod
    def from_vector(cls, vector: jax.Array, setpoint: jax.Array) -> "StabiliserObs":
        """The observation whose `vector()` is `vector` (10,), with the simulator's `setpoint` (2,)."""
        return cls(*(vector[2 * i:2 * i + 2] for i in range(len(VECTOR_FIELDS))), setpoint=setpoint)


VECTOR_FIELDS = ("vessel_rp", "vessel_rates", "platform_rp", "platform_rates", "error")  # the vector's (2,) parts, in order


def _in_vector(name: str) -> slice:
    i = VECTOR_FIELDS.index(name)
    return slice(2 * i, 2 * i + 2)


def observe_one(sim: Simulator, state: SimState) -> StabiliserObs:
    """The stabiliser observation of one env."""
    r = state.readings
    return StabiliserObs(
        vessel_rp=r.vessel_rp,
        vessel_rates=r.vessel_rates,
        platform_rp=r.platform_rp,
        platform_rates=r.platform_rates,
        error=sim.nest_error_one(state),
        setpoint=jnp.stack([state.setpoint.roll, state.setpoint.pitch]),
    )


def observe(sim: Simulator, state: SimState) -> StabiliserObs:
    """Batched stabiliser observations of a batched state."""
    return jax.vmap(lambda s: observe_one(sim, s))(state)


Stabiliser = Callable[[Any, StabiliserObs, Any], tuple[Command, Any]]


def closed_loop(
    sim: Simulator, stabiliser: tuple[Stabiliser, Any, Any], state: SimState, steps: int, record: Callable[[SimState], Any]
) -> Any:
    """`steps` control steps of the batched `state` under `stabiliser` = (fn, params, one env's memory);
    `record(state)` after every step, stacked on a leading step axis. Traceable (jit it).

    The loop for looking inside a closed-loop run (estimates, per-step tilts, as the benches
    do); `nest_mjx.evaluation.trials.rollout_metrics` is the one that scores trials.
    """
    fn, params, memory = stabiliser
    memory = jax.tree.map(lambda x: jnp.broadcast_to(x, state.time.shape + jnp.shape(x)), memory)
    act = jax.vmap(fn, in_axes=(None, 0, 0))

    def body(carry: tuple[SimState, Any], _: None) -> tuple[tuple[SimState, Any], Any]:
        state, memory = carry
        command, memory = act(params, observe(sim, state), memory)
        state = sim.step(state, command)
        return (state, memory), record(state)

    return jax.lax.scan(body, (state, memory), None, length=steps)[1]


#: The file the tuner writes and the defaults come from (package data of nest_mjx.control).
TUNED_GAINS_FILE = "tuned_gains.json"


def tuned_gains_record() -> dict[str, Any]:
    """The committed tuner record: {"provisional", "command", ..., "gains": {controller: {gain: value}}}."""
    text = resources.files("nest_mjx.control").joinpath(TUNED_GAINS_FILE).read_text(encoding="utf-8")
    return json.loads(text)


_TUNED = tuned_gains_record()["gains"]


class PidGains(NamedTuple):
    """Feedback on the platform's measured world attitude, in rad/s of setpoint rate per rad.

    Because the command is a rate integrated into the setpoint, `kp` acts as the loop's
    bandwidth (1/s); `ki` (1/s^2) removes the sensors' slow attitude error, `kd` (s) damps
    with the measured platform rate. Defaults: `tuned_gains.json` (see the module doc).
    """

    kp: float = _TUNED["pid"]["kp"]
    ki: float = _TUNED["pid"]["ki"]
    kd: float = _TUNED["pid"]["kd"]


class FeedforwardGains(NamedTuple):
    """Inverse kinematics of the measured vessel attitude, led by the actuator lag, plus feedback.

    lead (s): how far ahead the vessel attitude is predicted (the leg drivers' lag, 0.03 s,
    plus the servo's ramp lag, 0.033 s, is the model's value); track: fraction of the
    setpoint error closed each control step; feedback on the platform's world attitude
    removes what the vessel estimate gets wrong (1/s). Defaults: `tuned_gains.json`.
    """

    lead: float = _TUNED["feedforward"]["lead"]
    track: float = _TUNED["feedforward"]["track"]
    feedback: float = _TUNED["feedforward"]["feedback"]


class PidFfGains(NamedTuple):
    """PID on the platform's measured world attitude plus feedforward of the measured vessel rate.

    `ff` (dimensionless) is the share of the vessel's measured roll/pitch rate the platform
    counter-rotates at (1: the rigid-body ideal); `kp`, `ki`, `kd` as in `PidGains`, acting
    on what the feedforward leaves. Defaults: `tuned_gains.json`.
    """

    kp: float = _TUNED["pid_ff"]["kp"]
    ki: float = _TUNED["pid_ff"]["ki"]
    kd: float = _TUNED["pid_ff"]["kd"]
    ff: float = _TUNED["pid_ff"]["ff"]


#: Each tuned baseline's gains type, by controller name (the JSON's "gains" keys).
GAINS_TYPES: dict[str, type] = {"pid": PidGains, "feedforward": FeedforwardGains, "pid_ff": PidFfGains}


def _rate_command(rate: jax.Array, max_rate: float) -> Command:
    return Command(jnp.clip(rate / max_rate, -1.0, 1.0), jnp.ones((), jnp.float32))


def locked(params: Any, obs: StabiliserObs, memory: Any) -> tuple[Command, Any]:
    """Platform held at mid-stroke: the uncompensated deck."""
    return Command(jnp.zeros(2, jnp.float32), jnp.zeros((), jnp.float32)), memory


@functools.lru_cache(maxsize=None)
def make_pid(max_rate: float, dt: float) -> Stabiliser:
    """The paper's reactive baseline: PID (gains `PidGains`) on the platform's measured attitude only."""

    def pid(gains: PidGains, obs: StabiliserObs, integral: jax.Array) -> tuple[Command, jax.Array]:
        feedback, integral = _pid_feedback(gains, obs, integral, dt)
        return _rate_command(-feedback, max_rate), integral

    return pid


def _pid_feedback(gains: PidGains | PidFfGains, obs: StabiliserObs, integral: jax.Array, dt: float) -> tuple[jax.Array, jax.Array]:
    """kp * platform_rp + ki * integral(platform_rp) + kd * platform_rate, and the updated integral."""
    integral = integral + dt * obs.platform_rp
    return gains.kp * obs.platform_rp + gains.ki * integral + gains.kd * obs.platform_rates, integral


@functools.lru_cache(maxsize=None)
def make_pid_ff(max_rate: float, dt: float) -> Stabiliser:
    """PID with feedforward of the measured vessel rate (gains `PidFfGains`): what a control engineer tries next.

    The plate's world attitude is (to first order) the vessel's plus the deck-relative
    setpoint, so a setpoint rate of -vessel rate holds the plate still whatever the waves
    do; the PID needs to close only what that leaves (the actuator lag, the rate sensor's
    noise and bias, the kinematics' nonlinearity) instead of the whole wave motion:

        rate = -ff * vessel_rate - (kp * platform_rp + ki * integral(platform_rp) + kd * platform_rate)

    Unlike `feedforward` it needs no model of the linkage (no inverse kinematics, no lead):
    only the two measured rates and attitude the PID already reads.
    """

    def pid_ff(gains: PidFfGains, obs: StabiliserObs, integral: jax.Array) -> tuple[Command, jax.Array]:
        feedback, integral = _pid_feedback(gains, obs, integral, dt)
        rate = -gains.ff * obs.vessel_rates - feedback
        return _rate_command(rate, max_rate), integral

    return pid_ff


#: The baselines with a linear form (`linear_form`): those a residual policy's file can hold as its base.
LINEAR_FORMS: tuple[str, ...] = ("pid", "pid_ff")


def linear_form(name: str, sim: Simulator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The tuned `pid` or `pid_ff` as the linear controller with an integrator that a residual policy's file holds
    (`agents.inference`, base keys): (A (2, 10), B (2, 2), C (2, 10)) over the observation vector, so that
    z' = z + C obs and command = clip(A obs + B z', +-1) is the baseline's command and z its integral.
    `tests/test_stabilisers.py` holds the two to the same commands."""
    max_rate, dt = sim.config.low_level.max_rate, sim.config.control_dt
    if name not in LINEAR_FORMS:
        raise ValueError(f"no linear form for {name!r}; choose one of {list(LINEAR_FORMS)}")
    gains = PidGains() if name == "pid" else PidFfGains()
    ff = gains.ff if name == "pid_ff" else 0.0
    eye = np.eye(2, dtype=np.float64)
    obs_gain, integrator = np.zeros((2, 10)), np.zeros((2, 10))
    obs_gain[:, _in_vector("vessel_rates")] = -ff * eye
    obs_gain[:, _in_vector("platform_rp")] = -gains.kp * eye
    obs_gain[:, _in_vector("platform_rates")] = -gains.kd * eye
    integrator[:, _in_vector("platform_rp")] = dt * eye
    as_f32 = lambda x: np.asarray(x, np.float32)  # noqa: E731
    return as_f32(obs_gain / max_rate), as_f32(-gains.ki / max_rate * eye), as_f32(integrator)


def levelling_setpoint(vessel_rp: jax.Array) -> jax.Array:
    """Deck-relative (roll, pitch) that levels the plate on a vessel at (roll, pitch)."""
    vessel = mat_from_rpy(vessel_rp[0], vessel_rp[1], 0.0)
    return rpy_from_mat(vessel.T)[:2]


@functools.lru_cache(maxsize=None)
def make_feedforward(max_rate: float, dt: float) -> Stabiliser:
    """Model-based reference (gains `FeedforwardGains`): the levelling setpoint predicted `lead` ahead."""

    def feedforward(gains: FeedforwardGains, obs: StabiliserObs, memory: Any) -> tuple[Command, Any]:
        target = levelling_setpoint(obs.vessel_rp + gains.lead * obs.vessel_rates)
        target_rate = -obs.vessel_rates
        rate = target_rate + gains.track * (target - obs.setpoint) / dt - gains.feedback * obs.platform_rp
        return _rate_command(rate, max_rate), memory

    return feedforward


def make_policy_stabiliser(step: Callable[[Any, jax.Array, Any], tuple[jax.Array, Any]]) -> Stabiliser:
    """A learned policy as a stabiliser: `step(params, obs_vector (10,), memory) -> (command (2,), memory)`, the
    command in [-1, 1] (`agents.jax_policy.policy_step`: a residual policy's memory is its base's integral)."""

    def policy(params: Any, obs: StabiliserObs, memory: Any) -> tuple[Command, Any]:
        command, memory = step(params, obs.vector(), memory)
        return Command(jnp.clip(command, -1.0, 1.0), jnp.ones((), jnp.float32)), memory

    return policy


def side_by_side(stabilisers: list[tuple[Stabiliser, Any, Any]]) -> tuple[Stabiliser, Any]:
    """(one stabiliser that is `stabilisers[i]` = (fn, params, memory) in the envs whose parameter is i, its initial
    memory): several controllers meet the same seas in one compiled run (`rollout_metrics(..., per_env_params=True)`,
    `run_trials(..., per_env=True)`). Every controller is computed in every env and the env's own is picked."""

    def act(which: jax.Array, obs: StabiliserObs, memory: tuple) -> tuple[Command, tuple]:
        steps = [fn(params, obs, m) for (fn, params, _), m in zip(stabilisers, memory)]
        pick = lambda *xs: jnp.select([which == i for i in range(len(xs))], xs)  # noqa: E731
        return jax.tree.map(pick, *[command for command, _ in steps]), tuple(m for _, m in steps)

    return act, tuple(m for _, _, m in stabilisers)


def baseline(name: str, sim: Simulator) -> tuple[Stabiliser, Any, Any]:
    """A named baseline stabiliser with its default params and initial memory (per env)."""
    max_rate, dt = sim.config.low_level.max_rate, sim.config.control_dt
    if name == "locked":
        return locked, (), jnp.zeros(())
    if name == "pid":
        return make_pid(max_rate, dt), PidGains(), jnp.zeros(2, jnp.float32)
    if name == "feedforward":
        return make_feedforward(max_rate, dt), FeedforwardGains(), jnp.zeros(())
    if name == "pid_ff":
        return make_pid_ff(max_rate, dt), PidFfGains(), jnp.zeros(2, jnp.float32)
    raise ValueError(f"unknown controller {name!r}; choose locked, pid, feedforward or pid_ff")


__all__ = [
    "FeedforwardGains",
    "GAINS_TYPES",
    "PidFfGains",
    "PidGains",
    "TUNED_GAINS_FILE",
    "Stabiliser",
    "StabiliserObs",
    "baseline",
    "closed_loop",
    "LINEAR_FORMS",
    "levelling_setpoint",
    "linear_form",
    "locked",
    "make_feedforward",
    "make_pid",
    "make_pid_ff",
    "make_policy_stabiliser",
    "observe",
    "side_by_side",
    "observe_one",
    "tuned_gains_record",
    "VECTOR_FIELDS",
]
