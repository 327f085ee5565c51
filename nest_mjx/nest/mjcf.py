"""MJCF (mujoco.MjSpec) part of the 3-RPU Nest: three hinge->slide legs, a free top plate, the landing pad.

Model (3-RPS with rod spin assumed, see `nest_mjx.nest.kinematics`):

- leg i = body `nest_leg{i}` on the parent (deck) body at base point B_i, with a
  passive hinge about the tangential axis t_i, and a child rod body `nest_rod{i}` on an
  actuated slide along the leg.  The slide has `ref = leg_mid`, so its qpos *is* the
  leg length (joint-to-joint, m), its range is the stroke, and the position actuator's
  ctrl is a leg length (what `leg_drivers.step_leg_drivers` outputs).
- the top plate `nest_plate` is a free body (MuJoCo only allows free joints on
  children of the world), closed onto the three rod tips by one `equality/connect` per
  leg (site `nest_tip{i}` <-> site `nest_anchor{i}`): a ball joint each, so heave, roll
  and pitch follow the legs and x, y, yaw follow as parasitic motion.  Never two hinges
  plus a weld: that over-constrains the loop.
- the plate is built at the IK pose of mid-stroke (level, legs at `leg_mid`), so the
  model's qpos0 is a closed chain.

Collision filtering: every Nest geom has contype = conaffinity = 0 (legs, plate never
collide with anything), except the landing pad `pad`, a primitive cylinder whose
contype = conaffinity = PAD_CONTACT_BIT, the landing contact group: a UAV's landing
gear collides with the pad by carrying that bit or through explicit <pair>s.
"""

from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np

from nest_mjx.nest.kinematics import NestGeometry

# --- names other code looks up -----------------------------------------------------
NEST_BASE_SITE = "nest_base"  # Nest base frame on the deck (origin at the base joint centre)
LEG_BODIES = tuple(f"nest_leg{i}" for i in range(3))
ROD_BODIES = tuple(f"nest_rod{i}" for i in range(3))
HINGE_JOINTS = tuple(f"nest_hinge{i}" for i in range(3))
SLIDE_JOINTS = tuple(f"nest_slide{i}" for i in range(3))  # qpos = leg length, m
LEG_ACTUATORS = tuple(f"nest_drive{i}" for i in range(3))  # ctrl = leg length, m
TIP_SITES = tuple(f"nest_tip{i}" for i in range(3))  # rod tip (spherical joint centre)
ANCHOR_SITES = tuple(f"nest_anchor{i}" for i in range(3))  # same point on the plate
CONNECTS = tuple(f"nest_connect{i}" for i in range(3))
PLATE_BODY = "nest_plate"  # body frame = platform frame of `kinematics`
PLATE_JOINT = "nest_plate_free"
PAD_GEOM = "pad"
PAD_SITE = "pad_site"  # top surface centre of the pad, z along the pad normal

#: contype/conaffinity bit of the landing contact group (bit 3, value 8); only the pad has it.
PAD_CONTACT_BIT = 1 << 3

# --- plate and pad (m, kg) ---------------------------------------------------------
PLATE_MASS = 5.0  # aluminium plate plus pad: the whole moving top
PLATE_RADIUS = 0.36  # structural plate, covers the 0.30 m joint circle
PLATE_THICKNESS = 0.02
PAD_RADIUS = 0.50  # ~1 m landing pad
PAD_THICKNESS = 0.02

# --- legs ----------------------------------------------------------------------------
HOUSING_MASS = 0.6  # motor + lead-screw housing, swings on the base hinge
ROD_MASS = 0.25  # extending rod
HOUSING_RADIUS = 0.025
ROD_RADIUS = 0.012
HINGE_RANGE = 0.6  # rad, base hinge swing limit (the linkage needs < 0.2 rad over the whole stroke)
HINGE_DAMPING = 0.05  # N m s / rad, bearing friction; keeps the passive hinges quiet
HINGE_ARMATURE = 1e-3  # kg m^2, conditions the light hinge dofs

# --- drives: position servo on each slide -------------------------------------------
# Effective mass per leg ~10 kg (armature 8 + rod 0.25 + a third of the plate): the servo's
# natural frequency is ~9 Hz at damping ratio ~0.9, so a rate-limited ramp from the
# drivers does not overshoot the leg speed limit (measured: < 5 %).  It lags a ramp by
# kv / kp = 33 ms (8 mm at full speed) on top of the drivers' own 30 ms lag.  With the
# explicit (Euler) integrator dt * kv / m_eff ~ 0.5 is well inside the stability bound.
DRIVE_KP = 3.0e4  # N/m: 0.7 mm static sag under the plate's weight share (~20 N a leg)
DRIVE_KV = 1000.0  # N s/m
DRIVE_FORCE = 400.0  # N, force limit: a small 24 V lead-screw actuator
SLIDE_ARMATURE = 8.0  # kg, rotor inertia reflected through the screw, J (2 pi / lead)^2 with
#   J = 5e-6 kg m^2 and a 5 mm lead; a lead screw is barely back-drivable, and a heavy
#   slide keeps implicitfast's post-solve damping correction (dt * kv / armature) small
SLIDE_DAMPING = 20.0  # N s/m, lead-screw / nut viscous friction

