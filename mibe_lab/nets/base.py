"""What every network sees and returns: the shared contract of ``mibe_lab.nets``.

Inputs are always the robot-centric features of ``mibe_lab.state.robot_centric`` as float32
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

from mibe_lab.sim.actions import NUM_ACTIONS
from mibe_lab.state import robot_centric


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
        raise ValueError(
            f"human features have shape {tuple(humans.shape)}; expected (B, T, N, 7) "
            f"with (B, T) = {tuple(robot.shape[:2])}"
        )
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

    def __init__(
        self, in_dim: int, hidden: tuple[int, ...] = (128, 128), num_actions: int = NUM_ACTIONS
    ) -> None:
        super().__init__()
        self.value = mlp([in_dim, *hidden, 1])
        self.advantage = mlp([in_dim, *hidden, num_actions])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``(..., in_dim) -> (..., num_actions)``."""
        advantage = self.advantage(x)
        return self.value(x) + advantage - advantage.mean(-1, keepdim=True)


def prepare_inputs(
    robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor | None
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Validate the contract and make padding harmless.

    Args:
        robot: ``(B, T, 6)`` robot features (float32).
        humans: ``(B, T, N, 7)`` human features (float32).
        mask: ``(B, T, N)`` True for present humans (any dtype; read as bool), or None.

    Returns:
        ``(humans, mask)``: human features with padded rows set to 0 (they may hold garbage, even
        inf/nan, which must not reach any arithmetic) and the mask as bool, or None when every
        human is present (networks skip the masking work then).
    """
    check_inputs(robot, humans, mask)
    if robot.dtype != torch.float32 or humans.dtype != torch.float32:
        raise ValueError(
            f"features must be float32 (got robot {robot.dtype}, humans "
            f"{humans.dtype}); build them with featurize or call .float()"
        )
    if mask is None:
        return humans, None
    mask = mask.bool()
    # where, not multiply: 0 * inf is nan
    return torch.where(mask[..., None], humans, torch.zeros((), dtype=humans.dtype)), mask


class ValueNetwork(nn.Module):
    """State-value networks (CADRL, LSTM-RL, SARL): ``value(robot, humans, mask) -> (B, T)``.

    Every time step is an independent state (no memory); ``forward`` is ``value``.
    """

    kind = "value"
    recurrent = False

    def value(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        """State values ``(B, T)`` of ``robot (B, T, 6)``, ``humans (B, T, N, 7)``."""
        raise NotImplementedError

    def forward(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Alias of ``value``."""
        return self.value(robot, humans, mask)


class QNetwork(nn.Module):
    """Action-value networks (RGL, SG-DQN, MIBE): ``q_values(...) -> (q (B, T, 81), hidden)``.

    ``forward`` is ``q_values``. Non-recurrent networks take ``hidden=None`` and return None.
    """

    kind = "q"
    recurrent = False
    num_actions = NUM_ACTIONS

    def q_values(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor | None = None,
        hidden: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Q values ``(B, T, 81)`` (robot-centric action indices) and the memory after step T."""
        raise NotImplementedError

    def forward(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor | None = None,
        hidden: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Alias of ``q_values``."""
        return self.q_values(robot, humans, mask, hidden)

    def final_q(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Q ``(B, 81)`` at the last step of a window whose memory starts at its first step.

        This is what the window memory acts on (``QPlanningPolicy(memory="window")``) and what
        training regresses; a memoryless network only needs the last step.
        """
        q, _ = self.q_values(robot[:, -1:], humans[:, -1:], None if mask is None else mask[:, -1:])
        return q[:, 0]

    def memory_after(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor | None = None,
        hidden: torch.Tensor | None = None,
    ) -> torch.Tensor | None:
        """The memory after a window ``(B, T, ...)`` (None for memoryless networks)."""
        self._check_no_memory(hidden)
        return None

    def _check_no_memory(self, hidden: torch.Tensor | None) -> None:
        """A memoryless network given a memory: the caller expects recurrence it does not have."""
        if hidden is not None:
            raise ValueError(f"{type(self).__name__} is not recurrent; pass hidden=None")
