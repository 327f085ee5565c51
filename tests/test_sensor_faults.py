"""Sensor faults (issue 17, `nest_mjx.sensors.faults`): each changes the raw samples the way it claims, from its onset
on and not before, and nothing else; `eval.py --fault` builds its simulator with the fault from the end of the
warm-up. The same seed and motion with and without the fault: the healthy sensors' samples are the reference."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import child_env

from nest_mjx import rotations as rot
from nest_mjx.cli import FAULT_NAMES
from nest_mjx.sensors import suite as sensing
from nest_mjx.sensors.faults import FAULTS, SensorFault

ROOT = Path(__file__).resolve().parent.parent
DT, STEPS, ONSET = 0.02, 40, 20  # control steps; the fault starts at sample ONSET (0: the power-on sample)
AT = ONSET - 1  # the first faulty sample's index in `_samples`, which starts after the power-on sample
IMU = ("gyro_v", "accel_v", "gyro_p", "accel_p")
GPS = ("gps_pos", "gps_vel")


def _motion(t: jax.Array) -> sensing.BodyMotion:
    """A rolling, pitching, heaving and drifting body (the same for both mounts): every sample changes every step."""
    roll, pitch = 0.05 * jnp.sin(2.0 * t), 0.04 * jnp.sin(1.3 * t + 1.0)
    return sensing.BodyMotion(quat=rot.quat_from_rpy(roll, pitch, 0.1 * t),
                              pos=jnp.stack([0.5 * t, 0.2 * jnp.sin(t), 0.3 * jnp.sin(1.1 * t)]),
                              vel=jnp.stack([0.5 + 0 * t, 0.2 * jnp.cos(t), 0.33 * jnp.cos(1.1 * t)]),
                              omega_body=jnp.stack([0.1 * jnp.cos(2.0 * t), 0.052 * jnp.cos(1.3 * t + 1.0), 0.1 + 0 * t]))


def _samples(suite: sensing.SensorSuite) -> dict[str, np.ndarray]:
    """The raw samples (STEPS, ...) after the power-on sample, of one seed, on `_motion`; run op by op (for so few
    steps, compiling the loop costs more than it saves)."""
    state, _ = sensing.init_sensors(jax.random.PRNGKey(1), _motion(0.0), _motion(0.0), DT, suite)
    steps = []
    for i in range(1, STEPS + 1):
        state, samples = sensing.sample(state, jax.random.fold_in(jax.random.PRNGKey(3), i), _motion(i * DT),
                                        _motion(i * DT), DT, suite)
        steps.append(samples)
    return {name: np.stack([np.asarray(getattr(s, name)) for s in steps]) for name in sensing.Samples._fields}


@pytest.fixture(scope="module")
def runs() -> dict[str, dict[str, np.ndarray]]:
    """`_samples` of the healthy suite (`none`) and of each fault from ONSET."""
    return {kind: _samples(dataclasses.replace(sensing.SensorSuite(), fault=dataclasses.replace(fault, onset_s=ONSET * DT)))
            for kind, fault in FAULTS.items()}


@pytest.fixture(scope="module")
def healthy(runs) -> dict[str, np.ndarray]:
    return runs["none"]


def _split(kind: str, runs: dict) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """(faulty samples, healthy samples), and asserts that every sample before the onset, and every sample the
    fault does not touch, is the healthy one bit for bit."""
    faulty, healthy = runs[kind], runs["none"]
    touched = IMU if kind.startswith("imu") else GPS
    for name in healthy:
        np.testing.assert_array_equal(faulty[name][: AT if name in touched else None],
                                      healthy[name][: AT if name in touched else None], err_msg=name)
        assert name not in touched or not np.array_equal(faulty[name][AT:], healthy[name][AT:]), name
    return faulty, healthy


def test_healthy_samples_change_every_step(healthy) -> None:  # else "frozen" and "delayed" would prove nothing
    assert all(np.all(np.any(np.diff(healthy[n], axis=0) != 0, axis=-1)) for n in IMU)
    assert np.unique(healthy["gps_pos"][AT - 15 : AT], axis=0).shape[0] >= 2  # 5 Hz fixes: one in ten samples


def test_a_frozen_imu_repeats_its_last_sample_before_the_onset(runs) -> None:
    faulty, healthy = _split("imu-frozen", runs)
    for name in IMU:
        np.testing.assert_array_equal(faulty[name][AT:], np.broadcast_to(healthy[name][AT - 1],
                                                                            faulty[name][AT:].shape))


def test_a_delayed_imu_gives_the_same_samples_shifted(runs) -> None:
    faulty, healthy = _split("imu-delayed", runs)
    d = FAULTS["imu-delayed"].delay_steps
    for name in IMU:
        np.testing.assert_array_equal(faulty[name][AT:], healthy[name][AT - d : -d])


def test_a_biased_imu_reads_its_bias_on_top(runs) -> None:
    faulty, healthy = _split("imu-biased", runs)
    fault = FAULTS["imu-biased"]
    assert fault.gyro_bias > 1.0 * math.pi / 180.0 and fault.accel_bias > 10 * sensing.ImuParams().accel_turn_on_sigma - 1e-9
    for name, bias in (("gyro", fault.gyro_bias), ("accel", fault.accel_bias)):
        for mount in "vp":
            offset = faulty[f"{name}_{mount}"][AT:] - healthy[f"{name}_{mount}"][AT:]
            np.testing.assert_allclose(offset, np.broadcast_to([bias, bias, 0.0], offset.shape), rtol=1e-3, atol=1e-5)


def test_a_gps_dropout_holds_the_last_fix(runs) -> None:
    faulty, healthy = _split("gps-dropout", runs)
    for name in GPS:
        np.testing.assert_array_equal(faulty[name][AT:], np.broadcast_to(healthy[name][AT - 1],
                                                                            faulty[name][AT:].shape))


def test_no_fault_leaves_the_state_as_it_was() -> None:
    # The default suite adds nothing to the sensor state: checkpoints and compilations of healthy runs are unchanged.
    state, _ = jax.eval_shape(lambda: sensing.init_sensors(jax.random.PRNGKey(0), _motion(0.0), _motion(0.0), DT,
                                                           sensing.SensorSuite()))
    assert state.fault is None
    assert sensing.with_fault("ideal", "none", 40.0) is sensing.SENSOR_SUITES["ideal"]
    assert sensing.with_fault("ideal", "imu-frozen", 40.0).fault == SensorFault("imu-frozen", onset_s=40.0)


def test_fault_names_are_the_faults() -> None:
    assert FAULT_NAMES == tuple(FAULTS)
    with pytest.raises(ValueError, match="fault kind 'stuck'"):
        SensorFault("stuck")


def test_eval_runs_a_fault_end_to_end(tmp_path: Path) -> None:
    """`eval.py --fault imu-delayed --mission off` on one trial per sea state, 0.3 s (the delay line rides in the
    compiled rollout's carry); one compile, cheap, with the session's persistent cache, as tests/test_eval_mission.py."""
    out = tmp_path / "fault.json"
    proc = subprocess.run([sys.executable, "eval.py", "--controller", "pid", "--mission", "off", "--trials", "1",
                           "--warmup", "0.1", "--duration", "0.2", "--fault", "imu-delayed", "--json", str(out), "--quiet"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600, env=child_env(cheap=True))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "\ncontroller pid, sensors as-built, fault imu-delayed: 3 trials" in f"\n{proc.stdout}"
    doc = json.loads(out.read_text())
    assert doc["run"]["fault"] == "imu-delayed" and doc["summary"]["nonfinite_trials"] == 0
    assert all(math.isfinite(t["mean_nest_tilt_deg"]) for t in doc["trials"])
