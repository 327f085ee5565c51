"""The CPU MuJoCo peer (`bench/cpu_mujoco_peer.py`) simulates what ours does: its numba port (`bench/numba_hull.py`)
of the hull wrench, waves, leg drivers and position hold equals the JAX code, and its C-engine vessel floats like ours.

Tolerance of the wrench: 1e-4 of the force's and of the torque's magnitude (each vector's
norm, at least the weight and the weight x 1 m). Ours is float32 (eps 6e-8) and sums 504
clipped triangles whose pressure forces cancel down to the net wrench; the port is
float64. Measured: at most 7e-7 (force) and 1.5e-6 (torque, the sunk pose), so 1e-4
leaves a margin of ~70 for float32 rounding and still catches a wrong term (a dropped
sub-triangle, a swapped clipping case, a damping or wind sign: 1e-3 of the wrench and up).
The drop: the two trajectories measured 0.13 micrometres apart over the 2 s; the bounds
are 0.5 mm (the issue asks for a few millimetres).
"""

from __future__ import annotations

import json
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from mujoco import mjx
from conftest import CHEAP_COMPILE, ROOT

sys.path.insert(0, str(ROOT / "bench"))

import cpu_mujoco_peer as peer_bench  # noqa: E402
import numba_hull as nh  # noqa: E402
from nest_mjx.nest.kinematics import inverse_kinematics  # noqa: E402
from nest_mjx.nest.leg_drivers import LegDriverState, init_leg_drivers, step_leg_drivers  # noqa: E402
from nest_mjx.rotations import quat_from_rpy  # noqa: E402
from nest_mjx.sensors.suite import BodyMotion  # noqa: E402
from nest_mjx.sim.low_level import HoldState, LowLevelParams, allocate_thrust, position_hold  # noqa: E402
from nest_mjx.sim.simulator import SimConfig, Simulator  # noqa: E402
from nest_mjx.vessel.hydrostatics import RHO_WATER, hydrostatic_wrench  # noqa: E402
from waves import GRAVITY, SeaState, WaveField, WaveSpectrum, make_spectrum, sample_sea_states  # noqa: E402

NO_HOLD = LowLevelParams(pos_gain=0.0, vel_gain=0.0, vel_integral_gain=0.0, heading_gain=0.0, yaw_rate_gain=0.0)


@pytest.fixture(scope="module")
def sim() -> Simulator:
    return Simulator(SimConfig(low_level=NO_HOLD))  # thrust 0: ours' hold reads noisy sensors, the peer's the truth


@pytest.fixture(scope="module")
def rough(sim: Simulator):
    """Two of sim_bench.py's rough sea states, their spectra and ours' heads at t = 3.3 s."""
    def draw():
        sea = sample_sea_states(jax.random.PRNGKey(1), 2, peer_bench.WIND_RANGE)
        spectrum = make_spectrum(sim.config.grid, sea)
        return sea, spectrum, sim.hull.wave_heads(spectrum, 3.3)

    return jax.jit(draw)()  # op by op it compiles every primitive: seconds


@pytest.fixture(scope="module")
def peer(sim: Simulator, rough) -> peer_bench.Peer:
    sea, spectrum, _ = rough
    peer = peer_bench.Peer(sim, 2, sea=(spectrum, np.asarray(sea.wind_speed), np.asarray(sea.wind_direction)))
    peer_bench.compile_numba(peer)  # the outermost functions first: their callees (hull_wrench...) compile once, within
    return peer


