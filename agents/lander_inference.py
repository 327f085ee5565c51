"""The learned lander's policy file (.npz): its format, validation, and its forward pass for numpy or jax.numpy.

This module imports numpy and the standard library only, so a UAV can run the lander
without JAX. The forward pass (`lander_step`) is written once over an array module
`xp`: numpy here (`LanderPolicy`), jax.numpy in training and evaluation
(`agents.ppo.fusion`), so the deployed lander is the trained one by construction.

The network: each modality's image cut into patches (`patches`), each patch embedded
linearly plus a position and a modality embedding; one token for the UAV's own
navigation state (normalised); and a memory (`LanderSpec.memory`, `MEMORY_KINDS`), so
that the policy can see how the pad moves between two frames, which one frame cannot
show (the pad's sway is most of a rough-sea touchdown's speed across it): `latent`, one
more token for the previous decision's latent (zeros at the first decision); or
`frames`, the previous decision's images, each patch embedded beside its change since
then (zero at the first decision), the frame stacking of pixel RL (Mnih et al. 2015),
with no more tokens; pre-LayerNorm
Transformer layers in which a dropped modality's tokens are masked out of attention as
keys and out of the pooled latent (so whatever its pixels hold changes nothing); the
masked mean of the tokens, LayerNorm'd, is the latent (the latent memory's next one); a two-layer
head gives one logit per discrete action (`nest_mjx.control.landers.ACTIONS`), the
deployed action being the largest.

Keys (kind "lander", LANDER_FORMAT_VERSION 3): the scalars of `LanderSpec`
(`patch_rgb`, `patch_thermal`, `patch_lidar` (2,) int, `heads`, `lidar_scale`,
`nav_clip`, `memory`), `nav_mean` / `nav_std` (13,), and the weights named in
`weight_shapes`. A version 1 file (no `memory`) is read as a memoryless lander; version 2
knew memories 0 and 1 only.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, NoReturn

import numpy as np

LANDER_FORMAT_VERSION = 3
READABLE_VERSIONS = (1, 2, 3)  # 1: before the memory token (read with memory = 0); 2: before the frames memory
MODALITIES = ("rgb", "thermal", "lidar")  # token groups in this order, then the navigation token
MEMORY_KINDS = ("none", "latent", "frames")  # `LanderSpec.memory` indexes this
MASKED_LOGIT = -1e9  # an attention logit toward a dropped modality's token
LAYER_NORM_EPS = 1e-5


@dataclasses.dataclass(frozen=True)
class LanderSpec:
    """The fixed (non-learned) numbers of the lander network, and the observation it reads."""

    rgb_shape: tuple[int, int, int] = (64, 64, 3)
    thermal_shape: tuple[int, int] = (32, 32)
    lidar_shape: tuple[int, int] = (16, 64)
    nav_dim: int = 13
    patch_rgb: tuple[int, int] = (8, 8)
    patch_thermal: tuple[int, int] = (8, 8)
    patch_lidar: tuple[int, int] = (4, 8)
    heads: int = 2
    lidar_scale: float = 0.05  # 1/m: ranges to O(1) (0 stays "no return")
    nav_clip: float = 5.0  # normalised navigation state clipped to +-this
    memory: int = 0  # MEMORY_KINDS[memory]: 1 the previous latent as a token, 2 the previous frames (train.py --memory)

    def patch(self, modality: str) -> tuple[int, int]:
        return getattr(self, f"patch_{modality}")

    def tokens(self, modality: str) -> tuple[int, int]:
        """(token count, values per patch) of a modality; ValueError if its images do not divide into patches."""
        shape = getattr(self, f"{modality}_shape")
        (height, width), channels = shape[:2], (shape[2] if len(shape) == 3 else 1)
        ph, pw = self.patch(modality)
        if height % ph or width % pw:
            raise ValueError(f"{modality} images {shape[:2]} do not divide into {ph}x{pw} patches")
        return (height // ph) * (width // pw), ph * pw * channels

    @property
    def memory_kind(self) -> str:
        """The memory by name (`MEMORY_KINDS[memory]`): "none", "latent" or "frames"."""
        return MEMORY_KINDS[self.memory]

    def image_shape(self, modality: str) -> tuple[int, int, int]:
        """(H, W, C) of a modality's image as the network reads it (thermal and LiDAR have one channel)."""
        shape = getattr(self, f"{modality}_shape")
        return (*shape[:2], shape[2] if len(shape) == 3 else 1)

    def embedding_rows(self, modality: str) -> int:
        """Inputs per patch token: its values, and with the frames memory their change since the previous frame."""
        return self.tokens(modality)[1] * (2 if self.memory_kind == "frames" else 1)


