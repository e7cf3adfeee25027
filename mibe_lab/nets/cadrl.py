"""CADRL (Chen et al. 2017) as CrowdNav runs it with many humans.

CADRL's value network is a two-agent model: an MLP on the joint state of the robot and *one*
human,

    V(s_0, s_i) = MLP([s_0, s_i]),   widths 13 -> 150 -> 100 -> 100 -> 1   (CrowdNav sizes)

With several humans CrowdNav takes the most pessimistic pair,

    V(s_0, s_1..N) = min_i V(s_0, s_i),

so the robot acts as if the single most dangerous human were the only one. That is also why the
method ignores human-human interactions, the shortcoming the MIBE paper lists first.

Choices:

* **Padding.** The minimum runs over present humans only. A scene with no present human has no pair
  to evaluate, and no number would be honest (0 would be a value CrowdNav never trained for), so
  ``value`` raises ``ValueError`` for it (``needs_a_human``); the lookahead policy then shows it a
  standing human out of reach (``policies.learned.ValueLookaheadPolicy``).
"""

from __future__ import annotations

import torch

from mibe_lab.config import NetConfig
from mibe_lab.nets.base import ValueNetwork, mlp, prepare_inputs
from mibe_lab.nets.layers import HUMAN_IN, ROBOT_IN, joint_state

MLP_DIMS = (150, 100, 100, 1)
"""CrowdNav's CADRL value MLP."""


class CADRL(ValueNetwork):
    """Pairwise value MLP, minimum over humans.

    ``needs_a_human``: ``value`` needs at least one present human per sample.

    Args:
        config: unused (CADRL keeps CrowdNav's sizes); accepted for a uniform constructor.
        mlp_dims: widths of the value MLP after the 13 joint-state inputs.
    """

    needs_a_human = True

    def __init__(self, config: NetConfig | None = None, mlp_dims: tuple[int, ...] = MLP_DIMS) -> None:
        super().__init__()
        self.value_mlp = mlp([ROBOT_IN + HUMAN_IN, *mlp_dims])

    def pair_values(self, robot: torch.Tensor, humans: torch.Tensor) -> torch.Tensor:
        """``V(s_0, s_i)`` for every human: ``(B, T, 6)``, ``(B, T, N, 7)`` -> ``(B, T, N)``."""
        return self.value_mlp(joint_state(robot, humans)).squeeze(-1)

    def value(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``min_i V(s_0, s_i)`` over present humans, ``(B, T)``.

        Args:
            robot: ``(B, T, 6)`` robot features.
            humans: ``(B, T, N, 7)`` human features.
            mask: ``(B, T, N)`` True for present humans, or None.

        Returns:
            ``(B, T)`` state values.
        """
        humans, mask = prepare_inputs(robot, humans, mask)
        if humans.shape[2] == 0 or (mask is not None and not bool(mask.any(-1).all())):
            raise ValueError(
                "CADRL evaluates robot-human pairs: every sample needs at least one present human"
            )
        values = self.pair_values(robot, humans)
        if mask is not None:
            values = values.masked_fill(~mask, float("inf"))
        return values.amin(-1)
