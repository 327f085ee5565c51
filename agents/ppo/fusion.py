"""The lander's multimodal Transformer in JAX: parameters, the deployed policy head and the training-only heads.

The forward pass is `agents.lander_inference.lander_latent` run with jax.numpy (the one
the numpy lander runs), in full float32 (`default_matmul_precision("highest")`, so a
GPU does not round the matmuls to TF32 and the trained lander is the exported one).

Parameters: {"encoder": the exported weights (a flat dict, the file's names),
"value": MLP layers, "aux": MLP layers}. Training-only, never exported:
- the value head reads the latent and the env's privileged truth (an asymmetric critic,
  Pinto et al. 2018: the pad's offset and velocities, the distance, the episode time);
- the auxiliary head predicts from the latent alone whether each modality sees the pad
  (3 logits), the pad's offset in the heading frame (3, m / `AUX_OFFSET_SCALE`) and the
  UAV's velocity relative to the pad there (3, m/s / `AUX_VELOCITY_SCALE`; a lander with
  memory only): the paper's perception module is a detector, and this makes the latent
  carry one; the velocity is what only the memory (the previous latent or frames) can
  tell, so it makes the latent carry the pad's motion too.

Init: LeCun-uniform weights (`agents.core.networks`), zero biases, unit LayerNorm gains,
position and modality embeddings N(0, 0.02), the memory's embedding zero (the latent's, and
the frames' change rows of each patch embedding: `fusion_init`);
the policy head's last layer is scaled down (`networks.HEAD_SCALE`) so an untrained
lander starts near uniform over the actions.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import jax
import jax.numpy as jnp

from agents.core.networks import HEAD_SCALE, mlp_apply, mlp_init
from agents.lander_inference import MODALITIES, LanderSpec, lander_latent, memory_size, policy_head, weight_shapes

Array = jax.Array
Params = dict[str, Any]

AUX_OUTPUTS = 6  # per modality "sees the pad" logits (3), the pad's offset (3); with memory 3 more (`aux_outputs`)
AUX_OFFSET_SCALE = 5.0  # m: the offset target is divided by this (starts lie 2-8 m out, 6-12 m up)
AUX_VELOCITY_SCALE = 1.0  # m/s: the relative velocity's target is divided by this (the fast moves are 1 m/s)
EMBED_STD = 0.02


@jax.tree_util.register_static
@dataclasses.dataclass(frozen=True)
class FusionConfig:
    """The lander network's sizes (hashable, static under jit)."""

    spec: LanderSpec = LanderSpec()
    width: int = 32
    mlp: int = 64
    layers: int = 2
    critic_hidden: tuple[int, ...] = (64, 64)
    privileged_dim: int = 11

    @property
    def aux_outputs(self) -> int:
        """The auxiliary head's outputs: `AUX_OUTPUTS`, and the relative velocity's 3 with memory."""
        return AUX_OUTPUTS + 3 * (self.spec.memory_kind != "none")

    @property
    def memory_size(self) -> int:
        """The lander's memory per env (`agents.lander_inference.memory_size`)."""
        return memory_size(self.spec, self.width)


def fusion_init(key: Array, action_count: int, config: FusionConfig = FusionConfig()) -> Params:
    """Fresh parameters for `action_count` discrete actions."""
    shapes = weight_shapes(config.spec, config.width, config.mlp, config.layers, action_count)
    keys = dict(zip(shapes, jax.random.split(key, len(shapes) + 2)))
    k_value, k_aux = jax.random.split(jax.random.fold_in(key, 1))

    def init(name: str, shape: tuple[int, ...]) -> Array:
        if name.endswith("_g"):
            return jnp.ones(shape, jnp.float32)
        if name.startswith(("pos_", "modality")):
            return EMBED_STD * jax.random.normal(keys[name], shape, jnp.float32)
        if len(shape) == 1 or name == "embed_memory_w":
            # the memory's embedding starts at zero (a constant token), so a fresh lander is the memoryless one and
            # learns what to recall: the gradient reaches it through the remembered latent (a "zero convolution")
            return jnp.zeros(shape, jnp.float32)
        scale = HEAD_SCALE if name == "policy_w2" else 1.0
        patch_embedding = name in {f"embed_{modality}_w" for modality in MODALITIES}
        rows = shape[0] // 2 if config.spec.memory_kind == "frames" and patch_embedding else shape[0]
        limit = scale * (3.0 / rows) ** 0.5
        weights = jax.random.uniform(keys[name], (rows, *shape[1:]), jnp.float32, -limit, limit)
        # the frames' change rows start at zero too, as the latent memory's embedding: read once learned
        return jnp.concatenate([weights, jnp.zeros((shape[0] - rows, *shape[1:]), jnp.float32)])

    return {
        "encoder": {name: init(name, shape) for name, shape in shapes.items()},
        "value": mlp_init(k_value, (config.width + config.privileged_dim, *config.critic_hidden, 1)),
        "aux": mlp_init(k_aux, (config.width, config.width, config.aux_outputs)),
    }


def encoder_weights(params: Params, nav_mean: Array, nav_std: Array) -> dict[str, Array]:
    """The exported weights: the encoder's and the navigation normaliser's (mean and std)."""
    return params["encoder"] | {"nav_mean": nav_mean, "nav_std": nav_std}


def latent(params: Params, obs: Mapping[str, Array], memory: Array, nav_mean: Array, nav_std: Array,
           config: FusionConfig) -> Array:
    """The fused latent (..., width) of a (batched) `nest_landing` observation and the lander's memory (what the
    previous decision left, `agents.lander_inference.remembered`: zeros at an episode's first, (..., 0) without one)."""
    with jax.default_matmul_precision("highest"):
        return lander_latent(encoder_weights(params, nav_mean, nav_std), obs, memory, config.spec, jnp)


def heads(params: Params, z: Array, privileged: Array) -> tuple[Array, Array, Array]:
    """(action logits (..., A), value (...), aux (..., `FusionConfig.aux_outputs`)) from the latent and the
    normalised truth."""
    with jax.default_matmul_precision("highest"):
        logits = policy_head(params["encoder"], z, jnp)
        value = mlp_apply(params["value"], jnp.concatenate([z, privileged], axis=-1), "silu")[..., 0]
        aux = mlp_apply(params["aux"], z, "silu")
    return logits, value, aux


def privileged_features(truth: Mapping[str, Array], time: Array) -> Array:
    """The critic's privileged input (..., 11): pad offset, relative and pad velocity, distance, time (raw)."""
    return jnp.concatenate(
        [truth["pad_offset"], truth["rel_vel"], truth["pad_vel"], truth["distance"][..., None], time[..., None]], axis=-1
    ).astype(jnp.float32)


__all__ = ["AUX_OFFSET_SCALE", "AUX_OUTPUTS", "AUX_VELOCITY_SCALE", "FusionConfig", "encoder_weights", "fusion_init",
           "heads", "latent", "privileged_features"]
