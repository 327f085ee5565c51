"""Exported actor policy file (.npz): its format, validation, and numpy-only inference.

This module imports numpy and the standard library only, so a robot can run a trained policy
without JAX. `agents.export` writes the file from JAX state through `Policy.save`;
the format is defined here alone.

Keys (FORMAT_VERSION 1):
    format_version  int scalar
    activation      str scalar, a key of ACTIVATIONS
    layer_sizes     int (L + 1,): obs_dim, hidden..., action_dim
    w0..w{L-1}      float32 (layer_sizes[i], layer_sizes[i + 1])
    b0..b{L-1}      float32 (layer_sizes[i + 1],)
    obs_mean, obs_std  float32 (obs_dim,), std > 0
    obs_clip        float scalar > 0
    action_low, action_high  float32 (action_dim,), low < high

action = low + (tanh(mlp(clip((obs - mean) / std, +-clip))) + 1) (high - low) / 2,
the activation between layers and none after the last: the actor's deterministic
action, rescaled from (-1, 1) to [low, high]. Computation is float32.

Optional, together: a linear base controller the action is a residual on (a policy
trained as a correction to a tuned baseline, e.g. `pid_ff`), with an integrator memory z:
    base_obs_gain       float32 (action_dim, obs_dim)    A
    base_memory_gain    float32 (action_dim, memory_dim) B
    base_integrator     float32 (memory_dim, obs_dim)    C
    z' = z + C obs;  command = clip(clip(A obs + B z', +-1) + action, +-1)
(`base_command`, written once over an array module for numpy and jax.numpy). Without
them the command is the action and there is no memory. `Policy.step` computes the command.
"""

import os
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, NoReturn

import numpy as np

if TYPE_CHECKING:
    from agents.lander_inference import LanderPolicy

FORMAT_VERSION = 1

ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "relu": lambda x: np.maximum(x, 0.0),
    "tanh": np.tanh,
    "elu": lambda x: np.where(x > 0.0, x, np.expm1(np.minimum(x, 0.0))),
    "silu": lambda x: x * (0.5 + 0.5 * np.tanh(0.5 * x)),
}

_HEADER = ("format_version", "activation", "layer_sizes")
_FIELDS = ("obs_mean", "obs_std", "obs_clip", "action_low", "action_high")
_BASE = ("base_obs_gain", "base_memory_gain", "base_integrator")


def base_command(xp, gains: Sequence, obs, memory, action) -> tuple:
    """(the command in [-1, 1] (..., action_dim): the base controller's plus the network's action, the base's next
    memory (..., memory_dim)) for raw observations (..., obs_dim): gains = (A, B, C) of the format above, xp numpy
    or jax.numpy."""
    obs_gain, memory_gain, integrator = gains
    memory = memory + xp.matmul(obs, integrator.T)
    base = xp.clip(xp.matmul(obs, obs_gain.T) + xp.matmul(memory, memory_gain.T), -1.0, 1.0)
    return xp.clip(base + action, -1.0, 1.0), memory


