"""One physics step of the UAV's own systems: sensors -> estimator -> flight controller -> motors -> wind -> wrench.

`uav_substep` is what the simulator's payload (`payload.UavPayload`) calls (once per 200 Hz physics step,
the flight controller's rate): it reads the body's true motion only to sample the
sensors and to compute the aerodynamic forces; everything in between runs on the
estimate. Its output wrench goes into `xfrc_applied` (`UavLayout.xfrc`).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
from mujoco import mjx

from nest_mjx.sensors.suite import BodyMotion
from nest_mjx.uav.flight_controller import ControllerParams, ControllerState, TwistCommand, controller_init, controller_step
from nest_mjx.uav.layout import UavLayout
from nest_mjx.uav.navigation import NavParams, NavState, nav_estimate, nav_power_on, nav_step
from nest_mjx.uav.quadrotor import QuadrotorParams, motor_step, rotor_wrench
from nest_mjx.uav.wind import AirParams, GustState, gust_init, gust_step, gust_velocity, mean_wind

Array = jax.Array


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class UavConfig:
    """Airframe, navigation, flight-controller and air settings of the UAV."""

    quad: QuadrotorParams = QuadrotorParams()
    nav: NavParams = NavParams()
    control: ControllerParams = ControllerParams()
    air: AirParams = AirParams()


class UavState(NamedTuple):
    """Everything the UAV and its air remember between physics steps (the rigid body itself is in mjx.Data)."""

    motors: Array  # (4,) rotor speeds, rad/s
    nav: NavState
    control: ControllerState
    gust: GustState
    key: Array


def uav_start(
    key: Array,
    model: mjx.Model,
    data: mjx.Data,
    layout: UavLayout,
    wind_speed: Array,
    wind_direction: Array,
    dt: float,
    config: UavConfig = UavConfig(),
) -> tuple[mjx.Data, UavState]:
    """Power the UAV on where `data` has it (at rest, e.g. after `UavLayout.place`): (data, state).

    Rotors at hover speed and gusts stationary; one `mjx.forward` with their wrench in
    `xfrc_applied` (other bodies' entries kept), so the first accelerometer sample sees a
    hovering UAV, not a free fall; then the estimator from that sample (`nav_power_on`).
    """
    k_nav, k_gust, k_next = jax.random.split(key, 3)
    state = UavState(
        motors=jnp.full(4, config.quad.hover_rot_velocity, jnp.float32),
        nav=None,
        control=None,
        gust=gust_init(k_gust),
        key=k_next,
    )
    motion = layout.motion(data)
    wrench = uav_wrench(state, motion, wind_speed, wind_direction, config)
    data = mjx.forward(model, data.replace(xfrc_applied=data.xfrc_applied.at[layout.body_id].set(wrench)))
    nav = nav_power_on(k_nav, layout.motion(data), layout.accel(data), dt, config.nav)
    return data, state._replace(nav=nav, control=controller_init(nav_estimate(nav)))


def air_velocity(state: UavState, motion: BodyMotion, wind_speed: Array, wind_direction: Array, config: UavConfig) -> Array:
    """World wind (mean + gust) at the UAV's height, m/s (3,)."""
    height = motion.pos[2]
    return mean_wind(wind_speed, wind_direction, height, config.air) + gust_velocity(
        state.gust, wind_speed, wind_direction, height, config.air
    )


def uav_wrench(state: UavState, motion: BodyMotion, wind_speed: Array, wind_direction: Array, config: UavConfig = UavConfig()) -> Array:
    """World wrench (6,) of the rotors at their current speeds and of the air on the body, for `xfrc_applied`.

    """
    wind = air_velocity(state, motion, wind_speed, wind_direction, config)
    return rotor_wrench(state.motors, motion.quat, motion.vel - wind, config.quad)


def uav_substep(
    state: UavState,
    motion: BodyMotion,
    accel_world: Array,
    command: TwistCommand,
    wind_speed: Array,
    wind_direction: Array,
    dt: float,
    config: UavConfig = UavConfig(),
) -> tuple[UavState, Array]:
    """One physics step: (new state, world wrench (6,) on the UAV's CoM for the coming step).

    motion / accel_world: the body's true motion now and its acceleration over the last
    step (`UavLayout.motion`, `UavLayout.accel`); wind_speed / wind_direction: the sea
    state's U10 and direction of travel (scalars).
    """
    k_nav, k_gust, k_next = jax.random.split(state.key, 3)
    nav = nav_step(state.nav, k_nav, motion, accel_world, dt, config.nav)
    control, omega_cmd = controller_step(state.control, nav_estimate(nav), command, dt, config.control, config.quad)
    motors = motor_step(state.motors, omega_cmd, dt, config.quad)
    gust = gust_step(state.gust, k_gust, wind_speed, motion.pos[2], dt, config.air)
    state = UavState(motors=motors, nav=nav, control=control, gust=gust, key=k_next)
    return state, uav_wrench(state, motion, wind_speed, wind_direction, config)


__all__ = ["UavConfig", "UavState", "air_velocity", "uav_start", "uav_substep", "uav_wrench"]
