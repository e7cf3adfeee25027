"""What both learned policies share: epsilon-greedy exploration, the decision record, masks.

``EpsilonGreedy`` holds the seeded exploration generator (with probability ``epsilon`` an action
uniform over the 81), ``last_decision`` and the live-row split; ``as_mask`` reads a ``(B, N)`` mask
of present humans for the networks.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from mibe_lab.policies.base import Decision
from mibe_lab.sim.actions import NUM_ACTIONS


def as_mask(mask: np.ndarray | None, humans: Any, device: torch.device) -> torch.Tensor | None:
    """A ``(B, N)`` bool tensor of present humans, or None for none given or all present."""
    if mask is None:
        return None
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != tuple(humans.shape[:2]):
        want = tuple(humans.shape[:2])
        raise ValueError(f"mask has shape {mask.shape}; expected {want} (B, N) like humans")
    return None if mask.all() else torch.as_tensor(mask, device=device)


def net_device(net: Any) -> torch.device:
    """The device of ``net``'s parameters (CPU for a network without any)."""
    params = list(net.parameters()) if isinstance(net, torch.nn.Module) else []
    return params[0].device if params else torch.device("cpu")


class EpsilonGreedy:
    """Shared epsilon-greedy bookkeeping (seeded generator, ``last_decision``)."""

    frame = "world"
    """How this policy's action indices are read (``Decision.frame``)."""

    def __init__(self, epsilon: float, seed: int) -> None:
        if not 0.0 <= epsilon <= 1.0:
            raise ValueError(f"epsilon={epsilon!r}; allowed: 0 <= epsilon <= 1")
        self.epsilon = epsilon
        self.rng = np.random.default_rng(seed)
        self.last_decision = self._decision(np.zeros((0, 2)), np.zeros(0, np.int64), np.zeros(0, np.float32))

    def _decision(
        self, velocity: np.ndarray, action: np.ndarray, value: np.ndarray, margin: np.ndarray | None = None
    ) -> Decision:
        margin = np.full(len(action), np.inf) if margin is None else np.asarray(margin, dtype=float)
        return Decision(velocity, np.asarray(action, dtype=np.int64), value, self.frame, margin)

    def _on_live(
        self, decide: Any, robot: np.ndarray, humans: np.ndarray, live: np.ndarray, mask: np.ndarray | None
    ) -> Decision:
        """``decide`` on the live rows; the others stop (action 0, value NaN)."""
        idx = np.nonzero(live)[0]
        velocity, action = np.zeros((len(robot), 2)), np.zeros(len(robot), dtype=np.int64)
        value = np.full(len(robot), np.nan, dtype=np.float32)
        margin = np.full(len(robot), np.nan)
        if len(idx):
            inner = decide(robot[idx], humans[idx], None, None if mask is None else mask[idx])
            velocity[idx], action[idx], value[idx] = inner.velocity, inner.action, inner.value
            margin[idx] = inner.margin
        return self._decision(velocity, action, value, margin)

    def act(
        self,
        robot: np.ndarray,
        humans: np.ndarray,
        live: np.ndarray | None = None,
        mask: np.ndarray | None = None,
    ) -> np.ndarray:
        """World velocities ``(B, 2)`` of ``decide``; ``mask`` ``(B, N)`` marks the humans present."""
        return self.decide(robot, humans, live, mask).velocity

    def rng_state(self) -> dict:
        """The exploration generator's state (saved in checkpoints for exact resume)."""
        return self.rng.bit_generator.state

    def set_rng_state(self, state: dict) -> None:
        """Restore a state from ``rng_state``."""
        self.rng.bit_generator.state = state

    def _explore(self, greedy: np.ndarray) -> np.ndarray:
        """Replace each greedy action by a uniform one with probability ``epsilon``."""
        if self.epsilon <= 0.0:
            return greedy
        random = self.rng.integers(0, NUM_ACTIONS, greedy.shape[0])
        return np.where(self.rng.random(greedy.shape[0]) < self.epsilon, random, greedy)
