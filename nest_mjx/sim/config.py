"""The simulator's static settings (`SimConfig`) and what a carried payload (the UAV) must provide (`Payload`)."""

from __future__ import annotations

import dataclasses
import importlib.util
from typing import Any, Protocol

import jax
import mujoco
from mujoco import mjx

from nest_mjx.sensors.suite import SensorSuite
from nest_mjx.sim.low_level import LowLevelParams
from nest_mjx.vessel.hydrostatics import DampingParams, WindParams
from nest_mjx.vessel.mjcf import VesselConfig
from waves import SeaState, WaveField, WaveGrid

#: MJX implementations the simulator can step with (`SimConfig.backend`).
BACKENDS = ("jax", "warp")
#: What `SimConfig.backend` and the CLIs' `--backend` accept: an implementation, or "auto" (`resolve_backend`).
BACKEND_CHOICES = ("auto", *BACKENDS)


def resolve_backend(backend: str) -> str:
    """The MJX implementation `backend` names: "auto" is Warp on an NVIDIA GPU where warp-lang is installed (3.1-3.5 x
    faster `mjx.step` there, the same 1000-trial tables within 0.01 %: BENCHMARKS.md), JAX everywhere else. ValueError
    where "warp" is asked for and warp-lang is not installed."""
    installed = importlib.util.find_spec("warp") is not None
    if backend == "warp" and not installed:
        raise ValueError("backend 'warp' needs warp-lang: pip install 'mujoco-mjx[warp]'")
    if backend != "auto":
        return backend
    return "warp" if installed and jax.default_backend() == "gpu" else "jax"


class Payload(Protocol):
    """A body the vessel's model carries, with its own state and forces at every physics step (the UAV).

    Hashable (part of the static `SimConfig`). `add_to` edits the vessel's MjSpec before it
    is compiled; `init` gives the payload's state for one env (`mjx.Data` at the vessel's
    design pose); `substep` runs once per physics step before `mjx.step`: it reads the
    state and the data, returns the new state and the extra `xfrc_applied` (nbody, 6).
    `model` is the compiled host model (addresses are read from it at trace time); `heads`
    is the env's wave field (1, C, N, N) held over the control step, channel 0 the surface
    height (read it with `waves.sample_height`).
    """

    def add_to(self, spec: mujoco.MjSpec) -> None: ...

    def init(self, key: jax.Array, model: mujoco.MjModel, data: mjx.Data, sea: SeaState) -> Any: ...

    def substep(
        self, state: Any, model: mujoco.MjModel, data: mjx.Data, heads: WaveField, sea: SeaState, dt: float
    ) -> tuple[Any, jax.Array]: ...


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Static simulator settings. Physics at 1 / vessel.timestep (200 Hz), control at 1 / control_dt (50 Hz).

    pressure_decay: the wave pressure decays with depth (linear theory, exp(-k d)) instead
    of being hydrostatic under the local surface; see `HullForces.wrench`. Needs
    linear waves (grid choppiness 0). sensors: the IMU, attitude-filter and GPS models
    (`nest_mjx.sensors.suite.SensorSuite`); change them only to ask what the sensors cost.
    backend: MJX's implementation of `mjx.step`, "jax" (any device), "warp" (MuJoCo Warp
    kernels, `pip install 'mujoco-mjx[warp]'`; made for NVIDIA GPUs, and runs on the CPU too,
    slowly) or "auto" (the default: `resolve_backend`, Warp on a GPU where it is installed);
    everything around the step (waves, hull wrench, sensors) stays JAX.
    warp_max_envs: under Warp, the most envs one batched step holds contacts for. Warp's contact
    buffer is one for the whole batch (`mjx.make_data`'s naconmax), sized here to this many envs
    times the contacts one env can make (the JAX backend's count: 4 for the UAV's feet, none
    for the vessel and Nest alone); a step that finds it full flags every env `nonfinite`.
    """

    vessel: VesselConfig = VesselConfig()
    grid: WaveGrid = WaveGrid()
    control_dt: float = 0.02
    low_level: LowLevelParams = LowLevelParams()
    damping: DampingParams = DampingParams()
    wind: WindParams = WindParams()
    payload: Payload | None = None
    pressure_decay: bool = True
    sensors: SensorSuite = SensorSuite()
    backend: str = "auto"
    warp_max_envs: int = 16384

    def __post_init__(self) -> None:
        if self.backend not in BACKEND_CHOICES:
            raise ValueError(f"backend {self.backend!r} is not one of {', '.join(BACKEND_CHOICES)}")
        if self.pressure_decay and self.grid.choppiness > 0.0:
            raise ValueError("pressure_decay needs linear waves: set grid choppiness to 0 or pressure_decay=False")
        ratio = self.control_dt / self.vessel.timestep
        if ratio < 1.0 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"control_dt={self.control_dt} must be a whole multiple of the timestep {self.vessel.timestep}")

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return round(self.control_dt / self.vessel.timestep)


__all__ = ["BACKENDS", "BACKEND_CHOICES", "Payload", "SimConfig", "resolve_backend"]
