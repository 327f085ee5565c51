"""Pure-JAX agents, by concern: `sac` (the stabiliser's learner and loop), `ppo` (the lander's: a multimodal
Transformer trained with PPO), `core` (what both share: Adam, normalisers, networks, checkpoints); at the top, what
runs a trained policy: the export, numpy inference (`inference`, `lander_inference`) and the JAX policies eval.py runs
(`jax_policy`).

This file imports nothing, so that `agents.inference` (numpy only) loads without JAX.
"""
