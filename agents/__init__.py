"""Pure-JAX agents: networks, Adam, replay buffer, SAC, export and numpy inference."""
