"""The simulator's model as an MjSpec, for recordings and pictures: what they draw is what the simulator steps.

The one place that rebuilds it: the vessel's MJCF (`vessel_spec`) plus the simulator's
payload (the UAV, `SimConfig.payload`) added the same way the simulator adds it, so every
recording and picture shows it, posed from the trajectory's qpos.
"""

from __future__ import annotations

import mujoco

from nest_mjx.sim.simulator import Simulator
from nest_mjx.vessel.mjcf import vessel_spec


def model_spec(sim: Simulator) -> mujoco.MjSpec:
    """A fresh spec of `sim`'s model (its joints, and so its qpos layout, are the simulator's)."""
    spec = vessel_spec(sim.config.vessel)
    if sim.config.payload is not None:
        sim.config.payload.add_to(spec)
    return spec


__all__ = ["model_spec"]