def poses(sim: Simulator) -> dict[str, tuple]:
    """(position, roll-pitch-yaw, velocity, body angular velocity) of the hull: at its design height, heeled and
    lifted (one demihull out of the water), sunk and yawed beyond the tile (the sampling wraps)."""
    z0 = float(sim.layout.design_hull_pos[2])
    return {
        "design": ((0.3, -0.2, z0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
        "heeled, partly emerged": ((4.0, 7.5, z0 + 0.45), (0.45, 0.08, 0.3), (0.8, -0.4, 0.3), (0.3, -0.2, 0.1)),
        "sunk, yawed, off the tile": ((-31.0, 55.0, z0 - 0.2), (-0.1, -0.12, 2.0), (-1.2, 0.5, -0.4),
                                      (-0.1, 0.25, -0.3)),
    }


@pytest.fixture(scope="module")
def jax_wrench(sim: Simulator):
    return jax.jit(sim.hull.wrench)


def ours_wrench(wrench, heads, sea, b, pos, rpy, vel, omega) -> np.ndarray:
    field = heads._replace(channels=heads.channels[b : b + 1], tile=heads.tile[b : b + 1])
    motion = BodyMotion(quat=quat_from_rpy(*jnp.asarray(rpy, jnp.float32)), pos=jnp.asarray(pos, jnp.float32),
                        vel=jnp.asarray(vel, jnp.float32), omega_body=jnp.asarray(omega, jnp.float32))
    one = jax.tree.map(lambda x: x[b], sea)
    return np.asarray(wrench(motion, field, one), np.float64)


def peer_wrench(sim, peer, heads, b, pos, rpy, vel, omega) -> np.ndarray:
    quat = np.asarray(quat_from_rpy(*jnp.asarray(rpy, jnp.float32)), np.float64)  # the same quaternion as ours
    return nh.hull_wrench(peer.vertices, peer.faces, np.asarray(heads.channels[b], np.float64), float(heads.tile[b]),
                          peer.params, np.asarray(pos, np.float64), quat, np.asarray(vel, np.float64),
                          np.asarray(omega, np.float64), peer.wind_xy[b])


def close(peer_w: np.ndarray, ours_w: np.ndarray, weight: float) -> tuple[float, float]:
    """(force error, torque error), each relative to its vector's magnitude (at least the weight, weight x 1 m)."""
    return (np.linalg.norm(peer_w[:3] - ours_w[:3]) / max(np.linalg.norm(ours_w[:3]), weight),
            np.linalg.norm(peer_w[3:] - ours_w[3:]) / max(np.linalg.norm(ours_w[3:]), weight * 1.0))


@pytest.mark.parametrize("name", ["design", "heeled, partly emerged", "sunk, yawed, off the tile"])
def test_the_numba_wrench_is_ours_in_waves_with_damping_and_wind(sim, rough, peer, jax_wrench, name) -> None:
    sea, _, heads = rough
    pos, rpy, vel, omega = poses(sim)[name]
    for b in range(2):
        ours = ours_wrench(jax_wrench, heads, sea, b, pos, rpy, vel, omega)
        port = peer_wrench(sim, peer, heads, b, pos, rpy, vel, omega)
        force_err, torque_err = close(port, ours, sim.hull.weight)
        assert force_err < 1e-4 and torque_err < 1e-4, (name, b, force_err, torque_err, ours, port)
    if name == "heeled, partly emerged":  # the waterline does cut this pose's hull: fewer than all, more than none wet
        assert 0.2 < ours[2] / sim.hull.weight < 0.8


def test_the_numba_hydrostatics_clips_every_case_as_ours(peer) -> None:
    """Random triangles with 0-3 wet vertices (depths of both signs, some exactly 0): `hydrostatic_wrench` alone."""
    rng = np.random.default_rng(3)
    tri = rng.uniform(-2.0, 2.0, (400, 3, 3))
    depth = rng.uniform(-0.5, 0.5, (400, 3))
    depth[::17, 1] = 0.0
    com = np.array([0.1, -0.2, 0.05])
    wet = (depth > 0).sum(-1)
    assert set(np.unique(wet)) == {0, 1, 2, 3}
    force, torque = (np.asarray(x, np.float64) for x in jax.jit(hydrostatic_wrench)(
        jnp.asarray(tri, jnp.float32), jnp.asarray(depth, jnp.float32), jnp.asarray(com, jnp.float32)))
    port = nh.hydrostatic_wrench(tri, depth, com, RHO_WATER, GRAVITY)
    assert np.linalg.norm(port[:3] - force) < 1e-4 * np.linalg.norm(force)  # measured 4e-7
    assert np.linalg.norm(port[3:] - torque) < 1e-4 * np.linalg.norm(torque)


def test_the_numpy_and_numba_waves_are_ours(sim, rough, peer) -> None:
    _, _, heads = rough
    scale = float(jnp.abs(heads.channels).max())
    for fft in ("numba", "numpy"):
        mine = peer.heads(slice(0, 2), 3.3, fft)
        assert mine.shape == heads.channels.shape
        assert np.abs(mine - np.asarray(heads.channels)).max() < 1e-5 * scale, fft  # float32 FFT vs float64


def test_the_numba_inverse_fft_is_numpys() -> None:
    rng = np.random.default_rng(0)
    spectra = np.fft.rfft2(rng.standard_normal((2, 2, 64, 64)))
    spectra[..., 0] += 1j * rng.standard_normal(spectra.shape[:-1])  # c2r drops the imaginary part of the kx = 0 bin
    out = np.empty((2, 2, 64, 64))
    nh.heads_from_spectra_numba(spectra, *nh.fft_plan(64), out)
    reference = nh.heads_from_spectra(spectra, 64)
    assert np.abs(out - reference).max() < 1e-12 * np.abs(reference).max()


def test_the_ported_drivers_and_hold_are_ours(sim) -> None:
    cfg, default = sim.config, SimConfig()
    params = nh.hold_params(default)  # the shipped gains (the fixture's are zero)
    pos, vel = np.array([3.0, -1.5, 0.4]), np.array([0.4, 0.7, 0.0])
    quat = np.asarray(quat_from_rpy(0.05, -0.03, 0.6), np.float64)
    omega = np.array([0.01, 0.02, -0.15])
    integral = np.array([100.0, -620.0])
    thrust = nh.position_hold(integral, pos, vel, quat, omega, cfg.control_dt, params)

    @jax.jit
    def ours_thrust(integral, pos, vel):
        hold, force, moment = position_hold(HoldState(integral), pos, vel, jnp.float32(0.6), jnp.float32(-0.15),
                                            cfg.control_dt, default.low_level)
        thrust = allocate_thrust(force, moment, cfg.vessel.thruster_arm_x, cfg.vessel.thruster_arm_y)
        return hold, jnp.clip(thrust, -cfg.vessel.thrust_max, cfg.vessel.thrust_max)

    hold, ours = ours_thrust(jnp.asarray([100.0, -620.0], jnp.float32), jnp.asarray(pos, jnp.float32),
                             jnp.asarray(vel, jnp.float32))
    np.testing.assert_allclose(integral, np.asarray(hold.force_integral), rtol=1e-5)
    np.testing.assert_allclose(thrust, ours, rtol=1e-4, atol=1e-3)  # the heading from the quaternion (float64) vs 0.6
    legs = np.array([0.30, 0.35, 0.41])
    target = np.array([0.20, 0.36, 0.43])  # below the stroke, a small step, a speed-limited step
    ours_state = jax.jit(lambda state, target: jax.lax.fori_loop(0, 5, lambda _, s: step_leg_drivers(
        s, target, cfg.vessel.timestep, cfg.vessel.nest)[0], state))(LegDriverState(jnp.asarray(legs, jnp.float32)),
                                                                     jnp.asarray(target, jnp.float32))
    for _ in range(5):
        nh.leg_driver_step(legs, target, cfg.vessel.timestep, params)
    np.testing.assert_allclose(legs, np.asarray(ours_state.length), atol=1e-6)


@pytest.fixture(scope="module")
def drops(sim: Simulator):
    """2 s from 5 cm above the design height, level, in flat water with no wind, legs locked, no thrust:
    the hull height after every control step, ours (MJX) and the peer's (C MuJoCo), and the peer's python loop."""
    steps, lift = 100, 0.05
    cfg = sim.config
    n, tile = cfg.grid.n, jnp.full(1, 20.0)
    flat = WaveField(channels=jnp.zeros((1, 2, n, n)), tile=tile)
    calm = SeaState(wind_speed=jnp.float32(0.0), wind_direction=jnp.float32(0.0), omega_c=jnp.float32(0.9),
                    key=jax.random.PRNGKey(0))
    targets = inverse_kinematics(cfg.vessel.nest, 0.0, 0.0, 0.0)[0]

    def ours_run():
        start = sim.layout.at_rest(mjx.make_data(sim.mjx_model, impl="jax"),
                                   sim.layout.design_hull_pos + jnp.array([0.0, 0.0, lift]), jnp.array([1.0, 0, 0, 0]))

        def body(carry, _):
            data, drivers = carry
            data, drivers, _, _ = sim._physics(data, drivers, None, targets, jnp.zeros(4), flat, calm)
            return (data, drivers), data.qpos[2]

        return start.qpos, jax.lax.scan(body, (start, init_leg_drivers(cfg.vessel.nest)), None, length=steps)[1]

    start, ours = (np.asarray(x, np.float64) for x in jax.jit(ours_run, compiler_options=CHEAP_COMPILE)())
    still = WaveSpectrum(h0=jnp.zeros((1, n, n // 2 + 1), jnp.complex64), h0_neg_conj=jnp.zeros((1, n, n // 2 + 1),
                         jnp.complex64), tile=tile)

    def peer_run(loop: str) -> np.ndarray:
        peer = peer_bench.Peer(sim, 1, sea=(still, np.zeros(1), np.zeros(1)))
        peer.datas[0].qpos[:] = start
        heights = []
        for _ in range(steps):
            peer.run(1, 1, loop)
            heights.append(peer.datas[0].qpos[2])
        return np.array(heights)

    return ours, peer_run("compiled"), peer_run("python"), float(sim.layout.design_hull_pos[2])


def test_the_peer_floats_at_our_draft_after_a_drop(drops) -> None:
    ours, peer, _, design = drops
    assert np.isfinite(peer).all()
    assert np.abs(peer - ours).max() < 5e-4  # the whole 2 s heave decay within 0.5 mm (measured 0.13 micrometres)
    assert abs(peer[-10:].mean() - ours[-10:].mean()) < 5e-4  # where it settles
    assert abs(peer[-1] - design) < 0.01 and peer.min() < design - 0.01  # it did bob through the design height


def test_the_python_loop_steps_the_same_vessel(drops) -> None:
    _, compiled, python, _ = drops
    np.testing.assert_array_equal(compiled, python)  # the same functions, the same mj_step: bit-identical


def test_the_record_and_the_ratio_to_ours(tmp_path, monkeypatch, sim) -> None:
    ours = {"settings": {"device": "NVIDIA H100"}, "rows": [{"batch": 1, "physics_steps_per_s": 1200.0},
                                                          {"batch": 16384, "physics_steps_per_s": 2.4e6}]}
    (tmp_path / "ours.json").write_text(json.dumps(ours))
    monkeypatch.setattr(peer_bench, "Simulator", lambda: sim)
    monkeypatch.setattr(sys, "argv", ["cpu_mujoco_peer.py", "--batches", "1", "2", "--seconds", "0.04", "--repeats",
                                      "1", "--threads", "2", "--json", str(tmp_path / "peer.json"), "--ours",
                                      str(tmp_path / "ours.json")])
    peer_bench.main()
    record = json.loads((tmp_path / "peer.json").read_text())
    assert record["settings"]["device"] == "cpu" and record["settings"]["numba"]
    assert [r["batch"] for r in record["rows"]] == [1, 2] and all(r["finite"] for r in record["rows"])
    row = record["rows"][0]
    assert row["physics_steps_per_s"] == pytest.approx(2 * 4 / row["wall_s"])
    assert row["real_time_factor"] == pytest.approx(0.04 / row["wall_s"])
    (ratio,) = record["vs"]["per_batch"]
    assert ratio["batch"] == 1 and ratio["ours_over_peer"] == pytest.approx(1200.0 / row["physics_steps_per_s"])
    assert record["vs"]["gazebo"]["ours_one_vessel_over_gazebo"] == pytest.approx(1200.0 * 0.005)
    assert record["vs"]["best"]["ours_batch"] == 16384
