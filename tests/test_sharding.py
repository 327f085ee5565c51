"""Data parallel (`nest_mjx.sharding`): on 4 CPU devices a sharded SAC update, two sharded training epochs and a
sharded evaluation equal the same on one device; on one device the placement changes nothing.

The 4-device checks run in one child process (XLA_FLAGS=--xla_force_host_platform_device_count=4 must be set before
JAX starts): tests/data/data_parallel_child.py prints their differences as one JSON line.
"""

from __future__ import annotations

import json
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import ROOT, child_env

from nest_mjx.sharding import data_mesh, divisible, place


@pytest.fixture(scope="module")
def four_devices() -> dict:
    env = child_env(cheap=True)
    env["XLA_FLAGS"] = f"{env.get('XLA_FLAGS', '')} --xla_force_host_platform_device_count=4".strip()
    env["JAX_PLATFORMS"] = "cpu"
    done = subprocess.run([sys.executable, str(ROOT / "tests" / "data" / "data_parallel_child.py")], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_sharded_inputs_are_split_over_the_four_devices(four_devices):
    assert four_devices["devices"] == 4
    assert four_devices["batch_rows_per_device"] == [16] * 4  # the update's global batch of 64
    assert four_devices["replay_rows_per_device"] == [256] * 4  # the buffer's 1023 + 1 scratch rows
    assert four_devices["env_rows_per_device"] == [2] * 4


def test_a_sharded_update_is_the_single_device_update(four_devices):
    """The gradients averaged over the devices (Adam's moments after the step) and the losses agree within 1e-6
    relative; the weights within 1e-4 of the largest weight: Adam divides each gradient by its own root mean square, so a component whose
    gradient is near Adam's epsilon turns a last-bit difference of the reduction order into a larger one."""
    assert four_devices["gradients"] < 1e-6 and four_devices["losses"] < 1e-6, four_devices
    assert four_devices["weights"] < 1e-4, four_devices


def test_sharded_training_epochs_follow_the_single_device_run(four_devices):
    assert four_devices["updates"][0] == four_devices["updates"][1] > 0
    assert four_devices["epochs"] < 1e-4, four_devices


def test_a_four_device_evaluation_gives_the_one_device_table(four_devices):
    """The locked deck's trials, one a device, against all on one device; the rough sea tilts it most."""
    assert four_devices["trials"] < 1e-6, four_devices
    tilt = four_devices["trials_nest_tilt_deg"]  # winds 2, 4, 6, 4 m/s
    assert np.all(np.isfinite(tilt)) and tilt[2] > tilt[0]


def test_one_device_placement_changes_nothing():
    tree = {"envs": jnp.arange(8.0).reshape(8, 1), "weights": jnp.ones((3, 8)), "count": jnp.zeros((), jnp.int32)}
    placed = place(tree, data_mesh(jax.devices()[:1]), (8,))
    for a, b in zip(jax.tree.leaves(placed), jax.tree.leaves(tree)):
        np.testing.assert_array_equal(a, b)
        assert a.sharding.is_fully_replicated
    assert divisible(1024, 4) == 1024 and divisible(1023, 4) == 1020 and divisible(3, 4) == 4


def test_a_multi_host_launch_is_detected_only_from_its_variables(monkeypatch):
    from nest_mjx import sharding

    for name in (*sharding.CLUSTER_VARIABLES, *sharding.PROCESS_VARIABLES.values()):
        monkeypatch.delenv(name, raising=False)
    calls = []
    monkeypatch.setattr(jax.distributed, "initialize", lambda **kw: calls.append(kw))
    monkeypatch.setattr(jax.distributed, "is_initialized", lambda: bool(calls))
    assert sharding.initialize_distributed() is False and calls == []
    monkeypatch.setenv("JAX_COORDINATOR_ADDRESS", "host0:1234")
    monkeypatch.setenv("JAX_NUM_PROCESSES", "2")
    monkeypatch.setenv("JAX_PROCESS_ID", "1")
    assert sharding.initialize_distributed() is True and calls == [{"num_processes": 2, "process_id": 1}]
    assert sharding.initialize_distributed() is False and len(calls) == 1  # once only
