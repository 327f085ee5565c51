"""The UAV: hover, velocity tracking and touchdown on a heaving pad in a small MJX scene (estimator in the loop),
the model on the real vessel, the rotor model and mixer, Dryden gusts, the start sampler and every landing outcome.

One batched, jitted rollout (module-scope fixture) serves every physics test: one compile.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from nest_mjx.nest.mjcf import PAD_GEOM, PAD_RADIUS, PAD_THICKNESS
from nest_mjx.rotations import quat_from_rpy, tilt
from nest_mjx.uav.flight_controller import TwistCommand, mix
from nest_mjx.uav.layout import UavLayout
from nest_mjx.uav.outcome import LandingOutcome, LandingTruth, hull_strike, monitor_init, monitor_update
from nest_mjx.uav.quadrotor import FOOT_GEOMS, UAV_BODY, QuadrotorParams, add_uav, motor_step, rotor_wrench
from nest_mjx.uav.task import LandingTask, center_distance, pad_in_view, sample_start
from nest_mjx.uav.vehicle import UavConfig, uav_start, uav_substep
from nest_mjx.uav.wind import AirParams, gust_init, gust_step, gust_velocity, mean_wind
from waves import GRAVITY

DT = 0.005
QUAD = QuadrotorParams()
CONFIG = UavConfig()
TASK = LandingTask()
PAD_Z = 1.0  # m, the test pad's rest height (top face at PAD_Z + PAD_THICKNESS / 2)
STEPS = 2000  # 10 s
# Scenarios, one env each: (start xyz, command vx, vy, vz, heave amplitude m, heave rad/s, wind U10, seed)
SCENARIOS = {
    "hover": ((0.0, 0.0, 6.0), (0.0, 0.0, 0.0), 0.0, 1.0, 0.0, 0),
    "hover_wind": ((0.0, 0.0, 6.0), (0.0, 0.0, 0.0), 0.0, 1.0, 4.0, 1),
    "velocity": ((0.0, 0.0, 6.0), (1.2, -0.8, 0.0), 0.0, 1.0, 2.0, 2),
    "touchdown": ((0.0, 0.0, PAD_Z + 1.0), (0.0, 0.0, -0.6), 0.15, 2 * math.pi / 3.0, 0.0, 31),
}


def _scene() -> mujoco.MjModel:
    """A heaving pad (slide joint, driven kinematically) and the UAV, with the vessel's solver settings."""
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.option.timestep = DT
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    spec.option.iterations, spec.option.ls_iterations = 4, 8
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    deck = spec.worldbody.add_body(name="deck", pos=[0.0, 0.0, PAD_Z])
    deck.add_joint(name="heave", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 0.0, 1.0])
    deck.add_geom(name=PAD_GEOM, type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[PAD_RADIUS, PAD_THICKNESS / 2, 0.0], mass=20.0)
    add_uav(spec, QUAD)
    return spec.compile()


