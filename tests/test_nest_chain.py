"""The Nest's MJCF closed chain: compiles, loads from XML, starts closed, and stays closed in MJX at full leg speed."""

import math

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from nest_mjx.nest import mjcf as nm
from nest_mjx.nest.kinematics import NestGeometry, inverse_kinematics
from nest_mjx.rotations import rpy_from_mat
from nest_mjx.nest.leg_drivers import init_leg_drivers, step_leg_drivers

GEOM = NestGeometry()
DEG = math.pi / 180.0

# Sweep: every leg over its full stroke at full speed (0.8 s per stroke), alone and
# against the others, then hold an IK pose to check the settled tilt.
SEGMENT_STEPS = 180  # 0.9 s at 200 Hz: a full stroke at 0.25 m/s plus the driver lag
SETTLE_STEPS = 300
HOLD_RPH = (8.0 * DEG, -6.0 * DEG, 0.02)
# Settled-pose tolerances: each servo sags ~0.7 mm under its share of the plate's weight
# (kp = 3e4 N/m), almost all of it common to the three legs, so heave is off by ~1 mm
# while tilt is off by < 0.005 deg.
TILT_TOL = 0.05 * DEG
HEAVE_TOL = 2e-3
PARASITIC_TOL = 1e-3  # m, x and y


def _names_ids(m: mujoco.MjModel, obj: mujoco.mjtObj, names) -> np.ndarray:
    return np.array([mujoco.mj_name2id(m, obj, n) for n in names])


def _residual(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    tip, anc = _names_ids(m, mujoco.mjtObj.mjOBJ_SITE, nm.TIP_SITES), _names_ids(m, mujoco.mjtObj.mjOBJ_SITE, nm.ANCHOR_SITES)
    return np.linalg.norm(d.site_xpos[tip] - d.site_xpos[anc], axis=-1)


def test_spec_compiles_and_xml_loads_in_stock_mujoco():
    spec = nm.nest_test_scene(GEOM)
    m = spec.compile()
    m_xml = mujoco.MjModel.from_xml_string(spec.to_xml())
    for model in (m, m_xml):
        assert (model.nq, model.nv, model.nu, model.neq) == (13, 12, 3, 3)
        for names, obj in (
            (nm.LEG_BODIES + nm.ROD_BODIES + (nm.PLATE_BODY,), mujoco.mjtObj.mjOBJ_BODY),
            (nm.HINGE_JOINTS + nm.SLIDE_JOINTS + (nm.PLATE_JOINT,), mujoco.mjtObj.mjOBJ_JOINT),
            (nm.LEG_ACTUATORS, mujoco.mjtObj.mjOBJ_ACTUATOR),
            (nm.TIP_SITES + nm.ANCHOR_SITES + (nm.PAD_SITE, nm.NEST_BASE_SITE), mujoco.mjtObj.mjOBJ_SITE),
            (nm.CONNECTS, mujoco.mjtObj.mjOBJ_EQUALITY),
        ):
            assert np.all(_names_ids(model, obj, names) >= 0)
        np.testing.assert_allclose(model.jnt_range[_names_ids(model, mujoco.mjtObj.mjOBJ_JOINT, nm.HINGE_JOINTS)], [[-nm.HINGE_RANGE, nm.HINGE_RANGE]] * 3, rtol=1e-6)
        np.testing.assert_allclose(model.jnt_range[_names_ids(model, mujoco.mjtObj.mjOBJ_JOINT, nm.SLIDE_JOINTS)], [[GEOM.leg_min, GEOM.leg_max]] * 3)
    # plausible moving mass: 5 kg top, 0.85 kg per leg
    assert m.body(nm.PLATE_BODY).mass[0] == pytest.approx(nm.PLATE_MASS)
    # collision filtering: only the pad carries a contact bit, and it is the landing bit
    pad = m.geom(nm.PAD_GEOM).id
    assert m.geom_type[pad] == mujoco.mjtGeom.mjGEOM_CYLINDER
    assert 2.0 * m.geom_size[pad, 0] == pytest.approx(1.0)
    assert m.geom_contype[pad] == m.geom_conaffinity[pad] == nm.PAD_CONTACT_BIT
    others = np.arange(m.ngeom) != pad
    assert np.all(m.geom_contype[others] == 0) and np.all(m.geom_conaffinity[others] == 0)
    # pad_site on the pad's top face
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    top = d.geom_xpos[pad] + d.geom_xmat[pad].reshape(3, 3)[:, 2] * m.geom_size[pad, 1]
    np.testing.assert_allclose(d.site(nm.PAD_SITE).xpos, top, atol=1e-9)
    assert d.ncon == 0


def test_chain_starts_closed_at_mid_stroke_under_a_moved_parent():
    spec = mujoco.MjSpec()
    hull = spec.worldbody.add_body(name="hull", pos=[1.0, -2.0, 0.3])
    hull.alt.type = mujoco.mjtOrientation.mjORIENTATION_EULER  # an alternative orientation spec
    hull.alt.euler = [4.0, -3.0, 30.0]  # degrees (MjSpec default)
    hull.add_freejoint()
    hull.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[1.0, 0.5, 0.1], contype=0, conaffinity=0)
    nm.add_nest(spec, hull, GEOM, deck_pos=(0.2, 0.1, 0.1))
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert np.max(_residual(m, d)) < 1e-9
    hull_quat = d.xquat[m.body("hull").id]
    assert abs(hull_quat[0]) < 0.99  # the parent really is rotated
    np.testing.assert_allclose(d.xquat[m.body(nm.PLATE_BODY).id], hull_quat, atol=1e-9)
    # slide qpos is the joint-to-joint leg length
    slides = _names_ids(m, mujoco.mjtObj.mjOBJ_JOINT, nm.SLIDE_JOINTS)
    np.testing.assert_allclose(d.qpos[m.jnt_qposadr[slides]], GEOM.leg_mid)
    legs = _names_ids(m, mujoco.mjtObj.mjOBJ_BODY, nm.LEG_BODIES)
    tips = _names_ids(m, mujoco.mjtObj.mjOBJ_SITE, nm.TIP_SITES)
    np.testing.assert_allclose(np.linalg.norm(d.site_xpos[tips] - d.xpos[legs], axis=-1), GEOM.leg_mid, atol=1e-9)
    # plain MuJoCo holds it closed under gravity with the drives at mid-stroke
    d.ctrl[:] = GEOM.leg_mid
    for _ in range(200):
        mujoco.mj_step(m, d)
    assert np.max(_residual(m, d)) < 1e-4


