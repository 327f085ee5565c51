"""Data parallel over every device JAX sees: a 1-D mesh, and the placement that splits a state's batch axes over it.

The training loops and the evaluation are written for one device; they run data-parallel
unchanged, because `jax.jit` partitions a program over the shardings of its inputs
(GSPMD): place the envs (and the replay buffer's rows) split along the mesh's `data` axis
and every weight replicated, and the compiler runs each device's share of the envs, keeps
each device's rows of the buffer, and all-reduces the sums and means that span them: the
losses' gradients are averaged over the global batch, so an update is the single-device
update up to the order of the reductions. With one device `place` changes nothing.
Across hosts, `initialize_distributed` starts `jax.distributed` from the standard
environment (`JAX_COORDINATOR_ADDRESS` with `JAX_NUM_PROCESSES` and `JAX_PROCESS_ID`, or a SLURM / Open MPI
launch) before any device is used.
"""

from __future__ import annotations

import os
from typing import Any

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

AXIS = "data"
#: a multi-host launch: the coordinator (with JAX_NUM_PROCESSES and JAX_PROCESS_ID), or a SLURM / Open MPI job,
#: whose own variables `jax.distributed.initialize()` reads
CLUSTER_VARIABLES = ("JAX_COORDINATOR_ADDRESS", "SLURM_NTASKS", "OMPI_COMM_WORLD_SIZE")
PROCESS_VARIABLES = {"num_processes": "JAX_NUM_PROCESSES", "process_id": "JAX_PROCESS_ID"}


def initialize_distributed() -> bool:
    """Start `jax.distributed` when a multi-host launch is detected (first call only); whether it was started."""
    if not any(os.environ.get(name) for name in CLUSTER_VARIABLES) or jax.distributed.is_initialized():
        return False
    counts = {arg: int(os.environ[name]) for arg, name in PROCESS_VARIABLES.items() if os.environ.get(name)}
    jax.distributed.initialize(**counts)
    return True


def data_mesh(devices: list[jax.Device] | None = None) -> Mesh:
    """A 1-D mesh (axis `data`) over `devices` (default: every device of every process)."""
    return Mesh(np.asarray(devices if devices is not None else jax.devices()), (AXIS,))


def place(tree: Any, mesh: Mesh, batch_sizes: tuple[int, ...]) -> Any:
    """`tree` on the mesh: a leaf whose leading axis has one of `batch_sizes` rows, split evenly over the devices,
    is sharded along it; every other leaf (weights, counters, keys) is replicated."""
    devices = mesh.devices.size
    split, whole = NamedSharding(mesh, PartitionSpec(AXIS)), NamedSharding(mesh, PartitionSpec())

    def one(x: Any) -> jax.Array:
        batched = np.ndim(x) > 0 and np.shape(x)[0] in batch_sizes and np.shape(x)[0] % devices == 0
        return jax.device_put(x, split if batched else whole)

    return jax.tree.map(one, tree)


def divisible(rows: int, devices: int) -> int:
    """The largest row count <= `rows` that splits evenly over `devices` (at least `devices`)."""
    return max(devices, rows - rows % devices)


__all__ = ["AXIS", "CLUSTER_VARIABLES", "PROCESS_VARIABLES", "data_mesh", "divisible", "initialize_distributed", "place"]
