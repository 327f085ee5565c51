"""MJCF of the whole Nest USV (mujoco.MjSpec): hull, four thrusters in a "+", IMU sites, the Nest.

The hull is a free body whose frame origin is the design centre of mass of the whole
vessel (`HullParams`): the hull mesh (visual only: it collides with nothing, buoyancy
comes from `hydrostatics`) is written in that frame. The Nest's moving parts (legs and
top plate) carry their own mass, so the hull body gets the rest, placed so that the
assembled vessel has exactly the design mass, centre of mass and inertia at mid-stroke.

Thrusters ("+" layout, omnidirectional position hold): `thruster_bow` and
`thruster_stern` push along y (sway and yaw), `thruster_port` and `thruster_starboard`
along x (surge and yaw); each is a motor actuator on a site, ctrl = thrust in N.

Contacts: the hull mesh and every structural geom have contype = conaffinity = 0. The
landing pad alone carries `nest_mjcf.PAD_CONTACT_BIT`; a UAV added later collides with it.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import mujoco
import numpy as np

from nest_mjx.vessel.hull import HullParams, hull_mesh, hydrostatic_properties
from nest_mjx.nest.kinematics import NestGeometry
from nest_mjx.nest.mjcf import LEG_BODIES, PLATE_BODY, ROD_BODIES, add_nest
from waves import GRAVITY

HULL_BODY = "hull"
HULL_JOINT = "hull_free"
HULL_MESH = "hull_mesh"
VESSEL_IMU_SITE = "vessel_imu"  # at the hull frame origin (the design CoM)
THRUSTERS = ("thruster_bow", "thruster_stern", "thruster_port", "thruster_starboard")
NEST_BODIES = (*LEG_BODIES, *ROD_BODIES, PLATE_BODY)


@dataclasses.dataclass(frozen=True)
class VesselConfig:
    """Static description of the vessel model and its physics settings.

    Physics: 200 Hz (timestep 5 ms), Newton solver with 4 iterations (the closed chain
    needs 2-4, see `nest_mjcf`), semi-implicit Euler (RK4 would hold `xfrc_applied`
    over its stages and pump energy into the hull, see `hydrostatics`).
    Thrusters: 600 N each (a ~2 kW electric pod; 40 N, a T200, on the 2 m design,
    Froude-scaled), 2.1 m fore/aft and 1.15 m to the side of the centre of mass, at
    the waterline.
    """

    hull: HullParams = HullParams()
    nest: NestGeometry = NestGeometry()
    hull_mesh_refine: int = 1
    timestep: float = 0.005
    solver_iterations: int = 4
    solver_ls_iterations: int = 8
    thrust_max: float = 600.0
    thruster_arm_x: float = 2.1
    thruster_arm_y: float = 1.15

    @property
    def deck_z(self) -> float:
        """Deck height in the hull frame (the hull frame origin is the design CoM)."""
        return self.hull.depth - self.hull.kg


def _mass_properties(
    model: mujoco.MjModel, bodies: tuple[str, ...], frame_body: str
) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, CoM and inertia tensor of `bodies` at qpos0, in the frame of `frame_body` (level)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    origin = data.xpos[model.body(frame_body).id]
    mass, first, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
    for name in bodies:
        b = model.body(name).id
        m, r, rot = model.body_mass[b], data.xipos[b] - origin, data.ximat[b].reshape(3, 3)
        mass += m
        first += m * r
        inertia += rot @ np.diag(model.body_inertia[b]) @ rot.T + m * (r @ r * np.eye(3) - np.outer(r, r))
    return mass, first / mass, inertia


def vessel_spec(config: VesselConfig = VesselConfig()) -> mujoco.MjSpec:
    """The vessel as an editable MjSpec (a UAV can be added to it before compiling)."""
    spec = mujoco.MjSpec()
    spec.modelname = "nest_usv"
    spec.compiler.degree = False
    spec.option.timestep = config.timestep
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.iterations = config.solver_iterations
    spec.option.ls_iterations = config.solver_ls_iterations
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.worldbody.add_light(pos=[0.0, 0.0, 6.0], dir=[0.0, 0.0, -1.0])
    spec.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20.0, 20.0, 0.1], rgba=[0.1, 0.25, 0.45, 0.6], contype=0, conaffinity=0
    )

    vertices, faces = hull_mesh(config.hull, refine=config.hull_mesh_refine)
    spec.add_mesh(name=HULL_MESH, uservert=vertices.ravel().tolist(), userface=faces.ravel().tolist())
    floating = -hydrostatic_properties(config.hull, vertices, faces).waterline_z  # CoM above still water
    hull = spec.worldbody.add_body(name=HULL_BODY, pos=[0.0, 0.0, floating])
    hull.add_freejoint(name=HULL_JOINT)
    hull.explicitinertial = True  # placeholder until `_set_hull_inertia` knows the Nest's share
    hull.mass, hull.inertia = config.hull.mass, list(config.hull.inertia)
    hull.add_geom(
        type=mujoco.mjtGeom.mjGEOM_MESH, meshname=HULL_MESH, rgba=[0.9, 0.9, 0.92, 1.0], contype=0, conaffinity=0,
        mass=0.0,
    )
    deck = config.deck_z
    hull.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0.0, 0.0, deck - 0.01], size=[0.45, 0.5, 0.01],
        rgba=[0.3, 0.3, 0.32, 1.0], contype=0, conaffinity=0, mass=0.0,
    )
    hull.add_site(name=VESSEL_IMU_SITE, size=[0.02, 0.0, 0.0])
    ax, ay = config.thruster_arm_x, config.thruster_arm_y
    waterline = -config.hull.kg + 0.25
    placements = {
        "thruster_bow": ([ax, 0.0, waterline], [0.0, 1.0, 0.0]),
        "thruster_stern": ([-ax, 0.0, waterline], [0.0, 1.0, 0.0]),
        "thruster_port": ([0.0, ay, waterline], [1.0, 0.0, 0.0]),
        "thruster_starboard": ([0.0, -ay, waterline], [1.0, 0.0, 0.0]),
    }
    for name, (pos, direction) in placements.items():
        hull.add_site(name=name, pos=pos, size=[0.03, 0.0, 0.0], rgba=[0.9, 0.5, 0.1, 1.0])
        spec.add_actuator(
            name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_SITE, gear=[*direction, 0.0, 0.0, 0.0],
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE, ctrlrange=[-config.thrust_max, config.thrust_max],
        )
    add_nest(spec, hull, config.nest, deck_pos=(0.0, 0.0, deck))
    _set_hull_inertia(spec, hull, config.hull)
    return spec


def _set_hull_inertia(spec: mujoco.MjSpec, hull: mujoco.MjsBody, params: HullParams) -> None:
    """Give the hull body the design mass properties minus those of the Nest's moving parts."""
    nest_mass, nest_com, nest_inertia = _mass_properties(spec.copy().compile(), NEST_BODIES, HULL_BODY)
    hull_mass = params.mass - nest_mass
    com = -nest_mass * nest_com / hull_mass  # assembled CoM at the hull frame origin
    about_origin = np.diag(params.inertia) - nest_inertia
    about_com = about_origin - hull_mass * (com @ com * np.eye(3) - np.outer(com, com))
    moments, axes = np.linalg.eigh(about_com)
    axes[:, 2] *= np.sign(np.linalg.det(axes))  # a proper rotation
    iquat = np.zeros(4)
    mujoco.mju_mat2Quat(iquat, axes.ravel())
    hull.mass, hull.ipos, hull.inertia, hull.iquat = hull_mass, com, moments, iquat


def vessel_model(config: VesselConfig = VesselConfig(), add: Callable[[mujoco.MjSpec], None] | None = None) -> mujoco.MjModel:
    """The compiled vessel model, with whatever `add` puts into its spec first (a UAV)."""
    spec = vessel_spec(config)
    if add is not None:
        add(spec)
    return spec.compile()


__all__ = ["HULL_BODY", "HULL_JOINT", "THRUSTERS", "VESSEL_IMU_SITE", "VesselConfig", "vessel_model", "vessel_spec"]
