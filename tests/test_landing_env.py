"""`nest_landing`: reset and step under jit, an observation without truth, the scripted lander landing in a calm
sea, and a UAV dropped into the water.

One module-scoped env and two compiles (the batched reset and the batched step with the lander inside), shared by
every test; the episodes run as a Python loop over the compiled step. CPU-sized and short, and honest about it:
- the stabiliser is `locked` (the cheapest to compile; the stabilisers have their own tests), the warm-up is off;
- the task is v1 with a test-only start box (`SHORT`: 1-1.5 m from the pad, 4.5-5 m above the sea, instead of 2-8 m
  and 6-12 m), so an episode is decided within ~15 s instead of ~30 s; every other number (rates, sensors, touchdown
  limits, the settle check) is the task's;
- the thermal camera is dropped in every episode (a test-only render suite), which the no-truth test checks.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import CHEAP_COMPILE

from nest_mjx.control.landers import (
    ACTION_IDS, DEAD_RECKON_S, FAST_BEYOND, full_view_height, guidance, marker_offset, scripted_lander, sensor_lander,
    sensor_lander_init, vessel_offset,
)
from nest_mjx.envs.autoreset import LandingAutoReset
from nest_mjx.envs.landing import LANDED_BONUS, OFFSET_WEIGHT, TOUCHDOWN_WEIGHT, NestLandingEnv, approach_potential, landing_reward
from nest_mjx.rendering import RENDER_SUITES, RenderConfig, RenderSuite
from nest_mjx.rotations import rpy_from_quat
from nest_mjx.uav.outcome import LandingOutcome
from nest_mjx.uav.task import LandingTask

LANDERS = 4  # envs flown by the scripted lander; one more is dropped into the water
DECISIONS = 220  # at most 22 s of flight: the loop stops once every env is done
SHORT = dataclasses.replace(LandingTask(), start_distance=(1.0, 1.5), start_height=(4.5, 5.0))
THERMAL_DROPPED = RenderSuite(
    RENDER_SUITES["as-built"].rgb, dataclasses.replace(RENDER_SUITES["as-built"].thermal, p_dropped=1.0),
    RENDER_SUITES["as-built"].lidar,
)


@pytest.fixture(scope="module")
def env() -> NestLandingEnv:
    return NestLandingEnv(sea="calm", stabiliser="locked", task=SHORT, suite=THERMAL_DROPPED, warmup_s=0.0)


def _drop_over_water(env: NestLandingEnv, state, index: int):
    """Env `index` with the UAV moved 1 m above the sea, 12 m abeam of the hull (clear of it, within 20 m of the pad),
    at rest; its estimator moved with it (a teleport would otherwise look like a 12 m GNSS jump)."""
    sim = state.pipeline_state.sim
    data, nav = jax.tree.map(lambda x: x[index], (sim.data, sim.payload.uav.nav))
    motion = env.layout.motion(data)
    pos = env.sim.layout.hull_motion(data).pos * jnp.array([1.0, 1.0, 0.0]) + jnp.array([0.0, 12.0, 1.0])
    delta = pos - motion.pos
    data = env.layout.place(data, pos, rpy_from_quat(motion.quat)[2])
    gps = nav.sensors.gps._replace(pos=nav.sensors.gps.pos + delta)
    nav = nav._replace(
        pos=nav.pos + delta, sample=nav.sample._replace(gps_pos=nav.sample.gps_pos + delta),
        sensors=nav.sensors._replace(gps=gps),
    )
    uav = sim.payload.uav._replace(nav=jax.tree.map(lambda all_, one: all_.at[index].set(one), sim.payload.uav.nav, nav))
    sim = sim._replace(
        data=jax.tree.map(lambda all_, one: all_.at[index].set(one), sim.data, data),
        payload=sim.payload._replace(uav=uav),
    )
    return state.replace(pipeline_state=state.pipeline_state._replace(sim=sim))


@pytest.fixture(scope="module")
def episode(env):
    """Reset LANDERS + 1 envs, drop the last into the water, fly until every env is done (at most DECISIONS)."""
    n = LANDERS + 1
    reset = jax.jit(jax.vmap(env.reset), compiler_options=CHEAP_COMPILE)  # compiled once, run once
    water = jnp.arange(n) == LANDERS

    @jax.jit
    def step(state):
        action = jnp.where(water, ACTION_IDS["descend"], jax.vmap(scripted_lander)(state.info["truth"]))
        state = jax.vmap(env.step)(state, action)
        contact = state.pipeline_state.sim.data.qfrc_constraint[:, env.layout.qvel + 2]
        return state, contact

    first = reset(jax.random.split(jax.random.PRNGKey(3), n))
    state = _drop_over_water(env, first, LANDERS)
    logs, after_one = [], None
    for i in range(DECISIONS):
        state, contact = step(state)
        after_one = state if i == 0 else after_one
        logs.append({"outcome": state.info["outcome"], "contact": contact, "done": state.done})
        if bool(np.all(np.asarray(state.done))):
            break
    logs = {k: np.stack([np.asarray(log[k]) for log in logs]) for k in logs[0]}
    return first, after_one, state, logs


def test_reset_and_step_shapes_and_dtypes_under_jit(env, episode):
    first, after_one, _, _ = episode
    n = LANDERS + 1
    for state in (first, after_one):
        assert set(state.obs) == set(env.observation_size)
        for key, shape in env.observation_size.items():
            assert state.obs[key].shape == (n, *shape) and state.obs[key].dtype == jnp.float32, key
        assert state.reward.shape == (n,) and state.reward.dtype == jnp.float32
        assert state.done.shape == (n,) and state.done.dtype == jnp.float32
        assert state.info["outcome"].dtype == jnp.int32 and state.info["truth"]["pad_offset"].shape == (n, 3)
        assert np.all(np.asarray(state.info["task_version"]) == SHORT.version)
    assert env.action_size == 14
    assert not np.any(np.asarray(after_one.info["nonfinite"]))


def test_a_non_finite_env_waits_blanked_for_a_fresh_sea_and_the_others_carry_on(env, episode):
    """LandingAutoReset's step holds no reset: a non-finite env stays done and blanked, every step of it flagged (the
    trainer leaves those out and counts them); `reset_broken` (between epochs) puts it on a fresh sea and leaves the
    healthy envs bit for bit as they were. (On the episode's first states: no reset of its own to compile.)"""
    batched = LandingAutoReset(env)
    step, repair = (jax.jit(f, compiler_options=CHEAP_COMPILE) for f in (batched.step, batched.reset_broken))
    state, n = episode[0], LANDERS + 1
    sim = state.pipeline_state.sim
    poisoned = sim._replace(data=sim.data.replace(qvel=sim.data.qvel.at[1].set(jnp.nan)))
    state = state.replace(pipeline_state=state.pipeline_state._replace(sim=poisoned))
    broken = np.arange(n) == 1
    for _ in range(2):
        state = step(state, jnp.full(n, ACTION_IDS["hold"], jnp.int32))
        assert np.array_equal(np.asarray(state.info["ended"]["nonfinite"]), broken)
        assert np.array_equal(np.asarray(state.done), broken.astype(np.float32))
        assert not np.any(np.asarray(state.obs["rgb"][1]))  # blanked
    repaired = repair(state)
    assert not np.any(np.asarray(repaired.info["nonfinite"])) and not np.any(np.asarray(repaired.done))
    assert np.all(np.isfinite(np.asarray(repaired.pipeline_state.sim.data.qvel)))
    directions = [np.asarray(s.pipeline_state.sim.sea.wind_direction) for s in (state, repaired)]
    assert np.array_equal(directions[0] != directions[1], broken)  # env 1 on a fresh sea, the others on theirs
    for before, after in zip(jax.tree.leaves(state), jax.tree.leaves(repaired)):
        if np.ndim(before) and np.shape(before)[0] == n:
            np.testing.assert_array_equal(np.asarray(after)[~broken], np.asarray(before)[~broken])


def test_the_observation_carries_no_truth(env, episode):
    """The nav vector is the UAV's estimate: at power-on it differs from the true position by the sensors' errors
    (GNSS ~1 m); the dropped thermal camera is blank with mask 0, the others are delivered."""
    first = episode[0]
    true_pos = jax.vmap(env.layout.motion)(first.pipeline_state.sim.data).pos
    error = np.linalg.norm(np.asarray(first.obs["nav"][:, :3] - true_pos), axis=1)
    assert np.all(error > 0.01), error
    assert np.all(np.asarray(first.obs["thermal"]) == 0.0)
    np.testing.assert_array_equal(first.obs["mask"], np.tile([1.0, 0.0, 1.0], (LANDERS + 1, 1)))
    assert np.all(np.asarray(first.obs["rgb"]).reshape(LANDERS + 1, -1).max(axis=1) > 0.1)


def test_the_scripted_lander_lands_in_a_calm_sea(episode):
    """Most of the envs land (outcome LANDED: touchdown within the limits, on the pad and upright 2 s later), with
    the UAV's centre < 0.5 m from the pad's, and touchdown makes contact: the pad holds the UAV up at the end."""
    _, _, last, logs = episode
    outcome = np.asarray(last.info["outcome"][:LANDERS])
    landed = outcome == LandingOutcome.LANDED
    assert landed.sum() >= LANDERS - 1, (outcome, np.asarray(last.info["center_distance"]), logs["outcome"][::10].T)
    assert np.all(np.asarray(last.info["center_distance"])[:LANDERS][landed] < 0.5)
    assert np.all(np.asarray(last.info["mission_time"])[:LANDERS][landed] < SHORT.timeout_s)
    assert np.all(logs["contact"][-1, :LANDERS][landed] > 0.25 * 1.5 * 9.81)  # at least a quarter of its weight
    assert np.all(logs["done"][-1, :LANDERS][landed] == 1.0)


def test_a_uav_dropped_into_the_water_crashes_there(episode):
    logs = episode[3]
    assert logs["outcome"][-1, LANDERS] == LandingOutcome.CRASHED_WATER
    decided = np.argmax(logs["outcome"][:, LANDERS] != LandingOutcome.FLYING)
    assert decided < 30  # within 3 s of the drop


def _info(outcome: LandingOutcome, offset: tuple[float, float, float], touchdown: tuple[float, float] | None) -> dict:
    """The parts of the env's info the reward reads."""
    speed = jnp.full(2, jnp.nan) if touchdown is None else jnp.asarray(touchdown)
    return {"outcome": jnp.asarray(int(outcome)), "truth": {"pad_offset": jnp.asarray(offset)}, "touchdown_speed": speed}


def test_the_reward_charges_the_touchdown_speed_once_at_first_contact():
    """Progress alone in flight; at first contact the squared speeds over the task's limits cost TOUCHDOWN_WEIGHT
    each (a softer touchdown pays more) and the squared offset over the pad's radius OFFSET_WEIGHT, never again
    after it; the landing's bonus when it is decided."""
    task = LandingTask()
    high, low = _info(LandingOutcome.FLYING, (0.3, 0.0, -2.0), None), _info(LandingOutcome.FLYING, (0.1, 0.0, -1.0), None)
    progress = float(approach_potential(high["truth"]) - approach_potential(low["truth"]))
    assert float(landing_reward(high, low, task)) == pytest.approx(progress) and progress > 0
    at_limits = (task.touchdown_vertical, task.touchdown_horizontal)
    for speed, cost in ((at_limits, 2 * TOUCHDOWN_WEIGHT), ((0.4, 0.0), TOUCHDOWN_WEIGHT * (0.4 / at_limits[0]) ** 2)):
        contact = _info(LandingOutcome.FLYING, (0.0, 0.0, -0.1), speed)
        step = float(landing_reward(low, contact, task)) - float(approach_potential(low["truth"]) - approach_potential(contact["truth"]))
        assert step == pytest.approx(-cost, rel=1e-6)
        settled = _info(LandingOutcome.LANDED, (0.0, 0.0, -0.1), speed)
        assert float(landing_reward(contact, settled, task)) == pytest.approx(LANDED_BONUS)
    rim = _info(LandingOutcome.FLYING, (0.3, 0.4, -0.1), (0.0, 0.0))  # 0.5 m out: on the pad's rim, no speed
    step = float(landing_reward(low, rim, task)) - float(approach_potential(low["truth"]) - approach_potential(rim["truth"]))
    assert step == pytest.approx(-OFFSET_WEIGHT * (0.5 / task.pad_radius) ** 2, rel=1e-6)
    assert 2 * TOUCHDOWN_WEIGHT < LANDED_BONUS  # a landing at the limits still pays


# --- the landers' parts, without the env ----------------------------------------------------------
def test_guidance_aligns_then_descends_and_waits_for_a_climbing_pad():
    zero2, high, low = jnp.zeros(2), jnp.asarray(4.0), jnp.asarray(0.5)
    assert int(guidance(jnp.array([2.0, 0.3]), zero2, high, 0.0)) == ACTION_IDS["forward"]
    assert int(guidance(jnp.array([0.1, -0.3]), zero2, low, 0.0)) == ACTION_IDS["right"]  # beyond FAST_BEYOND
    assert int(guidance(jnp.array([0.1, -0.3]), zero2, low, 0.0, fast_beyond=0.5)) == ACTION_IDS["right_slow"]  # a later switch
    overshoot = guidance(jnp.array([0.3, 0.0]), jnp.array([1.0, 0.0]), low, 0.0, fast_beyond=0.5)  # 0.3 m ahead, closing
    assert int(overshoot) == ACTION_IDS["back_slow"]  # 0.3 m behind in the 0.6 s lead
    assert int(guidance(zero2, zero2, high, 0.0)) == ACTION_IDS["descend"]
    assert int(guidance(zero2, zero2, low, 0.0)) == ACTION_IDS["descend_slow"]
    assert int(guidance(zero2, zero2, low, 0.6)) == ACTION_IDS["hold"]  # 0.4 + 0.6 m/s would touch down too hard


def test_a_switch_inside_the_alignment_cone_leaves_only_coarse_moves():
    """A move comes only outside the cone (0.15 m + 10 % of the height), along its larger axis, so any switch up to
    0.15 m makes every move coarse: the grid's 0.05, 0.1 (FAST_BEYOND) and 0.15 are one lander; 0.5 is not."""
    rng = np.random.default_rng(0)
    n = 4096
    cases = [jnp.asarray(a, jnp.float32) for a in (rng.uniform(-3, 3, (n, 2)), rng.uniform(-1, 1, (n, 2)),
                                                  rng.uniform(0, 5, n), rng.uniform(-0.5, 0.5, n))]
    act = {b: np.asarray(jax.vmap(lambda o, v, h, c: guidance(o, v, h, c, b))(*cases))
           for b in (0.05, FAST_BEYOND, 0.15, 0.5)}
    fine = [ACTION_IDS[f"{axis}_slow"] for axis in ("forward", "back", "left", "right")]
    assert FAST_BEYOND <= 0.15 and not np.isin(act[FAST_BEYOND], fine).any()
    np.testing.assert_array_equal(act[0.05], act[FAST_BEYOND])
    np.testing.assert_array_equal(act[0.15], act[FAST_BEYOND])
    assert np.isin(act[0.5], fine).sum() > 10  # the later switch does take fine moves (38 of these 4096)


def test_a_border_running_off_the_image_is_centred_on_its_edge_in_view():
    """0.5 m above the pad, 0.10 m behind and 0.08 m to port of its middle: the 0.51 m heated border runs off the
    thermal image's top and right. Its centre comes back within a pixel (0.018 m), where the plain centroid of what is
    left is 0.05 m off (pulled toward the image centre)."""
    height, half_side, truth = 0.5, 0.255, np.array([0.10, -0.08])
    focal = 16.0 / np.tan(np.radians(30.0))
    centre = 16.0 - truth / height * focal  # (row, column) of the border's centre, continuous pixels
    v, u = np.mgrid[0:32, 0:32] + 0.5
    ring = np.maximum(np.abs(v - centre[0]), np.abs(u - centre[1])) / (half_side / height * focal)
    thermal = np.where((ring <= 1.0) & (ring > 2.0 / 3.0), 0.9, 0.1).astype(np.float32)  # one cell of three wide
    assert thermal[0].max() > 0.7 and thermal[:, -1].max() > 0.7 and thermal[-1].max() < 0.7 and thermal[:, 0].max() < 0.7
    found, offset = marker_offset(jnp.asarray(thermal), jnp.asarray(height), 60.0, half_side)
    assert bool(found) and np.abs(np.asarray(offset) - truth).max() < 0.018, offset
    weight = np.maximum(thermal - 0.7, 0.0)
    centroid = (16.0 - np.array([(weight.sum(1) * v[:, 0]).sum(), (weight.sum(0) * u[0]).sum()]) / weight.sum()) / focal * height
    assert np.abs(centroid - truth).max() > 0.04, centroid


def test_the_sensor_lander_finds_the_hot_marker_or_else_the_vessel():
    """Hot pixels ahead and to starboard of the image centre are a pad ahead and to the right (heading frame)."""
    thermal = jnp.zeros((32, 32)).at[5:8, 20:23].set(0.9)
    found, offset = marker_offset(thermal, jnp.asarray(5.0), 60.0, 0.255)
    focal = 16.0 / np.tan(np.radians(30.0))
    np.testing.assert_allclose(offset, [(16.0 - 6.5) / focal * 5.0, (16.0 - 21.5) / focal * 5.0], rtol=1e-5)
    assert bool(found)
    render = RenderConfig()
    flat = np.repeat(5.1 / np.cos(render.lidar.off_nadir())[:, None], 64, axis=1).astype(np.float32)  # a level sea
    nav = jnp.zeros(13).at[6].set(1.0)  # at rest, level, yaw 0: the heading frame is the world's
    obs = {"thermal": thermal, "lidar": jnp.asarray(flat), "mask": jnp.ones(3), "nav": nav}
    action, memory = sensor_lander(obs, sensor_lander_init(), 0.1, render)
    assert int(action) == ACTION_IDS["forward"] and float(memory.unseen_s) == 0.0  # measured
    # 1.7 m ahead: coarse beyond the shipped switch (FAST_BEYOND), fine within a 2 m one (bench/guidance_grid.py)
    assert int(sensor_lander(obs, sensor_lander_init(), 0.1, render, fast_beyond=2.0)[0]) == ACTION_IDS["forward_slow"]
    no_thermal = {**obs, "mask": jnp.array([1.0, 0.0, 1.0])}
    action, _ = sensor_lander(no_thermal, memory, 0.1, render)
    assert int(action) == ACTION_IDS["forward"]  # on the dead-reckoned offset for DEAD_RECKON_S
    memory = memory._replace(unseen_s=jnp.asarray(DEAD_RECKON_S))  # then stale
    action, _ = sensor_lander(no_thermal, memory, 0.1, render)
    assert int(action) == ACTION_IDS["hold"]  # no marker, and the LiDAR sees nothing standing out of the sea
    # the vessel to port in the LiDAR: returns 3 m shorter than the sea's at the azimuths around 90 deg
    ranges = flat.copy()
    ranges[8:12, 14:19] -= 3.0
    found, toward = vessel_offset(jnp.asarray(ranges), render.lidar)
    assert bool(found) and toward[1] > 0.2 and abs(float(toward[0])) < 0.05
    action, _ = sensor_lander({**obs, "thermal": jnp.zeros((32, 32)), "lidar": jnp.asarray(ranges)}, memory, 0.1, render)
    assert int(action) in (ACTION_IDS["left"], ACTION_IDS["left_slow"])


def test_the_sensor_lander_dead_reckons_below_the_full_view():
    """Low over the pad the image cannot hold the marker: the offset is carried on with the UAV's own velocity less
    the pad's, and over the middle the lander presses down (it used to hover there, lift off and drift away)."""
    render = RenderConfig()
    assert 0.3 < full_view_height(render) < 0.6  # task v1's 0.44 m
    low = np.repeat(0.15 / np.cos(render.lidar.off_nadir())[:, None], 64, axis=1).astype(np.float32)  # feet 5 cm up
    memory = sensor_lander_init()._replace(offset=jnp.array([0.05, 0.0]), pad_vel=jnp.array([0.1, 0.0]),
                                           unseen_s=jnp.zeros(()))
    yaw = np.pi / 2  # nose to world +y: the heading frame's x is the world's y
    nav = jnp.zeros(13).at[3:5].set(jnp.array([-0.2, 0.5])).at[6].set(np.cos(yaw / 2)).at[9].set(np.sin(yaw / 2))
    obs = {"thermal": jnp.zeros((32, 32)), "lidar": jnp.asarray(low), "mask": jnp.ones(3), "nav": nav}
    action, after = sensor_lander(obs, memory, 0.1, render)
    # relative velocity (world) (-0.3, 0.5) -> heading frame (0.5, 0.3): 0.1 s of it closes the offset to (0, -0.03)
    np.testing.assert_allclose(np.asarray(after.offset), [0.0, -0.03], atol=1e-6)
    assert int(action) == ACTION_IDS["descend"]
    np.testing.assert_allclose(float(after.unseen_s), 0.1)
    np.testing.assert_allclose(np.asarray(after.pad_vel), [0.1, 0.0])  # nothing measured: the pad's estimate is kept
    stale = memory._replace(unseen_s=jnp.asarray(2.0 * DEAD_RECKON_S))
    action, _ = sensor_lander(obs, stale, 0.1, render)
    assert int(action) == ACTION_IDS["descend"]  # stale, but within COMMIT_HEIGHT of the pad: still pressing down
    high = np.repeat(0.6 / np.cos(render.lidar.off_nadir())[:, None], 64, axis=1).astype(np.float32)  # feet 0.5 m up
    action, _ = sensor_lander({**obs, "lidar": jnp.asarray(high)}, stale, 0.1, render)
    assert int(action) == ACTION_IDS["ascend"]  # stale and low: climb to look again
    action, _ = sensor_lander({**obs, "lidar": jnp.asarray(high)}, memory, 0.1, render)
    # fresh: guidance on the reckoned offset, which the relative velocity (0.5 m/s along the nose) carries 0.3 m past
    # the pad in the guidance's 0.6 s lead: beyond FAST_BEYOND, a coarse move back
    assert int(action) == ACTION_IDS["back"]


def test_the_touchdown_breakdown_splits_by_the_first_limit_broken(load_script):
    """bench/touchdown_breakdown.py: a crashed touchdown counts once, under the first rule of the task it broke."""
    bench = load_script("bench/touchdown_breakdown.py", "touchdown_breakdown_for_test")
    task = {"touchdown_vertical": 1.0, "touchdown_horizontal": 0.5}
    def trial(outcome: str, down: float, across: float, feet: float) -> dict:
        return {"outcome": outcome, "touchdown_vertical_mps": down, "touchdown_horizontal_mps": across,
                "settle_feet_on_pad": feet}
    trials = [trial("crashed_touchdown", 1.2, 0.7, float("nan")),  # too fast down (and across: down comes first)
              trial("crashed_touchdown", 0.4, 0.6, float("nan")), trial("crashed_touchdown", 0.4, 0.3, 0.0),
              trial("crashed_touchdown", 0.4, 0.3, 2.0), trial("crashed_touchdown", 0.4, 0.3, 4.0),
              trial("landed", 0.2, 0.1, 4.0), trial("landed", 0.6, 0.3, 4.0), trial("crashed_hull", 2.0, 2.0, 0.0)]
    counts = bench.breakdown(trials, task)
    assert [counts[k] for k in ("crashed_touchdown", "too_fast_down", "too_fast_across", "off_pad", "partly_on_pad",
                                "tipped", "landed")] == [5, 1, 1, 1, 1, 1, 2]
    np.testing.assert_allclose(counts["landed_vertical_mps"], [0.4, 0.56])
    assert bench.row("x", counts) == "| x | 5 | 1 | 1 | 1 | 1 | 1 | 0.40, 0.56 | 0.20, 0.28 |"


def test_the_pad_motion_blind_lander_flies_on_its_own_velocity(load_script):
    """bench/pad_motion_blind.py's what-if lander: the true offset, but the UAV's own estimated velocity (heading
    frame) for the relative one and no pad climb, whatever the truth says of the pad's motion."""
    bench = load_script("bench/pad_motion_blind.py", "pad_motion_blind_for_test")
    yaw = np.pi / 2  # nose to world +y: world (-0.3, 0.5) m/s is (0.5, 0.3) in the heading frame
    nav = jnp.zeros(13).at[3:5].set(jnp.array([-0.3, 0.5])).at[6].set(np.cos(yaw / 2)).at[9].set(np.sin(yaw / 2))
    truth = {"pad_offset": jnp.array([0.3, 0.0, -0.6]), "rel_vel": jnp.array([-1.0, 0.4, 0.0]),
             "pad_vel": jnp.array([0.4, 0.2, 0.9])}
    expected = guidance(jnp.array([0.3, 0.0]), jnp.array([0.5, 0.3]), jnp.asarray(0.5), jnp.zeros(()))
    # 0.3 m ahead, closing at 0.5 m/s on its own velocity: aligned within the 0.6 s lead, so it descends (slowly: no
    # climb is seen, though the pad rises at 0.9 m/s)
    assert int(bench.blind_action(truth, nav)) == int(expected) == ACTION_IDS["descend_slow"]
    assert int(scripted_lander(truth)) == ACTION_IDS["forward"]  # the truth: the pad pulls away at 1 m/s


def test_the_guidance_grid_counts_pairs_and_picks_the_most_landings(load_script):
    """bench/guidance_grid.py's table from known outcomes: landed per sea state, the other outcomes, the landed
    trials' means, the paired count against the shipped value, and the value that lands the most."""
    summary = load_script("bench/guidance_grid.py", "guidance_grid_for_test").summary
    nan = float("nan")
    cells = {
        0.25: {"outcome": ["landed", "landed", "crashed_hull", "landed"], "center_distance_m": [0.1, 0.2, nan, 0.3],
               "time_s": [10.0, 20.0, nan, 30.0]},
        0.5: {"outcome": ["landed", "crashed_touchdown", "crashed_hull", "landed"],
              "center_distance_m": [0.1, 0.5, nan, 0.2], "time_s": [12.0, 14.0, nan, 16.0]},
    }
    rows, best = summary(cells, ["moderate", "rough"], 2, 0.5)
    assert rows == ["| 0.25 | moderate | 2/2 | - | 0.150 | 15.0 | 1:0 |",
                    "| 0.25 | rough | 1/2 | crashed_hull 1 | 0.300 | 30.0 | 0:0 |",
                    "| 0.5 | moderate | 1/2 | crashed_touchdown 1 | 0.100 | 12.0 | 0:0 |",
                    "| 0.5 | rough | 1/2 | crashed_hull 1 | 0.200 | 16.0 | 0:0 |"]
    assert best == 0.25
    assert summary({0.05: cells[0.25], 0.1: cells[0.25], 0.5: cells[0.5]}, ["moderate", "rough"], 2, 0.1)[1] == 0.1  # a tie
