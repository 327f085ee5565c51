"""The IRIS-class quadrotor: its parameters, its MJCF body (`add_uav`) and its rotor model (`motor_step`, `rotor_wrench`).

Rotors are not MuJoCo actuators: their forces enter through `xfrc_applied` (world-frame
force and torque about the body's CoM), computed every physics step from the rotor
speeds, so the vessel's actuator vector (`ctrl`) is the same with or without a UAV.

Contacts (checked in MJX's JAX collision table, `mujoco/mjx/_src/collision_driver.py`
of the installed mujoco-mjx 3.x, `_COLLISION_FUNC`): the pad is a primitive cylinder, and
MJX pairs a cylinder with PLANE, SPHERE, CAPSULE, ELLIPSOID and CYLINDER only (no BOX or
MESH). Sphere-cylinder (`collision_sdf.sphere_cylinder`: one contact, 10 gradient steps
on the signed distances) is the cheapest of them and gives one stable contact per foot;
capsule-cylinder gives two and is flagged "improve robustness" near the cylinder's rim.
So the feet are four spheres, each an explicit `<pair>` with the pad (contype =
conaffinity = 0 everywhere on the UAV, so it collides with nothing else). Measured
against MuJoCo's analytic distance on a resting foot: within 0.4 mm.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from nest_mjx.nest.mjcf import PAD_GEOM
from nest_mjx.rotations import quat_to_mat
from nest_mjx.vessel.hydrostatics import RHO_AIR
from waves import GRAVITY

UAV_BODY = "uav"
UAV_JOINT = "uav_free"
FOOT_GEOMS = tuple(f"uav_foot{i}" for i in range(4))


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class QuadrotorParams:
    """A 3DR Iris as PX4's Gazebo model has it (PX4 `Tools/simulation/gazebo-classic/
    sitl_gazebo-classic/models/iris/iris.sdf.jinja`, the stock SITL quadrotor), SI units.

    From iris.sdf.jinja:
    - mass 1.5 kg (base_link; the four 5 g rotor links are left out), inertia
      (0.029125, 0.029125, 0.055225) kg m^2 about the CoM, body axes x forward, z up;
    - rotor hubs at (0.13, -0.22), (-0.13, 0.20), (0.13, 0.22), (-0.13, -0.20) m, 0.023 m
      above the CoM (arm length `arm_length` ~0.25 m; 0.55 m motor to motor, the Iris's
      spec), turning ccw, ccw, cw, cw;
    - motorConstant 5.84e-6 N/(rad/s)^2 (thrust = k w^2), momentConstant 0.06 m
      (reaction torque = 0.06 x thrust), maxRotVelocity 1100 rad/s: 7.07 N a rotor,
      thrust-to-weight 1.92, hover at 794 rad/s;
    - timeConstantUp 0.0125 s, timeConstantDown 0.025 s (first-order rotor-speed lag);
    - rotorDragCoefficient 1.75e-4 N/(m/s)/(rad/s): each rotor's drag against the air
      velocity in its disc plane, proportional to its speed (0.56 N/(m/s) at hover):
      the dominant horizontal drag of a small quadrotor.
    Estimated (not in the model):
    - body_cda (0.03, 0.03, 0.06) m^2: parasitic drag area (Cd x A) of the body along its
      x, y, z axes; the sdf's 0.47 x 0.47 x 0.11 m collision box, Cd ~1, arms and props
      mostly open: a few per cent of the rotor drag at landing speeds;
    - feet: the Iris+ stands 0.10 m tall on four legs under its arms: four 15 mm spheres
      at (+-0.16, +-0.13) m (0.21 m from the centre, so all four are on the 0.5 m pad
      while the centre is within 0.29 m of the pad's), their lowest points 0.10 m below
      the CoM (`foot_z` - `foot_radius`);
    - min_rot_velocity 0: the Gazebo plugin's lower clamp (PX4's idle is a mixer setting).
    """

    mass: float = 1.5
    inertia: tuple[float, float, float] = (0.029125, 0.029125, 0.055225)
    rotor_xy: tuple[tuple[float, float], ...] = ((0.13, -0.22), (-0.13, 0.20), (0.13, 0.22), (-0.13, -0.20))
    rotor_z: float = 0.023
    rotor_spin: tuple[int, ...] = (1, 1, -1, -1)  # +1: counter-clockwise seen from above (angular velocity +z)
    motor_constant: float = 5.84e-6
    moment_constant: float = 0.06
    max_rot_velocity: float = 1100.0
    min_rot_velocity: float = 0.0
    time_constant_up: float = 0.0125
    time_constant_down: float = 0.025
    rotor_drag_coefficient: float = 1.75e-4
    body_cda: tuple[float, float, float] = (0.03, 0.03, 0.06)
    foot_xy: tuple[tuple[float, float], ...] = ((0.16, -0.13), (-0.16, 0.13), (0.16, 0.13), (-0.16, -0.13))
    foot_z: float = -0.085
    foot_radius: float = 0.015
    foot_friction: float = 0.8  # rubber feet on a painted / non-slip deck

    @property
    def arm_length(self) -> float:
        """Mean CoM-to-hub distance in the rotor plane, m."""
        return float(np.mean([math.hypot(x, y) for x, y in self.rotor_xy]))

    @property
    def max_rotor_thrust(self) -> float:
        """Thrust of one rotor at full speed, N."""
        return self.motor_constant * self.max_rot_velocity**2

    @property
    def min_rotor_thrust(self) -> float:
        """Thrust of one rotor at its lowest speed, N."""
        return self.motor_constant * self.min_rot_velocity**2

    @property
    def hover_rot_velocity(self) -> float:
        """Rotor speed that holds the weight with four equal rotors, rad/s."""
        return math.sqrt(self.mass * GRAVITY / (4.0 * self.motor_constant))

    def allocation(self) -> np.ndarray:
        """(4, 4) matrix from rotor thrusts to (collective thrust, roll, pitch, yaw torque), body frame."""
        x, y = np.asarray(self.rotor_xy, np.float64).T
        spin = np.asarray(self.rotor_spin, np.float64)
        return np.stack([np.ones(4), y, -x, -spin * self.moment_constant])


#: Contact of a foot with the pad: solref time constant 0.01 s (2 physics steps at 200 Hz,
#: MuJoCo's stiffest stable setting), critically damped; impedance 0.95-0.99 over 1 mm.
#: Measured on a 0.6 m/s descent onto a pad heaving 0.15 m at 3 s, rotors spooled down
#: on it: 2.2-3.9 mm deepest penetration over 8 seeds (tests/test_uav.py).
FOOT_SOLREF = (0.01, 1.0)
FOOT_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)


def add_uav(
    spec: mujoco.MjSpec,
    params: QuadrotorParams = QuadrotorParams(),
    pos: tuple[float, float, float] = (0.0, 0.0, 10.0),
    pad_geom: str = PAD_GEOM,
) -> None:
    """Add the quadrotor to `spec` as a free body `uav` at `pos`, its four feet paired with `pad_geom`.

    `spec` must already hold the pad (e.g. `vessel_spec()`, or any spec with a geom named
    `pad_geom`). Every UAV geom has contype = conaffinity = 0; the feet touch the pad only
    through explicit pairs, so nothing else can collide with them.
    """
    body = spec.worldbody.add_body(name=UAV_BODY, pos=list(pos))
    body.add_freejoint(name=UAV_JOINT)
    body.explicitinertial = True
    body.mass, body.inertia, body.ipos = params.mass, list(params.inertia), [0.0, 0.0, 0.0]
    none = dict(contype=0, conaffinity=0, mass=0.0)
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.09, 0.06, 0.04], rgba=[0.15, 0.15, 0.18, 1.0], **none)
    for (x, y), spin in zip(params.rotor_xy, params.rotor_spin):
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0.0, 0.0, 0.0, x, y, params.rotor_z], size=[0.012, 0.0, 0.0],
            rgba=[0.2, 0.2, 0.22, 1.0], **none,
        )
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER, pos=[x, y, params.rotor_z + 0.01], size=[0.12, 0.003, 0.0],
            rgba=[0.3, 0.6, 0.9, 0.35] if spin > 0 else [0.9, 0.4, 0.3, 0.35], **none,
        )
    for name, (x, y) in zip(FOOT_GEOMS, params.foot_xy):
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0.8 * x, 0.8 * y, 0.0, x, y, params.foot_z],
            size=[0.006, 0.0, 0.0], rgba=[0.2, 0.2, 0.22, 1.0], **none,
        )
        body.add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=[x, y, params.foot_z], size=[params.foot_radius, 0.0, 0.0],
            rgba=[0.1, 0.1, 0.1, 1.0], **none,
        )
        spec.add_pair(
            geomname1=name, geomname2=pad_geom, condim=3, friction=[params.foot_friction, params.foot_friction, 0.005,
            0.0001, 0.0001], solref=list(FOOT_SOLREF), solimp=list(FOOT_SOLIMP),
        )


def motor_step(omega: jax.Array, omega_cmd: jax.Array, dt: float, params: QuadrotorParams) -> jax.Array:
    """Rotor speeds (4,) after dt: exact first-order lag toward the clipped command, faster up than down."""
    target = jnp.clip(omega_cmd, params.min_rot_velocity, params.max_rot_velocity)
    tau = jnp.where(target > omega, params.time_constant_up, params.time_constant_down)
    return target + (omega - target) * jnp.exp(-dt / tau)


def rotor_wrench(omega: jax.Array, quat: jax.Array, air_vel: jax.Array, params: QuadrotorParams) -> jax.Array:
    """World-frame (force, torque about the CoM) (6,) of the four rotors and the body's drag, for `xfrc_applied`.

    omega (4,): rotor speeds, rad/s; quat: body attitude (w, x, y, z);
    air_vel (3,): the body's velocity relative to the air (its velocity minus the wind), world.
    Each rotor: thrust k w^2 along body z at its hub, reaction torque -spin x km x thrust
    about body z, and rotor drag -w x c_d x (air velocity in the disc plane) at the hub.
    The body adds quadratic parasitic drag 0.5 rho CdA |v| v per body axis.
    Left out: blade flapping moments, the rolling moment, ground effect, the change
    of thrust with inflow (descent through its own wake: vortex ring state).
    """
    rot = quat_to_mat(quat)
    v_body = rot.T @ air_vel
    thrust = params.motor_constant * omega**2
    hubs = jnp.concatenate([jnp.asarray(params.rotor_xy, jnp.float32), jnp.full((4, 1), params.rotor_z, jnp.float32)], 1)
    in_plane = v_body * jnp.array([1.0, 1.0, 0.0], jnp.float32)
    forces = thrust[:, None] * jnp.array([0.0, 0.0, 1.0], jnp.float32) - (
        params.rotor_drag_coefficient * omega[:, None] * in_plane[None]
    )
    spin = jnp.asarray(params.rotor_spin, jnp.float32)
    reaction = -spin * params.moment_constant * thrust
    torque = jnp.sum(jnp.cross(hubs, forces), axis=0) + jnp.array([0.0, 0.0, 1.0], jnp.float32) * jnp.sum(reaction)
    speed = jnp.sqrt(jnp.sum(v_body**2) + 1e-12)
    drag = -0.5 * RHO_AIR * jnp.asarray(params.body_cda, jnp.float32) * speed * v_body
    return jnp.concatenate([rot @ (jnp.sum(forces, axis=0) + drag), rot @ torque])


__all__ = ["FOOT_GEOMS", "QuadrotorParams", "UAV_BODY", "UAV_JOINT", "add_uav", "motor_step", "rotor_wrench"]
