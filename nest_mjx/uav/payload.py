"""The UAV as the simulator's payload (`sim.config.Payload`): its systems, its forces and its referee at 200 Hz.

`SimConfig(payload=UavPayload(...))` makes the simulator add the quadrotor to the
vessel's spec and call `UavPayload.substep` at every physics step. The substep flies the
UAV (`vehicle.uav_substep`) on the twist command held in its state, which the env sets
once per decision, and it also judges the episode (`outcome.monitor_update`): the
outcome rules want first contact and the touchdown speed at the physics step they
happen, and this hook is the only code that runs at that rate. What the judge needs
from the sensors (whether the marker is in view) is set by the env at each render.

`init` gives a parked UAV: motors off, its estimator powered on at the model's default
pose, held weightless where the env parks it (an external force cancels its weight, so it
stays at rest through any warm-up, and nothing of it is stepped or judged); the env
places it, powers it on (`vehicle.uav_start`) and starts the judge (`start_state`) at launch.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from nest_mjx.sim.layout import ModelLayout
from nest_mjx.uav.flight_controller import TwistCommand, controller_init
from nest_mjx.uav.layout import UavLayout
from nest_mjx.uav.navigation import nav_estimate, nav_power_on
from nest_mjx.uav.outcome import LandingMonitor, hull_strike, monitor_init, monitor_update
from nest_mjx.uav.quadrotor import add_uav
from nest_mjx.uav.task import LandingTask
from nest_mjx.uav.vehicle import UavConfig, UavState, uav_substep
from nest_mjx.uav.wind import gust_init
from nest_mjx.vessel.hull import hull_mesh
from nest_mjx.vessel.mjcf import VesselConfig
from waves import SeaState, WaveField, sample_height


class PayloadState(NamedTuple):
    """The UAV's state between physics steps, the command it flies and the episode's verdict so far."""

    uav: UavState
    command: TwistCommand  # held until the env's next decision
    monitor: LandingMonitor
    time: jax.Array  # () s since the episode's start (the UAV's power-on)
    marker_seen: jax.Array  # () bool, from the env's latest render
    parked: jax.Array  # () bool: held weightless at rest, motors off, not judged (before the launch)


@functools.lru_cache(maxsize=8)
def hull_box(vessel: VesselConfig = VesselConfig()) -> tuple[float, float, float]:
    """(half length, half beam, deck height) of the box `outcome.hull_strike` tests, hull frame (origin at the CoM).

    The half length is the farther of stern and bow from the CoM, so the box covers the
    demihulls' whole length (a little more at the nearer end); the half beam is the
    outside of the demihulls; from the deck down.
    """
    with jax.ensure_compile_time_eval():  # the mesh builder uses jnp: keep it out of any trace
        vertices, _ = hull_mesh(vessel.hull, refine=1)
    vertices = np.asarray(vertices)
    return float(np.abs(vertices[:, 0]).max()), float(np.abs(vertices[:, 1]).max()), float(vessel.deck_z)


def hold_command() -> TwistCommand:
    """Zero twist: hold position and heading."""
    zero = jnp.zeros((), jnp.float32)
    return TwistCommand(jnp.zeros(2, jnp.float32), zero, zero)


def start_state(uav: UavState, parked: bool = False) -> PayloadState:
    """An episode's first payload state around `uav` (e.g. from `uav_start`): time 0, holding, marker in view."""
    return PayloadState(
        uav=uav, command=hold_command(), monitor=monitor_init(), time=jnp.zeros((), jnp.float32),
        marker_seen=jnp.ones((), bool), parked=jnp.asarray(parked),
    )


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class UavPayload:
    """The quadrotor on the Nest's pad and its landing task; `hull_box` from `hull_box(config.vessel)`."""

    config: UavConfig = UavConfig()
    task: LandingTask = LandingTask()
    hull_box: tuple[float, float, float] = dataclasses.field(default_factory=hull_box)

    def add_to(self, spec: mujoco.MjSpec) -> None:
        """The quadrotor as a free body, its feet paired with the pad (`quadrotor.add_uav`)."""
        add_uav(spec, self.config.quad)

    def init(self, key: jax.Array, model: mujoco.MjModel, data: mjx.Data, sea: SeaState) -> PayloadState:
        """Parked: motors off, the estimator on at the default pose at rest (the env replaces it at reset)."""
        layout = UavLayout(model, self.config.quad)
        k_nav, k_gust, k_next = jax.random.split(key, 3)
        nav = nav_power_on(k_nav, layout.motion(data), jnp.zeros(3, jnp.float32), model.opt.timestep, self.config.nav)
        uav = UavState(
            motors=jnp.zeros(4, jnp.float32), nav=nav, control=controller_init(nav_estimate(nav)), gust=gust_init(k_gust),
            key=k_next,
        )
        return start_state(uav, parked=True)

    def substep(
        self, state: PayloadState, model: mujoco.MjModel, data: mjx.Data, heads: WaveField, sea: SeaState, dt: float
    ) -> tuple[PayloadState, jax.Array]:
        """Judge the instant `data` shows, then one step of the UAV's systems: (new state, its `xfrc_applied`).

        Parked: the state as it was and a wrench that cancels the UAV's weight (it rests where it was placed).
        """
        layout = UavLayout(model, self.config.quad)
        points = layout.check_points(data)
        clearance = jnp.min(points[:, 2] - sample_height(heads, points[None])[0])
        hull = ModelLayout(model).hull_motion(data)
        strike = hull_strike(points, hull.pos, hull.quat, *self.hull_box)
        truth = layout.truth(data, state.time, clearance, strike, state.marker_seen)
        monitor = monitor_update(state.monitor, truth, self.task, self.config.quad.foot_radius)
        uav, wrench = uav_substep(
            state.uav, layout.motion(data), layout.accel(data), state.command, sea.wind_speed, sea.wind_direction, dt,
            self.config,
        )
        flown = state._replace(uav=uav, monitor=monitor, time=state.time + dt)
        weightless = jnp.concatenate([-model.body_mass[layout.body_id] * jnp.asarray(model.opt.gravity), jnp.zeros(3)])
        state = jax.tree.map(lambda held, new: jnp.where(state.parked, held, new), state, flown)
        return state, layout.xfrc(jnp.where(state.parked, weightless.astype(jnp.float32), wrench))


__all__ = ["PayloadState", "UavPayload", "hold_command", "hull_box", "start_state"]
