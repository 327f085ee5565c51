"""Position-driven linear leg actuators of the Nest: stroke clip, speed limit and driver lag.

The real drivers are lead-screw linear actuators with their own position loop.  We model
what the outside world sees of them as a pure function on a tiny state: the driver's
current length setpoint.  Each step it

1. clips the requested leg lengths to the stroke [leg_min, leg_max],
2. moves toward them along a first-order lag with time constant `geom.driver_tau`
   (exact discretisation, 1 - exp(-dt / tau), stable for any dt),
3. limits that move to `geom.max_leg_speed * dt` (the motor's no-load speed).

The resulting length is the `ctrl` of the MuJoCo position actuator on the leg's slide
joint (whose qpos is the leg length itself, see `nest_mjcf`), so nothing upstream - a
controller or a learned agent - can command a leg past its stroke or its speed.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.nest.kinematics import NestGeometry


class LegDriverState(NamedTuple):
    """Driver state (a pytree): the current length setpoint of each leg, m, shape (3,)."""

    length: jax.Array


def init_leg_drivers(geom: NestGeometry) -> LegDriverState:
    """Drivers resting at mid-stroke, the pose `nest_mjcf` builds the Nest in."""
    return LegDriverState(length=jnp.full((3,), geom.leg_mid, jnp.float32))


def step_leg_drivers(
    state: LegDriverState, target_lengths: jax.Array, dt: float, geom: NestGeometry
) -> tuple[LegDriverState, jax.Array]:
    """Advance the drivers by dt toward `target_lengths` (3,); returns (state, ctrl (3,))."""
    target = jnp.clip(target_lengths, geom.leg_min, geom.leg_max)
    alpha = -jnp.expm1(-dt / geom.driver_tau)
    max_step = geom.max_leg_speed * dt
    step = jnp.clip(alpha * (target - state.length), -max_step, max_step)
    length = state.length + step
    return LegDriverState(length=length), length
