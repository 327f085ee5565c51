"""Export trained agents to their numpy policy files: the stabiliser's actor (`agents.inference`) and the lander
(`agents.lander_inference`).

The stabiliser:

Only the deterministic path is exported: the torso layers and the mean head, so
the file holds a plain MLP obs_dim -> hidden... -> action_dim (the paper's
10 -> 128 -> 128 -> 64 -> 64 -> 2) whose tanh output is the action in (-1, 1),
rescaled to [action_low, action_high]. The normaliser goes in as the mean and the
floored std that `agents.core.normalizer.normalize` divides by.
"""

import jax
import numpy as np

from agents.core import networks
from agents.core.normalizer import NormalizerState, std
from agents.inference import Policy
from agents.lander_inference import LanderPolicy
from agents.ppo.fusion import FusionConfig, encoder_weights


def _f32(x: float | jax.Array) -> np.ndarray:
    return np.asarray(x, np.float32)


def actor_policy(
    actor: networks.Params,
    normalizer: NormalizerState,
    activation: str,
    obs_clip: float,
    action_low: float | jax.Array = -1.0,
    action_high: float | jax.Array = 1.0,
    base: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> Policy:
    """The numpy `Policy` computing the actor's deterministic action for raw observations (a residual on the linear
    base controller `base` = (A, B, C) of `agents.inference`'s format, if given)."""
    layers = [*actor["torso"], actor["mean"]]
    return Policy.from_parts(
        weights=[_f32(layer["w"]) for layer in layers],
        biases=[_f32(layer["b"]) for layer in layers],
        activation=activation,
        obs_mean=_f32(normalizer.mean),
        obs_std=_f32(std(normalizer)),
        obs_clip=float(obs_clip),
        action_low=_f32(action_low),
        action_high=_f32(action_high),
        base=base,
    )


def lander_policy(params: dict, nav_norm: NormalizerState, config: FusionConfig) -> LanderPolicy:
    """The numpy `LanderPolicy` of the lander's encoder and policy head (the training-only heads stay behind)."""
    weights = encoder_weights(params, nav_norm.mean, std(nav_norm))
    return LanderPolicy.from_parts(config.spec, {k: np.asarray(v, np.float32) for k, v in weights.items()})
