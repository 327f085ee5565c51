"""The batched Nest USV simulator: MJX vessel + 3-RPU Nest in FFT waves, with its low-level layers.

One control step (default 50 Hz) of every env:
  1. the stabiliser's command (platform roll/pitch rates) and the heave layer update the
     Nest setpoint (workspace projection, anti-windup); inverse kinematics gives leg
     targets; the position hold gives the four thrusts;
  2. the wave heights of the env's tile are computed once, at the middle of the step
     (the surface is held over the substeps; the hull pose is not);
  3. `substeps` physics steps (default 4, so 200 Hz): leg drivers, then the hull wrench
     (mesh hydrostatics + damping + wind) recomputed from the *current* pose, plus the
     optional per-substep force hook, into `xfrc_applied`; `mjx.step`;
  4. the sensors sample once and the filters update.
Everything is a pure function of `SimState`; `Simulator.reset` and `Simulator.step`
take and return batched states (leading env axis) and are jit-compatible.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import mujoco
from mujoco import mjx

from nest_mjx.hull import hull_mesh, hydrostatic_properties
from nest_mjx.hydrostatics import DampingParams, WindParams, damping_wrench, hydrostatic_wrench, wind_wrench
from nest_mjx.kinematics import forward_kinematics, inverse_kinematics
from nest_mjx.leg_drivers import LegDriverState, init_leg_drivers, step_leg_drivers
from nest_mjx.low_level import (
    HoldState,
    LowLevelParams,
    NestSetpoint,
    allocate_thrust,
    init_hold,
    init_setpoint,
    position_hold,
    update_setpoint,
)
from nest_mjx.nest_mjcf import PLATE_BODY, SLIDE_JOINTS
from nest_mjx.rotations import quat_from_rpy, quat_to_mat, rpy_from_quat, tilt
from nest_mjx.sensing import BodyMotion, Readings, SensorState, SensorSuite, init_sensors, sense
from nest_mjx.vessel_mjcf import HULL_BODY, VesselConfig, vessel_model
from waves import (
    SeaState,
    WaveField,
    WaveGrid,
    WaveSpectrum,
    field_at,
    make_spectrum,
    pressure_heads_at,
    sample_channels,
    sample_height,
    wrap_time,
)

#: A per-substep force hook: (mjx.Data, wave field of this env (1, C, N, N) with its tile,
#: channel 0 the surface height (read it with `sample_height`), SeaState of this env) ->
#: extra xfrc_applied (nbody, 6). Rotors and gusts later.
ForceHook = Callable[[mjx.Data, WaveField, SeaState], jax.Array]


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Static simulator settings. Physics at 1 / vessel.timestep (200 Hz), control at 1 / control_dt (50 Hz).

    pressure_decay: the wave pressure decays with depth (linear theory, exp(-k d)) instead
    of being hydrostatic under the local surface; see `Simulator.hull_wrench`. Needs
    linear waves (grid choppiness 0). sensors: the IMU, attitude-filter and GPS models
    (`nest_mjx.sensing.SensorSuite`); change them only to ask what the sensors cost.
    """

    vessel: VesselConfig = VesselConfig()
    grid: WaveGrid = WaveGrid()
    control_dt: float = 0.02
    low_level: LowLevelParams = LowLevelParams()
    damping: DampingParams = DampingParams()
    wind: WindParams = WindParams()
    force_hook: ForceHook | None = None
    pressure_decay: bool = True
    sensors: SensorSuite = SensorSuite()

    def __post_init__(self) -> None:
        if self.pressure_decay and self.grid.choppiness > 0.0:
            raise ValueError("pressure_decay needs linear waves: set grid choppiness to 0 or pressure_decay=False")
        ratio = self.control_dt / self.vessel.timestep
        if ratio < 1.0 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"control_dt={self.control_dt} must be a whole multiple of the timestep {self.vessel.timestep}")

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return round(self.control_dt / self.vessel.timestep)


class Command(NamedTuple):
    """What a stabiliser sends each control step."""

    platform_rate: jax.Array  # (2,) roll-rate, pitch-rate commands in [-1, 1] (times max_rate)
    heave_enabled: jax.Array  # () 1 = heave layer on, 0 = heave held (the `locked` baseline)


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
    nonfinite: jax.Array  # () bool: the physics went non-finite this step (the env must reset)