@pytest.fixture(scope="module")
def rollouts() -> dict[str, dict[str, np.ndarray]]:
    """Every scenario for STEPS physics steps through one jitted function (compiled once); per-step truth and estimates."""
    model = _scene()
    mx = mjx.put_model(model, impl="jax")
    layout = UavLayout(model, QUAD)
    heave_q, heave_v = model.jnt_qposadr[model.joint("heave").id], model.jnt_dofadr[model.joint("heave").id]

    def one(start, cmd, amp, omega, wind, seed):
        data = layout.place(mjx.make_data(mx, impl="jax"), start, 0.4)
        data, uav = uav_start(jax.random.PRNGKey(seed), mx, data, layout, wind, 0.5, DT, CONFIG)
        command = TwistCommand(cmd[:2], cmd[2], jnp.zeros(()))

        def step(carry, i):
            data, uav, monitor = carry
            t = i * DT
            data = data.replace(
                qpos=data.qpos.at[heave_q].set(amp * jnp.sin(omega * t)),
                qvel=data.qvel.at[heave_v].set(amp * omega * jnp.cos(omega * t)),
            )
            uav, wrench = uav_substep(uav, layout.motion(data), layout.accel(data), command, wind, 0.5, DT, CONFIG)
            data = mjx.step(mx, data.replace(xfrc_applied=layout.xfrc(wrench)))
            motion = layout.motion(data)
            truth = layout.truth(
                data, (i + 1) * DT, jnp.min(layout.check_points(data)[:, 2]), jnp.zeros((), bool), jnp.ones((), bool)
            )
            monitor = monitor_update(monitor, truth, TASK, QUAD.foot_radius)
            thrust = QUAD.motor_constant * jnp.sum(uav.motors**2)
            log = dict(
                pos=motion.pos, vel=motion.vel, tilt=tilt(motion.quat), est_pos=uav.nav.pos, est_vel=uav.nav.vel,
                clearance=(truth.feet - truth.pad_pos) @ truth.pad_rot[:, 2] - QUAD.foot_radius, pad_vel=truth.pad_vel,
                contact_force=data.qfrc_constraint[layout.qvel : layout.qvel + 3],
                thrust_z=thrust * data.xmat[layout.body_id][2, 2],
                outcome=monitor.outcome, center=monitor.center_distance,
            )
            return (data, uav, monitor), log

        _, logs = jax.lax.scan(step, (data, uav, monitor_init()), jnp.arange(STEPS))
        return logs

    run = jax.jit(one)
    return {
        name: {k: np.asarray(v) for k, v in run(*(jnp.asarray(np.asarray(a, np.float32)) for a in args[:5]), args[5]).items()}
        for name, args in SCENARIOS.items()
    }


# --- flight, estimator in the loop --------------------------------------------------------------
@pytest.mark.parametrize("name", ["hover", "hover_wind"])
def test_hover_holds_altitude_on_its_own_estimate(rollouts, name):
    """Zero twist from power-on, calm and in a 4 m/s wind with gusts: the true altitude stays within 0.35 m of the
    start for 10 s (the barometer's drift alone moves 0.13 m, 1 sigma, in 10 s; worst of 6 other seeds 0.30 m), the
    UAV within 2.5 m horizontally (GNSS drift and the wind's push until the velocity integrator takes it; worst of
    6 seeds 2.2 m) and within 25 deg of level (it starts at rest in the wind, is blown downwind and caught: up to
    21 deg over those seeds). It flies on its own estimate: that differs from the truth by the GNSS drift."""
    log = rollouts[name]
    z = log["pos"][:, 2]
    assert np.max(np.abs(z - 6.0)) < 0.35, (z.min(), z.max())
    assert np.linalg.norm(log["pos"][-1, :2]) < 2.5
    assert np.degrees(log["tilt"]).max() < 25.0
    assert np.sqrt(np.mean((log["est_pos"][:, :2] - log["pos"][:, :2]) ** 2)) > 0.05


def test_commanded_velocity_is_tracked(rollouts):
    """(1.2, -0.8) m/s commanded from hover: the true mean horizontal velocity over 4-10 s is within 0.15 m/s of it
    per axis, the estimated velocity within 0.5 m/s of the truth throughout (0.4 measured, while it accelerates), and
    the altitude holds within 0.4 m."""
    log = rollouts["velocity"]
    mean = log["vel"][800:, :2].mean(axis=0)
    np.testing.assert_allclose(mean, [1.2, -0.8], atol=0.15)
    assert np.max(np.abs(log["est_vel"] - log["vel"])) < 0.5
    assert np.max(np.abs(log["pos"][:, 2] - 6.0)) < 0.4


