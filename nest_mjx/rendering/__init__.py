"""The UAV's rendered sensors: RGB, thermal and LiDAR on a stabilised downward gimbal, in pure JAX.

Why an own ray caster. The scene is a handful of analytic solids (the pad's cylinder,
the vessel as three convex polytopes) plus the sea, seen at tens of pixels a side, so
the cost is rays x scene: ~6k rays (64 x 64 RGB, 32 x 32 thermal, 16 x 64 LiDAR) against
four solids is a few hundred thousand plane tests per env, cheaper than anything
general. MJX's Warp batch renderer (`mjx.render`) runs on NVIDIA GPUs only and needs a
JAX twin for CI anyway; `mjx.ray` has no cylinders (the pad would need a proxy) and
walks every geom of the physics model. Neither knows the sea, which is not a geom:
`sea` evaluates the wave mode sum on a fine patch under the UAV and intersects rays
with it. `bench/render_bench.py` measures renders per second against batch size on
whatever device JAX sees.

Modules, one job each: `camera` (gimbal frame, pinhole rays and projection, the LiDAR
scan pattern), `geometry` (render solids, their poses, ray casting), `sea` (the
surface patch and rays against it), `surface` (the nearest hit of either), `marker`
(the ArUco-like code and its heated border), `rgb` and `thermal` (shading), `lidar`
(ranges and water dropouts), `degradation` (the suites, per-episode draws, how a draw
spoils a render), `render` (the config, the observation, the entry points), `demo` (a
fixed scene for benchmarks, PNGs and tests).

API (one env, no batch axis: the env `jax.vmap`s over envs; `config` is static):

    config = RenderConfig(wave_grid=sim_grid, suite=RENDER_SUITES["degraded"])
    scene = make_scene(hull_pos, hull_quat_or_mat, pad_pos, pad_quat_or_mat)  # pad_pos: the pad_site
    sea = Sea(spectrum=one_env_wave_spectrum, t=sim_time, wind_speed=u10)  # no batch axis
    draw = draw_degradation(config.suite, episode_key)  # at reset; keep it in the state, show it in info
    obs, pad_rays = render_frame(config, scene, sea, uav_pos, uav_yaw, draw, frame_key)
    obs.rgb (64, 64, 3), obs.thermal (32, 32), obs.lidar (16, 64) m, obs.mask (3,)
    render_all(...)  # the same arguments, the observation alone

`uav_pos` is the gimbal's world position (the sensors' common centre), `uav_yaw` the
UAV's heading; `pad_rays` (3,) int32 counts the rays of each modality that meet the pad
(geometric ground truth, for the task's "marker out of every sensor's view", never an
observation). Batched: `jax.vmap(functools.partial(render_frame, config))` over envs.
Ground truth per ray (material, distance, pad-frame point), e.g. for labels or an
auxiliary marker head: `surfaces(config, scene, sea, uav_pos, uav_yaw)`. Image conventions (`camera`): row 0
toward the UAV's nose, column 0 to its port side; `project(spec, uav_pos, uav_yaw,
points)` and `lidar_pixel(...)` map world points to continuous (row, column).

Not modelled: shadows, the UAV itself, the Nest's legs, antialiasing of solid edges (one
ray per pixel; the marker's texture is footprint-filtered), choppy (displaced) seas.
"""

from nest_mjx.rendering.camera import CameraSpec, LidarSpec, lidar_pixel, project
from nest_mjx.rendering.degradation import (
    MODALITIES,
    RENDER_SUITES,
    Degradation,
    ModalityFaults,
    RenderSuite,
    draw_degradation,
    no_degradation,
)
from nest_mjx.rendering.geometry import RenderGeometry, RenderScene, make_scene
from nest_mjx.rendering.marker import MarkerSpec
from nest_mjx.rendering.render import Observation, RenderConfig, Sea, render_all, render_frame, surfaces

__all__ = [
    "MODALITIES",
    "RENDER_SUITES",
    "CameraSpec",
    "Degradation",
    "LidarSpec",
    "MarkerSpec",
    "ModalityFaults",
    "Observation",
    "RenderConfig",
    "RenderGeometry",
    "RenderScene",
    "RenderSuite",
    "Sea",
    "draw_degradation",
    "lidar_pixel",
    "make_scene",
    "no_degradation",
    "project",
    "render_all",
    "render_frame",
    "surfaces",
]