def _sweep_targets() -> jax.Array:
    lo, mid, hi = GEOM.leg_min, GEOM.leg_mid, GEOM.leg_max
    hold = inverse_kinematics(GEOM, *HOLD_RPH)[0]
    segments = jnp.array([[hi, hi, hi], [lo, lo, lo], [hi, lo, lo], [lo, hi, hi], [lo, hi, lo], [hi, lo, hi], [mid, mid, mid]], jnp.float32)
    return jnp.concatenate([jnp.repeat(segments, SEGMENT_STEPS, axis=0), jnp.tile(hold, (SETTLE_STEPS, 1))])


@pytest.fixture(scope="module", params=["euler", "implicitfast"])
def sweep(request):
    """Run the full-stroke sweep once per integrator in MJX; per-step residuals, legs, plate pose."""
    spec = nm.nest_test_scene(GEOM)
    spec.option.integrator = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}[request.param]
    m = spec.compile()
    mx = mjx.put_model(m, impl="jax")
    tip, anc = _names_ids(m, mujoco.mjtObj.mjOBJ_SITE, nm.TIP_SITES), _names_ids(m, mujoco.mjtObj.mjOBJ_SITE, nm.ANCHOR_SITES)
    slide_q = m.jnt_qposadr[_names_ids(m, mujoco.mjtObj.mjOBJ_JOINT, nm.SLIDE_JOINTS)]
    slide_v = m.jnt_dofadr[_names_ids(m, mujoco.mjtObj.mjOBJ_JOINT, nm.SLIDE_JOINTS)]
    plate, base = m.body(nm.PLATE_BODY).id, m.site(nm.NEST_BASE_SITE).id
    dt = m.opt.timestep

    def body(carry, target):
        dx, drivers = carry
        drivers, ctrl = step_leg_drivers(drivers, target, dt, GEOM)
        dx = mjx.step(mx, dx.replace(ctrl=ctrl))
        res = jnp.linalg.norm(dx.site_xpos[tip] - dx.site_xpos[anc], axis=-1)  # positions of this step's forward pass
        return (dx, drivers), (res, ctrl, dx.qpos[slide_q], dx.qvel[slide_v])

    @jax.jit
    def run(targets):
        (dx, _), out = jax.lax.scan(body, (mjx.make_data(mx), init_leg_drivers(GEOM)), targets)
        dx = mjx.forward(mx, dx)
        rel_rot = dx.site_xmat[base].T @ dx.xmat[plate]
        rel_pos = dx.site_xmat[base].T @ (dx.xpos[plate] - dx.site_xpos[base])
        return out, rel_pos, rel_rot

    out, rel_pos, rel_rot = run(_sweep_targets())
    return tuple(np.asarray(o) for o in out) + (np.asarray(rel_pos), np.asarray(rel_rot))


def test_mjx_chain_stays_closed_at_full_stroke_and_speed(sweep):
    res, ctrl, q, qd, _, _ = sweep
    assert np.all(np.isfinite(res))
    assert res.max() < 1e-3, f"constraint residual {res.max() * 1e3:.3f} mm"
    # the sweep did what it claims: full stroke, full speed, on every leg
    sweep_q = q[: 6 * SEGMENT_STEPS]
    assert np.all(sweep_q.max(0) > GEOM.leg_max - 6e-3) and np.all(sweep_q.min(0) < GEOM.leg_min + 6e-3)
    speed = np.abs(qd).max(0)  # the servos follow the rate-limited ctrl without overshoot
    assert np.all(speed > 0.9 * GEOM.max_leg_speed) and np.all(speed < 1.1 * GEOM.max_leg_speed)
    assert np.all(np.abs(np.diff(ctrl, axis=0)) <= GEOM.max_leg_speed * nm.TEST_TIMESTEP * (1 + 1e-4))


def test_mjx_plate_settles_at_the_ik_pose(sweep):
    _, _, _, _, rel_pos, rel_rot = sweep
    roll, pitch, heave = HOLD_RPH
    _, pose = inverse_kinematics(GEOM, roll, pitch, heave)
    rpy = np.asarray(rpy_from_mat(jnp.asarray(rel_rot)))
    np.testing.assert_allclose(rpy[:2], [roll, pitch], atol=TILT_TOL)
    np.testing.assert_allclose(rpy[2], pose.rpy[2], atol=TILT_TOL)  # parasitic yaw, -0.42 deg
    np.testing.assert_allclose(rel_pos[:2], pose.pos[:2], atol=PARASITIC_TOL)  # parasitic x, y
    np.testing.assert_allclose(rel_pos[2], pose.pos[2], atol=HEAVE_TOL)