def test_touchdown_on_a_heaving_pad(rollouts):
    """Descending at 0.6 m/s from 0.9 m onto a pad heaving 0.15 m at 3 s (calm air): contact within 3.5 s, at most
    5 mm interpenetration (2.2-3.9 mm over 8 seeds), the UAV stays on the pad with its rotors spooled down, the
    vertical contact force balances weight minus thrust over whole heave periods, and the classifier says landed
    (7 of those 8 seeds land; the eighth drifts 0.35 m on its power-on estimate and tips off the rim)."""
    log = rollouts["touchdown"]
    touching = log["clearance"].min(axis=1) < 0.005
    assert touching.any()
    first = int(np.argmax(touching))
    assert first * DT < 3.5
    assert -log["clearance"].min() < 0.005  # penetration, m
    after = slice(first + 100, STEPS)  # from 0.5 s after first contact
    assert np.all(log["clearance"][after].min(axis=1) < 0.005)  # it stays on the pad
    assert log["contact_force"][after, 2].max() > QUAD.mass * GRAVITY / 4
    # momentum over whole periods (3 s = 600 steps): mean contact force = m g - mean thrust_z (pad and UAV move together)
    window = slice(STEPS - 1200, STEPS)  # 4-10 s
    expected = QUAD.mass * GRAVITY - log["thrust_z"][window].mean()
    assert log["contact_force"][window, 2].mean() == pytest.approx(expected, rel=0.1)
    assert log["outcome"][-1] == LandingOutcome.LANDED
    assert 0.0 <= log["center"][-1] < 0.3
    # the pad velocity the classifier judges the touchdown by is the prescribed heave (geom and cvel data are
    # those of the step's forward pass, at the step's start)
    amp, omega = SCENARIOS["touchdown"][2:4]
    t = np.arange(STEPS) * DT
    np.testing.assert_allclose(log["pad_vel"][:, 2], amp * omega * np.cos(omega * t), atol=1e-4)
    np.testing.assert_allclose(log["pad_vel"][:, :2], 0.0, atol=1e-6)


def test_flying_never_touches_and_stays_undecided(rollouts):
    for name in ("hover", "hover_wind", "velocity"):
        assert np.all(rollouts[name]["outcome"] == LandingOutcome.FLYING)
        assert np.all(np.abs(rollouts[name]["contact_force"]) < 1e-6)


# --- the model on the real vessel ---------------------------------------------------------------
def test_on_the_vessel_the_feet_contact_the_pad_and_nothing_else():
    """vessel_spec + add_uav compiles (MuJoCo and MJX); resting on the pad the four feet make the only contacts;
    inside the hull and the Nest the UAV collides with nothing."""
    from nest_mjx.nest.mjcf import PAD_SITE
    from nest_mjx.vessel.mjcf import vessel_spec

    spec = vessel_spec()
    add_uav(spec, QUAD)
    model = spec.compile()
    mjx.put_model(model, impl="jax")
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    pad_top = data.site_xpos[model.site(PAD_SITE).id].copy()
    layout = UavLayout(model, QUAD)
    feet = {model.geom(n).id for n in FOOT_GEOMS}
    pad = model.geom(PAD_GEOM).id
    uav_geoms = np.flatnonzero(model.geom_bodyid == model.body(UAV_BODY).id)
    assert np.all(model.geom_contype[uav_geoms] == 0) and np.all(model.geom_conaffinity[uav_geoms] == 0)
    assert {frozenset((int(a), int(b))) for a, b in zip(model.pair_geom1, model.pair_geom2)} == {frozenset((f, pad)) for f in feet}

    def contacts_at(pos):
        data.qpos[layout.qpos : layout.qpos + 7] = [*pos, 1.0, 0.0, 0.0, 0.0]
        mujoco.mj_forward(model, data)
        return [(int(c.geom1), int(c.geom2), float(c.dist)) for c in data.contact[: data.ncon]]

    resting = contacts_at(pad_top + [0.0, 0.0, QUAD.foot_radius - QUAD.foot_z - 0.001])
    assert len(resting) == 4 and all({g1, g2} in ({f, pad} for f in feet) and d < 0 for g1, g2, d in resting)
    assert contacts_at(pad_top + [0.0, 0.0, -0.3]) == []  # inside the Nest's legs and plate
    assert contacts_at([1.5, 0.0, 0.2]) == []  # inside the hull


# --- rotor model, mixer, motors --------------------------------------------------------------------
def test_rotor_wrench_hover_and_yaw_reaction():
    hover = jnp.full(4, QUAD.hover_rot_velocity)
    level = jnp.array([1.0, 0.0, 0.0, 0.0])
    wrench = np.asarray(rotor_wrench(hover, level, jnp.zeros(3), QUAD))
    np.testing.assert_allclose(wrench[:3], [0.0, 0.0, QUAD.mass * GRAVITY], rtol=1e-5, atol=1e-5)
    assert np.all(np.abs(wrench[3:5]) < 0.03)  # the sdf's rotors are 2 cm off symmetric in y: a small pitch lever
    assert abs(wrench[5]) < 1e-5
    faster_ccw = hover * jnp.array([1.05, 1.05, 1.0, 1.0])  # counter-clockwise rotors push the body clockwise
    assert rotor_wrench(faster_ccw, level, jnp.zeros(3), QUAD)[5] < -0.02
    drag = np.asarray(rotor_wrench(hover, level, jnp.array([3.0, 0.0, 0.0]), QUAD))
    assert drag[0] == pytest.approx(-(4 * QUAD.hover_rot_velocity * QUAD.rotor_drag_coefficient * 3.0) - 0.5 * 1.225 * 0.03 * 9.0, rel=1e-4)


