"""Pure-JAX agents: networks, Adam, replay buffer, SAC, export and numpy inference.

This file imports nothing, so that `agents.inference` (numpy only) loads without JAX.
"""
