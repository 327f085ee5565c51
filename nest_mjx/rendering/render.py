"""One env's sensor frame: the static `RenderConfig`, the `Observation`, and the functions the env vmaps.

Per render: one sea patch under the UAV (`sea.sea_patch`) shared by the three sensors,
each sensor's rays cast against it and the solids (`surface.cast`), shaded (`rgb`,
`thermal`) or ranged (`lidar`), then degraded by the episode's draw (`degradation`).
A modality the suite leaves out is not rendered at all.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from nest_mjx.rendering.camera import CameraSpec, LidarSpec, camera_rays, lidar_rays
from nest_mjx.rendering.degradation import RENDER_SUITES, Degradation, RenderSuite, degrade_camera, degrade_lidar
from nest_mjx.rendering.geometry import PAD, RenderGeometry, RenderScene
from nest_mjx.rendering.lidar import lidar_ranges
from nest_mjx.rendering.marker import MarkerSpec
from nest_mjx.rendering.rgb import RgbLook, glint_slope_variance, shade_rgb
from nest_mjx.rendering.sea import SeaPatch, sea_patch
from nest_mjx.rendering.surface import Surface, cast, sun_direction
from nest_mjx.rendering.thermal import ThermalLook, apparent_temperature, to_display
from waves.field import WaveGrid, WaveSpectrum

LIDAR_BEAM_RAD = 3e-3  # beam divergence: the LiDAR's footprint (unused by its shading, kept physical)
RGB_VEIL = (0.80, 0.80, 0.82)  # glare/fog haze colour
RGB_OCCLUDER = 0.08  # a dark smudge on the lens


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class RenderConfig:
    """Everything static about the UAV's sensors and the rendered scene (task v1 resolutions)."""

    rgb: CameraSpec = CameraSpec(size=64, fov_deg=90.0)
    thermal: CameraSpec = CameraSpec(size=32, fov_deg=60.0)
    lidar: LidarSpec = LidarSpec()
    geometry: RenderGeometry = RenderGeometry()
    marker: MarkerSpec = MarkerSpec()
    rgb_look: RgbLook = RgbLook()
    thermal_look: ThermalLook = ThermalLook()
    sun_elevation_deg: float = 50.0
    sun_azimuth_deg: float = 150.0
    wave_grid: WaveGrid = WaveGrid()  # the simulator's: the same spectra, dispersion and repeat period
    sea_nodes: int = 128
    suite: RenderSuite = RENDER_SUITES["as-built"]

    @property
    def max_tan(self) -> float:
        """tan of the widest ray of any simulated sensor (sizes the sea patch)."""
        specs = zip(self.suite.faults(), (self.rgb.max_tan, self.thermal.max_tan, self.lidar.max_tan))
        return max((tan for faults, tan in specs if faults is not None), default=1.0)


class Observation(NamedTuple):
    """What the UAV's sensors deliver at one decision; a dropped modality is zeros with mask 0."""

    rgb: jax.Array  # (64, 64, 3) float32 in [0, 1], gamma-encoded, row 0 toward the nose
    thermal: jax.Array  # (32, 32) float32 in [0, 1], apparent temperature over ThermalLook.span_c
    lidar: jax.Array  # (16, 64) float32 range (m), 0 = no return; rows = rings, columns = azimuths
    mask: jax.Array  # (3,) float32, 1 = delivered, in MODALITIES order (rgb, thermal, lidar)


class Sea(NamedTuple):
    """The sea one env renders: its spectrum (no batch axis; the grid settings are `RenderConfig.wave_grid`) and the time."""

    spectrum: WaveSpectrum  # h0, h0_neg_conj (N, N//2+1), tile ()
    t: jax.Array  # () s
    wind_speed: jax.Array  # () U10 (m/s), the SeaState's: how rough the facets below the modes are (glint)


def patch_under(config: RenderConfig, sea: Sea, uav_pos: jax.Array) -> SeaPatch:
    """The sea patch every sensor's rays are cast against, centred under the UAV."""
    reach = config.max_tan * jnp.maximum(uav_pos[2], 0.5)
    return sea_patch(config.wave_grid, sea.spectrum, sea.t, uav_pos[:2], reach, config.sea_nodes)


def surfaces(
    config: RenderConfig, scene: RenderScene, sea: Sea, uav_pos: jax.Array, uav_yaw: jax.Array
) -> tuple[tuple[Surface, jax.Array] | None, ...]:
    """What every ray of each simulated sensor meets, with the rays: ((Surface, dirs) or None) per modality.

    Ground truth, e.g. for labels.
    """
    return _cast_all(config, scene, patch_under(config, sea, uav_pos), uav_pos, uav_yaw)


