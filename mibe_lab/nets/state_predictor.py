"""The environment model of the planners: every human's next state from the current crowd.

Humans cannot see the robot (the invisible-robot setting), so their next states depend on the crowd
alone and the robot is not an input. Both predictors integrate as the simulator does,

    v_i' = predicted velocity,    p_i' = p_i + v_i' dt,    r_i' = r_i,

and work on world-frame states ``(B, N, 5)`` = px, py, vx, vy, radius.

* ``ConstantVelocityPredictor``: ``v_i' = v_i``, CrowdNav's propagation for the value-lookahead
  methods and the baseline a learned model must beat.
* ``StatePredictor``: ``v_i' = v_i + Delta_i`` with ``Delta_i`` from a small attention model over
  the other humans. Its inputs are translation invariant: for each ordered pair the relative
  position ``p_j - p_i``, relative velocity ``v_j - v_i``, distance and radius sum, and for each
  human its own velocity, speed and radius, never an absolute position. Messages from neighbours
  are pooled by a softmax over present neighbours ``j != i`` (a human alone gets a zero message):

      m_ij = MLP_e([p_j - p_i, v_j - v_i, |p_j - p_i|, r_i + r_j])     6 -> 64 -> 64
      w_ij = softmax_j(a . m_ij),   c_i = sum_j w_ij m_ij
      Delta_i = MLP_n([v_i, |v_i|, r_i, c_i])                        68 -> 64 -> 64 -> 2

Padded humans (``mask`` False) send no messages and are returned unchanged. ``loss`` is the mean
squared error over present humans and the four coordinates ``px, py, vx, vy``.
"""

from __future__ import annotations

import torch
from torch import nn

from mibe_lab.nets.base import mlp
from mibe_lab.nets.layers import masked_softmax
from mibe_lab.state import HUMAN_DIM

DT = 0.25
"""Default step, s (CrowdNav)."""
HIDDEN = 64
"""Width of the message and node MLPs."""


def prediction_loss(
    predicted: torch.Tensor, target: torch.Tensor, mask: torch.Tensor | None = None
) -> torch.Tensor:
    """MSE of positions and velocities over present humans: ``(B, N, 5)`` x 2 -> scalar."""
    error = (predicted[..., :4] - target[..., :4]) ** 2  # (B, N, 4)
    if mask is None:
        return error.mean()
    weights = mask.to(error.dtype).unsqueeze(-1)
    # where, not multiply: padded targets may hold garbage (inf * 0 = nan)
    return torch.where(weights > 0, error, 0.0).sum() / (4 * weights.sum()).clamp(min=1.0)


class HumanPredictor(nn.Module):
    """What both predictors share: ``dt``, input checks, the integration step and ``loss``.

    Args:
        dt: step length, s.
    """

    def __init__(self, dt: float = DT) -> None:
        super().__init__()
        if not dt > 0:
            raise ValueError(f"dt={dt!r}; must be > 0")
        self.dt = float(dt)

    def next_velocity(self, humans: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        """Predicted velocities ``(B, N, 2)`` of humans ``(B, N, 5)`` (padded rows are 0)."""
        raise NotImplementedError

    def forward(self, humans: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
        """Next world states.

        Args:
            humans: ``(B, N, 5)`` world human states.
            mask: ``(B, N)`` True for present humans, or None.

        Returns:
            ``(B, N, 5)`` predicted states after one step; padded rows unchanged.
        """
        _check(humans, mask)
        if mask is not None:
            mask = mask.bool()
            clean = torch.where(mask[..., None], humans, torch.zeros((), dtype=humans.dtype))
        else:
            clean = humans
        velocity = self.next_velocity(clean, mask)
        position = clean[..., :2] + velocity * self.dt
        predicted = torch.cat([position, velocity, clean[..., 4:5]], -1)
        return predicted if mask is None else torch.where(mask[..., None], predicted, humans)

    def loss(
        self, humans: torch.Tensor, next_humans_true: torch.Tensor, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``prediction_loss`` of ``self(humans, mask)`` against the true next states ``(B, N, 5)``."""
        if tuple(next_humans_true.shape) != tuple(humans.shape):
            raise ValueError(
                f"next_humans_true has shape {tuple(next_humans_true.shape)}; expected {tuple(humans.shape)}"
            )
        return prediction_loss(self(humans, mask), next_humans_true, None if mask is None else mask.bool())


class ConstantVelocityPredictor(HumanPredictor):
    """Every human keeps its velocity (CrowdNav's propagation); no parameters."""

    def next_velocity(self, humans: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        """``v_i' = v_i``, ``(B, N, 2)``."""
        return humans[..., 2:4]


class StatePredictor(HumanPredictor):
    """Learned velocity change from a translation-invariant attention model over humans.

    Args:
        dt: step length, s.
        hidden: width of the message and node MLPs.
    """

    def __init__(self, dt: float = DT, hidden: int = HIDDEN) -> None:
        super().__init__(dt)
        self.message = mlp([6, hidden, hidden], last_activation=True)
        self.score = nn.Linear(hidden, 1, bias=False)
        self.update = mlp([4 + hidden, hidden, hidden, 2])

    def next_velocity(self, humans: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        """``v_i + Delta_i``, ``(B, N, 2)``."""
        position, velocity, radius = humans[..., :2], humans[..., 2:4], humans[..., 4:5]
        # pair (i, j) holds j seen from i
        offset = position.unsqueeze(-3) - position.unsqueeze(-2)  # (B, N, N, 2)
        relative_velocity = velocity.unsqueeze(-3) - velocity.unsqueeze(-2)
        distance = torch.linalg.vector_norm(offset, dim=-1, keepdim=True)
        radius_sum = radius.unsqueeze(-3) + radius.unsqueeze(-2)
        messages = self.message(torch.cat([offset, relative_velocity, distance, radius_sum], -1))
        n = humans.shape[-2]
        neighbours = ~torch.eye(n, dtype=torch.bool, device=humans.device)
        if mask is not None:
            neighbours = neighbours & mask.unsqueeze(-1) & mask.unsqueeze(-2)
        weights = masked_softmax(self.score(messages).squeeze(-1), neighbours)  # (B, N, N)
        context = (weights.unsqueeze(-1) * messages).sum(-2)
        speed = torch.linalg.vector_norm(velocity, dim=-1, keepdim=True)
        delta = self.update(torch.cat([velocity, speed, radius, context], -1))
        return velocity + delta


def _check(humans: torch.Tensor, mask: torch.Tensor | None) -> None:
    if humans.ndim != 3 or humans.shape[-1] != HUMAN_DIM:
        raise ValueError(f"humans have shape {tuple(humans.shape)}; expected (B, N, {HUMAN_DIM})")
    if mask is not None and tuple(mask.shape) != tuple(humans.shape[:2]):
        raise ValueError(f"mask has shape {tuple(mask.shape)}; expected {tuple(humans.shape[:2])}")
