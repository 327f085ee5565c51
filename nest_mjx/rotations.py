"""Quaternion and rotation helpers shared by the sensors, controllers and metrics.

Conventions (the same everywhere in the project):
- quaternions are MuJoCo's (w, x, y, z), unit norm, and rotate body vectors into
  the world: v_world = R(q) v_body;
- roll, pitch, yaw are the aerospace intrinsic Z-Y-X angles, R = Rz(yaw) Ry(pitch)
  Rx(roll), with world z up (MuJoCo's default gravity is -z);
- tilt is the angle between the body z axis and world up, whatever its direction.
All functions take a single rotation (no batch axis); use `jax.vmap` for batches.
"""

import jax
import jax.numpy as jnp

Array = jax.Array


def quat_multiply(q1: Array, q2: Array) -> Array:
    """Hamilton product q1 * q2 (apply q2 first, then q1)."""
    w1, x1, y1, z1 = q1
    w2, x2, y2, z2 = q2
    return jnp.stack([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ])


def quat_to_mat(q: Array) -> Array:
    """Rotation matrix R (world from body) of a unit quaternion."""
    w, x, y, z = q
    return jnp.stack([
        jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)]),
        jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)]),
        jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]),
    ])


def as_matrix(rot: Array) -> Array:
    """A rotation given as a (3, 3) matrix or a (4,) quaternion, as a matrix."""
    return quat_to_mat(rot) if rot.shape == (4,) else rot


def quat_from_rpy(roll: Array, pitch: Array, yaw: Array) -> Array:
    """Quaternion of R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = jnp.cos(roll / 2), jnp.sin(roll / 2)
    cp, sp = jnp.cos(pitch / 2), jnp.sin(pitch / 2)
    cy, sy = jnp.cos(yaw / 2), jnp.sin(yaw / 2)
    return jnp.stack([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def mat_from_rpy(roll: Array, pitch: Array, yaw: Array) -> Array:
    """R = Rz(yaw) Ry(pitch) Rx(roll) as a (3, 3) matrix."""
    cr, sr = jnp.cos(roll), jnp.sin(roll)
    cp, sp = jnp.cos(pitch), jnp.sin(pitch)
    cy, sy = jnp.cos(yaw), jnp.sin(yaw)
    return jnp.stack([
        jnp.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr]),
        jnp.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr]),
        jnp.stack([-sp, cp * sr, cp * cr]),
    ])


def rpy_from_mat(r: Array) -> Array:
    """(roll, pitch, yaw) of a (..., 3, 3) rotation matrix; pitch in [-pi/2, pi/2]."""
    roll = jnp.arctan2(r[..., 2, 1], r[..., 2, 2])
    pitch = jnp.arcsin(jnp.clip(-r[..., 2, 0], -1.0, 1.0))
    yaw = jnp.arctan2(r[..., 1, 0], r[..., 0, 0])
    return jnp.stack([roll, pitch, yaw], axis=-1)


def rpy_from_quat(q: Array) -> Array:
    """(roll, pitch, yaw) of a unit quaternion."""
    return rpy_from_mat(quat_to_mat(q))


def tilt(rot: Array) -> Array:
    """Angle (rad) between the body z axis and world up, of a matrix or quaternion.

    atan2 of the horizontal and vertical parts of the body z axis keeps full
    float32 resolution near level, where arccos(R[2, 2]) would not (0.02 deg).
    """
    z_axis = as_matrix(rot)[:, 2]
    return jnp.arctan2(jnp.sqrt(z_axis[0] ** 2 + z_axis[1] ** 2), z_axis[2])


def quat_integrate(q: Array, omega_body: Array, dt: Array) -> Array:
    """Advance q by a constant body angular velocity over dt (exact exponential map)."""
    angle = jnp.linalg.norm(omega_body) * dt
    # sin(angle / 2) / |omega| written with sinc, which is smooth at omega = 0.
    vec = omega_body * (dt / 2) * jnp.sinc(angle / (2 * jnp.pi))
    dq = jnp.concatenate([jnp.cos(angle / 2)[None], vec])
    q_new = quat_multiply(q, dq)
    return q_new / jnp.linalg.norm(q_new)


def euler_rates(omega_body: Array, roll: Array, pitch: Array) -> Array:
    """(roll, pitch, yaw) rates from the body angular velocity (singular at pitch = +-90 deg)."""
    p, q, r = omega_body
    sr, cr = jnp.sin(roll), jnp.cos(roll)
    turn = q * sr + r * cr
    return jnp.stack([p + turn * jnp.tan(pitch), q * cr - r * sr, turn / jnp.cos(pitch)])
