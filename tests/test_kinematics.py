"""3-RPU kinematics, workspace projection and leg drivers: IK vs FK, constraints, reach, limits."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from nest_mjx.nest.kinematics import (
    NestGeometry,
    constraint_residual,
    forward_kinematics,
    heave_range,
    inverse_kinematics,
    parasitic_motion,
    project_to_workspace,
)
from nest_mjx.nest.leg_drivers import LegDriverState, init_leg_drivers, step_leg_drivers

GEOM = NestGeometry()
DEG = math.pi / 180.0
STROKE_TOL = 1e-6  # float32 rounding of leg lengths near 0.45 m

ik = jax.jit(jax.vmap(lambda r, p, h: inverse_kinematics(GEOM, r, p, h)))
fk = jax.jit(jax.vmap(lambda l: forward_kinematics(GEOM, l)))
project = jax.jit(jax.vmap(lambda r, p, h: project_to_workspace(GEOM, r, p, h)))
residual = jax.jit(jax.vmap(lambda pose: constraint_residual(GEOM, pose)))
heaves = jax.jit(jax.vmap(lambda r, p: heave_range(GEOM, r, p)))


def _random_requests(n: int, tilt_deg: float, heave: float, seed: int = 0):
    k1, k2, k3 = jax.random.split(jax.random.PRNGKey(seed), 3)
    roll = jax.random.uniform(k1, (n,), minval=-tilt_deg, maxval=tilt_deg) * DEG
    pitch = jax.random.uniform(k2, (n,), minval=-tilt_deg, maxval=tilt_deg) * DEG
    h = jax.random.uniform(k3, (n,), minval=-heave, maxval=heave)
    return roll, pitch, h


def _in_stroke(lengths) -> bool:
    lengths = np.asarray(lengths)
    return bool(np.all(lengths >= GEOM.leg_min - STROKE_TOL) and np.all(lengths <= GEOM.leg_max + STROKE_TOL))


@pytest.fixture(scope="module")
def feasible_poses():
    """256 random poses over the whole workspace (requests projected into it)."""
    return project(*_random_requests(256, 30.0, 0.12))


def test_home_pose_is_mid_stroke():
    lengths, pose = inverse_kinematics(GEOM, 0.0, 0.0, 0.0)
    np.testing.assert_allclose(lengths, GEOM.leg_mid, atol=1e-7)
    np.testing.assert_allclose(pose.pos, [0.0, 0.0, GEOM.home_height], atol=1e-7)


def test_ik_fk_round_trip(feasible_poses):
    roll, pitch, heave = feasible_poses
    lengths, _ = ik(roll, pitch, heave)
    assert _in_stroke(lengths)
    r, p, h = fk(lengths)
    np.testing.assert_allclose(r, roll, atol=1e-5)
    np.testing.assert_allclose(p, pitch, atol=1e-5)
    np.testing.assert_allclose(h, heave, atol=1e-5)
    # and the other way round: FK of any lengths in the stroke cube reproduces them
    grid = np.linspace(GEOM.leg_min, GEOM.leg_max, 5)
    cube = jnp.asarray(np.stack(np.meshgrid(grid, grid, grid), -1).reshape(-1, 3), jnp.float32)
    np.testing.assert_allclose(ik(*fk(cube))[0], cube, atol=1e-6)


def test_ik_satisfies_radial_plane_constraints(feasible_poses):
    roll, pitch, heave = feasible_poses
    _, pose = ik(roll, pitch, heave)
    np.testing.assert_allclose(residual(pose), 0.0, atol=1e-6)
    # the legs lie in their radial planes: no tangential component of P_i - B_i
    legs = pose.pos[:, None, :] + jnp.einsum("ij,nkj->nik", GEOM.platform_points, pose.rot) - GEOM.base_points
    np.testing.assert_allclose(jnp.sum(legs * GEOM.tangential_axes, -1), 0.0, atol=1e-6)


def test_parasitic_motion_small_and_consistent_with_fk(feasible_poses):
    roll, pitch, heave = feasible_poses
    lengths, pose = ik(roll, pitch, heave)
    x, y, yaw = pose.pos[:, 0], pose.pos[:, 1], pose.rpy[:, 2]
    # second order in tilt: at <= 27 deg, a couple of cm and a few degrees
    assert float(jnp.max(jnp.abs(x))) < 0.02 and float(jnp.max(jnp.abs(y))) < 0.02
    assert float(jnp.max(jnp.abs(yaw))) < 4.0 * DEG
    np.testing.assert_allclose(yaw, roll * pitch / 2.0, atol=2e-3)  # small-angle law
    # pure roll or pure pitch has no yaw
    _, _, yaw_roll = parasitic_motion(GEOM, 10.0 * DEG, 0.0)
    _, _, yaw_pitch = parasitic_motion(GEOM, 0.0, -10.0 * DEG)
    assert float(yaw_roll) == 0.0 and float(yaw_pitch) == 0.0
    # the pose FK recovers carries the same parasitic terms
    _, pose_fk = ik(*fk(lengths))
    np.testing.assert_allclose(pose_fk.pos, pose.pos, atol=1e-5)
    np.testing.assert_allclose(pose_fk.rpy, pose.rpy, atol=1e-5)


def test_ik_is_differentiable():
    jac = jax.jit(jax.jacfwd(lambda q: inverse_kinematics(GEOM, q[0], q[1], q[2])[0]))
    for q in (jnp.zeros(3), jnp.array([0.1, -0.15, 0.05])):
        j = np.asarray(jac(q))
        assert np.all(np.isfinite(j))
        assert abs(np.linalg.det(j)) > 1e-3  # never singular in the workspace


def test_reaches_10_deg_at_mid_heave_in_every_direction():
    azimuth = jnp.linspace(0.0, 2.0 * math.pi, 72, endpoint=False)
    roll, pitch = 10.0 * DEG * jnp.cos(azimuth), 10.0 * DEG * jnp.sin(azimuth)
    lengths, _ = ik(roll, pitch, jnp.zeros_like(roll))
    assert _in_stroke(lengths)
    lo, hi = heaves(roll, pitch)
    assert float(jnp.max(lo)) < 0.0 < float(jnp.min(hi))
    # and the documented reach at mid heave: pitch +19.8 / -19.3 deg, roll +-22.5 deg
    lo, hi = heaves(jnp.array([22.4, -22.4, 0.0, 0.0]) * DEG, jnp.array([0.0, 0.0, 19.7, -19.2]) * DEG)
    assert float(jnp.max(lo)) <= 0.0 <= float(jnp.min(hi))


def test_projection_keeps_tilt_and_clips_heave():
    roll, pitch = jnp.array([8.0, -8.0]) * DEG, jnp.array([-5.0, 3.0]) * DEG
    heave = jnp.array([0.30, -0.30])
    r, p, h = project(roll, pitch, heave)
    np.testing.assert_array_equal(r, roll)
    np.testing.assert_array_equal(p, pitch)
    lengths, _ = ik(r, p, h)
    assert _in_stroke(lengths)
    assert float(h[0]) < 0.1 and float(h[1]) > -0.1
    # heave went exactly to the workspace edge: one leg at full extension / retraction
    np.testing.assert_allclose(jnp.max(lengths[0]), GEOM.leg_max, atol=STROKE_TOL)
    np.testing.assert_allclose(jnp.min(lengths[1]), GEOM.leg_min, atol=STROKE_TOL)


def test_projection_scales_excess_tilt_down_to_the_edge():
    roll, pitch, heave = jnp.array([35.0, 0.0, 25.0]) * DEG, jnp.array([0.0, -35.0, 25.0]) * DEG, jnp.array([0.0, 0.2, -0.2])
    r, p, h = project(roll, pitch, heave)
    assert _in_stroke(ik(r, p, h)[0])
    scale = np.where(np.abs(roll) > 0, r / np.where(roll == 0, 1.0, roll), p / np.where(pitch == 0, 1.0, pitch))
    assert np.all(scale < 1.0) and np.all(scale > 0.5)
    np.testing.assert_allclose(r, scale * roll, atol=1e-7)  # tilt direction kept
    np.testing.assert_allclose(p, scale * pitch, atol=1e-7)
    lo, hi = heaves(r * 1.001, p * 1.001)  # a hair more tilt is infeasible at any heave
    assert np.all(np.asarray(hi) < np.asarray(lo))


def test_projection_always_in_stroke_and_identity_inside(feasible_poses):
    r, p, h = project(*_random_requests(512, 60.0, 0.5, seed=1))
    assert _in_stroke(ik(r, p, h)[0])
    inside = _random_requests(256, 10.0, 0.03, seed=2)  # all strictly inside the stroke
    for got, want in zip(project(*inside), inside):
        np.testing.assert_array_equal(got, want)
    for got, want in zip(project(*feasible_poses), feasible_poses):  # idempotent on the edge too
        np.testing.assert_allclose(got, want, atol=1e-7)


# --- leg drivers ---------------------------------------------------------------------

DT = 0.005


@jax.jit
def _drive(state: LegDriverState, targets: jax.Array) -> jax.Array:
    """Lengths after each of len(targets) driver steps."""

    def body(s, target):
        s, ctrl = step_leg_drivers(s, target, DT, GEOM)
        return s, ctrl

    return jax.lax.scan(body, state, targets)[1]


def test_driver_speed_limit_holds():
    targets = jnp.tile(jnp.array([GEOM.leg_max, GEOM.leg_min, GEOM.leg_mid]), (200, 1))
    out = _drive(init_leg_drivers(GEOM), targets)
    speed = jnp.abs(jnp.diff(jnp.concatenate([jnp.full((1, 3), GEOM.leg_mid), out]), axis=0)) / DT
    assert float(jnp.max(speed)) <= GEOM.max_leg_speed * (1.0 + 1e-4)
    # far from the target it runs at exactly the limit: half a stroke in 0.4 s
    np.testing.assert_allclose(speed[:60, :2], GEOM.max_leg_speed, rtol=1e-3)
    np.testing.assert_allclose(out[-1], [GEOM.leg_max, GEOM.leg_min, GEOM.leg_mid], atol=1e-6)


def test_driver_lag_converges_at_its_time_constant():
    step = 0.002  # small enough that the speed limit never binds
    targets = jnp.tile(jnp.array([GEOM.leg_mid + step, GEOM.leg_mid - step, GEOM.leg_mid]), (200, 1))
    out = _drive(init_leg_drivers(GEOM), targets)
    n = jnp.arange(1, 201)
    expected = step * jnp.exp(-n * DT / GEOM.driver_tau)
    np.testing.assert_allclose(GEOM.leg_mid + step - out[:, 0], expected, atol=5e-7)
    np.testing.assert_allclose(out[-1], targets[-1], atol=1e-6)


def test_driver_clips_targets_to_stroke():
    targets = jnp.tile(jnp.array([1.0, -1.0, GEOM.leg_max + 0.01]), (400, 1))
    out = _drive(init_leg_drivers(GEOM), targets)
    assert float(jnp.max(out)) <= GEOM.leg_max and float(jnp.min(out)) >= GEOM.leg_min
    np.testing.assert_allclose(out[-1], [GEOM.leg_max, GEOM.leg_min, GEOM.leg_max], atol=1e-6)
