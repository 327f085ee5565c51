"""Where the UAV and the pad live in a compiled model: the UAV's free joint, its feet, the pad's frame (ground truth)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from nest_mjx.nest.mjcf import PAD_GEOM
from nest_mjx.rotations import quat_from_rpy, quat_to_mat
from nest_mjx.sensors.suite import BodyMotion
from nest_mjx.uav.outcome import LandingTruth
from nest_mjx.uav.quadrotor import FOOT_GEOMS, UAV_BODY, QuadrotorParams


class UavLayout:
    """Addresses of the UAV's free joint, its foot geoms and the pad in one compiled model (static).

    `motion` reads qpos / qvel (now); the feet, the pad's pose and velocity read MuJoCo's
    derived quantities (geom_xpos, cvel), which after `mjx.step` are those of the step's
    forward pass, i.e. of its start, one step (5 ms) behind; feet and pad agree with
    each other.
    """

    def __init__(self, model: mujoco.MjModel, params: QuadrotorParams = QuadrotorParams(), pad_geom: str = PAD_GEOM) -> None:
        self.params = params
        self.nbody = model.nbody
        self.body_id = model.body(UAV_BODY).id
        joint = model.body_jntadr[self.body_id]
        self.qpos = int(model.jnt_qposadr[joint])
        self.qvel = int(model.jnt_dofadr[joint])
        self.feet = np.array([model.geom(n).id for n in FOOT_GEOMS])
        self.pad = model.geom(pad_geom).id
        self.pad_body = int(model.geom_bodyid[self.pad])
        self.pad_root = int(model.body_rootid[self.pad_body])
        self.pad_half_thickness = float(model.geom_size[self.pad, 1])
        self.hubs = jnp.asarray([[x, y, params.rotor_z] for x, y in params.rotor_xy], jnp.float32)

    def motion(self, data: mjx.Data) -> BodyMotion:
        """True pose and velocity of the UAV's body frame (its CoM and IMU)."""
        q, v = data.qpos[self.qpos : self.qpos + 7], data.qvel[self.qvel : self.qvel + 6]
        return BodyMotion(quat=q[3:], pos=q[:3], vel=v[:3], omega_body=v[3:])

    def accel(self, data: mjx.Data) -> jax.Array:
        """True world linear acceleration of the UAV's CoM over the last step (contacts included)."""
        return data.qacc[self.qvel : self.qvel + 3]

    def foot_positions(self, data: mjx.Data) -> jax.Array:
        """World positions (4, 3) of the foot-sphere centres."""
        return data.geom_xpos[self.feet]

    def check_points(self, data: mjx.Data) -> jax.Array:
        """Points (9, 3) that decide water entry and hull strikes: the CoM, the four feet, the four rotor hubs."""
        motion = self.motion(data)
        hubs = motion.pos + self.hubs @ quat_to_mat(motion.quat).T
        return jnp.concatenate([motion.pos[None], self.foot_positions(data), hubs])

    def pad_pose(self, data: mjx.Data) -> tuple[jax.Array, jax.Array]:
        """(centre of the pad's top face (3,), pad rotation matrix (3, 3)), world: the pad frame."""
        rot = data.geom_xmat[self.pad]
        return data.geom_xpos[self.pad] + rot[:, 2] * self.pad_half_thickness, rot

    def pad_velocity(self, data: mjx.Data) -> jax.Array:
        """World velocity (3,) of the pad's top-face centre (rigid-body velocity of the pad's body)."""
        point, _ = self.pad_pose(data)
        cvel = data.cvel[self.pad_body]  # (angular, linear) about the root subtree's CoM, world axes
        return cvel[3:] + jnp.cross(cvel[:3], point - data.subtree_com[self.pad_root])

    def truth(
        self, data: mjx.Data, time: jax.Array, water_clearance: jax.Array, hull_strike: jax.Array, marker_seen: jax.Array
    ) -> LandingTruth:
        """The ground truth `outcome.monitor_update` judges, from `data` plus what the env measures itself:
        the check points' lowest height above the wave surface, a hull strike, whether the marker is in view."""
        motion = self.motion(data)
        pad_pos, pad_rot = self.pad_pose(data)
        return LandingTruth(
            time=jnp.asarray(time, jnp.float32), uav_pos=motion.pos, uav_vel=motion.vel, uav_quat=motion.quat,
            pad_pos=pad_pos, pad_rot=pad_rot, pad_vel=self.pad_velocity(data), feet=self.foot_positions(data),
            water_clearance=water_clearance, hull_strike=hull_strike, marker_seen=marker_seen,
        )

    def xfrc(self, wrench: jax.Array) -> jax.Array:
        """`xfrc_applied` (nbody, 6) holding the UAV's wrench and nothing else."""
        return jnp.zeros((self.nbody, 6), jnp.float32).at[self.body_id].set(wrench)

    def place(self, data: mjx.Data, pos: jax.Array, yaw: jax.Array) -> mjx.Data:
        """`data` with the UAV at `pos`, level at `yaw`, at rest (other bodies untouched)."""
        zero = jnp.zeros((), jnp.float32)
        pose = jnp.concatenate([jnp.asarray(pos, jnp.float32), quat_from_rpy(zero, zero, jnp.asarray(yaw, jnp.float32))])
        qpos = data.qpos.at[self.qpos : self.qpos + 7].set(pose)
        return data.replace(qpos=qpos, qvel=data.qvel.at[self.qvel : self.qvel + 6].set(0.0))


__all__ = ["UavLayout"]
