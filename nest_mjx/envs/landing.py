"""Landing the UAV on the stabilised Nest as a Brax environment (`nest_landing`), on `LandingTask` (version 1).

`NestLandingEnv` is a single-env `brax.envs.base.Env`: the vessel and the Nest under a
selectable stabiliser (`locked`, `pid`, `feedforward`, `pid_ff`, or a stabiliser tuple
`(fn, params, memory)` such as eval.py's `policy_stabiliser(policy)`), carrying the
UAV as the simulator's payload (`nest_mjx.uav.payload.UavPayload`: flown and judged at
every 200 Hz physics step). One env step is one 10 Hz decision: the action's twist is
set, then 5 control steps (50 Hz) of the simulator run, each with the stabiliser, then
the three sensors are rendered once (`nest_mjx.rendering.render_frame`).

Actions: discrete ids, `nest_mjx.control.landers.ACTIONS` (heading frame, x along the
nose, y to port, rotated by the UAV's own estimated yaw): 0 hold; 1-4 forward, back,
left, right at 1.0 m/s; 5-8 the same at 0.3 m/s; 9 descend 1.0 m/s; 10 descend slowly
0.4 m/s; 11 ascend 1.0 m/s; 12-13 yaw left, right at 0.5 rad/s. Each sets the whole twist.

Observation (a dict; what the UAV itself has, never the truth nor the vessel's state):
`rgb` (64, 64, 3), `thermal` (32, 32), `lidar` (16, 64) m, `mask` (3,) (1 = delivered;
a dropped modality is zeros), `nav` (13,): the UAV's estimator's world position (3),
velocity (3), attitude quaternion (4, w first) and body rates (3).

Info (training-only ground truth and bookkeeping): `truth` (`pad_offset` pad centre
minus UAV centre and `rel_vel` UAV minus pad velocity, both in the UAV's true heading
frame; `pad_vel` world; `distance` to the standing point over the pad), `teacher` (the
scripted lander's action on that truth, its switch `TEACHER_FAST_BEYOND`: a label for training aids), `degradation`
(the episode's draw), `pad_rays` (rays of each modality on the pad), `outcome`
(`LandingOutcome`), `center_distance`, `mission_time`, `touchdown_speed`, `settle`, `time` (s
since the start), `task_version`, `nonfinite` (sticky: the physics went non-finite in
this episode; it ends the episode, the observation is zeroed, and it is never scored).

Reward (training only), per decision: the progress toward the standing point over the
pad, as the decrease of `approach_potential` (the horizontal offset weighted
`HORIZONTAL_WEIGHT` times the height above it: a metre closer over the pad is worth more
than a metre lower, so that dropping straight down, which the plain 3-D distance rewards
most at every start of the task's box, is not what pays), plus 10 when the episode ends landed, -10 when it
ends crashed (water, hull, touchdown), -5 when lost or timed out; at first contact, minus
`TOUCHDOWN_WEIGHT` x the sum of the squared touchdown speeds relative to the pad over the
task's limits (along the pad normal, across it), so that a soft touchdown pays before a hard
one crashes, and `OFFSET_WEIGHT` x the squared horizontal offset from the pad's centre over its
radius (at the end of the decision that touched: the learned lander's failures set down near
the rim, where a foot misses the pad or the UAV tips over it); 0 on a non-finite step. done: the outcome is decided, or the physics went non-finite.

Reset: a sea state from the band (as `nest_stabiliser`), the hull settled on the local
surface, `warmup_s` of the stabiliser running (the UAV parked `PARKED` high, held at rest,
motors off, not judged), then the launch: the start drawn relative to the pad's pose
(`sample_start`), the UAV placed and powered on, and the judge started. `relaunch` is a
launch alone, on the sea that is running (training restarts: `LandingAutoReset`).

Not modelled: the rendered pad pose is the one of the last physics step's forward pass
(5 ms behind the hull's, `UavLayout`).
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from brax.envs import register_environment
from brax.envs.base import Env, State

from nest_mjx.control.landers import ACTIONS, STAND_HEIGHT, scripted_lander, twist_command
from nest_mjx.control.stabilisers import Stabiliser, baseline, observe_one
from nest_mjx.rendering import (
    RENDER_SUITES, Degradation, RenderConfig, RenderSuite, Sea, draw_degradation, make_scene, render_frame,
)
from nest_mjx.rotations import mat_from_rpy, rpy_from_quat
from nest_mjx.sim.simulator import SimConfig, SimState, Simulator
from nest_mjx.uav.layout import UavLayout
from nest_mjx.uav.navigation import nav_estimate
from nest_mjx.uav.outcome import LandingOutcome
from nest_mjx.uav.payload import UavPayload, hull_box, start_state
from nest_mjx.uav.task import LandingTask, sample_start
from nest_mjx.uav.vehicle import UavConfig, uav_start
from waves import make_spectrum, sample_sea_states
from waves.sea_state import BANDS

DIRECTIONS_DEG: tuple[float, float] = (0.0, 360.0)  # seas from any direction, as `nest_stabiliser` draws them
PARKED = (0.0, 0.0, 500.0)  # m: where the UAV waits out the warm-up, held at rest (out of every sensor's way)
LANDED_BONUS, CRASH_PENALTY, LOST_PENALTY = 10.0, -10.0, -5.0
HORIZONTAL_WEIGHT = 3.0  # the approach potential's weight on the horizontal offset (module docstring; chosen, not tuned)
#: at first contact, minus this x the sum of the squared touchdown speeds over the task's limits: a touchdown at both
#: limits costs 8 of the landing's 10, a 0.4 m/s descent onto a still pad 0.64 (module docstring; chosen, not tuned)
TOUCHDOWN_WEIGHT = 4.0
OFFSET_WEIGHT = 4.0  # chosen like TOUCHDOWN_WEIGHT, not tuned: a touchdown at the rim costs 4 of the landing's 10
#: the teacher's switch to coarse moves (m; `control.landers.FAST_BEYOND` is the references' 0.1): the shipped lander
#: trained on 0.5; a retrain on 0.1 landed no more (bench/results/h100-fast-beyond-0.1, BENCHMARKS.md) and the CPU
#: test's short training came 20 % closer on it against 40 % on 0.5: two values measured, not a grid
TEACHER_FAST_BEYOND = 0.5
_CRASHED = (LandingOutcome.CRASHED_WATER, LandingOutcome.CRASHED_HULL, LandingOutcome.CRASHED_TOUCHDOWN)


def _blank_if(bad: jax.Array, obs: dict[str, jax.Array]) -> dict[str, jax.Array]:
    """The observation, zeroed where the physics went non-finite (nothing of a broken state reaches the policy)."""
    return jax.tree.map(lambda x: jnp.where(bad, 0.0, x).astype(x.dtype), obs)


class LandingState(NamedTuple):
    """The env's pipeline state: the simulator's (the UAV in `sim.payload`), the stabiliser's memory, the draw."""

    sim: SimState
    memory: Any
    degradation: Degradation


