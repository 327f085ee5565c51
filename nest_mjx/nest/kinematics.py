"""3-RPU Nest geometry, closed-form inverse kinematics, numeric forward kinematics and workspace limits.

Frames. The Nest base frame sits on the deck at the centre of the three base joints:
x forward (bow), y to port, z up. The platform frame sits at the centre of the three
platform (spherical) joints of the top plate. Its orientation relative to the base is

    R = Rz(yaw) @ Ry(pitch) @ Rx(roll)        (ZYX / aerospace convention)

so `roll` is about x, `pitch` about y (positive pitch lowers the bow-side joint), and
`yaw` is the linkage's parasitic torsion.  `heave` is the height of the platform frame
above `NestGeometry.home_height` (the height at which a level platform has all three
legs at mid-stroke).

Mechanism. Leg i: a revolute joint at base point B_i with its axis tangential
t_i = (-sin a_i, cos a_i, 0), a prismatic (actuated) joint along the leg, and a joint at
the platform point P_i = p + R b_i.  A rigid 3-RPU with fixed universal-joint axes has
no spare mobility and binds; real ones work because the rod spins in its bore, so the
platform end behaves as a spherical joint.  We therefore model it as 3-RPS with rod
spin assumed.  Each leg is confined to its radial plane, t_i . (P_i - B_i) = 0, and
because t_i . B_i = 0 this is t_i . (p + R b_i) = 0: three constraints that fix the
parasitic x, y and yaw given roll and pitch (closed form, see `parasitic_motion`).

Everything is pure jax.numpy, float32-friendly and jit / vmap / grad safe; the geometry
is a frozen (hashable) dataclass, so it can be closed over or passed as a static arg.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from nest_mjx.rotations import mat_from_rpy


@dataclasses.dataclass(frozen=True)
class NestGeometry:
    """Dimensions and drive limits of the 3-RPU Nest (SI units).

    Defaults: a platform sized for a ~1 m landing pad on the catamaran's deck.

    - base_radius 0.30 m, platform_radius 0.30 m: equal radii, so the legs are
      vertical at the home pose (no parasitic motion at level, simplest stiff frame);
      the 0.6 m joint circle sits well inside the 1 m pad.
    - leg_mid 0.35 m, stroke +-0.10 m: a compact inline lead-screw actuator
      (closed length 0.25 m = 1.25 x its 0.20 m stroke, a telescoping design).
      Reach at mid heave (heave = 0): pitch +19.8 / -19.3 deg, roll +-22.5 deg (the
      bow leg limits pitch, 0.10 m over 0.30 m; the two aft legs limit roll, 0.10 m
      over 0.26 m); at least 19.3 deg in every direction.  Trading heave for tilt
      (`project_to_workspace`) extends pitch to +27 / -26 deg and roll to 22.7 deg.
    - max_leg_speed 0.25 m/s: full stroke in 0.8 s, several times the leg speed that
      compensating a few degrees of wave-induced deck tilt at 0.2-0.5 Hz needs.
    - driver_tau 0.03 s: first-order lag of the driver's position loop.
    - leg_angles: leg 0 toward the bow (+x), then 120 and 240 deg (port-aft,
      starboard-aft), counter-clockwise seen from above.
    """

    base_radius: float = 0.30
    platform_radius: float = 0.30
    leg_mid: float = 0.35
    stroke: float = 0.10
    max_leg_speed: float = 0.25
    driver_tau: float = 0.03
    leg_angles_deg: tuple[float, float, float] = (0.0, 120.0, 240.0)

    @property
    def leg_min(self) -> float:
        """Shortest leg length (fully retracted), m."""
        return self.leg_mid - self.stroke

    @property
    def leg_max(self) -> float:
        """Longest leg length (fully extended), m."""
        return self.leg_mid + self.stroke

    @property
    def home_height(self) -> float:
        """Height of the level platform frame above the base with legs at mid-stroke, m."""
        return math.sqrt(self.leg_mid**2 - (self.base_radius - self.platform_radius) ** 2)

    @property
    def radial_axes(self) -> np.ndarray:
        """(3, 3) unit vectors u_i from the centre toward leg i, in the base xy plane."""
        a = np.deg2rad(np.asarray(self.leg_angles_deg))
        return np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=-1).astype(np.float32)

    @property
    def tangential_axes(self) -> np.ndarray:
        """(3, 3) base revolute axes t_i = z x u_i (tangential, in the deck plane)."""
        a = np.deg2rad(np.asarray(self.leg_angles_deg))
        return np.stack([-np.sin(a), np.cos(a), np.zeros(3)], axis=-1).astype(np.float32)

    @property
    def base_points(self) -> np.ndarray:
        """(3, 3) base joint centres B_i in the base frame, m."""
        return self.base_radius * self.radial_axes

    @property
    def platform_points(self) -> np.ndarray:
        """(3, 3) platform joint centres b_i in the platform frame, m."""
        return self.platform_radius * self.radial_axes


class NestPose(NamedTuple):
    """Full 6-DoF pose of the platform frame in the Nest base frame."""

    pos: jax.Array  # (3,) platform frame origin p, m (x, y parasitic; z = home + heave)
    rot: jax.Array  # (3, 3) rotation R = Rz(yaw) Ry(pitch) Rx(roll)
    rpy: jax.Array  # (3,) roll, pitch, yaw (yaw parasitic), rad


def parasitic_motion(geom: NestGeometry, roll: jax.Array, pitch: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Parasitic (x, y, yaw) of the platform that satisfy t_i . (p + R b_i) = 0 for all legs.

    For three legs at 0/120/240 deg with equal platform radius r the three constraints
    reduce to R01 = R10 (yaw), y = -r R10 and x = r (R00 - R11) / 2.  With R in ZYX
    form, R01 = R10 gives tan(yaw) = sin(pitch) sin(roll) / (cos(pitch) + cos(roll)),
    smooth for |roll|, |pitch| < 90 deg.  Independent of heave and of the base radius.
    """
    yaw = jnp.arctan2(jnp.sin(pitch) * jnp.sin(roll), jnp.cos(pitch) + jnp.cos(roll))
    rot = mat_from_rpy(roll, pitch, yaw)
    r = geom.platform_radius
    return r * (rot[0, 0] - rot[1, 1]) / 2.0, -r * rot[1, 0], yaw


