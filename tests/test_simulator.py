"""The assembled vessel in MJX: floating, rest, free decay, righting, convergence, sensors, position hold."""

from __future__ import annotations

import dataclasses
import importlib.util

import jax
import mujoco
from mujoco import mjx
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import CHEAP_COMPILE

from nest_mjx.vessel.hull import hull_mesh, hydrostatic_properties
from nest_mjx.vessel.hydrostatics import DampingParams
from nest_mjx.sim.low_level import LowLevelParams
from nest_mjx.rotations import quat_from_rpy, rpy_from_quat
from nest_mjx.sensors.suite import SensorSuite
from nest_mjx.sim.nest_attitude import platform_rp_through_hull
from nest_mjx.sim.config import resolve_backend
from nest_mjx.sim.simulator import DIVERGED_SPEED, SimConfig, SimState, Simulator, locked_command
from nest_mjx.evaluation.trajectory import trial_frame
from nest_mjx.evaluation.trials import sea_states
from nest_mjx.vessel.mjcf import VesselConfig

NO_HOLD = LowLevelParams(pos_gain=0.0, vel_gain=0.0, vel_integral_gain=0.0, heading_gain=0.0, yaw_rate_gain=0.0)
STILL = SimConfig(low_level=NO_HOLD)
UNDAMPED = SimConfig(low_level=NO_HOLD, damping=DampingParams(linear=(0.0,) * 6, quadratic=(0.0,) * 6))


def _still_water(sim: Simulator, poses: list[tuple[np.ndarray, np.ndarray]]) -> SimState:
    """Envs on flat water with no wind (wave amplitudes zeroed), hulls placed at the given poses (compiled: op by op
    it takes twice as long; one vmapped placement, not one per pose: half the compile time)."""

    def build() -> SimState:
        sea = sea_states(np.full(len(poses), 1e-3), np.zeros(len(poses)), np.arange(len(poses)))
        state = sim.reset(jax.random.PRNGKey(0), sea)
        state = state._replace(spectrum=jax.tree.map(jnp.zeros_like, state.spectrum)._replace(tile=state.spectrum.tile))
        pos, quat = (jnp.asarray(np.stack(x), jnp.float32) for x in zip(*poses))
        return jax.vmap(sim.place_hull)(state, pos, quat)

    return jax.jit(build, compiler_options=CHEAP_COMPILE)()


def _locked_scan(sim: Simulator, state: SimState, steps: int, record) -> tuple[SimState, object]:
    """Locked Nest for `steps` control steps; returns the final state and `record(state)` after every step."""
    batch = state.time.shape[0]
    command = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch,) + x.shape), locked_command())

    def body(s: SimState, _: None) -> tuple[SimState, object]:
        s = sim.step(s, command)
        return s, record(s)

    return jax.jit(lambda s: jax.lax.scan(body, s, None, length=steps))(state)


def _locked_rollout(sim: Simulator, state: SimState, steps: int) -> tuple[SimState, jax.Array]:
    """Locked Nest for `steps` control steps; returns the final state and the hull qpos trace."""
    return _locked_scan(sim, state, steps, lambda s: s.data.qpos[:, :7])


@pytest.fixture(scope="module")
def still() -> Simulator:
    return Simulator(STILL)


@pytest.fixture(scope="module")
def design_height(still: Simulator) -> float:
    vertices, faces = hull_mesh(still.config.vessel.hull)
    return -hydrostatic_properties(still.config.vessel.hull, vertices, faces).waterline_z


STILL_CHUNK = 10  # control steps per call of the still-water runs' one compiled scan


@pytest.fixture(scope="module")
def still_chunk(still: Simulator):
    """STILL_CHUNK locked control steps of three still-water envs, compiled once: (state, (hull qpos, non-finite flags))."""
    scan = lambda s: _locked_scan(still, s, STILL_CHUNK, lambda s: (s.data.qpos[:, :7], s.nonfinite))  # noqa: E731
    return jax.jit(scan, compiler_options=CHEAP_COMPILE)


