"""Small pieces the method files share: joint states, node graphs, masked softmax, embeddings.

* ``joint_state``: CrowdNav's per-human input ``[robot, human_i]`` (CADRL, LSTM-RL, SARL).
* ``node_mask`` and ``NodeEmbedding``: the graph of RGL, SG-DQN and MIBE's ablation, node 0 the
  robot and nodes 1..N the humans, every node embedded into one common width so that nodes can be
  compared and mixed.
* ``masked_softmax``: a softmax over present entries only, safe when none is present.
"""

from __future__ import annotations

import torch
from torch import nn

from mibe_lab.nets.base import mlp
from mibe_lab.state import HUMAN_FEATURES, ROBOT_FEATURES

ROBOT_IN = len(ROBOT_FEATURES)
HUMAN_IN = len(HUMAN_FEATURES)


def joint_state(robot: torch.Tensor, humans: torch.Tensor) -> torch.Tensor:
    """``[robot, human_i]`` for every human: ``(..., 6)``, ``(..., N, 7)`` -> ``(..., N, 13)``."""
    expanded = robot.unsqueeze(-2).expand(*humans.shape[:-1], robot.shape[-1])
    return torch.cat([expanded, humans], -1)


def node_mask(mask: torch.Tensor | None) -> torch.Tensor | None:
    """Human mask ``(..., N)`` -> node mask ``(..., N + 1)``; the robot node is always present."""
    if mask is None:
        return None
    return torch.cat([mask.new_ones(*mask.shape[:-1], 1), mask], -1)


def masked_softmax(scores: torch.Tensor, mask: torch.Tensor | None, dim: int = -1) -> torch.Tensor:
    """Softmax of ``scores`` over the entries where ``mask`` (broadcastable) is True.

    Masked entries get weight exactly 0; a slice with no present entry is all 0 (not nan).
    """
    if mask is None:
        return torch.softmax(scores, dim)
    mask = mask.expand_as(scores)
    scores = scores.masked_fill(~mask, float("-inf"))
    # an all-masked slice would be softmax(-inf, ...) = nan: give it finite scores, zero it after
    scores = scores.masked_fill(~mask.any(dim, keepdim=True), 0.0)
    return torch.softmax(scores, dim) * mask


def masked_mean(values: torch.Tensor, mask: torch.Tensor | None, dim: int = -2) -> torch.Tensor:
    """Mean of ``values (..., N, D)`` over present rows (``mask (..., N)``); 0 if none is present."""
    if mask is None:
        return values.mean(dim)
    weights = mask.to(values.dtype).unsqueeze(-1)
    return (values * weights).sum(dim) / weights.sum(dim).clamp(min=1.0)


class NodeEmbedding(nn.Module):
    """Robot and humans into one node width: two MLPs (different input widths), ReLU after each.

    Args:
        dims: hidden and output widths of both MLPs, e.g. ``(64, 32)`` (RGL, SG-D3QN).
        robot_dim: robot feature width (6).
        human_dim: human feature width (7).
    """

    def __init__(self, dims: tuple[int, ...], robot_dim: int = ROBOT_IN, human_dim: int = HUMAN_IN) -> None:
        super().__init__()
        self.dim = dims[-1]
        self.robot = mlp([robot_dim, *dims], last_activation=True)
        self.human = mlp([human_dim, *dims], last_activation=True)

    def forward(self, robot: torch.Tensor, humans: torch.Tensor) -> torch.Tensor:
        """``(..., 6)``, ``(..., N, 7)`` -> nodes ``(..., N + 1, dim)``, robot first."""
        return torch.cat([self.robot(robot).unsqueeze(-2), self.human(humans)], -2)