def _cast_all(
    config: RenderConfig, scene: RenderScene, patch: SeaPatch, uav_pos: jax.Array, uav_yaw: jax.Array
) -> tuple[tuple[Surface, jax.Array] | None, ...]:
    """`surfaces` on a given sea patch: all rays through one `cast` (one trace)."""
    rays = (
        (camera_rays(config.rgb, uav_yaw), config.rgb.pixel_angle),
        (camera_rays(config.thermal, uav_yaw), config.thermal.pixel_angle),
        (lidar_rays(config.lidar, uav_yaw), LIDAR_BEAM_RAD),
    )
    chosen = [(dirs, angle) for (dirs, angle), faults in zip(rays, config.suite.faults()) if faults is not None]
    if not chosen:
        return (None, None, None)
    dirs = jnp.concatenate([d for d, _ in chosen])
    angles = jnp.concatenate([jnp.full(d.shape[0], a, jnp.float32) for d, a in chosen])
    surface = cast(config.geometry, scene, patch, uav_pos, dirs, angles)
    out, start = [], 0
    for (d, _), faults in zip(rays, config.suite.faults()):
        if faults is None:
            out.append(None)
            continue
        stop = start + d.shape[0]
        out.append((Surface(*(x[start:stop] for x in surface)), d))
        start = stop
    return tuple(out)


def render_frame(
    config: RenderConfig,
    scene: RenderScene,
    sea: Sea,
    uav_pos: jax.Array,
    uav_yaw: jax.Array,
    degradation: Degradation,
    key: jax.Array,
) -> tuple[Observation, jax.Array]:
    """Render and degrade every modality for one env at one instant (jit- and vmap-safe).

    `uav_pos` (3,) is the gimbal's world position (the sensors' common centre), `uav_yaw`
    () its heading; `degradation` is the episode's `draw_degradation(config.suite, k)`;
    `key` draws this frame's noise and LiDAR dropouts. Returns the observation and, as
    ground truth, how many rays of each modality meet the pad, (3,) int32: geometric
    (before degradations; 0 for an unsimulated modality), what the task's "marker out
    of every sensor's view" and an auxiliary marker head need.
    """
    suite = config.suite
    sun = sun_direction(config.sun_elevation_deg, config.sun_azimuth_deg)
    patch = patch_under(config, sea, uav_pos)
    seen = _cast_all(config, scene, patch, uav_pos, uav_yaw)
    seen_rgb, seen_thermal, seen_lidar = seen
    k_rgb, k_thermal, k_lidar, k_returns = jax.random.split(key, 4)
    rgb = jnp.zeros((config.rgb.size, config.rgb.size, 3))
    thermal = jnp.zeros((config.thermal.size, config.thermal.size))
    lidar = jnp.zeros((config.lidar.rings, config.lidar.azimuths))
    if seen_rgb is not None:
        glint_var = glint_slope_variance(config.rgb_look, sea.wind_speed, patch.slope_variance)
        clean = shade_rgb(config.rgb_look, config.marker, *seen_rgb, sun, glint_var).reshape(rgb.shape)
        rgb = degrade_camera(clean, suite.rgb, degradation, 0, k_rgb, jnp.asarray(RGB_VEIL), RGB_OCCLUDER)
    if seen_thermal is not None:
        look = config.thermal_look
        clean = to_display(look, apparent_temperature(look, config.marker, *seen_thermal, sun)).reshape(thermal.shape)
        occluder = to_display(look, jnp.float32(look.air_c))  # a droplet at the air's temperature
        thermal = degrade_camera(clean, suite.thermal, degradation, 1, k_thermal, jnp.mean(clean), occluder)
    if seen_lidar is not None:
        ranges = lidar_ranges(config.lidar, *seen_lidar, k_returns)
        lidar = degrade_lidar(ranges, suite.lidar, degradation, 2, k_lidar)
    simulated = jnp.array([faults is not None for faults in suite.faults()])
    mask = (simulated & ~degradation.dropped).astype(jnp.float32)
    pad_rays = jnp.stack([jnp.sum(s[0].material == PAD) if s is not None else jnp.int32(0) for s in seen]).astype(jnp.int32)
    return Observation(rgb=rgb, thermal=thermal, lidar=lidar, mask=mask), pad_rays


def render_all(*args: Any) -> Observation:
    """The observation of `render_frame` (the same arguments) without the ground truth."""
    return render_frame(*args)[0]


__all__ = ["LIDAR_BEAM_RAD", "Observation", "RenderConfig", "Sea", "patch_under", "render_all", "render_frame", "surfaces"]