class NestLandingEnv(Env):
    """The UAV landing on the Nest of one vessel in one sea state of the band (see the module docstring)."""

    def __init__(
        self,
        sea: str = "calm",
        stabiliser: str | tuple[Stabiliser, Any, Any] = "pid_ff",
        task: LandingTask = LandingTask(),
        suite: str | RenderSuite = "as-built",
        config: SimConfig = SimConfig(),
        uav: UavConfig = UavConfig(),
        warmup_s: float = 1.0,
    ) -> None:
        if sea not in BANDS:
            raise ValueError(f"unknown sea {sea!r}; choose one of {sorted(BANDS)}")
        if isinstance(suite, str) and suite not in RENDER_SUITES:
            raise ValueError(f"unknown render suite {suite!r}; choose one of {sorted(RENDER_SUITES)}")
        per_decision = 1.0 / (task.decision_hz * config.control_dt)
        if abs(per_decision - round(per_decision)) > 1e-6 or task.physics_hz * config.vessel.timestep != 1.0:
            raise ValueError("the task's decision and physics rates must divide the simulator's control and physics steps")
        self.sea, self.task, self.uav = sea, task, uav
        payload = UavPayload(config=uav, task=task, hull_box=hull_box(config.vessel))
        self.sim = Simulator(dataclasses.replace(config, payload=payload))
        self.stabiliser = baseline(stabiliser, self.sim) if isinstance(stabiliser, str) else stabiliser
        self.render = RenderConfig(wave_grid=config.grid, suite=RENDER_SUITES[suite] if isinstance(suite, str) else suite)
        self.layout = UavLayout(self.sim.model, uav.quad)
        self.control_steps = round(per_decision)
        self.warmup_steps = round(warmup_s / config.control_dt)

    @property
    def observation_size(self) -> dict[str, tuple[int, ...]]:
        r = self.render
        return {
            "rgb": (r.rgb.size, r.rgb.size, 3), "thermal": (r.thermal.size, r.thermal.size),
            "lidar": (r.lidar.rings, r.lidar.azimuths), "mask": (3,), "nav": (13,),
        }

    @property
    def action_size(self) -> int:
        """The number of discrete actions (an action is an int id)."""
        return len(ACTIONS)

    @property
    def backend(self) -> str:
        return "mjx"

    # --- the simulator under the stabiliser -------------------------------------------
    def _control(self, sim: SimState, memory: Any, steps: int) -> tuple[SimState, Any, jax.Array]:
        """`steps` control steps, each with the stabiliser: (state, memory, whether any went non-finite)."""
        act, params, _ = self.stabiliser
        if steps == 0:
            return sim, memory, jnp.zeros((), bool)

        def one(carry: tuple[SimState, Any], _: None) -> tuple[tuple[SimState, Any], jax.Array]:
            sim, memory = carry
            command, memory = act(params, observe_one(self.sim, sim), memory)
            sim = self.sim.step_one(sim, command)
            return (sim, memory), sim.nonfinite

        (sim, memory), bad = jax.lax.scan(one, (sim, memory), None, length=steps)
        return sim, memory, jnp.any(bad)

    # --- what the UAV sees and what is true ----------------------------------------------
    def _truth(self, sim: SimState) -> dict[str, jax.Array]:
        motion = self.layout.motion(sim.data)
        pad_pos, pad_rot = self.layout.pad_pose(sim.data)
        pad_vel = self.layout.pad_velocity(sim.data)
        zero = jnp.zeros((), jnp.float32)
        heading = mat_from_rpy(zero, zero, rpy_from_quat(motion.quat)[2])
        standing = pad_pos + STAND_HEIGHT * pad_rot[:, 2]
        return {
            "pad_offset": (pad_pos - motion.pos) @ heading,
            "rel_vel": (motion.vel - pad_vel) @ heading,
            "pad_vel": pad_vel,
            "distance": jnp.linalg.norm(standing - motion.pos),
        }

    def _sense(self, sim: SimState, degradation: Degradation, key: jax.Array) -> tuple[dict[str, jax.Array], jax.Array]:
        """(observation, pad rays per modality): one render from the UAV's true pose, plus its own estimate."""
        hull = self.sim.layout.hull_motion(sim.data)
        pad_pos, pad_rot = self.layout.pad_pose(sim.data)
        motion = self.layout.motion(sim.data)
        sea = Sea(spectrum=sim.spectrum, t=sim.time, wind_speed=sim.sea.wind_speed)
        scene = make_scene(hull.pos, hull.quat, pad_pos, pad_rot)
        frame, pad_rays = render_frame(self.render, scene, sea, motion.pos, rpy_from_quat(motion.quat)[2], degradation, key)
        est = nav_estimate(sim.payload.uav.nav)
        nav = jnp.concatenate([est.pos, est.vel, est.quat, est.rate]).astype(jnp.float32)
        obs = {"rgb": frame.rgb, "thermal": frame.thermal, "lidar": frame.lidar, "mask": frame.mask, "nav": nav}
        return obs, pad_rays

    def _info(self, sim: SimState, degradation: Degradation, pad_rays: jax.Array, rng: jax.Array, nonfinite: jax.Array) -> dict:
        monitor = sim.payload.monitor
        truth = self._truth(sim)
        return {
            "rng": rng, "truth": truth, "teacher": scripted_lander(truth, TEACHER_FAST_BEYOND), "degradation": degradation,
            "pad_rays": pad_rays,
            "outcome": monitor.outcome, "center_distance": monitor.center_distance, "mission_time": monitor.mission_time,
            "touchdown_speed": monitor.touchdown_speed, "settle": monitor.settle, "time": sim.payload.time,
            "task_version": jnp.asarray(self.task.version, jnp.int32), "nonfinite": nonfinite,
        }

    # --- Brax API ------------------------------------------------------------------------------
    def reset(self, rng: jax.Array) -> State:
        """A fresh sea, the hull settled and the stabiliser warmed up, the UAV started near the pad (module docstring)."""
        k_sea, k_sim, k_launch = jax.random.split(rng, 3)
        sea = sample_sea_states(k_sea, 1, BANDS[self.sea], DIRECTIONS_DEG)
        spectrum, sea = jax.tree.map(lambda x: x[0], (make_spectrum(self.sim.config.grid, sea), sea))
        sim = self.sim.settle_on_surface(self.sim.reset_one(k_sim, spectrum, sea))
        sim = sim._replace(data=self.layout.place(sim.data, jnp.asarray(PARKED), jnp.zeros(())))
        sim, memory, bad = self._control(sim, self.stabiliser[2], self.warmup_steps)
        return self.launch(sim, memory, bad, k_launch)

    def relaunch(self, state: State, rng: jax.Array) -> State:
        """A new landing from a fresh start on the same running sea: the vessel, the Nest and the stabiliser carry on.

        A training restart that costs no warm-up (`LandingAutoReset`): the start, the UAV's
        power-on, the degradation draw and the judge are new, the sea state is the one that
        has been running. A non-finite state stays blanked and done (a fresh one needs `reset`).
        """
        landing: LandingState = state.pipeline_state
        return self.launch(landing.sim, landing.memory, state.info["nonfinite"], rng)

    def launch(self, sim: SimState, memory: Any, bad: jax.Array, rng: jax.Array) -> State:
        """The episode's first state on a running simulator state and stabiliser memory: the start drawn relative to
        the pad's pose now, the UAV placed and powered on, the degradation drawn, the judge started, the first render.

        `bad`: the simulator went non-finite before (the observation is then blanked and the episode done).
        """
        k_start, k_uav, k_draw, k_render, k_next = jax.random.split(rng, 5)
        start = sample_start(k_start, self.task, self.layout.pad_pose(sim.data)[0])
        data = self.layout.place(sim.data, start.pos, start.yaw)
        dt = self.sim.config.vessel.timestep
        data, uav = uav_start(k_uav, self.sim.mjx_model, data, self.layout, sim.sea.wind_speed, sim.sea.wind_direction,
                              dt, self.uav)
        sim = sim._replace(data=data, payload=start_state(uav))
        degradation = draw_degradation(self.render.suite, k_draw)
        obs, pad_rays = self._sense(sim, degradation, k_render)
        sim = sim._replace(payload=sim.payload._replace(marker_seen=jnp.any(pad_rays > 0)))
        zero = jnp.zeros((), jnp.float32)
        info = self._info(sim, degradation, pad_rays, k_next, bad)
        obs = _blank_if(bad, obs)
        return State(
            pipeline_state=LandingState(sim, memory, degradation), obs=obs, reward=zero, done=bad.astype(jnp.float32),
            metrics={"distance": info["truth"]["distance"]}, info=info,
        )

    def step(self, state: State, action: jax.Array) -> State:
        """One 10 Hz decision: the action's twist, 5 control steps with the stabiliser, one render."""
        landing: LandingState = state.pipeline_state
        payload = landing.sim.payload
        yaw = rpy_from_quat(nav_estimate(payload.uav.nav).quat)[2]
        sim = landing.sim._replace(payload=payload._replace(command=twist_command(action, yaw)))
        sim, memory, bad = self._control(sim, landing.memory, self.control_steps)
        k_render, k_next = jax.random.split(state.info["rng"])
        obs, pad_rays = self._sense(sim, landing.degradation, k_render)
        sim = sim._replace(payload=sim.payload._replace(marker_seen=jnp.any(pad_rays > 0)))
        info = self._info(sim, landing.degradation, pad_rays, k_next, state.info["nonfinite"] | bad)
        obs = _blank_if(bad, obs)
        reward = jnp.where(bad, 0.0, landing_reward(state.info, info, self.task))
        done = (info["outcome"] != LandingOutcome.FLYING) | info["nonfinite"]
        return state.replace(
            pipeline_state=LandingState(sim, memory, landing.degradation), obs=obs, reward=reward.astype(jnp.float32),
            done=done.astype(jnp.float32), metrics={"distance": info["truth"]["distance"]}, info=info,
        )


