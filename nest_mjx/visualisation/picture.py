"""An offscreen MuJoCo picture of one instant of a trial: the vessel and the Nest at the trial's qpos, on its own sea.

The vessel's MJCF with its flat ground plane swapped for the sea patch of that instant
(`sea_mesh`) as a static mesh, posed at the trajectory's qpos and rendered with
`mujoco.Renderer` (headless: set `MUJOCO_GL=egl` before mujoco is imported).
"""

from __future__ import annotations

import mujoco
import numpy as np

from nest_mjx.evaluation.trajectory import Trajectory
from nest_mjx.sim.simulator import Simulator
from nest_mjx.visualisation.model import model_spec
from nest_mjx.visualisation.sea_mesh import SeaFrames

SEA_RGBA = (0.12, 0.35, 0.55, 1.0)


def picture_model(sim: Simulator, sea: SeaFrames, frame: int, size: tuple[int, int]) -> mujoco.MjModel:
    """The vessel model with sea frame `frame` in place of the ground plane, its offscreen buffer `size` (w, h)."""
    spec = model_spec(sim)
    for geom in list(spec.worldbody.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_PLANE:
            spec.delete(geom)
    spec.add_mesh(name="sea", uservert=sea.vertices[frame].ravel().tolist(), userface=sea.triangles.ravel().tolist(),
                  inertia=mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL)
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="sea", rgba=list(SEA_RGBA), contype=0,
                            conaffinity=0)
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     rgb1=[0.55, 0.7, 0.88], rgb2=[0.92, 0.95, 1.0], width=256, height=256)
    spec.worldbody.add_light(type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, dir=[-0.4, 0.3, -1.0], castshadow=False,
                             diffuse=[0.6, 0.6, 0.6])
    spec.visual.global_.offwidth, spec.visual.global_.offheight = size
    spec.visual.headlight.ambient = [0.3, 0.3, 0.3]
    return spec.compile()


def render_instant(sim: Simulator, trajectory: Trajectory, sea: SeaFrames, frame: int, size: tuple[int, int] = (1280, 720),
                   azimuth: float = 135.0, elevation: float = -22.0, distance: float = 8.0) -> np.ndarray:
    """RGB (h, w, 3) of sea frame `frame`: the model at that frame's qpos, an orbit camera on the hull."""
    model = picture_model(sim, sea, frame, size)
    data = mujoco.MjData(model)
    data.qpos[:] = trajectory.frames.qpos[sea.steps[frame]]
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = data.xpos[sim.layout.hull_id] + np.array([0.0, 0.0, 0.3])
    camera.azimuth, camera.elevation, camera.distance = azimuth, elevation, distance
    with mujoco.Renderer(model, height=size[1], width=size[0]) as renderer:
        renderer.update_scene(data, camera)
        return renderer.render()


__all__ = ["picture_model", "render_instant"]