def locked_command() -> Command:
    """Platform held at mid-stroke: no rate command, heave layer off."""
    return Command(jnp.zeros(2, jnp.float32), jnp.zeros((), jnp.float32))


class Simulator:
    """Builds the MJX model once; `reset` and `step` act on batched `SimState`s."""

    def __init__(self, config: SimConfig = SimConfig()) -> None:
        self.config = config
        self.model = vessel_model(config.vessel)
        self.mjx_model = mjx.put_model(self.model, impl="jax")
        vertices, faces = hull_mesh(config.vessel.hull, refine=config.vessel.hull_mesh_refine)
        self.hull_vertices = jnp.asarray(vertices)
        self.hull_faces = np.asarray(faces)
        self.keel_depth = float(hydrostatic_properties(config.vessel.hull, vertices, faces).draft)
        self.hull_id = self.model.body(HULL_BODY).id
        self.plate_id = self.model.body(PLATE_BODY).id
        self.hull_qpos = int(self.model.jnt_qposadr[self.model.body_jntadr[self.hull_id]])
        self.plate_qpos = int(self.model.jnt_qposadr[self.model.body_jntadr[self.plate_id]])
        self.hull_qvel = int(self.model.jnt_dofadr[self.model.body_jntadr[self.hull_id]])
        self.plate_qvel = int(self.model.jnt_dofadr[self.model.body_jntadr[self.plate_id]])
        self.slide_qpos = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in SLIDE_JOINTS])
        self.vessel_mass = float(self.model.body_subtreemass[0])
        self.hull_ipos = jnp.asarray(self.model.body_ipos[self.hull_id], jnp.float32)
        q0 = self.model.qpos0
        hull_rot0 = np.zeros(9)
        mujoco.mju_quat2Mat(hull_rot0, q0[self.hull_qpos + 3 : self.hull_qpos + 7])
        rel = hull_rot0.reshape(3, 3).T @ (q0[self.plate_qpos : self.plate_qpos + 3] - q0[self.hull_qpos : self.hull_qpos + 3])
        self.plate_offset = jnp.asarray(rel, jnp.float32)  # plate origin in the hull frame at mid-stroke

    # --- ground truth -------------------------------------------------------------
    def hull_motion(self, data: mjx.Data) -> BodyMotion:
        """True pose and velocity of the hull frame (the vessel IMU's point), from qpos/qvel."""
        q, v = data.qpos[self.hull_qpos : self.hull_qpos + 7], data.qvel[self.hull_qvel : self.hull_qvel + 6]
        return BodyMotion(quat=q[3:], pos=q[:3], vel=v[:3], omega_body=v[3:])

    def plate_motion(self, data: mjx.Data) -> BodyMotion:
        """True pose and velocity of the top plate frame (the platform IMU's point)."""
        q, v = data.qpos[self.plate_qpos : self.plate_qpos + 7], data.qvel[self.plate_qvel : self.plate_qvel + 6]
        return BodyMotion(quat=q[3:], pos=q[:3], vel=v[:3], omega_body=v[3:])

    def tilts(self, state: SimState) -> tuple[jax.Array, jax.Array]:
        """Ground-truth (deck tilt, Nest tilt), rad: angle between each surface normal and world up."""
        return tilt(self.hull_motion(state.data).quat), tilt(self.plate_motion(state.data).quat)

    def leg_lengths(self, data: mjx.Data) -> jax.Array:
        """Leg lengths (3,), m: the slide encoders."""
        return data.qpos[self.slide_qpos]

    def place_hull(self, state: SimState, pos: jax.Array, quat: jax.Array) -> SimState:
        """Move one env's hull to (pos, quat) at rest, legs at mid-stroke, chain closed."""
        qpos = jnp.asarray(self.model.qpos0, jnp.float32)
        qpos = qpos.at[self.hull_qpos : self.hull_qpos + 3].set(pos).at[self.hull_qpos + 3 : self.hull_qpos + 7].set(quat)
        qpos = qpos.at[self.plate_qpos : self.plate_qpos + 3].set(pos + quat_to_mat(quat) @ self.plate_offset)
        qpos = qpos.at[self.plate_qpos + 3 : self.plate_qpos + 7].set(quat)
        data = state.data.replace(qpos=qpos, qvel=jnp.zeros_like(state.data.qvel))
        sensors = init_sensors(state.key, self.hull_motion(data), self.plate_motion(data), self.config.sensors)
        return state._replace(data=data, sensors=sensors, readings=self._true_readings(data))

    def settle_on_surface(self, state: SimState) -> SimState:
        """Place one env's hull on the local wave surface: a plane fitted under its vertices.

        Heave from the plane's height (plus the still-water CoM height), roll and pitch
        from its slopes; started at rest, the hull then needs ~1 s, not ~10 s, to settle.
        """
        spectrum = jax.tree.map(lambda x: x[None], state.spectrum)
        heights = field_at(self.config.grid, spectrum, state.time, slopes=False)
        xy = self.hull_vertices[:, :2]
        surface = sample_height(heights, xy[None])[0]
        design = jnp.asarray(self.model.qpos0[self.hull_qpos : self.hull_qpos + 3], jnp.float32)
        basis = jnp.concatenate([jnp.ones((xy.shape[0], 1)), xy], axis=1)
        (mean, slope_x, slope_y), *_ = jnp.linalg.lstsq(basis, surface)
        quat = quat_from_rpy(jnp.arctan(slope_y), -jnp.arctan(slope_x), 0.0)
        return self.place_hull(state, design + jnp.array([0.0, 0.0, 1.0]) * mean, quat)

    def nest_error_one(self, state: SimState) -> jax.Array:
        """Setpoint minus the encoder-measured deck-relative platform (roll, pitch), (2,)."""
        roll, pitch, _ = forward_kinematics(self.config.vessel.nest, self.leg_lengths(state.data))
        return jnp.stack([state.setpoint.roll - roll, state.setpoint.pitch - pitch])

    # --- forces ---------------------------------------------------------------------
    def wave_heads(self, spectrum: WaveSpectrum, t: jax.Array) -> WaveField:
        """The field hydrostatics reads: surface height, plus the pressure head at the keel depth when decaying."""
        if self.config.pressure_decay:
            return pressure_heads_at(self.config.grid, spectrum, t, (0.0, self.keel_depth))
        return field_at(self.config.grid, spectrum, t, slopes=False)

    def hull_wrench(self, data: mjx.Data, heads: WaveField, sea: SeaState) -> jax.Array:
        """Hydrostatic + damping + wind wrench on the hull's CoM, (6,) world frame.

        The pressure head at a hull vertex at height z (still water at z = 0) is
        head(z) - z, where head is the wave's own head: the surface height at the
        waterline and, with `pressure_decay`, blended linearly down to the exp(-k T)-damped
        field at the keel depth T (below T it stays there). Each mode's exp(k z) is convex,
        so the blend slightly overstates the head between waterline and keel. A vertex is
        wet where its head is positive.
        """
        hull = self.hull_motion(data)
        rot = quat_to_mat(hull.quat)
        vertices = self.hull_vertices @ rot.T + hull.pos
        heads_at = sample_channels(heads, vertices[None])[0]
        head = heads_at[:, 0]
        if self.config.pressure_decay:
            head = head + (heads_at[:, 1] - head) * jnp.clip(-vertices[:, 2] / self.keel_depth, 0.0, 1.0)
        depth = (head - vertices[:, 2])[self.hull_faces]
        com = hull.pos + rot @ self.hull_ipos
        force, torque = hydrostatic_wrench(vertices[self.hull_faces], depth, com)
        wet = force[2] / (self.vessel_mass * 9.81)
        f_damp, t_damp = damping_wrench(hull.vel, rot @ hull.omega_body, hull.quat, wet, self.config.damping)
        wind_xy = sea.wind_speed * jnp.stack([jnp.cos(sea.wind_direction), jnp.sin(sea.wind_direction)])
        f_wind, t_wind = wind_wrench(wind_xy, hull.vel, hull.quat, self.config.wind)
        return jnp.concatenate([force + f_damp + f_wind, torque + t_damp + t_wind])

    # --- one env ----------------------------------------------------------------------
    def reset_one(self, key: jax.Array, spectrum: WaveSpectrum, sea: SeaState) -> SimState:
        data = mjx.make_data(self.mjx_model, impl="jax")
        k_sensors, k_next = jax.random.split(key)
        sensors = init_sensors(k_sensors, self.hull_motion(data), self.plate_motion(data), self.config.sensors)
        return SimState(
            data=data,
            spectrum=spectrum,
            sea=sea,
            time=jnp.zeros((), jnp.float32),
            drivers=init_leg_drivers(self.config.vessel.nest),
            setpoint=init_setpoint(),
            hold=init_hold(),
            sensors=sensors,
            readings=self._true_readings(data),
            key=k_next,
            nonfinite=jnp.zeros((), bool),
        )

    def _true_readings(self, data: mjx.Data) -> Readings:
        """Noise-free readings of a vessel at rest: the first observation of an episode."""
        hull, plate = self.hull_motion(data), self.plate_motion(data)
        zero2 = jnp.zeros(2, jnp.float32)
        return Readings(
            vessel_rp=rpy_from_quat(hull.quat)[:2],
            vessel_rates=zero2,
            platform_rp=rpy_from_quat(plate.quat)[:2],
            platform_rates=zero2,
            vertical_accel=jnp.zeros((), jnp.float32),
            gps_pos=hull.pos,
            gps_vel=hull.vel,
            heading=rpy_from_quat(hull.quat)[2],
            yaw_rate=jnp.zeros((), jnp.float32),
        )

    def step_one(self, state: SimState, command: Command) -> SimState:
        cfg = self.config
        geom, dt = cfg.vessel.nest, cfg.control_dt
        readings = state.readings
        setpoint = update_setpoint(
            state.setpoint, command.platform_rate, command.heave_enabled, readings.vertical_accel, dt, geom, cfg.low_level
        )
        targets, _ = inverse_kinematics(geom, setpoint.roll, setpoint.pitch, setpoint.heave)
        hold, force_body, moment = position_hold(
            state.hold, readings.gps_pos, readings.gps_vel, readings.heading, readings.yaw_rate, dt, cfg.low_level
        )
        thrust = jnp.clip(
            allocate_thrust(force_body, moment, cfg.vessel.thruster_arm_x, cfg.vessel.thruster_arm_y),
            -cfg.vessel.thrust_max,
            cfg.vessel.thrust_max,
        )
        spectrum = jax.tree.map(lambda x: x[None], state.spectrum)
        sea = jax.tree.map(lambda x: x[None], state.sea)
        heads = self.wave_heads(spectrum, state.time + 0.5 * dt)

        def substep(carry: tuple[mjx.Data, LegDriverState], _: None) -> tuple[tuple[mjx.Data, LegDriverState], None]:
            data, drivers = carry
            drivers, legs = step_leg_drivers(drivers, targets, cfg.vessel.timestep, geom)
            xfrc = jnp.zeros((self.model.nbody, 6), jnp.float32).at[self.hull_id].set(
                self.hull_wrench(data, heads, state.sea)
            )
            if cfg.force_hook is not None:
                xfrc = xfrc + cfg.force_hook(data, heads, sea)
            data = data.replace(ctrl=jnp.concatenate([thrust, legs]), xfrc_applied=xfrc)
            return (mjx.step(self.mjx_model, data), drivers), None

        (data, drivers), _ = jax.lax.scan(substep, (state.data, state.drivers), None, length=cfg.substeps)
        key, k_sense = jax.random.split(state.key)
        sensors, readings = sense(
            state.sensors, k_sense, self.hull_motion(data), self.plate_motion(data), dt, self.config.sensors
        )
        finite = jnp.all(jnp.isfinite(data.qpos)) & jnp.all(jnp.isfinite(data.qvel))
        return state._replace(
            data=data,
            time=wrap_time(state.time + dt, cfg.grid),
            drivers=drivers,
            setpoint=setpoint,
            hold=hold,
            sensors=sensors,
            readings=readings,
            key=key,
            nonfinite=~finite,
        )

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



__all__ = ["Command", "ForceHook", "SimConfig", "SimState", "Simulator", "locked_command"]
