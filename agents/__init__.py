"""Pure-JAX agents: the SAC stabiliser, the PPO lander (a multimodal Transformer), Adam, checkpoints, export and
numpy inference.

This file imports nothing, so that `agents.inference` (numpy only) loads without JAX.
"""
