"""The SAC stabiliser's learner (`learner`: networks, losses, one update), its replay buffer and its training loop."""