class Policy:
    """A deterministic MLP policy with its observation normaliser and action scaling."""

    def __init__(self, arrays: Mapping[str, np.ndarray], source: str = "policy") -> None:
        """From the file format's arrays (key -> array); ValueError, prefixed by source, if they do not fit it."""
        self.arrays = _validated(arrays, source)
        n = len(self.arrays["layer_sizes"]) - 1
        self.weights = [self.arrays[f"w{i}"] for i in range(n)]
        self.biases = [self.arrays[f"b{i}"] for i in range(n)]
        self.obs_mean, self.obs_std = self.arrays["obs_mean"], self.arrays["obs_std"]
        self.obs_clip = self.arrays["obs_clip"]
        self.action_low, self.action_high = self.arrays["action_low"], self.arrays["action_high"]
        self.activation = str(self.arrays["activation"])
        self.obs_dim, self.action_dim = int(self.arrays["layer_sizes"][0]), int(self.arrays["layer_sizes"][-1])
        self.base = tuple(self.arrays[k] for k in _BASE) if _BASE[0] in self.arrays else None
        self.memory_dim = 0 if self.base is None else self.base[2].shape[0]

    @classmethod
    def from_parts(
        cls,
        weights: Sequence[np.ndarray],
        biases: Sequence[np.ndarray],
        activation: str,
        obs_mean: np.ndarray,
        obs_std: np.ndarray,
        obs_clip: float,
        action_low: np.ndarray,
        action_high: np.ndarray,
        base: Sequence[np.ndarray] | None = None,
    ) -> "Policy":
        """From layer weights (fan_in, fan_out) and biases, normaliser and action bounds (broadcast to action_dim),
        and optionally the base controller's (A, B, C) the action is a residual on."""
        sizes = [np.shape(weights[0])[0], *(np.shape(w)[1] for w in weights)]
        arrays = {f"w{i}": np.asarray(w) for i, w in enumerate(weights)}
        arrays |= {f"b{i}": np.asarray(b) for i, b in enumerate(biases)}
        return cls(
            arrays
            | {
                "format_version": np.asarray(FORMAT_VERSION, np.int64),
                "activation": np.asarray(activation),
                "layer_sizes": np.asarray(sizes, np.int64),
                "obs_mean": np.asarray(obs_mean),
                "obs_std": np.asarray(obs_std),
                "obs_clip": np.asarray(obs_clip),
                "action_low": np.broadcast_to(action_low, sizes[-1:]),
                "action_high": np.broadcast_to(action_high, sizes[-1:]),
            }
            | ({} if base is None else {k: np.asarray(g) for k, g in zip(_BASE, base)})
        )

    @classmethod
    def load(cls, path: str) -> "Policy":
        """Read and validate a policy file; one-line ValueError naming the file and the problem if it is truncated,
        corrupted, of another format version or of an inconsistent architecture (OSError if it cannot be opened,
        TypeError if path is no path: an int would be opened as a file descriptor)."""
        if not isinstance(path, (str, bytes, os.PathLike)):
            raise TypeError(f"path must be a str, bytes or os.PathLike, got {type(path).__name__}")
        return cls(read_npz(path, "policy"), str(path))

    def save(self, path: str) -> None:
        """Write the policy file (numpy .npz, no pickled objects)."""
        np.savez(path, **self.arrays)

    def initial_memory(self, batch_shape: tuple[int, ...] = ()) -> np.ndarray:
        """The base controller's memory at power-on (batch_shape + (memory_dim,)), zeros; empty without a base."""
        return np.zeros((*batch_shape, self.memory_dim), np.float32)

    def step(self, obs: np.ndarray, memory: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the command(s) to send, the next memory) for observation(s) (..., obs_dim) and the memory (...,
        memory_dim) the last step returned (`initial_memory()` at power-on): the action, on the base if there is one."""
        action = self(obs)
        if self.base is None:
            return action, memory
        return base_command(np, self.base, np.asarray(obs, np.float32), np.asarray(memory, np.float32), action)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The network's action(s) for one observation (obs_dim,) or a batch (..., obs_dim) (with a base, the
        residual; `step` gives the command); TypeError if it is not real numbers, ValueError if it has another
        shape or a non-finite value (a NaN would pass the clip and come out an action)."""
        try:
            obs = np.asarray(obs)
        except ValueError as err:  # a ragged nesting of sequences
            raise ValueError(f"observation is not an array of numbers ({err})") from None
        if obs.dtype.kind not in "fiu":
            raise TypeError(f"observation must be real numbers, got dtype {obs.dtype}")
        if obs.shape[-1:] != (self.obs_dim,):
            raise ValueError(f"observation has shape {obs.shape}; expected (..., {self.obs_dim})")
        obs = obs.astype(np.float32)
        if not np.all(np.isfinite(obs)):
            raise ValueError(f"observation has non-finite values at {np.argwhere(~np.isfinite(obs))[0].tolist()}")
        x = np.clip((obs - self.obs_mean) / self.obs_std, -self.obs_clip, self.obs_clip)
        act = ACTIVATIONS[self.activation]
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = x @ w + b
            if i < len(self.weights) - 1:
                x = act(x)
        unit = np.tanh(x)
        return self.action_low + (unit + np.float32(1.0)) * np.float32(0.5) * (self.action_high - self.action_low)


def load_lander(path: str) -> "LanderPolicy":
    """The learned lander's file (`agents.lander_inference.LanderPolicy`), validated; one-line ValueError if it is not."""
    from agents.lander_inference import LanderPolicy

    return LanderPolicy.load(path)


