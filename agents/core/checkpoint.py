"""Training checkpoints: any loop state (a pytree of arrays and typed PRNG keys) to one .npz and back, bit for bit.

Shared by the stabiliser's and the lander's trainers. Every leaf is stored under its tree
path, with a format version and a JSON `extra` (the trainer's logged rows); the file is
written atomically, and a load checks every name, shape and dtype against a template.
"""

import json
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from agents.core.atomic_file import write_atomically
from agents.inference import read_npz

PyTree = Any

CHECKPOINT_VERSION = 1
_VERSION_KEY = "__checkpoint_version__"
_EXTRA_KEY = "__extra__"

def _is_key(leaf: Any) -> bool:
    return jax.dtypes.issubdtype(leaf.dtype, jax.dtypes.prng_key)


def _stored_spec(leaf: Any) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype a leaf has in the file (typed PRNG keys as their uint32 key data)."""
    if _is_key(leaf):
        leaf = jax.eval_shape(jax.random.key_data, leaf)
    return tuple(leaf.shape), np.dtype(leaf.dtype)


def save_checkpoint(path: str, loop_state: PyTree, extra: dict | None = None) -> None:
    """Write every leaf of loop_state (keyed by its tree path) plus JSON `extra` to one .npz, atomically.

    Temporary file beside path, fsync, os.replace, fsync of the folder: a crash leaves the old
    checkpoint or the new one, never a torn file.
    """
    arrays = {
        jax.tree_util.keystr(p): np.asarray(jax.random.key_data(x) if _is_key(x) else x)
        for p, x in jax.tree_util.tree_flatten_with_path(loop_state)[0]
    }
    arrays[_VERSION_KEY] = np.asarray(CHECKPOINT_VERSION, np.int64)
    arrays[_EXTRA_KEY] = np.asarray(json.dumps(extra or {}))
    write_atomically(path, lambda f: np.savez(f, **arrays), "wb")


def load_checkpoint(path: str, template: PyTree) -> tuple[PyTree, dict]:
    """(state, extra) from a checkpoint, bit for bit, shaped and placed like `template`; ValueError on any mismatch.

    template: a state of the same configuration (e.g. init_fn()), or its jax.eval_shape
    when it holds no typed PRNG keys.
    """
    arrays = read_npz(path, "checkpoint")
    version = arrays.pop(_VERSION_KEY, None)
    if version is None or version.shape != () or version.dtype.kind not in "iu" or int(version) != CHECKPOINT_VERSION:
        raise ValueError(f"{path}: checkpoint version {version!r}; this loader reads {CHECKPOINT_VERSION}")
    try:
        extra = json.loads(str(arrays.pop(_EXTRA_KEY, "{}")))
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: the checkpoint's {_EXTRA_KEY} is not JSON ({e})") from e

    flat, treedef = jax.tree_util.tree_flatten_with_path(template)
    names = [jax.tree_util.keystr(p) for p, _ in flat]
    missing, unexpected = sorted(set(names) - arrays.keys()), sorted(arrays.keys() - set(names))
    if missing or unexpected:
        raise ValueError(
            f"{path}: checkpoint does not match the template: "
            f"missing {len(missing)} {missing[:3]}, unexpected {len(unexpected)} {unexpected[:3]}"
        )
    leaves = []
    for name, (_, leaf) in zip(names, flat):
        shape, dtype = _stored_spec(leaf)
        value = arrays[name]
        if value.shape != shape or value.dtype != dtype:
            raise ValueError(
                f"{path}: shape or dtype mismatch at '{name}': {value.dtype}{list(value.shape)} in the file, "
                f"{dtype}{list(shape)} in the template"
            )
        if _is_key(leaf):
            leaves.append(jax.random.wrap_key_data(jnp.asarray(value), impl=jax.random.key_impl(leaf)))
        else:
            # Same placement as the template: a committed leaf keeps its sharding, an uncommitted
            # one stays uncommitted (a different placement would recompile epoch_fn).
            leaves.append(jax.device_put(value, leaf.sharding if getattr(leaf, "committed", False) else None))
    return jax.tree_util.tree_unflatten(treedef, leaves), extra


def checkpoint_extra(path: str) -> dict:
    """The JSON `extra` a checkpoint was saved with, without loading its state (ValueError if unreadable)."""
    try:
        return json.loads(str(read_npz(path, "checkpoint").get(_EXTRA_KEY, "{}")))
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: the checkpoint's {_EXTRA_KEY} is not JSON ({e})") from e
