"""The simulator's static settings (`SimConfig`) and the per-substep force hook type."""

from __future__ import annotations

import dataclasses
from typing import Callable

import jax
from mujoco import mjx

from nest_mjx.sensors.suite import SensorSuite
from nest_mjx.sim.low_level import LowLevelParams
from nest_mjx.vessel.hydrostatics import DampingParams, WindParams
from nest_mjx.vessel.mjcf import VesselConfig
from waves import SeaState, WaveField, WaveGrid

#: A per-substep force hook: (mjx.Data, wave field of this env (1, C, N, N) with its tile,
#: channel 0 the surface height (read it with `sample_height`), SeaState of this env) ->
#: extra xfrc_applied (nbody, 6). Rotors and gusts later.
ForceHook = Callable[[mjx.Data, WaveField, SeaState], jax.Array]


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Static simulator settings. Physics at 1 / vessel.timestep (200 Hz), control at 1 / control_dt (50 Hz).

    pressure_decay: the wave pressure decays with depth (linear theory, exp(-k d)) instead
    of being hydrostatic under the local surface; see `HullForces.wrench`. Needs
    linear waves (grid choppiness 0). sensors: the IMU, attitude-filter and GPS models
    (`nest_mjx.sensors.suite.SensorSuite`); change them only to ask what the sensors cost.
    """

    vessel: VesselConfig = VesselConfig()
    grid: WaveGrid = WaveGrid()
    control_dt: float = 0.02
    low_level: LowLevelParams = LowLevelParams()
    damping: DampingParams = DampingParams()
    wind: WindParams = WindParams()
    force_hook: ForceHook | None = None
    pressure_decay: bool = True
    sensors: SensorSuite = SensorSuite()

    def __post_init__(self) -> None:
        if self.pressure_decay and self.grid.choppiness > 0.0:
            raise ValueError("pressure_decay needs linear waves: set grid choppiness to 0 or pressure_decay=False")
        ratio = self.control_dt / self.vessel.timestep
        if ratio < 1.0 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"control_dt={self.control_dt} must be a whole multiple of the timestep {self.vessel.timestep}")

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return round(self.control_dt / self.vessel.timestep)


__all__ = ["ForceHook", "SimConfig"]
