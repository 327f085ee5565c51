"""The Nest's attitude through the hull: the vessel filter composed with the leg encoders, blended in.

The platform filter's roll/pitch carries the platform accelerometer's turn-on offset;
the vessel filter composed with the leg encoders' forward kinematics carries the vessel
accelerometer's, an independent one (docs/accelerometer_offset.md). A weighted mean of
the two lowers the offset's share of the estimate by up to 1/sqrt(2), without changing
a sensor. The encoders are taken as exact: a 0.1 mm count on the Nest's ~0.5 m joint
circle is 0.01 deg, far below the filters' errors. The weight
(`SensorSuite.encoder_weight`) is chosen by `bench/encoder_fusion.py`.

The encoders' forward kinematics is solved here once per control step and carried in
`Readings.encoder_rph`, which every other user (the stabilisers' error,
`Simulator.nest_error_one`) reads.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from nest_mjx.nest.kinematics import NestGeometry, forward_kinematics, platform_pose
from nest_mjx.rotations import quat_to_mat, rpy_from_mat
from nest_mjx.sensors.suite import Readings, SensorState


def encoder_attitude(leg_lengths: jax.Array, geom: NestGeometry) -> jax.Array:
    """Deck-relative (roll, pitch, heave) of the top plate from the leg encoders (forward kinematics), (3,)."""
    return jnp.stack(forward_kinematics(geom, leg_lengths))


def platform_rp_through_hull(sensors: SensorState, encoder_rph: jax.Array, geom: NestGeometry) -> jax.Array:
    """World (roll, pitch) of the top plate from the vessel filter and the encoders' attitude (`encoder_attitude`), (2,)."""
    roll, pitch, heave = encoder_rph
    plate = quat_to_mat(sensors.vessel_attitude.quat) @ platform_pose(geom, roll, pitch, heave).rot
    return rpy_from_mat(plate)[:2]


def fuse_platform_attitude(
    readings: Readings, sensors: SensorState, leg_lengths: jax.Array, geom: NestGeometry, weight: float
) -> Readings:
    """`readings` with the encoders' attitude (`encoder_rph`) and platform_rp = (1 - weight) x its own
    filter + weight x through the hull (rates unchanged)."""
    encoder_rph = encoder_attitude(leg_lengths, geom)
    readings = readings._replace(encoder_rph=encoder_rph)
    if weight == 0.0:
        return readings
    through_hull = platform_rp_through_hull(sensors, encoder_rph, geom)
    return readings._replace(platform_rp=(1.0 - weight) * readings.platform_rp + weight * through_hull)


__all__ = ["encoder_attitude", "fuse_platform_attitude", "platform_rp_through_hull"]
