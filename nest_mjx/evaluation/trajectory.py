"""One trial's per-step record, taken inside the scan that scores it (what a recording or a figure replays).

`rollout_metrics(..., trajectory=True)` stacks one `TrialFrame` per control step of the
env at `trajectory_env`, so a recording shows the very run whose metrics were printed,
never a second visual-only simulation. A frame is a few dozen floats: the pose of every
body is MuJoCo's `qpos` (hull and top-plate free joints, leg hinges and slides, and in a
mission the UAV's free joint), the rest is what the time series plot. The wave field is
not stored: `sea` and the wrapped wave time rebuild it exactly with `waves.field_at`.

A mission (`mission.run_missions(..., trajectory_of=i)`) stacks one frame per 10 Hz
decision of its flight, from the launch to the outcome, and beside it a `LandingFrame`:
the images the lander saw and the action it chose.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from nest_mjx.sim.simulator import SimState, Simulator
from nest_mjx.vessel.mjcf import THRUSTERS
from waves import SeaState


class TrialFrame(NamedTuple):
    """One env after one control step (a leading step axis once stacked by the scan)."""

    wave_time: jax.Array  # () s, the simulator's wave clock (wrapped into the field's repeat period)
    qpos: jax.Array  # (nq,) MuJoCo generalised positions: free joints as pos + wxyz quaternion
    leg_lengths: jax.Array  # (3,) m, the slide encoders
    actions: jax.Array  # (2,) the stabiliser's roll-rate, pitch-rate commands in [-1, 1]
    thrust: jax.Array  # (4,) N, the position hold's thruster commands (`THRUSTERS`: bow, stern, port, starboard)
    deck_tilt: jax.Array  # () rad, ground truth
    nest_tilt: jax.Array  # () rad, ground truth


class LandingFrame(NamedTuple):
    """The UAV's side of one mission decision: the observation the lander acted on (rendered at the decision's
    start) and its action (a leading decision axis once stacked)."""

    rgb: jax.Array  # (H, W, 3) in [0, 1]
    thermal: jax.Array  # (h, w) in [0, 1]
    lidar: jax.Array  # (rows, columns) range, m (0: no return)
    mask: jax.Array  # (3,) 1 where the modality was delivered (`rendering.MODALITIES` order)
    action: jax.Array  # () int32, an id of `control.landers.ACTIONS`


class Trajectory(NamedTuple):
    """A whole trial: `frames` stacked over its steps, `frame_dt` s apart, the first one ending `start_s` +
    `frame_dt` s after power-on; the env's sea state (scalar leaves); for a mission, its `landing` frames."""

    frames: TrialFrame
    sea: SeaState
    frame_dt: float  # the control step; a mission's decision
    start_s: float = 0.0  # a mission's frames start at the launch, after the warm-up
    landing: LandingFrame | None = None


def trial_frame(sim: Simulator, state: SimState, platform_rate: jax.Array, tilts: tuple[jax.Array, jax.Array],
                env: jax.Array) -> TrialFrame:
    """The frame of batched env `env` after a step: `state` and `platform_rate` (the stabiliser's commands) batched,
    `tilts` the step's (deck, nest)."""
    pick = lambda x: jnp.take(x, env, axis=0)  # noqa: E731
    return TrialFrame(
        wave_time=pick(state.time),
        qpos=pick(state.data.qpos),
        leg_lengths=pick(jax.vmap(sim.layout.leg_lengths)(state.data)),
        actions=pick(platform_rate),
        thrust=pick(state.data.ctrl)[np.array([sim.model.actuator(name).id for name in THRUSTERS])],
        deck_tilt=pick(tilts[0]),
        nest_tilt=pick(tilts[1]),
    )


__all__ = ["LandingFrame", "TrialFrame", "Trajectory", "trial_frame"]
