"""The stabilisers against the tuned baselines, not only against `locked`: in rough seas the shipped SAC policy and
pid_ff (feedforward of the measured vessel rate) both leave the Nest far steadier than the tuned pid.

Measured (BENCHMARKS.md): rough Nest tilt pid 0.68, pid_ff 0.36, SAC 0.36 deg on the paper's trials (CPU,
power-on sensors, 40 s warm-up), SAC 0.38 against pid 0.67 over 1000 trials (H100). The test asks for less than
0.8 x pid on a short run (3 rough seas, 20 s from power-on unscored, 10 s scored), where it measured (CPU,
mean Nest tilt) pid 0.63, pid_ff 0.39, SAC 0.37 deg, ratios 0.62 and 0.58: a margin that noise does not cross, and that a broken feedforward sign, a policy that ignores its
input or a pid_ff reduced to pid would. One compiled rollout runs all three controllers (a per-env switch), so
the test costs one compile.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.inference import Policy
from agents.jax_policy import apply_policy, policy_params
from nest_mjx.control.stabilisers import PidFfGains, PidGains, make_pid, make_pid_ff, make_policy_stabiliser
from nest_mjx.evaluation.trials import default_simulator, rollout_metrics_jit, sea_states

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = ("pid", "pid_ff", "sac")
DIRECTIONS = np.array([30.0, 120.0, 250.0])  # following-ish, beam from starboard, beam from port
WARMUP_S, SCORED_S = 20.0, 10.0


def _switch(sim):
    """One stabiliser that is pid, pid_ff or the shipped SAC policy by its per-env parameter (0, 1, 2)."""
    max_rate, dt = sim.config.low_level.max_rate, sim.config.control_dt
    pid, pid_ff = make_pid(max_rate, dt), make_pid_ff(max_rate, dt)
    params, activation = policy_params(Policy.load(str(ROOT / "weights" / "stabiliser.npz")))
    sac = make_policy_stabiliser(lambda p, obs: apply_policy(p, obs, activation))

    def switch(which, obs, memory):
        c_pid, m_pid = pid(PidGains(), obs, memory[0])
        c_ff, m_ff = pid_ff(PidFfGains(), obs, memory[1])
        c_sac, _ = sac(params, obs, ())
        pick = lambda a, b, c: jnp.where(which == 0, a, jnp.where(which == 1, b, c))  # noqa: E731
        return jax.tree.map(pick, c_pid, c_ff, c_sac), (m_pid, m_ff)

    return switch


@pytest.fixture(scope="module")
def rough_nest_tilt() -> dict[str, np.ndarray]:
    sim = default_simulator()
    n = len(DIRECTIONS)
    which = jnp.repeat(jnp.arange(len(CONTROLLERS)), n)
    seeds = np.tile(300 + np.arange(n), len(CONTROLLERS))  # the same three seas for every controller
    sea = sea_states(np.full(which.size, 6.0), np.tile(DIRECTIONS, len(CONTROLLERS)), seeds)
    memory = (jnp.zeros(2, jnp.float32), jnp.zeros(2, jnp.float32))
    dt = sim.config.control_dt
    out = rollout_metrics_jit(sim, _switch(sim), which, memory, sea, round(WARMUP_S / dt), round(SCORED_S / dt),
                              per_env_params=True)
    assert not np.any(np.asarray(out["nonfinite"]))
    deck = np.degrees(np.asarray(out["mean_deck_tilt"])).reshape(len(CONTROLLERS), n)
    np.testing.assert_allclose(deck, np.broadcast_to(deck[0], deck.shape), rtol=0.05)  # the same seas for all
    nest = np.degrees(np.asarray(out["mean_nest_tilt"])).reshape(len(CONTROLLERS), n)
    return dict(zip(CONTROLLERS, nest))


@pytest.mark.parametrize("controller", ["sac", "pid_ff"])
def test_beats_the_tuned_pid_in_rough_seas(rough_nest_tilt, controller: str) -> None:
    pid = rough_nest_tilt["pid"]
    assert rough_nest_tilt[controller].mean() < 0.8 * pid.mean(), rough_nest_tilt
