"""What a cold start costs: the attitude filters' power-on schedule, chosen from a grid, and the trials' warm-up.

    python bench/cold_start.py [--seas 24] [--seconds 60] [--controllers pid feedforward] [--json FILE]

Part 1 (the schedule, `AttitudeParams.align_kp / align_ki / bias_settle_s`): the vessel
rides 3 sea states x `--seas / 3` directions over the full circle (tuning seeds, never
the evaluation's) with the Nest locked, from power-on; its true hull and plate motion is
recorded once. Every schedule of the grid then runs both IMUs and filters over that
motion (4 noise draws each), and is scored by the mean roll/pitch estimation error over
the whole window, averaged over seas and both IMUs. The grid brackets the winner in
every constant; the script says so, or names the edge it sits on.

Part 2 (the warm-up): with the chosen schedule, each controller's mean Nest tilt in
consecutive 10-s windows since power-on, against its mean over the last third of the
run; the warm-up is the first window start whose next 20 s are within 10 % of it.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from nest_mjx.control.stabilisers import baseline, closed_loop  # noqa: E402
from nest_mjx.evaluation.trials import sea_states  # noqa: E402
from nest_mjx.rotations import rpy_from_quat  # noqa: E402
from nest_mjx.sensors.attitude_filter import AttitudeParams, attitude_power_on, attitude_update, roll_pitch  # noqa: E402
from nest_mjx.sensors.imu import ImuParams, imu_init, imu_measure  # noqa: E402
from nest_mjx.sim.simulator import SimConfig, Simulator, locked_command  # noqa: E402

TUNING_SEED = 2_000_000  # far from the evaluation's seeds (0 .. 3N) and the baselines' tuning seeds
GRID = {"align_kp": (1.0, 2.0, 4.0, 8.0, 16.0), "align_ki": (1.0, 2.0, 4.0, 8.0, 16.0, 32.0), "bias_settle_s": (0.125, 0.25, 0.5, 1.0, 2.0, 4.0)}
WINDOW_S = 10.0
NOISE_DRAWS = 4


def tuning_seas(count: int):
    """`count` seas: calm / moderate / rough x directions spread over the full circle."""
    per = max(1, count // 3)
    wind = np.repeat([2.0, 4.0, 6.0], per)
    direction = np.tile(np.arange(per) * 360.0 / per, 3) + 11.25
    return sea_states(wind, direction, TUNING_SEED + np.arange(wind.size)), wind


def record_motion(sim: Simulator, sea, steps: int):
    """True hull and plate motion at every control step of a locked-Nest run from power-on (leaves (T, B, ...))."""
    state = jax.vmap(sim.settle_on_surface)(sim.reset(jax.random.PRNGKey(0), sea))
    command = jax.tree.map(lambda x: jnp.broadcast_to(x, (sea.wind_speed.shape[0],) + x.shape), locked_command())

    def body(s, _):
        s = sim.step(s, command)
        return s, (jax.vmap(sim.layout.hull_motion)(s.data), jax.vmap(sim.layout.plate_motion)(s.data))

    first = (jax.vmap(sim.layout.hull_motion)(state.data), jax.vmap(sim.layout.plate_motion)(state.data))
    _, rest = jax.jit(lambda s: jax.lax.scan(body, s, None, length=steps))(state)
    return jax.tree.map(lambda a, b: jnp.concatenate([a[None], b]), first, rest)


@jax.jit
def filter_errors(motion, keys: jax.Array, params: AttitudeParams) -> jax.Array:
    """|roll/pitch estimate - truth| (deg), mean over both IMUs and axes, per (noise draw, step, sea).

    `params` may hold traced gains (it is a pytree), so one compile serves the whole grid.
    """
    imu, dt = ImuParams(), 0.02

    def one(body, key):
        k_init, k_run = jax.random.split(key)
        first = jax.tree.map(lambda x: x[0], body)
        sensor, gyro, accel = imu_measure(imu_init(k_init, imu), k_run, imu, first.omega_body, jnp.zeros(3), first.quat, dt)
        filt = attitude_power_on(gyro, accel, 0.0)  # no compass here: roll and pitch do not depend on the start yaw

        def step(carry, inputs):
            sensor, filt, vel = carry
            m, i = inputs
            sensor, gyro, accel = imu_measure(
                sensor, jax.random.fold_in(k_run, i), imu, m.omega_body, (m.vel - vel) / dt, m.quat, dt
            )
            filt = attitude_update(filt, gyro, accel, dt, params)
            return (sensor, filt, m.vel), jnp.abs(roll_pitch(filt) - rpy_from_quat(m.quat)[:2]).mean()

        rest = jax.tree.map(lambda x: x[1:], body)
        _, err = jax.lax.scan(step, (sensor, filt, first.vel), (rest, jnp.arange(1, body.quat.shape[0])))
        return jnp.degrees(err)

    per_sea = jax.vmap(one, in_axes=(1, None), out_axes=1)
    per_draw = jax.vmap(per_sea, in_axes=(None, 0))
    return sum(per_draw(body, keys) for body in motion) / len(motion)


def choose_schedule(motion) -> tuple[dict[str, float], list[dict[str, float]]]:
    """Score every grid point; return the winner and the table (mean error over the run, deg)."""
    keys = jax.random.split(jax.random.PRNGKey(TUNING_SEED), NOISE_DRAWS)
    rows = []
    for values in itertools.product(*GRID.values()):
        point = dict(zip(GRID, values))
        params = AttitudeParams(**{k: jnp.float32(v) for k, v in point.items()})
        err = np.asarray(filter_errors(motion, keys, params))
        rows.append({**point, "mean_error_deg": float(err.mean()), "first_10s_deg": float(err[:, : round(WINDOW_S / 0.02)].mean())})
    best = min(rows, key=lambda r: r["mean_error_deg"])
    return {k: best[k] for k in GRID}, rows


def steady_gains_error(motion) -> float:
    """The same score for a filter that runs its steady gains from the second sample on (no schedule)."""
    keys = jax.random.split(jax.random.PRNGKey(TUNING_SEED), NOISE_DRAWS)
    params = AttitudeParams(align_kp=jnp.float32(1e-3), align_ki=jnp.float32(0.0), bias_settle_s=jnp.float32(1.0))
    return float(np.asarray(filter_errors(motion, keys, params)).mean())


def edges(winner: dict[str, float]) -> list[str]:
    """The constants whose winning value sits on an edge of the grid."""
    return [k for k, v in winner.items() if v in (GRID[k][0], GRID[k][-1])]


def nest_tilt_windows(sim: Simulator, sea, controller: str, steps: int) -> np.ndarray:
    """Mean Nest tilt (deg) over the seas, per 10-s window since power-on, for a baseline controller."""
    state = jax.vmap(sim.settle_on_surface)(sim.reset(jax.random.PRNGKey(1), sea))
    nest_tilt = lambda s: jax.vmap(sim.tilts)(s)[1]  # noqa: E731
    nest = jax.jit(lambda s: closed_loop(sim, baseline(controller, sim), s, steps, nest_tilt))(state)
    per_window = round(WINDOW_S / sim.config.control_dt)
    nest = np.degrees(np.asarray(nest))[: steps // per_window * per_window]
    return nest.reshape(-1, per_window, sea.wind_speed.shape[0]).mean(axis=(1, 2))


def warmup_from(windows: np.ndarray, tolerance: float = 0.10) -> float:
    """The first window start (s) whose next 20 s average within `tolerance` above the steady level (the last third's mean).

    Two windows, not one: a single 10-s window of a few dozen seas still varies by ~10 % with the wave groups.
    """
    steady = windows[-max(1, len(windows) // 3):].mean()
    pairs = (windows[:-1] + windows[1:]) / 2
    return float(np.argmax(pairs <= (1.0 + tolerance) * steady)) * WINDOW_S


def rescore(path: Path) -> None:
    """A recorded run (`--json`), summarised again: the grid's winner, its edges, each controller's warm-up."""
    record = json.loads(path.read_text())
    best = min(record["grid"], key=lambda r: r["mean_error_deg"])
    winner = {k: best[k] for k in GRID}
    print(f"{path}: {record['seas']} seas on {record['device']}; winner {winner} "
          f"({best['mean_error_deg']:.3f} deg), on a grid edge: {edges(winner) or 'none'}")
    for controller, run in record["warmup"].items():
        windows = np.asarray(run["windows_deg"])
        print(f"{controller:12s} windows (deg) {' '.join(f'{w:.3f}' for w in windows)}; "
              f"steady {windows[-max(1, len(windows) // 3):].mean():.3f}; warm-up {warmup_from(windows):.0f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seas", type=int, default=24, help="tuning seas (a multiple of 3)")
    parser.add_argument("--seconds", type=float, default=60.0, help="filter run per sea for part 1, s")
    parser.add_argument("--warmup-seconds", type=float, default=120.0, help="controller run for part 2, s")
    parser.add_argument("--controllers", nargs="*", default=["pid", "feedforward"])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--rescore", type=Path, metavar="JSON",
                        help="print a recorded run's winner and warm-ups again, by this script's criteria, and exit")
    args = parser.parse_args()
    if args.rescore:
        rescore(args.rescore)
        return
    sea, _ = tuning_seas(args.seas)
    start = time.perf_counter()
    sim = Simulator()
    motion = record_motion(sim, sea, round(args.seconds / sim.config.control_dt))
    winner, rows = choose_schedule(motion)
    print(f"power-on schedule, {sea.wind_speed.shape[0]} seas x {NOISE_DRAWS} noise draws, {args.seconds:.0f} s from power-on "
          f"({jax.devices()[0].device_kind}):")
    print(f"{'align_kp':>9} {'align_ki':>9} {'t_b (s)':>8} {'mean err (deg)':>15} {'0-10 s (deg)':>13}")
    for r in sorted(rows, key=lambda r: r["mean_error_deg"])[:10]:
        print(f"{r['align_kp']:9.2f} {r['align_ki']:9.2f} {r['bias_settle_s']:8.1f} {r['mean_error_deg']:15.3f} {r['first_10s_deg']:13.3f}")
    steady = steady_gains_error(motion)
    print(f"winner {winner}; on a grid edge: {edges(winner) or 'none'}; steady gains alone: {steady:.3f} deg")
    print(f"shipped AttitudeParams: align_kp {AttitudeParams().align_kp}, align_ki {AttitudeParams().align_ki}, "
          f"bias_settle_s {AttitudeParams().bias_settle_s}")
    record = {"device": jax.devices()[0].device_kind, "seas": int(sea.wind_speed.shape[0]), "winner": winner,
              "edges": edges(winner), "steady_gains_error_deg": steady, "grid": rows, "warmup": {}}
    chosen = Simulator(dataclasses.replace(SimConfig(), sensors=dataclasses.replace(
        SimConfig().sensors, attitude=AttitudeParams(**winner))))
    for controller in args.controllers:
        windows = nest_tilt_windows(chosen, sea, controller, round(args.warmup_seconds / chosen.config.control_dt))
        warmup = warmup_from(windows)
        record["warmup"][controller] = {"windows_deg": windows.tolist(), "warmup_s": warmup}
        print(f"{controller:12s} Nest tilt per {WINDOW_S:.0f} s window since power-on (deg): "
              f"{' '.join(f'{w:.3f}' for w in windows)}; within 10 % of steady from {warmup:.0f} s")
    print(f"({time.perf_counter() - start:.0f} s)")
    if args.json:
        args.json.write_text(json.dumps(record, indent=2))


if __name__ == "__main__":
    main()