# --- closed-chain constraint ---------------------------------------------------------
#: solref time constant 0.01 s (= 2 dt at 200 Hz; MuJoCo clamps anything stiffer to 2 dt),
#: critical damping; constant impedance 0.99.  Measured in MJX while sweeping every leg
#: over its full stroke at full speed (tests/test_nest_chain.py): max tip-anchor gap
#: ~0.05 mm with Euler, ~0.3 mm with implicitfast, 0.02 mm at rest; with MuJoCo's
#: defaults (0.02 s, 0.9-0.95) it is 0.5 mm at rest and about 1 mm moving.
CONNECT_SOLREF = (0.01, 1.0)
CONNECT_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)

_NO_CONTACT = dict(contype=0, conaffinity=0)


def _leg_quat(geom: NestGeometry, i: int) -> np.ndarray:
    """Orientation of leg body i in the base frame.

    Leg body axes: z along the leg (B_i -> P_i at mid-stroke), y = t_i (the hinge axis),
    x = y cross z (outward-ish, in the radial plane).
    """
    u, t = geom.radial_axes[i].astype(np.float64), geom.tangential_axes[i].astype(np.float64)
    d = (geom.platform_radius - geom.base_radius) * u + np.array([0.0, 0.0, geom.home_height])
    ez = d / np.linalg.norm(d)
    ex = np.cross(t, ez)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.stack([ex, t, ez], axis=1).ravel())
    return quat


def _world_pose(spec: mujoco.MjSpec, body: mujoco.MjsBody) -> tuple[np.ndarray, np.ndarray]:
    """World position and quaternion of `body` at the spec's qpos0 (compiles a copy)."""
    if body.name == "world":
        return np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    if not body.name:
        raise ValueError("add_nest: the parent body needs a name")
    model = spec.copy().compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    bid = model.body(body.name).id
    return data.xpos[bid].copy(), data.xquat[bid].copy()


