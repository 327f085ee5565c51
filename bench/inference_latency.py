"""Per-action latency of an exported policy under numpy alone, on one CPU core: the stabiliser's or the lander's.

    python bench/inference_latency.py [--weights weights/stabiliser.npz] [--calls 20000]
    python bench/inference_latency.py --weights weights/lander.npz --calls 2000

Pins BLAS to one thread (and the process to one core where the OS allows it) before
numpy loads, then times single-observation calls, the way the robot's loop would call
it: `agents.inference.Policy` at the stabiliser's 50 Hz, or a lander file (kind
"lander", `agents.inference.load_lander`) at the UAV's 10 Hz decisions, on random
images of the env's shapes with every modality delivered. No JAX is imported.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from agents.inference import Policy, load_lander, read_npz  # noqa: E402


def _observations(weights: str, calls: int):
    """(the policy, `calls` single observations for it): a lander's obs dicts or the stabiliser's vectors."""
    rng = np.random.default_rng(0)
    if str(read_npz(weights, "policy").get("kind", "")) == "lander":
        lander = load_lander(weights)
        spec = lander.spec
        shapes = {"rgb": spec.rgb_shape, "thermal": spec.thermal_shape, "lidar": spec.lidar_shape}
        obs = [{name: rng.random(shape, np.float32) for name, shape in shapes.items()}
               | {"mask": np.ones(3, np.float32), "nav": rng.normal(size=spec.nav_dim).astype(np.float32)}
               for _ in range(min(calls, 64))]
        return lander.act, [obs[i % len(obs)] for i in range(calls)]
    policy = Policy.load(weights)
    return policy, list(rng.normal(size=(calls, policy.obs_dim)).astype(np.float32) * 0.05)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", default="weights/stabiliser.npz")
    parser.add_argument("--calls", type=int, default=20_000)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    policy, obs = _observations(args.weights, args.calls)
    for o in obs[:500]:  # warm caches
        policy(o)
    times = np.empty(args.calls)
    for i, o in enumerate(obs):
        start = time.perf_counter()
        policy(o)
        times[i] = time.perf_counter() - start
    us = 1e6 * times
    print(f"{args.weights}: {args.calls} single-observation calls on one core, numpy {np.__version__}")
    print(f"  median {np.median(us):.1f} us, p99 {np.percentile(us, 99):.1f} us, max {us.max():.1f} us per action")
    assert "jax" not in sys.modules, "inference must not import jax"


if __name__ == "__main__":
    main()
