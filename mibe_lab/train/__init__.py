"""Training: replay with history windows, imitation warm start, DQN, checkpoints and resume."""
