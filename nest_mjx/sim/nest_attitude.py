"""The Nest's attitude through the hull: the vessel filter composed with the leg encoders, blended in.

The platform filter's roll/pitch carries the platform accelerometer's turn-on offset;
the vessel filter composed with the leg encoders' forward kinematics carries the vessel
accelerometer's, an independent one (docs/accelerometer_offset.md). A weighted mean of
the two lowers the offset's share of the estimate by up to 1/sqrt(2), without changing
a sensor. The encoders are taken as exact: a 0.1 mm count on the Nest's ~0.5 m joint
circle is 0.01 deg, far below the filters' errors. The weight
(`SensorSuite.encoder_weight`) is chosen by `bench/encoder_fusion.py`.
"""

from __future__ import annotations

import jax

from nest_mjx.nest.kinematics import NestGeometry, forward_kinematics, platform_pose
from nest_mjx.rotations import quat_to_mat, rpy_from_mat
from nest_mjx.sensors.suite import Readings, SensorState


def platform_rp_through_hull(sensors: SensorState, leg_lengths: jax.Array, geom: NestGeometry) -> jax.Array:
    """World (roll, pitch) of the top plate from the vessel filter and the leg encoders, (2,)."""
    roll, pitch, heave = forward_kinematics(geom, leg_lengths)
    plate = quat_to_mat(sensors.vessel_attitude.quat) @ platform_pose(geom, roll, pitch, heave).rot
    return rpy_from_mat(plate)[:2]


def fuse_platform_attitude(
    readings: Readings, sensors: SensorState, leg_lengths: jax.Array, geom: NestGeometry, weight: float
) -> Readings:
    """`readings` with platform_rp = (1 - weight) x its own filter + weight x through the hull (rates unchanged)."""
    if weight == 0.0:
        return readings
    through_hull = platform_rp_through_hull(sensors, leg_lengths, geom)
    return readings._replace(platform_rp=(1.0 - weight) * readings.platform_rp + weight * through_hull)


__all__ = ["fuse_platform_attitude", "platform_rp_through_hull"]