def patches(image: Any, patch: tuple[int, int], xp: Any) -> Any:
    """(..., H, W, C) -> (..., H/ph * W/pw, ph * pw * C): non-overlapping patches, row-major."""
    *lead, height, width, channels = image.shape
    ph, pw = patch
    x = image.reshape(*lead, height // ph, ph, width // pw, pw, channels)
    x = xp.swapaxes(x, -4, -3)
    return x.reshape(*lead, (height // ph) * (width // pw), ph * pw * channels)


def _layer_norm(x: Any, gain: Any, bias: Any, xp: Any) -> Any:
    mean = x.mean(axis=-1, keepdims=True)
    var = ((x - mean) ** 2).mean(axis=-1, keepdims=True)
    return (x - mean) / xp.sqrt(var + LAYER_NORM_EPS) * gain + bias


def _silu(x: Any, xp: Any) -> Any:
    return x * (0.5 + 0.5 * xp.tanh(0.5 * x))  # = x sigmoid(x), without exp overflow


def _softmax(x: Any, xp: Any) -> Any:
    e = xp.exp(x - x.max(axis=-1, keepdims=True))
    return e / e.sum(axis=-1, keepdims=True)


def _images(obs: Mapping[str, Any], spec: LanderSpec) -> dict[str, Any]:
    """Each modality's image (..., H, W, C) as the network reads it (LiDAR ranges scaled by `spec.lidar_scale`)."""
    images = {name: obs[name] if name == "rgb" else obs[name][..., None] for name in MODALITIES}
    return images | {"lidar": images["lidar"] * spec.lidar_scale}


def _previous_images(memory: Any, spec: LanderSpec) -> tuple[dict[str, Any], Any]:
    """(each modality's previous image, whether there was a previous decision (..., 1)) from a frames memory."""
    images, start = {}, 0
    for name in MODALITIES:
        shape = spec.image_shape(name)
        size = math.prod(shape)
        images[name] = memory[..., start : start + size].reshape(*memory.shape[:-1], *shape)
        start += size
    return images, memory[..., start : start + 1]


def lander_tokens(p: Mapping[str, Any], obs: Mapping[str, Any], memory: Any, spec: LanderSpec, xp: Any
                  ) -> tuple[Any, Any]:
    """(tokens (..., T, D), key mask (..., T) bool): every modality's patch tokens, the navigation token, then (with
    the latent memory) the memory token of `memory` (..., D), the previous latent. With the frames memory each patch
    is embedded with its change since the previous decision's image (zero at an episode's first)."""
    tokens, masks = [], []
    images = _images(obs, spec)
    if spec.memory_kind == "frames":
        previous, seen = _previous_images(memory, spec)
    for i, name in enumerate(MODALITIES):
        x = patches(images[name], spec.patch(name), xp)
        if spec.memory_kind == "frames":
            change = seen[..., None, None] * (images[name] - previous[name])
            x = xp.concatenate([x, patches(change, spec.patch(name), xp)], axis=-1)
        x = x @ p[f"embed_{name}_w"] + p[f"embed_{name}_b"]
        tokens.append(x + p[f"pos_{name}"] + p["modality"][i])
        on = obs["mask"][..., i : i + 1] > 0.5
        masks.append(xp.broadcast_to(on, x.shape[:-1]))
    nav = xp.clip((obs["nav"] - p["nav_mean"]) / p["nav_std"], -spec.nav_clip, spec.nav_clip)
    always = xp.ones(nav.shape[:-1] + (1,), bool)  # the navigation and memory tokens are never masked
    tokens.append((nav @ p["embed_nav_w"] + p["embed_nav_b"] + p["modality"][len(MODALITIES)])[..., None, :])
    masks.append(always)
    if spec.memory_kind == "latent":
        recalled = memory @ p["embed_memory_w"] + p["embed_memory_b"] + p["modality"][len(MODALITIES) + 1]
        tokens.append(recalled[..., None, :])
        masks.append(always)
    return xp.concatenate(tokens, axis=-2), xp.concatenate(masks, axis=-1)


def _attention(p: Mapping[str, Any], i: int, x: Any, key_mask: Any, heads: int, xp: Any) -> Any:
    """Multi-head self-attention of layer i over the tokens whose key_mask is set."""
    *lead, count, width = x.shape
    qkv = (x @ p[f"l{i}_wqkv"] + p[f"l{i}_bqkv"]).reshape(*lead, count, 3, heads, width // heads)
    q, k, v = (xp.swapaxes(qkv[..., j, :, :], -3, -2) for j in range(3))  # (..., heads, tokens, width / heads)
    logits = q @ xp.swapaxes(k, -1, -2) / math.sqrt(width // heads)
    weights = _softmax(xp.where(key_mask[..., None, None, :], logits, MASKED_LOGIT), xp)
    out = xp.swapaxes(weights @ v, -3, -2).reshape(*lead, count, width)
    return out @ p[f"l{i}_wo"] + p[f"l{i}_bo"]


def layer_count(p: Mapping[str, Any]) -> int:
    """How many Transformer layers the weights hold."""
    return sum(1 for key in p if key.endswith("_wqkv"))


def memory_size(spec: LanderSpec, width: int) -> int:
    """The length of the lander's memory: 0; the latent's width; or every modality's image and one flag (frames)."""
    frames = sum(math.prod(spec.image_shape(name)) for name in MODALITIES) + 1
    return {"none": 0, "latent": width, "frames": frames}[spec.memory_kind]


def remembered(obs: Mapping[str, Any], latent: Any, spec: LanderSpec, xp: Any) -> Any:
    """The memory this decision leaves for the next one (..., `memory_size`): nothing, its latent, or its images
    (flattened, as the network reads them) and a 1 (there was a previous decision)."""
    if spec.memory_kind == "latent":
        return latent
    if spec.memory_kind == "none":
        return latent[..., :0]
    flat = [image.reshape(*image.shape[:-3], -1) for image in _images(obs, spec).values()]
    return xp.concatenate([*flat, xp.ones_like(flat[0][..., :1])], axis=-1)


def lander_latent(p: Mapping[str, Any], obs: Mapping[str, Any], memory: Any, spec: LanderSpec, xp: Any) -> Any:
    """The fused latent (..., D) (with the latent memory, also the next decision's): pre-LN Transformer layers, then
    the masked mean of the tokens, LayerNorm'd. `memory` (..., `memory_size`): what the previous decision left
    (`remembered`), zeros at the first decision."""
    x, key_mask = lander_tokens(p, obs, memory, spec, xp)
    for i in range(layer_count(p)):
        x = x + _attention(p, i, _layer_norm(x, p[f"l{i}_ln1_g"], p[f"l{i}_ln1_b"], xp), key_mask, spec.heads, xp)
        h = _layer_norm(x, p[f"l{i}_ln2_g"], p[f"l{i}_ln2_b"], xp)
        x = x + _silu(h @ p[f"l{i}_w1"] + p[f"l{i}_b1"], xp) @ p[f"l{i}_w2"] + p[f"l{i}_b2"]
    weight = key_mask.astype(x.dtype)[..., None]
    pooled = (x * weight).sum(axis=-2) / weight.sum(axis=-2)
    return _layer_norm(pooled, p["final_ln_g"], p["final_ln_b"], xp)


def policy_head(p: Mapping[str, Any], latent: Any, xp: Any) -> Any:
    """One logit per discrete action (..., A)."""
    return _silu(latent @ p["policy_w1"] + p["policy_b1"], xp) @ p["policy_w2"] + p["policy_b2"]


def lander_step(p: Mapping[str, Any], obs: Mapping[str, Any], memory: Any, spec: LanderSpec, xp: Any
                ) -> tuple[Any, Any]:
    """(action logits (..., A), next memory) for an observation dict of `nest_landing` (batched or not) and the
    memory the previous decision left (zeros (..., `memory_size`) at the first)."""
    z = lander_latent(p, obs, memory, spec, xp)
    return policy_head(p, z, xp), remembered(obs, z, spec, xp)


def weight_shapes(spec: LanderSpec, width: int, mlp: int, layers: int, actions: int) -> dict[str, tuple[int, ...]]:
    """Every weight's shape for a network of these sizes (the format's definition of the weights)."""
    shapes: dict[str, tuple[int, ...]] = {"modality": (len(MODALITIES) + 1 + (spec.memory_kind == "latent"), width)}
    for name in MODALITIES:
        count = spec.tokens(name)[0]
        shapes |= {f"embed_{name}_w": (spec.embedding_rows(name), width), f"embed_{name}_b": (width,),
                   f"pos_{name}": (count, width)}
    shapes |= {"embed_nav_w": (spec.nav_dim, width), "embed_nav_b": (width,)}
    if spec.memory_kind == "latent":
        shapes |= {"embed_memory_w": (width, width), "embed_memory_b": (width,)}
    for i in range(layers):
        shapes |= {f"l{i}_ln1_g": (width,), f"l{i}_ln1_b": (width,), f"l{i}_wqkv": (width, 3 * width),
                   f"l{i}_bqkv": (3 * width,), f"l{i}_wo": (width, width), f"l{i}_bo": (width,),
                   f"l{i}_ln2_g": (width,), f"l{i}_ln2_b": (width,), f"l{i}_w1": (width, mlp), f"l{i}_b1": (mlp,),
                   f"l{i}_w2": (mlp, width), f"l{i}_b2": (width,)}
    shapes |= {"final_ln_g": (width,), "final_ln_b": (width,), "policy_w1": (width, width), "policy_b1": (width,),
               "policy_w2": (width, actions), "policy_b2": (actions,)}
    return shapes


class LanderPolicy:
    """The exported lander with numpy alone: `step(obs, memory)` per decision, `initial_memory` before the first.

    A lander with memory (`spec.memory`) must be stepped: each decision's memory is the one the
    previous `step` returned. `logits` and `act` without a memory are a first decision's."""

    def __init__(self, arrays: Mapping[str, np.ndarray], source: str = "lander") -> None:
        """From the format's arrays; ValueError, prefixed by source, if they do not fit it."""
        self.spec, self.params = _validated(arrays, source)
        self.action_count = int(self.params["policy_b2"].shape[0])
        self.memory_size = memory_size(self.spec, int(self.params["final_ln_g"].shape[0]))

    @classmethod
    def from_parts(cls, spec: LanderSpec, weights: Mapping[str, np.ndarray]) -> "LanderPolicy":
        """From the spec and the weights (the exported `nav_mean` and `nav_std` among them)."""
        return cls(_header(spec) | {k: np.asarray(v) for k, v in weights.items()}, "exported lander")

    @classmethod
    def load(cls, path: str) -> "LanderPolicy":
        """Read and validate a lander file: one-line ValueError naming the file and the problem."""
        from agents.inference import read_npz

        return cls(read_npz(path, "lander"), str(path))

    def arrays(self) -> dict[str, np.ndarray]:
        """The file's arrays (header, spec and weights)."""
        return _header(self.spec) | self.params

    def save(self, path: str) -> None:
        """Write the lander file (numpy .npz, no pickled objects)."""
        np.savez(path, **self.arrays())

    def initial_memory(self, batch_shape: tuple[int, ...] = ()) -> np.ndarray:
        """The memory before an episode's first decision: zeros (*batch_shape, memory_size)."""
        return np.zeros((*batch_shape, self.memory_size), np.float32)

    def step(self, obs: Mapping[str, np.ndarray], memory: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(action logits (..., A) float32, next memory) for one observation dict or a batch of them and the memory
        the previous step returned; TypeError or ValueError naming the entry that is missing, not real numbers, of
        another shape or not finite (a NaN would come out as action 0, the largest of NaN logits; a dropped
        modality's pixels too must be numbers)."""
        checked = checked_observation(obs, self.spec)
        lead = checked["nav"].shape[:-1]
        memory = np.asarray(memory, np.float32)
        if memory.shape != (*lead, self.memory_size) or not np.all(np.isfinite(memory)):
            raise ValueError(f"memory has shape {memory.shape}; expected finite ({', '.join(map(str, lead))}"
                             f"{', ' if lead else ''}{self.memory_size}), the previous step's")
        return lander_step(self.params, checked, memory, self.spec, np)

    def logits(self, obs: Mapping[str, np.ndarray], memory: np.ndarray | None = None) -> np.ndarray:
        """The action logits (..., A) (`step`'s), with a first decision's memory unless one is given."""
        lead = np.shape(obs["nav"])[:-1] if isinstance(obs, Mapping) and "nav" in obs else ()
        return self.step(obs, self.initial_memory(lead) if memory is None else memory)[0]

    def act(self, obs: Mapping[str, np.ndarray], memory: np.ndarray | None = None) -> np.ndarray:
        """The action id(s): the largest logit (`logits`)."""
        return np.argmax(self.logits(obs, memory), axis=-1)


def checked_observation(obs: Mapping[str, Any], spec: LanderSpec) -> dict[str, np.ndarray]:
    """The observation's entries the lander reads, as float32 arrays sharing their leading (batch) axes; TypeError or
    ValueError naming the entry that does not fit `spec`."""
    if not isinstance(obs, Mapping):
        raise TypeError(f"observation must be a mapping of {(*MODALITIES, 'mask', 'nav')}, got {type(obs).__name__}")
    shapes = {"rgb": spec.rgb_shape, "thermal": spec.thermal_shape, "lidar": spec.lidar_shape,
              "mask": (len(MODALITIES),), "nav": (spec.nav_dim,)}
    out, lead = {}, None
    for key, shape in shapes.items():
        if key not in obs:
            raise ValueError(f"observation has no '{key}'")
        value = np.asarray(obs[key])
        if value.dtype.kind not in "fiub":
            raise TypeError(f"observation '{key}' must be real numbers, got dtype {value.dtype}")
        if value.ndim < len(shape) or value.shape[value.ndim - len(shape):] != shape:
            raise ValueError(f"observation '{key}' has shape {value.shape}; expected (..., {', '.join(map(str, shape))})")
        if lead is not None and value.shape[: value.ndim - len(shape)] != lead:
            raise ValueError(f"observation '{key}' has batch shape {value.shape[: value.ndim - len(shape)]}; "
                             f"the others have {lead}")
        lead = value.shape[: value.ndim - len(shape)]
        out[key] = value.astype(np.float32)
        if not np.all(np.isfinite(out[key])):
            raise ValueError(f"observation '{key}' has non-finite values")
    return out


def _header(spec: LanderSpec) -> dict[str, np.ndarray]:
    """The file's kind, format version and spec."""
    header = {"format_version": np.asarray(LANDER_FORMAT_VERSION, np.int64), "kind": np.asarray("lander")}
    return header | {k: np.asarray(v) for k, v in dataclasses.asdict(spec).items()}


def _validated(arrays: Mapping[str, np.ndarray], where: str) -> tuple[LanderSpec, dict[str, np.ndarray]]:
    """(spec, float32 weights) checked against the format; ValueError otherwise."""

    def fail(msg: str) -> NoReturn:
        raise ValueError(f"{where}: {msg}")

    kind = np.asarray(arrays.get("kind", ""))
    if kind.shape != () or str(kind) != "lander":
        fail(f"kind is {kind!r}; a lander file says 'lander'")
    version = np.asarray(arrays.get("format_version", -1))
    if version.shape != () or version.dtype.kind not in "iu" or int(version) not in READABLE_VERSIONS:
        fail(f"format_version is {version!r}; this reader understands {READABLE_VERSIONS}")
    fields = dataclasses.fields(LanderSpec)
    if int(version) == 1:
        arrays = {"memory": np.asarray(0)} | dict(arrays)
    try:
        spec = LanderSpec(**{f.name: _spec_value(arrays[f.name], f.type) for f in fields})
        if not 0 <= spec.memory < len(MEMORY_KINDS):
            raise ValueError(f"memory is {spec.memory}; one of 0-{len(MEMORY_KINDS) - 1} ({', '.join(MEMORY_KINDS)})")
        width, actions = arrays["final_ln_g"].shape[0], arrays["policy_b2"].shape[0]
        mlp, layers = arrays["l0_b1"].shape[0], layer_count(arrays)
        shapes = weight_shapes(spec, width, mlp, layers, actions)
    except (KeyError, TypeError, ValueError, IndexError) as e:
        fail(f"not a consistent lander ({type(e).__name__}: {e})")
    shapes |= {"nav_mean": (spec.nav_dim,), "nav_std": (spec.nav_dim,)}
    if spec.heads < 1 or width % spec.heads:
        fail(f"{spec.heads} heads do not divide the width {width}")
    names = {f.name for f in fields} | {"kind", "format_version"}
    extra = sorted(arrays.keys() - shapes.keys() - names)
    if extra:
        fail(f"unexpected key(s) {extra}")
    params = {}
    for key, shape in shapes.items():
        value = np.asarray(arrays[key]) if key in arrays else fail(f"missing key '{key}'")
        if value.dtype.kind not in "fiu" or value.shape != shape:
            fail(f"'{key}' is {value.dtype}{list(value.shape)}; expected a real {list(shape)}")
        if not np.all(np.isfinite(value)):
            fail(f"'{key}' has non-finite values")
        params[key] = value.astype(np.float32)
    if np.any(params["nav_std"] <= 0.0):
        fail("'nav_std' must be > 0")
    return spec, params


def _spec_value(value: np.ndarray, kind: str) -> Any:
    """A `LanderSpec` field from its stored array (`kind`: the field's annotation)."""
    if kind.startswith("tuple"):
        return tuple(int(v) for v in np.asarray(value).reshape(-1))
    return int(value) if kind == "int" else float(value)
