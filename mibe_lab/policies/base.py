"""What every policy provides: ``reset`` at episode start and a batched ``act``.

Policies see the world-frame state arrays of ``mibe_lab.frames`` and return world-frame robot
velocities; learned policies convert to the robot-centric frame themselves (one shared transform).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class Policy(Protocol):
    """A batched robot policy."""

    name: str

    def reset(self, batch_size: int, indices: np.ndarray | None = None) -> None:
        """Forget per-episode memory (e.g. a GRU hidden state) for ``indices`` (default: all)."""

    def act(self, robot: np.ndarray, humans: np.ndarray) -> np.ndarray:
        """Robot velocities ``(B, 2)`` (m/s, world frame) for states ``(B, 9)``, ``(B, N, 5)``."""
