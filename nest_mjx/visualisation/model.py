"""The simulator's model as an MjSpec, for recordings and pictures: what they draw is what the simulator steps.

The one place that rebuilds it: today the vessel's MJCF (`vessel_spec`); a payload that
joins the simulator's spec (the UAV) is added here the same way, and every recording and
picture then shows it, posed from the trajectory's qpos.
"""

from __future__ import annotations

import mujoco

from nest_mjx.sim.simulator import Simulator
from nest_mjx.vessel.mjcf import vessel_spec


def model_spec(sim: Simulator) -> mujoco.MjSpec:
    """A fresh spec of `sim`'s model (its joints, and so its qpos layout, are the simulator's)."""
    return vessel_spec(sim.config.vessel)


__all__ = ["model_spec"]
