"""What every network sees and returns: the shared contract of ``mibe_lab.nets``.

Inputs are always the robot-centric features of ``mibe_lab.frames.robot_centric`` as float32
tensors, optionally with a time axis:

* ``robot``: ``(B, T, 6)`` = dg, v_pref, theta, radius, vx, vy
* ``humans``: ``(B, T, N, 7)`` = px, py, vx, vy, radius, da, radius_sum
* ``mask``: ``(B, T, N)`` bool, True where a human is present (None = all present)

Two kinds of network:

* ``ValueNetwork`` (CADRL, LSTM-RL, SARL): ``value(robot, humans, mask) -> (B, T)`` state values;
  the policy looks one step ahead over the 81 actions (CrowdNav).
* ``QNetwork`` (RGL, SG-DQN, MIBE): ``q_values(robot, humans, mask, hidden) -> (q (B, T, 81),
  hidden)``. Actions are indexed in the **robot-centric frame** (heading ``j`` is the angle
  ``2 pi j / 16`` from the goal direction; ``mibe_lab.sim.actions`` defines speeds), so that
  ``Q`` does not depend on the scene's orientation. Recurrent networks (MIBE's GRU) take and return
  a hidden state ``(B, N + 1, H)``; others return ``None``. A window of T steps is processed in
  order; ``hidden`` is the memory before its first step (None = zeros, an episode start).

``featurize`` turns world-frame simulator arrays into these tensors.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch
from torch import nn

from mibe_lab.frames import robot_centric
from mibe_lab.sim.actions import NUM_ACTIONS


class Features(NamedTuple):
    """Robot-centric network inputs (float32 tensors); see the module docstring for shapes."""

    robot: torch.Tensor
    humans: torch.Tensor
    mask: torch.Tensor | None = None


def featurize(robot: Any, humans: Any, mask: Any = None) -> Features:
    """World states ``(B, 9)``, ``(B, N, 5)`` (numpy or torch) -> ``Features`` without time axis."""
    r, h = robot_centric(robot, humans)
    r = torch.as_tensor(np.asarray(r) if isinstance(r, np.ndarray) else r, dtype=torch.float32)
    h = torch.as_tensor(np.asarray(h) if isinstance(h, np.ndarray) else h, dtype=torch.float32)
    m = None if mask is None else torch.as_tensor(mask, dtype=torch.bool)
    return Features(r, h, m)


def check_inputs(robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor | None) -> None:
    """Raise ``ValueError`` unless shapes follow the contract ``(B, T, 6)``, ``(B, T, N, 7)``."""
    if robot.dim() != 3 or robot.shape[-1] != 6:
        raise ValueError(f"robot features have shape {tuple(robot.shape)}; expected (B, T, 6)")
    if humans.dim() != 4 or humans.shape[-1] != 7 or humans.shape[:2] != robot.shape[:2]:
        raise ValueError(f"human features have shape {tuple(humans.shape)}; expected (B, T, N, 7) "
                         f"with (B, T) = {tuple(robot.shape[:2])}")
    if mask is not None and tuple(mask.shape) != tuple(humans.shape[:3]):
        raise ValueError(f"mask has shape {tuple(mask.shape)}; expected {tuple(humans.shape[:3])}")


def mlp(sizes: list[int], last_activation: bool = False) -> nn.Sequential:
    """Linear layers of the given widths with ReLUs between (and after the last if asked)."""
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(nn.Linear(a, b))
        if i < len(sizes) - 2 or last_activation:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class DuelingHead(nn.Module):
    """Dueling Q head: ``Q = V + A - mean_a A``, the mean taken per sample (not over the batch).

    Args:
        in_dim: input feature width.
        hidden: hidden widths of both streams.
        num_actions: number of actions (81).
    """

    def __init__(self, in_dim: int, hidden: tuple[int, ...] = (128, 128),
                 num_actions: int = NUM_ACTIONS) -> None:
        super().__init__()
        self.value = mlp([in_dim, *hidden, 1])
        self.advantage = mlp([in_dim, *hidden, num_actions])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``(..., in_dim) -> (..., num_actions)``."""
        advantage = self.advantage(x)
        return self.value(x) + advantage - advantage.mean(-1, keepdim=True)
