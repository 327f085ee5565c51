"""One mission trial's last seconds, decision by decision: what the lander chose and where the pad was.

    python bench/landing_failure.py --trial 2018                    # scripted lander, pid_ff deck, eval's 1000-trial seas
    python bench/landing_failure.py --trial 2032 --controller sac --lander classical --per-sea 1000 --seconds 4

Runs trial K alone, numbered as `eval.py --trials N --seed S` numbers it (N = `--per-sea`: trials N+1..2N are moderate,
2N+1..3N rough; a trial does not depend on its batch, though the CPU and a GPU round differently), with the
flight recorded (`run_missions(..., trajectory_of=0)`), then prints, for every 10 Hz decision from `--seconds`
before first contact (or before the outcome, without one) to the end: the action, the UAV's horizontal offset from
the pad's centre and its height above the pad's top face (pad frame), the four feet's heights above that face
(negative: beside the pad, below its top), the UAV's tilt, the pad's velocity (world, differenced between
decisions) and the pad's tilt. The poses are the recorded `qpos` run through MuJoCo's kinematics on the CPU. A
diagnostic for the landing guidance (issue 14), about 2-3 minutes on a 2-core CPU, mostly compile.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from eval import CONTROLLERS, REFERENCE_LANDERS  # noqa: E402
from nest_mjx.control.landers import ACTIONS  # noqa: E402
from nest_mjx.uav.layout import UavLayout  # noqa: E402


def decision_rows(model: mujoco.MjModel, layout: UavLayout, qpos: np.ndarray, frame_dt: float) -> dict[str, np.ndarray]:
    """Per recorded frame (`qpos` (T, nq)), in the pad frame: `offset` (T, 2) UAV centre minus pad centre, `height`
    (T,) of the UAV centre above the pad's top face, `feet` (T, 4) heights of the foot-sphere centres above it;
    `tilt_deg` (T,) of the UAV and `pad_tilt_deg` (T,) from world up; `pad_vel` (T, 3) world, differenced over
    `frame_dt` (zeros at the first frame)."""
    data = mujoco.MjData(model)
    rows: dict[str, list] = {k: [] for k in ("offset", "height", "feet", "tilt_deg", "pad_tilt_deg", "pad_pos")}
    for q in np.asarray(qpos, np.float64):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        rot = data.geom_xmat[layout.pad].reshape(3, 3)
        pad = data.geom_xpos[layout.pad] + rot[:, 2] * layout.pad_half_thickness
        local = (np.vstack([q[layout.qpos : layout.qpos + 3], data.geom_xpos[layout.feet]]) - pad) @ rot
        body = data.xmat[layout.body_id].reshape(3, 3)
        rows["offset"].append(local[0, :2])
        rows["height"].append(local[0, 2])
        rows["feet"].append(local[1:, 2])
        rows["tilt_deg"].append(np.degrees(np.arccos(np.clip(body[2, 2], -1.0, 1.0))))
        rows["pad_tilt_deg"].append(np.degrees(np.arccos(np.clip(rot[2, 2], -1.0, 1.0))))
        rows["pad_pos"].append(pad)
    out = {k: np.asarray(v) for k, v in rows.items()}
    pad_pos = out.pop("pad_pos")
    out["pad_vel"] = np.vstack([np.zeros((1, 3)), np.diff(pad_pos, axis=0) / frame_dt])
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trial", type=int, required=True, help="1-based, as eval.py --trials N numbers them")
    parser.add_argument("--per-sea", type=int, default=1000, help="N of eval.py --trials N (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="eval.py's --seed (default 0)")
    parser.add_argument("--controller", default="pid_ff", choices=CONTROLLERS)
    parser.add_argument("--weights", default="weights/stabiliser.npz", help="--controller sac's policy")
    parser.add_argument("--lander", default="scripted", help="scripted, classical or a learned lander's .npz")
    parser.add_argument("--seconds", type=float, default=3.0, help="printed before first contact (default 3)")
    args = parser.parse_args(argv)
    if not 1 <= args.trial <= 3 * args.per_sea:
        parser.error(f"--trial must be in 1..{3 * args.per_sea} for --per-sea {args.per_sea}")

    from eval import learned_lander, policy_stabiliser
    from nest_mjx.evaluation import mission, report
    from nest_mjx.uav.outcome import LandingOutcome

    stabiliser = args.controller
    if stabiliser == "sac":
        from agents.inference import Policy

        stabiliser = policy_stabiliser(Policy.load(args.weights))
    env = mission.mission_env(stabiliser)
    if args.lander in REFERENCE_LANDERS:
        lander = mission.reference_lander(args.lander, env)
    else:
        from agents.inference import load_lander

        lander = learned_lander(load_lander(args.lander))
    plan, pick = report.random_plan(args.per_sea, args.seed), slice(args.trial - 1, args.trial)
    result = mission.run_missions(env, lander, plan.wind_speed[pick], plan.wind_direction_deg[pick], plan.seeds[pick],
                                  trajectory_of=0)
    trajectory = result["trajectory"]
    rows = decision_rows(env.sim.model, env.layout, trajectory.frames.qpos, trajectory.frame_dt)
    actions = np.asarray(trajectory.landing.action)
    times = trajectory.frame_dt * (1 + np.arange(len(actions)))
    contact = float(result["time_s"][0])
    end = contact if np.isfinite(contact) else float(times[-1])
    print(f"trial {args.trial} (wind {plan.wind_speed[pick][0]:.1f} m/s from {plan.wind_direction_deg[pick][0]:.0f} deg, "
          f"seed {plan.seeds[pick][0]}), {args.controller} deck, {args.lander} lander: "
          f"{LandingOutcome(int(result['outcome'][0])).name.lower()}, first contact {contact:.2f} s, "
          f"touchdown speed (normal, across) {np.round(result['touchdown_mps'][0], 2)} m/s, "
          f"settle (feet, tilt rad) {np.round(result['settle'][0], 2)}, centre distance {result['center_distance_m'][0]:.3f} m")
    print("   t s  action         offset x, y m    r m  height m  feet above the pad's top m    tilt  pad velocity m/s"
          "        pad tilt")
    for j in np.flatnonzero(times >= end - args.seconds):
        print(f"{times[j]:6.1f}  {ACTIONS[int(actions[j])][0]:13s} {rows['offset'][j, 0]:+6.2f} {rows['offset'][j, 1]:+6.2f}  "
              f"{np.hypot(*rows['offset'][j]):5.2f}  {rows['height'][j]:+7.2f}  {np.array2string(rows['feet'][j], precision=2)}  "
              f"{rows['tilt_deg'][j]:5.1f}  {np.array2string(rows['pad_vel'][j], precision=2)}  {rows['pad_tilt_deg'][j]:5.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