def platform_pose(geom: NestGeometry, roll: jax.Array, pitch: jax.Array, heave: jax.Array) -> NestPose:
    """Full platform pose for a commanded (roll, pitch, heave), parasitic terms included."""
    x, y, yaw = parasitic_motion(geom, roll, pitch)
    pos = jnp.stack([x, y, geom.home_height + heave])
    return NestPose(pos=pos, rot=mat_from_rpy(roll, pitch, yaw), rpy=jnp.stack([roll, pitch, yaw]))


def leg_vectors(geom: NestGeometry, pose: NestPose) -> jax.Array:
    """(3, 3) vectors P_i - B_i from each base joint to its platform joint, base frame."""
    return pose.pos + geom.platform_points @ pose.rot.T - geom.base_points


def constraint_residual(geom: NestGeometry, pose: NestPose) -> jax.Array:
    """(3,) t_i . (p + R b_i): zero when every leg stays in its radial plane."""
    tips = pose.pos + geom.platform_points @ pose.rot.T
    return jnp.sum(geom.tangential_axes * tips, axis=-1)


def inverse_kinematics(
    geom: NestGeometry, roll: jax.Array, pitch: jax.Array, heave: jax.Array
) -> tuple[jax.Array, NestPose]:
    """Closed-form IK: (roll, pitch, heave) -> leg lengths |p + R b_i - B_i| (3,) and the pose."""
    pose = platform_pose(geom, roll, pitch, heave)
    return jnp.linalg.norm(leg_vectors(geom, pose), axis=-1), pose


