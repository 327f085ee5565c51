"""`import nest_mjx` registers the Brax envs without importing jax, whichever of nest_mjx and brax.envs comes first."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

PRELUDE = """
import sys
def heavy():
    return sorted({m.split('.')[0] for m in sys.modules} & {'jax', 'brax', 'mujoco'})
def built(sea):
    try:
        envs.get_environment('nest_stabiliser', sea=sea)
    except ValueError as err:  # the env's own check of its arguments: Brax reached NestStabiliserEnv
        return str(err)
"""
# Each: a fresh interpreter, imports in one order, then Brax builds the env.
ORDERS = {
    "nest_mjx first": """
import nest_mjx
assert heavy() == [], heavy()  # eval.py checks its input on nest_mjx's numpy-only modules: nothing slow yet
from brax import envs
assert 'nest_mjx.envs.stabiliser' not in sys.modules  # registered lazily: importing brax.envs builds nothing
assert built('stormy').startswith("unknown sea 'stormy'")
from nest_mjx.envs.stabiliser import NestStabiliserEnv
env = envs.get_environment('nest_stabiliser', sea='calm')
assert type(env) is NestStabiliserEnv and env.sea == 'calm' and env.observation_size == 10
""",
    "brax.envs first": """
from brax import envs
import nest_mjx
assert built('stormy').startswith("unknown sea 'stormy'")
""",
    "env module first": """
import nest_mjx.envs.stabiliser as stabiliser  # imports brax.envs while itself half imported
from brax import envs
assert envs._envs['nest_stabiliser'] is stabiliser.NestStabiliserEnv
assert built('stormy').startswith("unknown sea 'stormy'")
""",
}


def test_import_nest_mjx_registers_the_envs_lazily() -> None:
    env = os.environ | {"JAX_PLATFORMS": "cpu"}  # `-c` puts the cwd, the repository root, on sys.path
    procs = {name: subprocess.Popen([sys.executable, "-c", PRELUDE + code], cwd=ROOT, env=env, text=True,
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE) for name, code in ORDERS.items()}
    for name, proc in procs.items():
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, (name, err[-2000:])