def test_mixer_inverts_the_allocation_and_respects_limits():
    allocation = jnp.asarray(QUAD.allocation(), jnp.float32)
    thrusts = jnp.array([3.0, 4.0, 3.5, 4.5])
    np.testing.assert_allclose(mix(allocation @ thrusts, QUAD), thrusts, rtol=1e-4)
    greedy = mix(jnp.array([30.0, 2.0, 0.0, 1.0]), QUAD)  # more than the rotors have: roll kept, yaw dropped
    assert np.all(greedy <= QUAD.max_rotor_thrust + 1e-5) and np.all(greedy >= -1e-6)
    achieved = allocation @ greedy
    assert achieved[1] == pytest.approx(2.0, rel=1e-3)


def test_motor_lag_is_first_order_and_asymmetric():
    omega = jnp.full(4, 500.0)
    up = motor_step(omega, jnp.full(4, 900.0), QUAD.time_constant_up, QUAD)
    down = motor_step(omega, jnp.full(4, 100.0), QUAD.time_constant_down, QUAD)
    np.testing.assert_allclose(up, 900.0 - 400.0 / math.e, rtol=1e-5)
    np.testing.assert_allclose(down, 100.0 + 400.0 / math.e, rtol=1e-5)
    assert float(motor_step(omega, jnp.full(4, 5000.0), 10.0, QUAD)[0]) == pytest.approx(QUAD.max_rot_velocity)


# --- wind ---------------------------------------------------------------------------------------------------
def test_mean_wind_profile_and_dryden_variance():
    air = AirParams()
    np.testing.assert_allclose(mean_wind(6.0, 0.5, 10.0, air), [6.0 * math.cos(0.5), 6.0 * math.sin(0.5), 0.0], rtol=1e-5)
    assert float(mean_wind(6.0, 0.0, 3.0, air)[0]) < float(mean_wind(6.0, 0.0, 8.0, air)[0]) < 6.0
    height, steps, dt = 5.0, 2000, 0.05  # the discretisation is exact: any step keeps the variance

    def run(key):
        def step(state, k):
            state = gust_step(state, k, 6.0, height, dt, air)
            return state, gust_velocity(state, 6.0, 0.0, height, air)

        keys = jax.random.split(key, steps + 1)
        return jax.lax.scan(step, gust_init(keys[0]), keys[1:])[1]

    gusts = np.asarray(jax.jit(jax.vmap(run))(jax.random.split(jax.random.PRNGKey(0), 64)))
    # MIL-F-8785C at 5 m (16.4 ft): sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4
    w20 = 6.0 * math.log(6.096 / 2e-4) / math.log(10.0 / 2e-4)
    sigma_w = 0.1 * w20
    sigma_uv = sigma_w / (0.177 + 0.000823 * height / 0.3048) ** 0.4
    np.testing.assert_allclose(gusts.reshape(-1, 3).std(axis=0), [sigma_uv, sigma_uv, sigma_w], rtol=0.1)


# --- the task --------------------------------------------------------------------------------------------------
def test_task_numbers_match_the_nest_and_the_sampler_keeps_its_box():
    assert TASK.version == 1 and TASK.pad_radius == PAD_RADIUS
    pad = jnp.array([3.0, -2.0, 1.0])
    starts = jax.jit(jax.vmap(lambda k: sample_start(k, TASK, pad)))(jax.random.split(jax.random.PRNGKey(0), 4000))
    offset = np.asarray(starts.pos) - np.asarray(pad)
    distance = np.linalg.norm(offset[:, :2], axis=1)
    assert distance.min() >= 2.0 and distance.max() <= 8.0 and distance.max() > 7.5
    assert starts.pos[:, 2].min() >= 6.0 and starts.pos[:, 2].max() <= 12.0
    assert bool(jnp.all(jax.vmap(lambda p: pad_in_view(p, pad, TASK.rgb_fov_deg, TASK.pad_radius))(starts.pos)))
    bearing = np.arctan2(offset[:, 1], offset[:, 0])
    assert np.histogram(bearing, bins=4, range=(-math.pi, math.pi))[0].min() > 800
    assert np.abs(np.asarray(starts.yaw)).max() > 3.0


