"""Reproducer of an XLA:CPU hang: a batched `mjx.step` of the vessel never returns from ~256 envs up.

    python docs/xla_cpu_batch_hang.py [--envs 96 128 192 256] [--timeout 120]

Each env count runs in a fresh subprocess (8 vmapped `mjx.step`s in a `lax.scan`) under a
timeout. Measured with jaxlib 0.10.2 on a 2-core CPU: 96, 128 and 192 envs finish in
~9 s (compile included); 256 hangs with every thread idle, with or without
`--xla_cpu_multi_thread_eigen=false`, `--xla_cpu_parallel_codegen_split_count=1` or
`jax_cpu_enable_async_dispatch=False`. `nest_mjx.evaluation.trials` therefore runs CPU batches in
chunks of `CPU_CHUNK` envs.

With the UAV, its rendered sensors and the deck's stabiliser on board it comes far sooner (same jaxlib,
2 cores, 2026-12-24/25): 48 missions in one run (`eval.py --controller sac --trials 16 --lander scripted`,
three tries) and `train.py --agent lander --envs 48` stopped with every thread idle, while 32 ran. Missions
therefore run in chunks of `mission.MISSION_CPU_CHUNK` = 32 on a CPU (the 48 above then finished in 378 s),
and train.py takes at most 32 lander envs on a CPU.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

CHILD = """
import sys, jax
from mujoco import mjx
from nest_mjx.sim.simulator import Simulator
from waves import sample_sea_states
sim = Simulator()
state = jax.jit(sim.reset)(jax.random.PRNGKey(0), sample_sea_states(jax.random.PRNGKey(1), int(sys.argv[1])))
step = jax.vmap(lambda d: mjx.step(sim.mjx_model, d))
run = jax.jit(lambda d: jax.lax.scan(lambda d, _: (step(d), None), d, None, length=8)[0].qpos)
jax.block_until_ready(run(state.data))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, nargs="+", default=[96, 128, 192, 256])
    parser.add_argument("--timeout", type=float, default=120.0)
    args = parser.parse_args()
    for n in args.envs:
        start = time.perf_counter()
        try:
            subprocess.run([sys.executable, "-c", CHILD, str(n)], check=True, timeout=args.timeout, capture_output=True)
            print(f"{n:5d} envs: finished in {time.perf_counter() - start:.1f} s", flush=True)
        except subprocess.TimeoutExpired:
            print(f"{n:5d} envs: no result after {args.timeout:.0f} s (hang)", flush=True)


if __name__ == "__main__":
    main()