@pytest.fixture(scope="module")
def still_water_run(still: Simulator, still_chunk, design_height: float):
    """10 s in flat water: dropped 5 cm high, released at equilibrium, heeled 10 deg.
    Returns the first state, the final state, the hull qpos trace and the per-step non-finite flags."""
    level = quat_from_rpy(0.0, 0.0, 0.0)
    poses = [
        (np.array([0.0, 0.0, design_height + 0.05]), level),
        (np.array([0.0, 0.0, design_height]), level),
        (np.array([0.0, 0.0, design_height]), quat_from_rpy(np.deg2rad(10.0), np.deg2rad(3.0), 0.0)),
    ]
    first = final = _still_water(still, poses)
    records = []
    for _ in range(500 // STILL_CHUNK):
        final, record = still_chunk(final)
        records.append(record)
    trace, nonfinite = (jnp.concatenate(xs) for xs in zip(*records))
    return first, final, trace, np.asarray(nonfinite)


def test_vessel_floats_at_archimedes_draft(still_water_run, design_height: float) -> None:
    _, final, _, _ = still_water_run
    hull = VesselConfig().hull
    draft = hydrostatic_properties(hull, *hull_mesh(hull)).draft
    # CoM height above still water after settling from a 5 cm drop, vs the Archimedes prediction.
    assert abs(float(final.data.qpos[0, 2]) - design_height) < 0.02 * draft


def test_vessel_at_rest_stays_at_rest(still_water_run) -> None:
    _, _, trace, _ = still_water_run
    drift = np.linalg.norm(np.asarray(trace[:, 1, :3] - trace[0, 1, :3]), axis=-1)
    assert drift.max() < 0.01


def test_heeled_hull_is_righted(still_water_run) -> None:
    _, _, trace, _ = still_water_run
    rpy = np.degrees(np.asarray(jax.vmap(rpy_from_quat)(trace[:, 2, 3:7])))
    assert abs(rpy[0, 0]) > 8.0
    assert np.abs(rpy[-50:, :2]).max() < 0.3  # upright after 10 s


def test_undamped_free_roll_does_not_gain_energy(design_height: float) -> None:
    sim = Simulator(UNDAMPED)
    state = _still_water(sim, [(np.array([0.0, 0.0, design_height]), quat_from_rpy(np.deg2rad(5.0), 0.0, 0.0))])
    _, trace = _locked_rollout(sim, state, steps=1500)  # 30 s
    roll = np.degrees(np.asarray(jax.vmap(rpy_from_quat)(trace[:, 0, 3:7])[:, 0]))
    first, last = np.abs(roll[:250]).max(), np.abs(roll[-250:]).max()
    assert first > 4.0
    assert last <= 1.02 * first  # energy never grows (a lagged restoring force would pump it)


def _rough_seas():
    """Four rough seas (6 m/s from 0, 30, 60, 90 deg) for the default-settings runs."""
    return sea_states(np.full(4, 6.0), np.array([0.0, 30.0, 60.0, 90.0]), 10 + np.arange(4))


def _rough_resets(sims: tuple[Simulator, ...]) -> tuple[SimState, ...]:
    """Each simulator's envs in the rough seas at power-on (one program, cheaply compiled: it runs once)."""
    return jax.jit(lambda: tuple(sim.reset(jax.random.PRNGKey(3), _rough_seas()) for sim in sims),
                   compiler_options=CHEAP_COMPILE)()


# The deck-tilt convergence window: 5 s warm-up, then 10 s. Half dt and the refined mesh measured 0.03 % and 0.12 %
# from the default deck tilt over it (CPU), against 0.05 % and 0.11 % over 10 s + 20 s: the limit is 5 %.
DECK_WARMUP, DECK_SCORED = 250, 500
HALF_DT, FINE_MESH = SimConfig(vessel=VesselConfig(timestep=0.0025)), SimConfig(vessel=VesselConfig(hull_mesh_refine=2))


def _mean_deck_tilt_deg(deck: np.ndarray) -> float:
    """Mean locked-deck tilt (deg) over the four seas and the convergence window of a per-step (T, 4) trace (rad)."""
    return float(np.degrees(np.mean(deck[DECK_WARMUP : DECK_WARMUP + DECK_SCORED])))


def test_deck_tilt_converged_in_time_step_and_mesh(rough_runs) -> None:
    base = _mean_deck_tilt_deg(rough_runs["default"][3])  # the default settings: the rough run's own deck
    half_dt, fine_mesh = (_mean_deck_tilt_deg(rough_runs[name]) for name in ("half_dt", "fine_mesh"))
    assert abs(half_dt - base) < 0.05 * base
    assert abs(fine_mesh - base) < 0.05 * base


@pytest.fixture(scope="module")
def rough_runs() -> dict[str, object]:
    """The locked runs in the four rough seas from power-on, compiled as one program (a third less compile time than a
    program each, CPU). "default": 40 s of the default simulator: attitude estimate vs truth, position, deck tilt;
    "half_dt", "fine_mesh": DECK_WARMUP + DECK_SCORED steps of HALF_DT and of FINE_MESH: deck tilt."""
    sims = sim, half_dt, fine_mesh = Simulator(), Simulator(HALF_DT), Simulator(FINE_MESH)

    def plate_errors(s: SimState) -> jax.Array:
        """Plate roll/pitch error of: its own filter, the fused reading, the through-hull path on the true hull."""
        truth = rpy_from_quat(sim.layout.plate_motion(s.data).quat)[:2]
        own = rpy_from_quat(s.sensors.platform_attitude.quat)[:2]
        true_hull = s.sensors._replace(vessel_attitude=s.sensors.vessel_attitude._replace(quat=sim.layout.hull_motion(s.data).quat))
        exact = platform_rp_through_hull(true_hull, s.readings.encoder_rph, sim.config.vessel.nest)
        return jnp.stack([own, s.readings.platform_rp, exact]) - truth

    def record(s: SimState):
        truth = jax.vmap(rpy_from_quat)(s.data.qpos[:, 3:7])[:, :2]
        return s.readings.vessel_rp - truth, jax.vmap(plate_errors)(s), s.data.qpos[:, :2], jax.vmap(sim.tilts)(s)[0]

    def runs(states: tuple[SimState, ...]):
        deck = lambda what_if: lambda s: jax.vmap(what_if.tilts)(s)[0]  # noqa: E731
        steps = DECK_WARMUP + DECK_SCORED
        return (_locked_scan(sim, states[0], 2000, record)[1],
                _locked_scan(half_dt, states[1], steps, deck(half_dt))[1],
                _locked_scan(fine_mesh, states[2], steps, deck(fine_mesh))[1])

    (error, plate, xy, deck), half_dt_deck, fine_mesh_deck = jax.device_get(jax.jit(runs)(_rough_resets(sims)))
    return {"default": (np.degrees(error), np.degrees(plate), xy, deck),
            "half_dt": half_dt_deck, "fine_mesh": fine_mesh_deck}


@pytest.fixture(scope="module")
def rough_run(rough_runs):
    """40 s of the default simulator in four rough seas: attitude estimate vs truth (deg), position, deck tilt (rad)."""
    return rough_runs["default"]


def test_vessel_attitude_filter_error_in_rough_sea(rough_run) -> None:
    error = rough_run[0]
    rms = np.sqrt(np.mean(error[250:] ** 2, axis=(0, 1)))  # per axis, after 5 s
    assert np.all(rms < 0.5)  # the documented size (nest_mjx.sensors.suite)


def test_plate_attitude_through_the_hull_beats_the_plate_filter_alone(rough_run) -> None:
    """The encoder path is exact on the true hull; blended in (the shipped weight), it lowers the plate's estimate error."""
    plate = rough_run[1]
    assert np.abs(plate[:, :, 2]).max() < 2e-3  # forward kinematics composed with the hull: the true plate attitude
    own, fused = (np.sqrt(np.mean(plate[1000:, :, i] ** 2)) for i in (0, 1))  # after 20 s: both filters aligned
    assert SensorSuite().encoder_weight > 0.0 and fused < 0.95 * own


def test_position_hold_keeps_vessel_near_station(rough_run) -> None:
    xy = rough_run[2]
    assert np.linalg.norm(xy, axis=-1).max() < 3.0  # GPS drift is ~1 m per axis


def test_nonfinite_physics_is_flagged_per_env(still_water_run, still_chunk) -> None:
    """The still-water envs, env 1 made NaN before the first step (the run's compiled steps): flagged from that step on,
    the finite envs beside it never, here or in the still-water run itself."""
    first, _, _, finite_run = still_water_run
    state = first._replace(data=first.data.replace(qvel=first.data.qvel.at[1, 0].set(jnp.nan)))
    _, (_, nonfinite) = still_chunk(state)
    assert np.asarray(nonfinite).tolist() == [[False, True, False]] * STILL_CHUNK
    assert not finite_run.any()


def test_physics_faults_are_flagged_and_leave_the_other_envs_bit_identical(still_water_run, still_chunk) -> None:
    """Issue 17's physics faults, injected into the still-water envs before the first step (the run's compiled steps):
    env 1 a NaN velocity, env 2 a huge force (1e30 N on the hull, held in qfrc_applied, which the simulator leaves as
    it is). Both are flagged from the step they go non-finite on and stay flagged, while env 0 runs bit for bit as in
    the still-water run without them."""
    first, _, trace, _ = still_water_run
    data = first.data.replace(qvel=first.data.qvel.at[1, 0].set(jnp.nan),
                              qfrc_applied=first.data.qfrc_applied.at[2, 0].set(1e30))
    _, (qpos, nonfinite) = still_chunk(first._replace(data=data))
    nonfinite = np.asarray(nonfinite)
    np.testing.assert_array_equal(np.asarray(qpos)[:, 0], np.asarray(trace)[:STILL_CHUNK, 0])
    assert not nonfinite[:, 0].any() and nonfinite[:, 1].all() and nonfinite[-1, 2], nonfinite.tolist()
    assert np.all(nonfinite[np.argmax(nonfinite[:, 2]):, 2])  # sticky once it happened


def test_a_finite_blow_up_is_flagged_as_a_non_finite_one(still_water_run, still_chunk) -> None:
    """A huge force that stays finite (1e7 N held on env 2's 1165 kg hull: 160-480 m/s within the chunk, measured, every
    number finite) is flagged from its first step, since no body moves past `DIVERGED_SPEED`; env 0 runs as alone."""
    first, _, trace, _ = still_water_run
    final, (qpos, nonfinite) = still_chunk(first._replace(data=first.data.replace(
        qfrc_applied=first.data.qfrc_applied.at[2, 0].set(1e7))))
    assert np.isfinite(np.asarray(final.data.qpos[2])).all() and np.isfinite(np.asarray(final.data.qvel[2])).all()
    assert np.abs(np.asarray(final.data.qvel[2])).max() > DIVERGED_SPEED
    assert np.asarray(nonfinite)[:, 2].all() and not np.asarray(nonfinite)[:, :2].any()
    np.testing.assert_array_equal(np.asarray(qpos)[:, 0], np.asarray(trace)[:STILL_CHUNK, 0])


def test_config_rejects_control_step_off_the_physics_grid() -> None:
    with pytest.raises(ValueError, match="control_dt"):
        SimConfig(control_dt=0.012)
    assert dataclasses.replace(SimConfig(), control_dt=0.04).substeps == 8


def test_config_rejects_an_unknown_backend() -> None:
    with pytest.raises(ValueError, match="backend 'mjwarp' is not one of auto, jax, warp"):
        SimConfig(backend="mjwarp")


def test_auto_backend_is_jax_off_a_gpu() -> None:
    """The default backend, "auto", names Warp only on a GPU: on this CPU it is JAX whether or not warp-lang is here."""
    assert jax.default_backend() == "cpu"
    assert SimConfig().backend == "auto" and resolve_backend("auto") == "jax"
    assert resolve_backend("jax") == "jax"
    if importlib.util.find_spec("warp") is None:
        with pytest.raises(ValueError, match="needs warp-lang"):
            resolve_backend("warp")
    else:
        assert resolve_backend("warp") == "warp"


@pytest.mark.skipif(importlib.util.find_spec("warp") is None, reason="warp-lang not installed (mujoco-mjx[warp])")
def test_the_warp_backend_steps_as_the_jax_one() -> None:
    """MJX's Warp implementation (`SimConfig.backend`) moves the vessel and the Nest as the JAX one does: two rough
    seas, 50 control steps (1 s, 200 physics steps), every qpos within float32 rounding (measured: 1e-7)."""
    sea = sea_states(np.full(2, 6.0), np.array([0.0, 60.0]), np.arange(2))
    command = jax.tree.map(lambda x: jnp.broadcast_to(x, (2,) + x.shape), locked_command())
    starts, finals, frames = [], [], []
    for backend in ("jax", "warp"):
        sim = Simulator(SimConfig(backend=backend))
        state = jax.jit(sim.reset)(jax.random.PRNGKey(0), sea)
        run = jax.jit(lambda s: jax.lax.scan(lambda s, _: (sim.step(s, command), None), s, None, length=50)[0])
        final = run(state)
        starts.append(np.asarray(state.data.qpos))
        finals.append(np.asarray(final.data.qpos))
        # a recorded trial's frame (eval.py --rerun, run_trials' trajectory) picks one env out of Warp's Data too
        frames.append(trial_frame(sim, final, jnp.zeros((2, 3)), (jnp.zeros(2), jnp.zeros(2)), jnp.asarray(1)))
    assert np.abs(finals[0] - starts[0]).max() > 0.01  # the waves moved the vessel: the comparison is not of rest
    np.testing.assert_allclose(finals[1], finals[0], atol=1e-5)
    np.testing.assert_allclose(frames[1].qpos, finals[0][1], atol=1e-5)
    np.testing.assert_allclose(frames[1].leg_lengths, frames[0].leg_lengths, atol=1e-5)


@pytest.mark.skipif(importlib.util.find_spec("warp") is None, reason="warp-lang not installed (mujoco-mjx[warp])")
def test_warp_keeps_every_envs_contacts_or_flags_them() -> None:
    """Under Warp one contact buffer serves the whole batch (`SimConfig.warp_max_envs`). Three UAVs with their four
    feet 1 mm into their pads are pushed out of them as under JAX; with a buffer for two envs' contacts every env is
    flagged `nonfinite` (contacts were lost), not stepped on silently."""
    from nest_mjx.nest.mjcf import PAD_SITE
    from nest_mjx.uav.layout import UavLayout
    from nest_mjx.uav.payload import UavPayload

    def pad_top(sim: Simulator, qpos) -> np.ndarray:
        host = mujoco.MjData(sim.model)
        host.qpos[:] = np.asarray(qpos)
        mujoco.mj_kinematics(sim.model, host)
        return host.site_xpos[sim.model.site(PAD_SITE).id].copy()

    n = 3
    sea = sea_states(np.full(n, 2.0), np.zeros(n), np.arange(n))
    command = jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), locked_command())
    finals = {}
    for backend, max_envs in (("jax", n), ("warp", n), ("warp", n - 1)):
        sim = Simulator(SimConfig(payload=UavPayload(), backend=backend, warp_max_envs=max_envs))
        layout = UavLayout(sim.model, UavPayload().config.quad)
        state = jax.jit(sim.reset)(jax.random.PRNGKey(0), sea)
        quad = UavPayload().config.quad
        stand = quad.foot_radius - quad.foot_z - 0.001  # the UAV's origin over the pad top, feet 1 mm into it
        tops = np.stack([pad_top(sim, q) for q in np.asarray(state.data.qpos)])
        data = jax.vmap(lambda d, top: layout.place(d, top + jnp.array([0.0, 0.0, stand]), jnp.zeros(())))(
            state.data, jnp.asarray(tops, jnp.float32))
        if backend == "jax":  # the start: each env's four feet in the pad
            dist = jax.vmap(lambda d: mjx.forward(sim.mjx_model, d)._impl.contact.dist)(data)
            assert np.all(np.sum(np.asarray(dist) < 0, axis=1) == 4)
        state = state._replace(data=data, payload=state.payload._replace(parked=jnp.zeros(n, bool)))
        run = jax.jit(lambda s: jax.lax.scan(lambda s, _: (sim.step(s, command), s.nonfinite), s, None, length=5))
        final, flags = run(state)
        qpos = np.asarray(final.data.qpos)
        finals[backend, max_envs] = (qpos[:, layout.qpos + 2] - [pad_top(sim, q)[2] for q in qpos], np.asarray(flags))
    stood, flags = finals["jax", n]
    assert not flags.any() and np.all(stood > stand)  # pushed out of the pad, not through it
    np.testing.assert_allclose(finals["warp", n][0], stood, atol=1e-3)  # measured: 0.2 mm apart, of a 20 mm push
    assert not finals["warp", n][1].any()
    lost, flags = finals["warp", n - 1]
    assert flags[1].all()  # every env flagged by the first step, which found the buffer full
    assert np.abs(lost - stood).max() > 0.002  # rightly: the env that lost its contacts moved 4.5 mm off (measured)