def test_center_distance_is_horizontal_in_the_pad_frame():
    tilted = quat_from_rpy(jnp.asarray(0.3), jnp.asarray(0.0), jnp.asarray(0.0))
    pad = jnp.array([1.0, 2.0, 1.0])
    above = pad + jnp.array([0.0, -0.5 * math.sin(0.3), 0.5 * math.cos(0.3)])  # 0.5 m along the tilted normal
    assert float(center_distance(above, pad, tilted)) == pytest.approx(0.0, abs=1e-6)
    assert float(center_distance(pad + jnp.array([0.2, 0.0, 0.3]), pad, jnp.array([1.0, 0, 0, 0]))) == pytest.approx(0.2)


# --- every outcome --------------------------------------------------------------------------------------------
_UPDATE = jax.jit(monitor_update, static_argnums=(2, 3))


def _truth(time, z=0.5, vel=(0.0, 0.0, 0.0), xy=(0.0, 0.0), roll=0.0, water=5.0, hull=False, seen=True):
    """Ground truth with the UAV's centre `z` above a level pad at the origin (feet 0.1 m below the centre)."""
    pos = jnp.array([xy[0], xy[1], z])
    feet = pos + jnp.asarray([[x, y, QUAD.foot_z] for x, y in QUAD.foot_xy])
    return LandingTruth(
        time=jnp.asarray(time, jnp.float32), uav_pos=pos, uav_vel=jnp.asarray(vel, jnp.float32),
        uav_quat=quat_from_rpy(jnp.asarray(roll), jnp.asarray(0.0), jnp.asarray(0.0)), pad_pos=jnp.zeros(3),
        pad_rot=jnp.eye(3), pad_vel=jnp.zeros(3), feet=feet, water_clearance=jnp.asarray(water),
        hull_strike=jnp.asarray(hull), marker_seen=jnp.asarray(seen),
    )


def _run(truths):
    monitor = monitor_init()
    for truth in truths:
        monitor = _UPDATE(monitor, truth, TASK, QUAD.foot_radius)
    return monitor


ON_PAD = -QUAD.foot_z + QUAD.foot_radius  # centre height with the feet resting on the pad


@pytest.mark.parametrize(
    "expected, truths",
    [
        (LandingOutcome.LANDED, [_truth(1.0, ON_PAD, vel=(0.2, 0.0, -0.8)), _truth(2.0, ON_PAD), _truth(3.0, ON_PAD)]),
        (LandingOutcome.CRASHED_TOUCHDOWN, [_truth(1.0, ON_PAD, vel=(0.0, 0.0, -1.2))]),  # too fast down
        (LandingOutcome.CRASHED_TOUCHDOWN, [_truth(1.0, ON_PAD, vel=(0.6, 0.0, -0.2))]),  # too fast across
        (LandingOutcome.CRASHED_TOUCHDOWN, [_truth(1.0, ON_PAD), _truth(3.0, ON_PAD, roll=0.5)]),  # tipped over
        (LandingOutcome.CRASHED_TOUCHDOWN, [_truth(1.0, ON_PAD, xy=(0.35, 0.0)), _truth(3.0, ON_PAD, xy=(0.35, 0.0))]),  # feet off the rim
        (LandingOutcome.CRASHED_WATER, [_truth(1.0, 3.0), _truth(2.0, 3.0, water=-0.01)]),
        (LandingOutcome.CRASHED_HULL, [_truth(1.0, 3.0, hull=True)]),
        (LandingOutcome.LOST, [_truth(1.0, 3.0), _truth(2.0, 3.0, seen=False), _truth(7.5, 3.0, seen=False)]),
        (LandingOutcome.LOST, [_truth(1.0, 21.0)]),  # over 20 m from the pad
        (LandingOutcome.TIMED_OUT, [_truth(1.0, 3.0), _truth(90.0, 3.0)]),
        (LandingOutcome.FLYING, [_truth(1.0, 3.0), _truth(89.9, 3.0)]),
    ],
)
def test_every_outcome_is_detected(expected, truths):
    monitor = _run(truths)
    assert int(monitor.outcome) == expected
    if expected == LandingOutcome.LANDED:
        assert float(monitor.mission_time) == pytest.approx(1.0)
        assert float(monitor.center_distance) == pytest.approx(0.0, abs=1e-6)
        np.testing.assert_allclose(monitor.touchdown_speed, [0.8, 0.2], rtol=1e-5)


