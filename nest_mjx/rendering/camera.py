"""The stabilised downward gimbal: camera frames, pinhole rays and projection, the LiDAR scan pattern.

The gimbal holds every sensor level, looking straight down; only the UAV's position and
yaw reach it (its roll and pitch are stabilised away). Camera frame (OpenCV): x to the
image's right, y down the image, z along the optical axis (world down). The image's top
points along the UAV's nose, so the image's right is the UAV's starboard side.

Pixels: (row v, column u), pixel (v, u) covers [u, u + 1) x [v, v + 1) in continuous
image coordinates and its ray goes through the centre (u + 0.5, v + 0.5); `project`
returns continuous coordinates, so a point on pixel (v, u)'s ray projects to
(v + 0.5, u + 0.5).

LiDAR scan pattern (`LidarSpec`): a downward cone of `rings` elevation rings by `azimuths`
columns. Ring i (row i) is `off_nadir(i)` from straight down, evenly spaced from
`min_off_nadir_deg` (row 0, the innermost) to `max_off_nadir_deg`; column j is the
azimuth 2 pi j / azimuths counter-clockwise seen from above, from the UAV's nose (j = 0)
toward its port side. Rows and columns are the range image's axes.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class CameraSpec:
    """A square pinhole camera: `size` pixels a side, `fov_deg` across (horizontal = vertical)."""

    size: int
    fov_deg: float

    @property
    def focal_px(self) -> float:
        """Focal length in pixels."""
        return 0.5 * self.size / math.tan(math.radians(0.5 * self.fov_deg))

    @property
    def pixel_angle(self) -> float:
        """Angle one pixel subtends at the image centre (rad), for footprint filtering."""
        return 1.0 / self.focal_px

    @property
    def max_tan(self) -> float:
        """tan of the largest off-axis angle of any ray (the image corner)."""
        return math.sqrt(2.0) * math.tan(math.radians(0.5 * self.fov_deg))


@dataclasses.dataclass(frozen=True)
class LidarSpec:
    """A downward-cone scanning LiDAR and its range image (rows = rings, columns = azimuths).

    Defaults: 16 rings from 1.5 to 45 deg off nadir by 64 azimuths (5.6 deg apart),
    returns out to 40 m (the UAV flies below 12 m: the outer ring meets the sea at
    ~17 m). Water returns little near-infrared except near specular incidence: the
    chance of a return off the sea is `water_return` exp(-(incidence / water_lobe_deg)^2),
    with the incidence angle taken to the local wave normal; solids always return.
    """

    rings: int = 16
    azimuths: int = 64
    min_off_nadir_deg: float = 1.5
    max_off_nadir_deg: float = 45.0
    max_range: float = 40.0
    water_return: float = 0.9
    water_lobe_deg: float = 12.0

    @property
    def ring_step(self) -> float:
        """Angle between neighbouring rings (rad)."""
        return math.radians(self.max_off_nadir_deg - self.min_off_nadir_deg) / (self.rings - 1)

    @property
    def max_tan(self) -> float:
        """tan of the outermost ring's off-nadir angle."""
        return math.tan(math.radians(self.max_off_nadir_deg))

    def off_nadir(self) -> np.ndarray:
        """Off-nadir angle of each ring (rad), (rings,)."""
        return math.radians(self.min_off_nadir_deg) + self.ring_step * np.arange(self.rings)


def gimbal_frame(yaw: jax.Array) -> jax.Array:
    """World-from-camera rotation (3, 3) of the level downward gimbal: columns are the camera's x, y, z."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    right = jnp.stack([s, -c, 0.0 * c])  # starboard
    down_image = jnp.stack([-c, -s, 0.0 * c])  # toward the tail
    return jnp.stack([right, down_image, jnp.array([0.0, 0.0, -1.0])], axis=1)


def camera_rays(spec: CameraSpec, yaw: jax.Array) -> jax.Array:
    """Unit world directions (size * size, 3) of every pixel's ray, row-major (v, u)."""
    centres = (np.arange(spec.size) + 0.5 - 0.5 * spec.size) / spec.focal_px
    y, x = np.meshgrid(centres, centres, indexing="ij")
    local = np.stack([x, y, np.ones_like(x)], axis=-1).reshape(-1, 3)
    local = local / np.linalg.norm(local, axis=-1, keepdims=True)
    return jnp.asarray(local, jnp.float32) @ gimbal_frame(yaw).T


def project(spec: CameraSpec, cam_pos: jax.Array, yaw: jax.Array, points: jax.Array) -> jax.Array:
    """Continuous image coordinates (..., 2) as (v, u) of world points (..., 3); see the module doc."""
    local = (points - cam_pos) @ gimbal_frame(yaw)
    uv = local[..., :2] / local[..., 2:3] * spec.focal_px + 0.5 * spec.size
    return uv[..., ::-1]


def lidar_rays(spec: LidarSpec, yaw: jax.Array) -> jax.Array:
    """Unit world directions (rings * azimuths, 3) of the scan pattern, row-major (ring, azimuth)."""
    theta = spec.off_nadir()[:, None]
    phi = 2.0 * np.pi * np.arange(spec.azimuths)[None, :] / spec.azimuths
    sin_t = np.sin(theta)
    body = np.stack(
        np.broadcast_arrays(sin_t * np.cos(phi), sin_t * np.sin(phi), -np.cos(theta)), axis=-1
    ).reshape(-1, 3)
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    yaw_mat = jnp.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return jnp.asarray(body, jnp.float32) @ yaw_mat.T


def lidar_pixel(spec: LidarSpec, sensor_pos: jax.Array, yaw: jax.Array, points: jax.Array) -> jax.Array:
    """Continuous (row, column) of world points (..., 3) in the range image; integer values are ray centres."""
    rel = points - sensor_pos
    theta = jnp.arctan2(jnp.hypot(rel[..., 0], rel[..., 1]), -rel[..., 2])
    phi = jnp.mod(jnp.arctan2(rel[..., 1], rel[..., 0]) - yaw, 2.0 * jnp.pi)
    row = (theta - math.radians(spec.min_off_nadir_deg)) / spec.ring_step
    return jnp.stack([row, phi * spec.azimuths / (2.0 * jnp.pi)], axis=-1)


__all__ = ["CameraSpec", "LidarSpec", "camera_rays", "gimbal_frame", "lidar_pixel", "lidar_rays", "project"]
