"""The batched Nest USV simulator: MJX vessel + 3-RPU Nest in FFT waves, with its low-level layers.

One control step (default 50 Hz) of every env, as `Simulator.step_one` reads:
  1. the low-level layers (`low_level_step`): the stabiliser's command (platform roll/pitch
     rates) and the heave loop update the Nest setpoint (workspace projection,
     anti-windup), inverse kinematics gives leg targets, the position hold the thrusts;
  2. the wave heads of the env's tile are computed once, at the middle of the step
     (the surface is held over the substeps; the hull pose is not);
  3. `substeps` physics steps (default 4, so 200 Hz): leg drivers, then the hull wrench
     (`HullForces`: mesh hydrostatics + damping + wind) recomputed from the *current*
     pose, plus the optional payload's own step (the UAV: its systems and forces,
     `SimConfig.payload`), into `xfrc_applied`; `mjx.step`;
  4. the sensors sample once and the filters update.
A step whose physics went non-finite, or finite but past `DIVERGED_SPEED` in any degree
of freedom (a blow-up that has not yet overflowed float32: no body of the model moves so
fast), or (under Warp) lost contacts to a full contact buffer, is flagged `nonfinite`: the
env must reset, and its step is never learnt from.
Everything is a pure function of `SimState`; `Simulator.reset` and `Simulator.step`
take and return batched states (leading env axis) and are jit-compatible.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from mujoco import mjx

from nest_mjx.nest.leg_drivers import LegDriverState, init_leg_drivers, step_leg_drivers
from nest_mjx.rotations import quat_from_rpy, tilt
from nest_mjx.sensors.suite import Readings, SensorState, init_sensors, sense
from nest_mjx.sim.config import Payload, SimConfig, resolve_backend
from nest_mjx.sim.hull_forces import HullForces
from nest_mjx.sim.layout import ModelLayout
from nest_mjx.sim.nest_attitude import fuse_platform_attitude
from nest_mjx.sim.low_level import (
    Command,
    HoldState,
    NestSetpoint,
    init_hold,
    init_setpoint,
    locked_command,
    low_level_step,
)
from nest_mjx.vessel.mjcf import vessel_model
from waves import SeaState, WaveField, WaveSpectrum, field_at, make_spectrum, sample_height, wrap_time

#: m/s or rad/s in any generalised velocity: past it the physics has blown up (the vessel holds station at a few m/s
#: at most, the UAV flies at under 20 m/s, a Nest leg strokes at under 1 m/s, nothing spins at 100 rad/s).
DIVERGED_SPEED = 100.0


class SimState(NamedTuple):
    """The complete state of one env (batched: a leading env axis on every leaf)."""

    data: mjx.Data
    spectrum: WaveSpectrum  # this env's tile, leaves without the batch axis
    sea: SeaState  # this env's sea state, scalar leaves
    time: jax.Array  # s, wrapped into the wave repeat period
    drivers: LegDriverState
    setpoint: NestSetpoint
    hold: HoldState
    sensors: SensorState
    readings: Readings
    key: jax.Array
    nonfinite: jax.Array  # () bool: the physics went non-finite or diverged this step (the env must reset)
    payload: Any = None  # the payload's state (`SimConfig.payload`), None without one


class Simulator:
    """Builds the MJX model once; `reset` and `step` act on batched `SimState`s."""

    def __init__(self, config: SimConfig = SimConfig()) -> None:
        self.config = config
        self.backend = resolve_backend(config.backend)  # the implementation that steps (config's "auto" resolved)
        self.model = vessel_model(config.vessel, None if config.payload is None else config.payload.add_to)
        self.mjx_model = mjx.put_model(self.model, impl=self.backend)  # MJX says in one line where warp-lang is missing
        # Warp's contact buffer serves the whole batch: as many contacts per env as JAX allocates, for warp_max_envs
        per_env = mjx.make_data(self.model, impl="jax")._impl.contact.dist.shape[0] if self.backend == "warp" else 0
        self.warp_contacts = per_env * config.warp_max_envs if per_env else None
        self.layout = ModelLayout(self.model)
        self.hull = HullForces(config, self.model, self.layout.hull_id)

    # --- ground truth (scoring only) --------------------------------------------------
    def tilts(self, state: SimState) -> tuple[jax.Array, jax.Array]:
        """Ground-truth (deck tilt, Nest tilt), rad: angle between each surface normal and world up."""
        return tilt(self.layout.hull_motion(state.data).quat), tilt(self.layout.plate_motion(state.data).quat)

    def nest_error_one(self, state: SimState) -> jax.Array:
        """Setpoint minus the encoder-measured deck-relative platform (roll, pitch) (`Readings.encoder_rph`), (2,)."""
        roll, pitch, _ = state.readings.encoder_rph
        return jnp.stack([state.setpoint.roll - roll, state.setpoint.pitch - pitch])

    # --- one env ----------------------------------------------------------------------
    def reset_one(self, key: jax.Array, spectrum: WaveSpectrum, sea: SeaState) -> SimState:
        """One env at its still-water design pose, at rest."""
        # Warp allocates its data from the host model (its contact and constraint buffers are sized there)
        warp = {"naconmax": self.warp_contacts} if self.warp_contacts else {}
        data = mjx.make_data(self.model if self.backend == "warp" else self.mjx_model, impl=self.backend, **warp)
        k_sensors, k_payload, k_next = jax.random.split(key, 3)
        payload = self.config.payload
        return self._with_sensors(
            SimState(
                data=data,
                spectrum=spectrum,
                sea=sea,
                time=jnp.zeros((), jnp.float32),
                drivers=init_leg_drivers(self.config.vessel.nest),
                setpoint=init_setpoint(),
                hold=init_hold(),
                sensors=None,
                readings=None,
                key=k_next,
                nonfinite=jnp.zeros((), bool),
                payload=None if payload is None else payload.init(k_payload, self.model, data, sea),
            ),
            k_sensors,
        )

    def _with_sensors(self, state: SimState, key: jax.Array) -> SimState:
        """Sensors powered on at the state's current pose: fresh biases, filters aligned from the first readings."""
        vessel, platform = self.layout.hull_motion(state.data), self.layout.plate_motion(state.data)
        sensors, readings = init_sensors(key, vessel, platform, self.config.control_dt, self.config.sensors)
        return state._replace(sensors=sensors, readings=self._fused(readings, sensors, state.data))

    def _fused(self, readings: Readings, sensors: SensorState, data: mjx.Data) -> Readings:
        """The readings with the encoders' attitude and the platform attitude blended through the hull (`SensorSuite.encoder_weight`)."""
        cfg = self.config
        return fuse_platform_attitude(readings, sensors, self.layout.leg_lengths(data), cfg.vessel.nest, cfg.sensors.encoder_weight)

    def place_hull(self, state: SimState, pos: jax.Array, quat: jax.Array) -> SimState:
        """Move one env's hull to (pos, quat) at rest, legs at mid-stroke, chain closed."""
        return self._with_sensors(state._replace(data=self.layout.at_rest(state.data, pos, quat)), state.key)

    def settle_on_surface(self, state: SimState) -> SimState:
        """Place one env's hull on the local wave surface: a plane fitted under its vertices.

        Heave from the plane's height (plus the still-water CoM height), roll and pitch
        from its slopes; started at rest, the hull then needs ~1 s, not ~10 s, to settle.
        """
        spectrum = jax.tree.map(lambda x: x[None], state.spectrum)
        heights = field_at(self.config.grid, spectrum, state.time, slopes=False)
        xy = self.hull.vertices[:, :2]
        surface = sample_height(heights, xy[None])[0]
        basis = jnp.concatenate([jnp.ones((xy.shape[0], 1)), xy], axis=1)
        (mean, slope_x, slope_y), *_ = jnp.linalg.lstsq(basis, surface)
        quat = quat_from_rpy(jnp.arctan(slope_y), -jnp.arctan(slope_x), 0.0)
        return self.place_hull(state, self.layout.design_hull_pos + jnp.array([0.0, 0.0, 1.0]) * mean, quat)

    def step_one(self, state: SimState, command: Command) -> SimState:
        """One control step of one env (see the module docstring for its four stages)."""
        cfg = self.config
        setpoint, hold, leg_targets, thrust = low_level_step(
            state.setpoint, state.hold, command, state.readings, cfg.control_dt, cfg.vessel, cfg.low_level
        )
        heads = self.hull.wave_heads(jax.tree.map(lambda x: x[None], state.spectrum), state.time + 0.5 * cfg.control_dt)
        data, drivers, payload, full = self._physics(state.data, state.drivers, state.payload, leg_targets, thrust, heads,
                                                     state.sea)
        key, k_sense = jax.random.split(state.key)
        sensors, readings = sense(
            state.sensors, k_sense, self.layout.hull_motion(data), self.layout.plate_motion(data), cfg.control_dt, cfg.sensors
        )
        healthy = jnp.all(jnp.isfinite(data.qpos)) & jnp.all(jnp.abs(data.qvel) < DIVERGED_SPEED) & ~full  # NaN fails too
        return state._replace(
            data=data,
            time=wrap_time(state.time + cfg.control_dt, cfg.grid),
            drivers=drivers,
            setpoint=setpoint,
            hold=hold,
            sensors=sensors,
            readings=self._fused(readings, sensors, data),
            key=key,
            nonfinite=~healthy,
            payload=payload,
        )

    def _physics(
        self,
        data: mjx.Data,
        drivers: LegDriverState,
        payload: Any,
        leg_targets: jax.Array,
        thrust: jax.Array,
        heads: WaveField,
        sea: SeaState,
    ) -> tuple[mjx.Data, LegDriverState, Any, jax.Array]:
        """`substeps` physics steps with the surface held: leg drivers, hull wrench, payload, `mjx.step`; and whether
        any of them found Warp's contact buffer full (contacts lost: `SimConfig.warp_max_envs`)."""
        cfg = self.config

        Carry = tuple[mjx.Data, LegDriverState, Any]

        def substep(carry: Carry, _: None) -> tuple[Carry, jax.Array]:
            data, drivers, payload = carry
            drivers, legs = step_leg_drivers(drivers, leg_targets, cfg.vessel.timestep, cfg.vessel.nest)
            wrench = self.hull.wrench(self.layout.hull_motion(data), heads, sea)
            xfrc = jnp.zeros((self.layout.nbody, 6), jnp.float32).at[self.layout.hull_id].set(wrench)
            if cfg.payload is not None:
                payload, extra = cfg.payload.substep(payload, self.model, data, heads, sea, cfg.vessel.timestep)
                xfrc = xfrc + extra
            data = mjx.step(self.mjx_model, data.replace(ctrl=jnp.concatenate([thrust, legs]), xfrc_applied=xfrc))
            # MuJoCo Warp counts every candidate pair its broadphase found, kept or not, and the contacts it kept (its
            # private Data, the only place that says); measured on the CPU: 3 envs' 12 contacts in a buffer of 8, 12 and 8
            full = (jnp.maximum(data._impl.ncollision[0], data._impl.nacon[0]) > self.warp_contacts if self.warp_contacts
                    else jnp.zeros((), bool))
            return (data, drivers, payload), full

        (data, drivers, payload), full = jax.lax.scan(substep, (data, drivers, payload), None, length=cfg.substeps)
        return data, drivers, payload, jnp.any(full)

    # --- batched API ----------------------------------------------------------------
    def reset(self, key: jax.Array, sea: SeaState) -> SimState:
        """Fresh envs, one per sea state (batched), vessel floating level at its still-water draft.

        `key` seeds the sensors: one PRNG key split over the batch, or one key per env (B, 2).
        """
        spectrum = make_spectrum(self.config.grid, sea)
        keys = key if key.ndim == 2 else jax.random.split(key, sea.wind_speed.shape[0])
        return jax.vmap(self.reset_one)(keys, spectrum, sea)

    def step(self, state: SimState, command: Command) -> SimState:
        """Advance every env by one control step."""
        return jax.vmap(self.step_one)(state, command)


__all__ = ["DIVERGED_SPEED", "Command", "Payload", "SimConfig", "SimState", "Simulator", "locked_command"]
