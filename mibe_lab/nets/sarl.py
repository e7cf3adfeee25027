"""SARL (Chen et al. 2019): socially attentive value network, as CrowdNav's ``sarl``.

Each human is judged in the context of the whole crowd, and the crowd is summarised by an
attention-weighted sum (sizes are CrowdNav's):

    e_i     = MLP_1([s_0, s_i])                    13 -> 150 -> 100 (ReLU after)   pairwise embedding
    h_i     = MLP_2(e_i)                           100 -> 100 -> 50                 interaction feature
    e_m     = mean_j e_j                                                            global state
    alpha_i = softmax_i(MLP_att([e_i, e_m]))       200 -> 100 -> 100 -> 1           attention
    c       = sum_i alpha_i h_i                                                     crowd representation
    V       = MLP_3([s_0, c])                      56 -> 150 -> 100 -> 100 -> 1

Choices:

* **Padding.** The mean and the softmax run over present humans only, so padded humans have
  attention exactly 0. With no present human the crowd representation is 0.
* **Attention for plotting.** ``value_and_attention`` returns the weights ``alpha`` too
  (``(B, T, N)``, 0 for padded humans); ``value`` discards them.
"""

from __future__ import annotations

import torch

from mibe_lab.config import NetConfig
from mibe_lab.nets.base import ValueNetwork, mlp, prepare_inputs
from mibe_lab.nets.layers import HUMAN_IN, ROBOT_IN, joint_state, masked_mean, masked_softmax

MLP1_DIMS = (150, 100)
MLP2_DIMS = (100, 50)
ATTENTION_DIMS = (100, 100, 1)
MLP3_DIMS = (150, 100, 100, 1)


class SARL(ValueNetwork):
    """Pairwise embeddings, attention pooling with a global state, value MLP.

    Args:
        config: unused (SARL keeps CrowdNav's sizes); accepted for a uniform constructor.
    """

    def __init__(self, config: NetConfig | None = None) -> None:
        super().__init__()
        self.mlp1 = mlp([ROBOT_IN + HUMAN_IN, *MLP1_DIMS], last_activation=True)
        self.mlp2 = mlp([MLP1_DIMS[-1], *MLP2_DIMS])
        self.attention = mlp([2 * MLP1_DIMS[-1], *ATTENTION_DIMS])
        self.mlp3 = mlp([ROBOT_IN + MLP2_DIMS[-1], *MLP3_DIMS])

    def value_and_attention(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """State values and SARL's attention weights.

        Args:
            robot: ``(B, T, 6)`` robot features.
            humans: ``(B, T, N, 7)`` human features.
            mask: ``(B, T, N)`` True for present humans, or None.

        Returns:
            ``(value (B, T), alpha (B, T, N))``; rows of ``alpha`` sum to 1 over present humans.
        """
        humans, mask = prepare_inputs(robot, humans, mask)
        embedded = self.mlp1(joint_state(robot, humans))  # (B, T, N, 100)
        features = self.mlp2(embedded)  # (B, T, N, 50)
        global_state = masked_mean(embedded, mask).unsqueeze(-2).expand_as(embedded)
        scores = self.attention(torch.cat([embedded, global_state], -1)).squeeze(-1)
        alpha = masked_softmax(scores, mask)
        crowd = (alpha.unsqueeze(-1) * features).sum(-2)  # (B, T, 50)
        return self.mlp3(torch.cat([robot, crowd], -1)).squeeze(-1), alpha

    def value(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        """State values ``(B, T)``; see ``value_and_attention``."""
        return self.value_and_attention(robot, humans, mask)[0]