def landing_reward(before: dict, after: dict, task: LandingTask) -> jax.Array:
    """One decision's reward from the env's info before and after it: progress toward the standing point, the
    touchdown's speed and offset at first contact and the ending's bonus or penalty (module docstring)."""
    ended = (before["outcome"] == LandingOutcome.FLYING) & (after["outcome"] != LandingOutcome.FLYING)
    outcome = after["outcome"]
    crashed = jnp.isin(outcome, jnp.asarray([int(c) for c in _CRASHED]))
    ending = jnp.where(outcome == LandingOutcome.LANDED, LANDED_BONUS, jnp.where(crashed, CRASH_PENALTY, LOST_PENALTY))
    progress = approach_potential(before["truth"]) - approach_potential(after["truth"])
    touched = jnp.isnan(before["touchdown_speed"][0]) & ~jnp.isnan(after["touchdown_speed"][0])
    limits = jnp.asarray([task.touchdown_vertical, task.touchdown_horizontal])
    speed_cost = TOUCHDOWN_WEIGHT * jnp.sum((jnp.nan_to_num(after["touchdown_speed"]) / limits) ** 2)
    offset_cost = OFFSET_WEIGHT * jnp.sum(after["truth"]["pad_offset"][:2] ** 2) / task.pad_radius**2
    touchdown = -(speed_cost + offset_cost)
    return progress + jnp.where(ended, ending, 0.0) + jnp.where(touched, touchdown, 0.0)


def approach_potential(truth: dict[str, jax.Array]) -> jax.Array:
    """`HORIZONTAL_WEIGHT` x the horizontal offset to the pad plus the height above the standing point, m."""
    offset = truth["pad_offset"]
    return HORIZONTAL_WEIGHT * jnp.linalg.norm(offset[:2]) + jnp.abs(-offset[2] - STAND_HEIGHT)


register_environment("nest_landing", NestLandingEnv)

__all__ = ["HORIZONTAL_WEIGHT", "OFFSET_WEIGHT", "TEACHER_FAST_BEYOND", "TOUCHDOWN_WEIGHT", "LandingState", "NestLandingEnv",
           "approach_potential", "landing_reward"]
