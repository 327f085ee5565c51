"""Where the vessel's bodies live in MJX's flat state: joint addresses, ground-truth motion, placing the hull at rest."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from nest_mjx.nest.mjcf import PLATE_BODY, SLIDE_JOINTS
from nest_mjx.rotations import quat_to_mat
from nest_mjx.sensors.suite import BodyMotion
from nest_mjx.vessel.mjcf import HULL_BODY


class ModelLayout:
    """qpos/qvel addresses of the hull and top-plate free joints and the leg slides of one compiled model."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.nbody = model.nbody
        self.hull_id = model.body(HULL_BODY).id
        self.plate_id = model.body(PLATE_BODY).id
        self.hull_qpos = int(model.jnt_qposadr[model.body_jntadr[self.hull_id]])
        self.plate_qpos = int(model.jnt_qposadr[model.body_jntadr[self.plate_id]])
        self.hull_qvel = int(model.jnt_dofadr[model.body_jntadr[self.hull_id]])
        self.plate_qvel = int(model.jnt_dofadr[model.body_jntadr[self.plate_id]])
        self.slide_qpos = np.array([model.jnt_qposadr[model.joint(n).id] for n in SLIDE_JOINTS])
        self.slide_qvel = np.array([model.jnt_dofadr[model.joint(n).id] for n in SLIDE_JOINTS])
        self.qpos0 = jnp.asarray(model.qpos0, jnp.float32)
        self.design_hull_pos = jnp.asarray(model.qpos0[self.hull_qpos : self.hull_qpos + 3], jnp.float32)
        q0 = model.qpos0
        hull_rot0 = np.zeros(9)
        mujoco.mju_quat2Mat(hull_rot0, q0[self.hull_qpos + 3 : self.hull_qpos + 7])
        rel = hull_rot0.reshape(3, 3).T @ (q0[self.plate_qpos : self.plate_qpos + 3] - q0[self.hull_qpos : self.hull_qpos + 3])
        self.plate_offset = jnp.asarray(rel, jnp.float32)  # plate origin in the hull frame at mid-stroke

    def _free_body_motion(self, data: mjx.Data, qpos: int, qvel: int) -> BodyMotion:
        q, v = data.qpos[qpos : qpos + 7], data.qvel[qvel : qvel + 6]
        return BodyMotion(quat=q[3:], pos=q[:3], vel=v[:3], omega_body=v[3:])

    def hull_motion(self, data: mjx.Data) -> BodyMotion:
        """True pose and velocity of the hull frame (the vessel IMU's point)."""
        return self._free_body_motion(data, self.hull_qpos, self.hull_qvel)

    def plate_motion(self, data: mjx.Data) -> BodyMotion:
        """True pose and velocity of the top plate frame (the platform IMU's point)."""
        return self._free_body_motion(data, self.plate_qpos, self.plate_qvel)

    def leg_lengths(self, data: mjx.Data) -> jax.Array:
        """Leg lengths (3,), m: the slide encoders."""
        return data.qpos[self.slide_qpos]

    def leg_speeds(self, data: mjx.Data) -> jax.Array:
        """Leg extension rates (3,), m/s (true, not an encoder's)."""
        return data.qvel[self.slide_qvel]

    def at_rest(self, data: mjx.Data, pos: jax.Array, quat: jax.Array) -> mjx.Data:
        """`data` with the hull at (pos, quat) and at rest, legs at mid-stroke, the chain closed."""
        qpos = self.qpos0.at[self.hull_qpos : self.hull_qpos + 3].set(pos)
        qpos = qpos.at[self.hull_qpos + 3 : self.hull_qpos + 7].set(quat)
        qpos = qpos.at[self.plate_qpos : self.plate_qpos + 3].set(pos + quat_to_mat(quat) @ self.plate_offset)
        qpos = qpos.at[self.plate_qpos + 3 : self.plate_qpos + 7].set(quat)
        return data.replace(qpos=qpos, qvel=jnp.zeros_like(data.qvel))


__all__ = ["ModelLayout"]