def add_nest(
    spec: mujoco.MjSpec,
    parent_body: mujoco.MjsBody,
    geom: NestGeometry = NestGeometry(),
    deck_pos: Sequence[float] = (0.0, 0.0, 0.0),
) -> mujoco.MjsBody:
    """Add the Nest under `parent_body`, base frame at `deck_pos` (parent frame, axes parallel).

    The legs and their actuators hang off `parent_body`; the top plate is added to the
    worldbody at the world pose that closes the chain at mid-stroke, from the parent's
    pose at qpos0.  Returns the plate body.
    """
    deck_pos = np.asarray(deck_pos, np.float64)
    hinge_range = np.degrees(HINGE_RANGE) if spec.compiler.degree else HINGE_RANGE  # MjSpec defaults to degrees
    parent_body.add_site(name=NEST_BASE_SITE, pos=deck_pos, size=[0.01, 0.01, 0.01], group=3)

    for i in range(3):
        leg = parent_body.add_body(name=LEG_BODIES[i], pos=deck_pos + geom.base_points[i], quat=_leg_quat(geom, i))
        leg.add_joint(
            name=HINGE_JOINTS[i],
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0.0, 1.0, 0.0],
            range=[-hinge_range, hinge_range],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=[HINGE_DAMPING, 0.0, 0.0],
            armature=HINGE_ARMATURE,
        )
        housing_len = geom.leg_min - 0.03  # clears the rod tip's ball joint when fully retracted
        leg.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            fromto=[0.0, 0.0, 0.0, 0.0, 0.0, housing_len],
            size=[HOUSING_RADIUS, 0.0, 0.0],
            mass=HOUSING_MASS,
            rgba=[0.25, 0.25, 0.3, 1.0],
            **_NO_CONTACT,
        )
        rod = leg.add_body(name=ROD_BODIES[i], pos=[0.0, 0.0, geom.leg_mid])
        rod.add_joint(
            name=SLIDE_JOINTS[i],
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0.0, 0.0, 1.0],
            ref=geom.leg_mid,
            range=[geom.leg_min, geom.leg_max],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=[SLIDE_DAMPING, 0.0, 0.0],
            armature=SLIDE_ARMATURE,
        )
        rod.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            fromto=[0.0, 0.0, -(2.0 * geom.stroke + 0.03), 0.0, 0.0, 0.0],
            size=[ROD_RADIUS, 0.0, 0.0],
            mass=ROD_MASS,
            rgba=[0.75, 0.75, 0.78, 1.0],
            **_NO_CONTACT,
        )
        rod.add_site(name=TIP_SITES[i], size=[0.015, 0.0, 0.0], rgba=[0.9, 0.4, 0.1, 1.0])
        drive = spec.add_actuator(
            name=LEG_ACTUATORS[i],
            target=SLIDE_JOINTS[i],
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            ctrlrange=[geom.leg_min, geom.leg_max],
            forcelimited=mujoco.mjtLimited.mjLIMITED_TRUE,
            forcerange=[-DRIVE_FORCE, DRIVE_FORCE],
        )
        drive.set_to_position(kp=DRIVE_KP, kv=DRIVE_KV)

    parent_pos, parent_quat = _world_pose(spec, parent_body)
    home = deck_pos + np.array([0.0, 0.0, geom.home_height])  # IK at mid-stroke: level, no parasitic offset
    plate_pos = np.zeros(3)
    mujoco.mju_rotVecQuat(plate_pos, home, parent_quat)
    plate = spec.worldbody.add_body(name=PLATE_BODY, pos=parent_pos + plate_pos, quat=parent_quat)
    plate.add_freejoint(name=PLATE_JOINT)
    plate.explicitinertial = True
    plate.mass = PLATE_MASS
    plate.ipos = [0.0, 0.0, PLATE_THICKNESS]
    plate.inertia = [  # solid disc of the pad's radius
        PLATE_MASS * (3.0 * PAD_RADIUS**2 + (PLATE_THICKNESS + PAD_THICKNESS) ** 2) / 12.0,
        PLATE_MASS * (3.0 * PAD_RADIUS**2 + (PLATE_THICKNESS + PAD_THICKNESS) ** 2) / 12.0,
        PLATE_MASS * PAD_RADIUS**2 / 2.0,
    ]
    plate.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        pos=[0.0, 0.0, PLATE_THICKNESS / 2.0],
        size=[PLATE_RADIUS, PLATE_THICKNESS / 2.0, 0.0],
        rgba=[0.5, 0.5, 0.55, 1.0],
        **_NO_CONTACT,
    )
    plate.add_geom(
        name=PAD_GEOM,
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        pos=[0.0, 0.0, PLATE_THICKNESS + PAD_THICKNESS / 2.0],
        size=[PAD_RADIUS, PAD_THICKNESS / 2.0, 0.0],
        rgba=[0.1, 0.45, 0.2, 1.0],
        contype=PAD_CONTACT_BIT,
        conaffinity=PAD_CONTACT_BIT,
    )
    plate.add_site(name=PAD_SITE, pos=[0.0, 0.0, PLATE_THICKNESS + PAD_THICKNESS], size=[0.02, 0.0, 0.0])
    for i in range(3):
        plate.add_site(name=ANCHOR_SITES[i], pos=geom.platform_points[i], size=[0.012, 0.0, 0.0])
        spec.add_equality(
            name=CONNECTS[i],
            type=mujoco.mjtEq.mjEQ_CONNECT,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            name1=TIP_SITES[i],
            name2=ANCHOR_SITES[i],
            solref=list(CONNECT_SOLREF),
            solimp=list(CONNECT_SOLIMP),
        )
    return plate


#: Test-scene solver settings: 200 Hz physics, Newton solver.  One Newton iteration is
#: not enough while the legs move (the gap reaches 3 mm), 2-4 converge; 4 leave margin.
#: Euler (MuJoCo's default) keeps the loop tightest: implicitfast applies its implicit
#: kv / damping correction after the constraint solve, which opens the loop a little
#: (still sub-mm, see CONNECT_SOLIMP).
TEST_TIMESTEP = 0.005
TEST_ITERATIONS = 4
TEST_LS_ITERATIONS = 8
TEST_DECK_HEIGHT = 0.5  # m, top of the fixed base the test scene mounts the Nest on


def nest_test_scene(geom: NestGeometry = NestGeometry()) -> mujoco.MjSpec:
    """The Nest on a fixed pedestal in the world: for tests and the stock viewer."""
    spec = mujoco.MjSpec()
    spec.modelname = "nest_test"
    spec.option.timestep = TEST_TIMESTEP
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.iterations = TEST_ITERATIONS
    spec.option.ls_iterations = TEST_LS_ITERATIONS
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.worldbody.add_light(pos=[0.0, 0.0, 3.0], dir=[0.0, 0.0, -1.0])
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3.0, 3.0, 0.1], rgba=[0.2, 0.3, 0.5, 1.0], **_NO_CONTACT)
    base = spec.worldbody.add_body(name="nest_test_base", pos=[0.0, 0.0, TEST_DECK_HEIGHT / 2.0])
    base.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.4, 0.4, TEST_DECK_HEIGHT / 2.0], rgba=[0.6, 0.6, 0.6, 1.0], **_NO_CONTACT
    )
    add_nest(spec, base, geom, deck_pos=(0.0, 0.0, TEST_DECK_HEIGHT / 2.0))
    return spec
