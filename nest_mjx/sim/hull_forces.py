"""The wave field the hull feels and the wrench on it: mesh hydrostatics, damping and wind, for `xfrc_applied`."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from nest_mjx.rotations import quat_to_mat
from nest_mjx.sensors.suite import BodyMotion
from nest_mjx.sim.config import SimConfig
from nest_mjx.vessel.hull import hull_mesh, hydrostatic_properties
from nest_mjx.vessel.hydrostatics import damping_wrench, hydrostatic_wrench, wind_wrench
from waves import GRAVITY, SeaState, WaveField, WaveSpectrum, field_at, pressure_heads_at, sample_channels


class HullForces:
    """The hull's mesh (vertices in the hull frame, faces), its keel depth and mass, and the forces on it."""

    def __init__(self, config: SimConfig, model: mujoco.MjModel, hull_id: int) -> None:
        self.config = config
        vertices, faces = hull_mesh(config.vessel.hull, refine=config.vessel.hull_mesh_refine)
        self.vertices = jnp.asarray(vertices)
        self.faces = np.asarray(faces)
        self.keel_depth = float(hydrostatic_properties(config.vessel.hull, vertices, faces).draft)
        self.weight = float(model.body_subtreemass[0]) * GRAVITY
        self.com_offset = jnp.asarray(model.body_ipos[hull_id], jnp.float32)  # CoM in the hull frame

    def wave_heads(self, spectrum: WaveSpectrum, t: jax.Array) -> WaveField:
        """The field hydrostatics reads: surface height, plus the pressure head at the keel depth when decaying."""
        if self.config.pressure_decay:
            return pressure_heads_at(self.config.grid, spectrum, t, (0.0, self.keel_depth))
        return field_at(self.config.grid, spectrum, t, slopes=False)

    def wrench(self, hull: BodyMotion, heads: WaveField, sea: SeaState) -> jax.Array:
        """Hydrostatic + damping + wind wrench on the hull's CoM, (6,) world frame.

        The pressure head at a hull vertex at height z (still water at z = 0) is
        head(z) - z, where head is the wave's own head: the surface height at the
        waterline and, with `pressure_decay`, blended linearly down to the exp(-k T)-damped
        field at the keel depth T (below T it stays there). Each mode's exp(k z) is convex,
        so the blend slightly overstates the head between waterline and keel. A vertex is
        wet where its head is positive.
        """
        rot = quat_to_mat(hull.quat)
        vertices = self.vertices @ rot.T + hull.pos
        heads_at = sample_channels(heads, vertices[None])[0]
        head = heads_at[:, 0]
        if self.config.pressure_decay:
            head = head + (heads_at[:, 1] - head) * jnp.clip(-vertices[:, 2] / self.keel_depth, 0.0, 1.0)
        depth = (head - vertices[:, 2])[self.faces]
        com = hull.pos + rot @ self.com_offset
        force, torque = hydrostatic_wrench(vertices[self.faces], depth, com)
        wet = force[2] / self.weight
        f_damp, t_damp = damping_wrench(hull.vel, rot @ hull.omega_body, hull.quat, wet, self.config.damping)
        wind_xy = sea.wind_speed * jnp.stack([jnp.cos(sea.wind_direction), jnp.sin(sea.wind_direction)])
        f_wind, t_wind = wind_wrench(wind_xy, hull.vel, hull.quat, self.config.wind)
        return jnp.concatenate([force + f_damp + f_wind, torque + t_damp + t_wind])


__all__ = ["HullForces"]