def test_an_outcome_sticks_and_the_hull_box_is_geometric():
    monitor = _run([_truth(1.0, 3.0, hull=True), _truth(2.0, 3.0, water=-1.0)])
    assert int(monitor.outcome) == LandingOutcome.CRASHED_HULL
    box = dict(half_length=2.5, half_beam=1.5, deck_z=0.1)
    level = jnp.array([1.0, 0.0, 0.0, 0.0])
    assert bool(hull_strike(jnp.array([[2.0, 1.0, 0.0]]), jnp.zeros(3), level, **box))
    assert not bool(hull_strike(jnp.array([[2.0, 1.0, 0.2], [3.0, 0.0, 0.0]]), jnp.zeros(3), level, **box))


@pytest.mark.parametrize(
    "truths, feet, tilt_rad",
    [
        ([_truth(1.0, ON_PAD), _truth(3.0, ON_PAD)], 4, 0.0),  # landed
        ([_truth(1.0, ON_PAD), _truth(3.0, ON_PAD, roll=0.5)], 4, 0.5),  # tipped over
        ([_truth(1.0, ON_PAD, xy=(0.35, 0.0)), _truth(3.0, ON_PAD, xy=(0.35, 0.0))], 2, 0.0),  # two feet off the rim
        ([_truth(1.0, ON_PAD, vel=(0.0, 0.0, -1.2))], np.nan, np.nan),  # too fast: decided at contact, no settle check
    ],
)
def test_the_settle_check_records_which_of_its_conditions_failed(truths, feet, tilt_rad):
    """The monitor keeps the feet touching the pad and the tilt at the settle check (only there): what a
    crashed_touchdown with a soft touchdown failed."""
    np.testing.assert_allclose(_run(truths).settle, [feet, tilt_rad], atol=1e-5)


def test_the_failure_printout_reads_the_pad_frame_from_recorded_poses(load_script):
    """bench/landing_failure.py's rows from two recorded frames of the small scene: the UAV's offset and height
    over the pad's top face, its feet's heights, its tilt, and the pad's heave velocity differenced between frames."""
    rows_of = load_script("bench/landing_failure.py", "landing_failure_for_test_uav").decision_rows
    model = _scene()
    layout = UavLayout(model, QUAD)
    heave = model.jnt_qposadr[model.joint("heave").id]
    frames = np.tile(model.qpos0, (2, 1))
    frames[:, layout.qpos : layout.qpos + 3] = [0.2, -0.1, PAD_Z + 0.8]
    frames[:, layout.qpos + 3 : layout.qpos + 7] = np.asarray(quat_from_rpy(0.0, math.radians(10.0), 0.3))
    frames[1, heave] = 0.05
    rows = rows_of(model, layout, frames, 0.1)
    top = PAD_Z + PAD_THICKNESS / 2 + np.array([0.0, 0.05])
    np.testing.assert_allclose(rows["offset"], [[0.2, -0.1]] * 2, atol=1e-9)
    np.testing.assert_allclose(rows["height"], PAD_Z + 0.8 - top, atol=1e-9)
    data = mujoco.MjData(model)
    data.qpos[:] = frames[0]
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(rows["feet"][0], data.geom_xpos[layout.feet][:, 2] - top[0], atol=1e-9)
    np.testing.assert_allclose(rows["tilt_deg"], 10.0, atol=1e-4)
    np.testing.assert_allclose(rows["pad_tilt_deg"], 0.0, atol=1e-4)
    np.testing.assert_allclose(rows["pad_vel"], [[0.0, 0.0, 0.0], [0.0, 0.0, 0.5]], atol=1e-9)
