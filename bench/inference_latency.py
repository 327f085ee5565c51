"""Per-action latency of the exported policy under numpy alone, on one CPU core.

    python bench/inference_latency.py [--weights weights/stabiliser.npz] [--calls 20000]

Pins BLAS to one thread (and the process to one core where the OS allows it) before
numpy loads, then times single-observation calls of `agents.inference.Policy`, the way
a robot's 50 Hz control loop would call it. No JAX is imported.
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
from agents.inference import Policy  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", default="weights/stabiliser.npz")
    parser.add_argument("--calls", type=int, default=20_000)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    policy = Policy.load(args.weights)
    obs = np.random.default_rng(0).normal(size=(args.calls, policy.obs_dim)).astype(np.float32) * 0.05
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