def forward_kinematics(
    geom: NestGeometry, leg_lengths: jax.Array, iters: int = 6
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Numeric FK: leg lengths (3,) -> (roll, pitch, heave) by a fixed number of Newton steps.

    Starts from the level pose at the mean leg height; the 3x3 Jacobian of the closed-
    form IK is well conditioned over the whole stroke (legs near vertical), and Newton
    converges quadratically: 4 steps reach float32 precision over the workspace, 6 give
    margin.
    """
    leg_lengths = jnp.asarray(leg_lengths, jnp.float32)

    def lengths(q: jax.Array) -> jax.Array:
        return inverse_kinematics(geom, q[0], q[1], q[2])[0]

    def newton(q: jax.Array, _) -> tuple[jax.Array, None]:
        jac = jax.jacfwd(lengths)(q)
        return q - jnp.linalg.solve(jac, lengths(q) - leg_lengths), None

    q0 = jnp.stack([0.0, 0.0, jnp.mean(leg_lengths) - geom.leg_mid])
    q, _ = jax.lax.scan(newton, q0, None, length=iters)
    return q[0], q[1], q[2]


# --- workspace -------------------------------------------------------------------

#: Roll/pitch requests are clipped to this before the workspace search (rad). It is
#: well past the geometric reach (~19-23 deg at mid heave), so it never binds a
#: feasible request, and keeps the tilt-scaling bisection on a monotone branch.
TILT_SEARCH_LIMIT = math.radians(40.0)


def heave_range(geom: NestGeometry, roll: jax.Array, pitch: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Closed-form heave interval [lo, hi] keeping all legs in stroke at this tilt.

    x, y and yaw do not depend on heave, so leg i has a fixed horizontal part d_i and a
    vertical part w_i + heave: L_i^2 = |d_i|^2 + (w_i + heave)^2, monotone in heave.
    Empty (lo > hi) when the tilt alone needs more than the stroke.
    """
    vec = leg_vectors(geom, platform_pose(geom, roll, pitch, jnp.zeros(())))
    d2 = vec[:, 0] ** 2 + vec[:, 1] ** 2
    w = vec[:, 2]
    lo = jnp.sqrt(jnp.maximum(geom.leg_min**2 - d2, 0.0)) - w
    hi = jnp.sqrt(jnp.maximum(geom.leg_max**2 - d2, 0.0)) - w
    return jnp.max(lo), jnp.min(hi)


def project_to_workspace(
    geom: NestGeometry, roll: jax.Array, pitch: jax.Array, heave: jax.Array, iters: int = 24
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Closest feasible (roll, pitch, heave), tilt has priority over heave.

    1. If the requested tilt fits in the stroke at some heave, keep it exactly and clip
       heave into `heave_range` (a feasible request comes back unchanged).
    2. Otherwise scale roll and pitch down together (same tilt direction) to the largest
       feasible fraction, found by `iters` bisection steps (24 -> 6e-8 of the request),
       always keeping the feasible end, then clip heave as in 1.
    """
    roll = jnp.clip(roll, -TILT_SEARCH_LIMIT, TILT_SEARCH_LIMIT)
    pitch = jnp.clip(pitch, -TILT_SEARCH_LIMIT, TILT_SEARCH_LIMIT)

    def slack(s: jax.Array) -> jax.Array:
        lo, hi = heave_range(geom, s * roll, s * pitch)
        return hi - lo

    def bisect(bounds: tuple[jax.Array, jax.Array], _) -> tuple[tuple[jax.Array, jax.Array], None]:
        s_ok, s_bad = bounds
        mid = 0.5 * (s_ok + s_bad)
        ok = slack(mid) >= 0.0
        return (jnp.where(ok, mid, s_ok), jnp.where(ok, s_bad, mid)), None

    (s_ok, _), _ = jax.lax.scan(bisect, (jnp.zeros(()), jnp.ones(())), None, length=iters)
    scale = jnp.where(slack(jnp.ones(())) >= 0.0, 1.0, s_ok)
    roll, pitch = scale * roll, scale * pitch
    lo, hi = heave_range(geom, roll, pitch)
    return roll, pitch, jnp.clip(heave, lo, jnp.maximum(lo, hi))
