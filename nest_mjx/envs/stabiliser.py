"""The deck stabiliser as a Brax environment (`nest_stabiliser`), and its fresh-sea auto-reset.

`NestStabiliserEnv` is a single-env `brax.envs.base.Env` (not a `PipelineEnv`: one
control step is a whole simulator step with its own substeps, waves and low-level
layers), so Brax's `VmapWrapper` and `EpisodeWrapper` apply as usual. Every reset draws
its own sea state (wind speed from the preset's band, direction uniform over the full
circle, `DIRECTIONS_DEG`, random phases) and puts the hull on the local wave surface.

Why the full circle: the hull and the Nest (legs at 0/120/240 deg) are mirror symmetric
port/starboard, but not fore/aft, so following and head seas differ; and the mirror
symmetry would let a smaller band (0..180 deg) suffice only for a policy that is itself
mirror-equivariant (roll and roll-rate observations and command flipped together), which
an MLP trained on one side's seas is not. A sea costs the same to simulate from any
direction, so the full circle costs nothing over the half.

Observation (10): the paper's, from the simulated IMUs and leg encoders (see
`stabilisers.StabiliserObs`). Action (2): roll- and pitch-rate commands in [-1, 1],
times `LowLevelParams.max_rate` (0.6 rad/s). Reward, per 20 ms control step, from
ground truth (the policy never sees it):

    r = -(Nest tilt / 1 deg) - 0.5 [Nest tilt > 1 deg] - 0.02 |a_t - a_{t-1}|^2

so it pays for a low mean tilt (the paper's efficacy), for time below 1 deg, and a
little for smooth commands (a_t: the command sent to the platform).

`base="pid_ff"` (or "pid") makes the action a residual: the command is the tuned baseline's,
computed from the same sensor readings (its integral kept in `info["base_memory"]`), plus
`residual_scale` (default `RESIDUAL_SCALE`) x the action, so a zero action is the baseline and learning starts from it
instead of from an untrained network's commands. The exported file holds the base in linear
form (`stabilisers.linear_form`), so eval.py and numpy inference run the same composition.
The logged metrics (`State.metrics`) count only the steps the evaluation scores, from `WARMUP_S` after power-on (`scored` is 1 there, else 0, and the tilts are zeroed outside
it), so the training efficacy is the evaluation's measure and not diluted by the cold start every
episode begins with. The trainer learns from the same steps by default: until `learn_after_s`
(`WARMUP_S` unless given) the state's `info["cold_start"]` is set and `agents.sac.train` keeps its
transitions out of the buffer. In the filters' first seconds the readings are degrees and degrees
per second off, and their gains settle over tens of seconds; a memoryless policy fed that mixture
of filter ages learned badly (a 2-minute H200 run at 0.69 deg, where the policy trained on settled
filters holds 0.26 deg; the CPU experiments in BENCHMARKS.md, "Stabiliser II"). A non-finite
physics state sets `info["nonfinite"]` and ends the episode; `FreshSeaAutoReset` then restarts it
on a fresh sea.

Training wraps it in `FreshSeaAutoReset` (`nest_mjx.envs.autoreset`): a finished env
restarts on a fresh sea, not on its first one as Brax's `AutoResetWrapper` would.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs import register_environment
from brax.envs.base import Env, State
from brax.envs.wrappers.training import EpisodeWrapper, VmapWrapper

from nest_mjx.sim.simulator import Command, SimConfig, Simulator
from nest_mjx.control.stabilisers import LINEAR_FORMS, StabiliserObs, baseline, observe_one
from nest_mjx.envs.autoreset import FreshSeaAutoReset, StaggeredEpisodes
from nest_mjx.sensors.settling import WARMUP_S
from waves import make_spectrum, sample_sea_states
from waves.sea_state import BANDS

ONE_DEG = float(jnp.deg2rad(1.0))
#: A residual policy's default reach: its action in [-1, 1] times this is added to the base's command (a share of
#: the full rate; chosen, not tuned: room to undo the base's largest errors while a zero action is the base itself;
#: `train.py --residual-scale` picks another, `bench/residual_scale.py` compares them).
RESIDUAL_SCALE = 0.25
DIRECTIONS_DEG: tuple[float, float] = (0.0, 360.0)  # training seas' direction band, deg (waves.sea_state convention)


class NestStabiliserEnv(Env):
    """One Nest USV in one sea state of the chosen band; the agent commands platform rates."""

    def __init__(self, sea: str = "rough", config: SimConfig = SimConfig(), simulator: Simulator | None = None,
                 learn_after_s: float = WARMUP_S, base: str | None = None, residual_scale: float = RESIDUAL_SCALE) -> None:
        if sea not in BANDS:
            raise ValueError(f"unknown sea {sea!r}; choose one of {sorted(BANDS)}")
        if not learn_after_s >= 0.0:
            raise ValueError(f"learn_after_s must be >= 0 s, got {learn_after_s!r}")
        if base is not None and base not in LINEAR_FORMS:
            raise ValueError(f"unknown base {base!r}; choose one of {list(LINEAR_FORMS)} or None")
        if not 0.0 < residual_scale <= 1.0:
            raise ValueError(f"residual_scale must be in (0, 1], got {residual_scale!r}")
        self.sea = sea
        self.residual_scale = float(residual_scale)
        self.learn_after_s = float(learn_after_s)
        self.sim = simulator if simulator is not None else Simulator(config)
        self.base = base
        self._base = baseline(base, self.sim) if base is not None else None

    @property
    def observation_size(self) -> int:
        return 10

    @property
    def action_size(self) -> int:
        return 2

    @property
    def backend(self) -> str:
        return "mjx"

    def reset(self, rng: jax.Array) -> State:
        """A fresh sea state from the band, the hull settled on its surface."""
        k_sea, k_sim, k_next = jax.random.split(rng, 3)
        sea = sample_sea_states(k_sea, 1, BANDS[self.sea], DIRECTIONS_DEG)
        spectrum = make_spectrum(self.sim.config.grid, sea)
        one = jax.tree.map(lambda x: x[0], (spectrum, sea))
        sim_state = self.sim.settle_on_surface(self.sim.reset_one(k_sim, *one))
        obs = observe_one(self.sim, sim_state).vector()
        zero = jnp.zeros((), jnp.float32)
        info = {"rng": k_next, "last_action": jnp.zeros(2, jnp.float32), "nonfinite": jnp.zeros((), bool),
                "power_on_s": zero, "cold_start": jnp.ones((), bool)}
        if self._base is not None:
            info["base_memory"] = self._base[2]
        metrics = {"nest_tilt_deg": zero, "deck_tilt_deg": zero, "below_1deg": zero, "scored": zero}
        return State(pipeline_state=sim_state, obs=obs, reward=zero, done=zero, metrics=metrics, info=info)

    def step(self, state: State, action: jax.Array) -> State:
        """One 20 ms control step with the platform-rate action (on a base: the base's command plus
        `residual_scale` x the action)."""
        action, base_memory = self._command(state, jnp.clip(action, -1.0, 1.0))
        sim_state = self.sim.step_one(state.pipeline_state, Command(action, jnp.ones((), jnp.float32)))
        deck, nest = self.sim.tilts(sim_state)
        smooth = jnp.sum((action - state.info["last_action"]) ** 2)
        reward = -nest / ONE_DEG - 0.5 * (nest > ONE_DEG) - 0.02 * smooth
        bad = sim_state.nonfinite
        obs = jnp.where(bad, 0.0, observe_one(self.sim, sim_state).vector())
        power_on_s = state.info["power_on_s"] + self.sim.config.control_dt
        scored = (power_on_s > WARMUP_S).astype(jnp.float32)
        metrics = {
            "nest_tilt_deg": scored * jnp.rad2deg(nest),
            "deck_tilt_deg": scored * jnp.rad2deg(deck),
            "below_1deg": scored * (nest < ONE_DEG),
            "scored": scored,
        }
        info = {**state.info, "last_action": action, "nonfinite": bad, "power_on_s": power_on_s,
                "cold_start": power_on_s <= self.learn_after_s}
        if base_memory is not None:
            info["base_memory"] = base_memory
        return state.replace(
            pipeline_state=sim_state,
            obs=obs,
            reward=jnp.where(bad, 0.0, reward),
            done=bad.astype(jnp.float32),
            metrics=metrics,
            info=info,
        )

    def _command(self, state: State, action: jax.Array) -> tuple[jax.Array, jax.Array | None]:
        """(the platform-rate command in [-1, 1], the base's next memory or None): the action itself, or on a base
        its command from the observation the policy read plus the scaled action."""
        if self._base is None:
            return action, None
        fn, gains, _ = self._base
        setpoint = state.pipeline_state.setpoint
        obs = StabiliserObs.from_vector(state.obs, jnp.stack([setpoint.roll, setpoint.pitch]))
        command, memory = fn(gains, obs, state.info["base_memory"])
        return jnp.clip(command.platform_rate + self.residual_scale * action, -1.0, 1.0), memory


def make_training_env(sea: str, episode_steps: int, config: SimConfig = SimConfig(), stagger: bool = True,
                      learn_after_s: float = WARMUP_S, base: str | None = None,
                      residual_scale: float = RESIDUAL_SCALE) -> Env:
    """Batched env for training: time limit (truncation), vmap, fresh-sea auto-reset, staggered first episodes."""
    single = NestStabiliserEnv(sea, config, learn_after_s=learn_after_s, base=base, residual_scale=residual_scale)
    env = FreshSeaAutoReset(VmapWrapper(EpisodeWrapper(single, episode_steps, 1)))
    return StaggeredEpisodes(env, episode_steps) if stagger else env


register_environment("nest_stabiliser", NestStabiliserEnv)

__all__ = ["NestStabiliserEnv", "RESIDUAL_SCALE", "make_training_env"]