def read_npz(path: str, what: str) -> dict[str, np.ndarray]:
    """Every array in the .npz file at path, pickles refused; OSError if it cannot be opened, else a one-line
    ValueError `<path>: not a readable <what> .npz (<why>)` for whatever a torn or corrupted file makes fail.

    Shared by the policy and the checkpoint loaders. A flipped data byte fails the zip member's CRC-32,
    which zipfile checks as numpy reads each member to its end, so a corrupted file is refused, never half-read.
    """
    with open(path, "rb") as f:
        try:
            loaded = np.load(f, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                raise ValueError("it holds a single array, not a .npz archive")
            with loaded:
                return {k: loaded[k] for k in loaded.files}
        except Exception as e:  # zipfile and numpy's header parser raise many kinds (BadZipFile, EOFError, TokenError...)
            why = " ".join(f"{type(e).__name__}: {e}".split())
            raise ValueError(f"{path}: not a readable {what} .npz ({why})") from e


def _validated(arrays: Mapping[str, np.ndarray], where: str) -> dict[str, np.ndarray]:
    """The arrays checked against the format (float32 where the format says so); ValueError otherwise."""

    def fail(msg: str) -> NoReturn:
        raise ValueError(f"{where}: {msg}")

    for key in _HEADER:
        if key not in arrays:
            fail(f"missing key '{key}'")
    version = np.asarray(arrays["format_version"])
    if version.shape != () or version.dtype.kind not in "iu" or int(version) != FORMAT_VERSION:
        fail(f"format_version is {version!r}; this reader understands {FORMAT_VERSION}")
    sizes = np.asarray(arrays["layer_sizes"])
    if sizes.ndim != 1 or len(sizes) < 2 or sizes.dtype.kind not in "iu" or np.any(sizes < 1):
        fail(f"layer_sizes must be >= 2 positive integers, got {sizes!r}")
    n = len(sizes) - 1
    expected = {*_HEADER, *_FIELDS, *(f"{p}{i}" for i in range(n) for p in "wb")}
    based = any(k in arrays for k in _BASE)
    expected |= set(_BASE) if based else set()
    missing, extra = sorted(expected - arrays.keys()), sorted(arrays.keys() - expected)
    if missing and based and set(missing) <= set(_BASE):
        fail(f"missing key(s) {missing} (a base controller needs all of {list(_BASE)})")
    if missing:
        fail(f"missing key(s) {missing} (layer_sizes {sizes.tolist()} needs {n} layers)")
    if extra:
        fail(f"unexpected key(s) {extra} (layer_sizes {sizes.tolist()} has {n} layers)")
    activation = np.asarray(arrays["activation"])
    if activation.shape != () or activation.dtype.kind != "U" or str(activation) not in ACTIVATIONS:
        fail(f"activation {activation!r} is not one of {sorted(ACTIVATIONS)}")

    obs_dim, action_dim = int(sizes[0]), int(sizes[-1])
    shapes = {f"w{i}": (int(sizes[i]), int(sizes[i + 1])) for i in range(n)}
    shapes |= {f"b{i}": (int(sizes[i + 1]),) for i in range(n)}
    shapes |= {"obs_mean": (obs_dim,), "obs_std": (obs_dim,), "obs_clip": ()}
    shapes |= {"action_low": (action_dim,), "action_high": (action_dim,)}
    if based:
        memory_dim = (np.shape(arrays["base_integrator"]) or (0,))[0]
        shapes |= {"base_obs_gain": (action_dim, obs_dim), "base_memory_gain": (action_dim, memory_dim),
                   "base_integrator": (memory_dim, obs_dim)}
    out = {k: np.asarray(arrays[k]) for k in _HEADER}
    for key, shape in shapes.items():
        value = np.asarray(arrays[key])
        if value.dtype.kind not in "fiu":
            fail(f"'{key}' has dtype {value.dtype}; expected a real number array")
        if value.shape != shape:
            fail(f"'{key}' has shape {value.shape}; expected {shape} from layer_sizes {sizes.tolist()}")
        if not np.all(np.isfinite(value)):
            fail(f"'{key}' has non-finite values")
        out[key] = value.astype(np.float32)
    if np.any(out["obs_std"] <= 0.0):
        fail("'obs_std' must be > 0")
    if out["obs_clip"] <= 0.0:
        fail("'obs_clip' must be > 0")
    if np.any(out["action_low"] >= out["action_high"]):
        fail("'action_low' must be below 'action_high'")
    return out
