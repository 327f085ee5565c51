"""The PPO lander's learner: the multimodal fusion network's JAX side (`fusion`), the PPO loss with GAE (`loss`) and
its training loop (`train`)."""
