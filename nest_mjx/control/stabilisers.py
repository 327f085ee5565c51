"""The stabiliser interface and its baselines: locked, reactive PID, model-based feedforward.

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
"""

from __future__ import annotations

import functools
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp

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
        return jnp.concatenate([self.vessel_rp, self.vessel_rates, self.platform_rp, self.platform_rates, self.error])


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


class PidGains(NamedTuple):
    """Feedback on the platform's measured world attitude, in rad/s of setpoint rate per rad.

    Because the command is a rate integrated into the setpoint, `kp` acts as the loop's
    bandwidth (1/s). Tuned on seas and seeds the evaluation never sees
    (`bench/tune_baselines.py`; on the CPU with its grid cut to kp 6-64 x ki 0-6 at
    kd 0.05 and two tuning directions): the score (mean Nest / deck tilt over the three
    sea states) falls from 0.39-0.44 at kp 10 to 0.16 at kp 45 and rises again by kp 64, where
    the ~60 ms actuator lag eats the phase margin.
    """

    kp: float = 45.0
    ki: float = 2.0
    kd: float = 0.05


class FeedforwardGains(NamedTuple):
    """Inverse kinematics of the measured vessel attitude, led by the actuator lag, plus feedback.

    lead 0.065 s: the leg drivers' lag (0.03 s) plus the servo's ramp lag (0.033 s);
    track: fraction of the setpoint error closed each control step; feedback on the
    platform's world attitude removes what the vessel estimate gets wrong (1/s). Swept on
    the tuning seas (`bench/tune_baselines.py`, on the CPU over lead 0.065/0.1 x track
    0.5/0.8 x feedback 1/3): the model's lead, track 0.8 and feedback 1 score best (0.13,
    against 0.23 for track 0.5).
    """

    lead: float = 0.065
    track: float = 0.8
    feedback: float = 1.0


def _rate_command(rate: jax.Array, max_rate: float) -> Command:
    return Command(jnp.clip(rate / max_rate, -1.0, 1.0), jnp.ones((), jnp.float32))


def locked(params: Any, obs: StabiliserObs, memory: Any) -> tuple[Command, Any]:
    """Platform held at mid-stroke: the uncompensated deck."""
    return Command(jnp.zeros(2, jnp.float32), jnp.zeros((), jnp.float32)), memory


@functools.lru_cache(maxsize=None)
def make_pid(max_rate: float, dt: float) -> Stabiliser:
    """The paper's reactive baseline: PID (gains `PidGains`) on the platform's measured attitude only."""

    def pid(gains: PidGains, obs: StabiliserObs, integral: jax.Array) -> tuple[Command, jax.Array]:
        integral = integral + dt * obs.platform_rp
        rate = -(gains.kp * obs.platform_rp + gains.ki * integral + gains.kd * obs.platform_rates)
        return _rate_command(rate, max_rate), integral

    return pid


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


def make_policy_stabiliser(act: Callable[[Any, jax.Array], jax.Array]) -> Stabiliser:
    """A learned policy as a stabiliser: `act(params, obs_vector (10,)) -> action (2,)` in [-1, 1]."""

    def policy(params: Any, obs: StabiliserObs, memory: Any) -> tuple[Command, Any]:
        return Command(jnp.clip(act(params, obs.vector()), -1.0, 1.0), jnp.ones((), jnp.float32)), memory

    return policy


def baseline(name: str, sim: Simulator) -> tuple[Stabiliser, Any, Any]:
    """A named baseline stabiliser with its default params and initial memory (per env)."""
    max_rate, dt = sim.config.low_level.max_rate, sim.config.control_dt
    if name == "locked":
        return locked, (), jnp.zeros(())
    if name == "pid":
        return make_pid(max_rate, dt), PidGains(), jnp.zeros(2, jnp.float32)
    if name == "feedforward":
        return make_feedforward(max_rate, dt), FeedforwardGains(), jnp.zeros(())
    raise ValueError(f"unknown controller {name!r}; choose locked, pid or feedforward")


__all__ = [
    "FeedforwardGains",
    "PidGains",
    "Stabiliser",
    "StabiliserObs",
    "baseline",
    "levelling_setpoint",
    "locked",
    "make_feedforward",
    "make_pid",
    "make_policy_stabiliser",
    "observe",
    "observe_one",
]
