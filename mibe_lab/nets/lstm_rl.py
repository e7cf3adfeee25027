"""LSTM-RL (Everett et al. 2018, as CrowdNav's ``lstm_rl``): read the crowd as a sequence.

Every human becomes one element of a sequence that an LSTM reads; its final hidden state is a
fixed-size summary of any number of humans:

    e_i = MLP_1([s_0, s_i])                       13 -> 150 -> 100   (per-human embedding)
    h   = LSTM(e_(1), ..., e_(N))                 hidden 50, humans sorted by da, farthest first
    V   = MLP_2([s_0, h])                         56 -> 150 -> 100 -> 100 -> 1

Sorting by distance ``da`` in *descending* order puts the closest human last, where an LSTM's memory
is freshest (CrowdNav). Since the order comes from the features, the value does not depend on the
order humans are listed in.

Choices:

* **Padding.** Padded humans sort after every present one (their key is ``-inf``) and the summary
  is the LSTM output at the last *present* position. An LSTM is causal, so the padded elements that
  follow never touch it: one ``nn.LSTM`` call over the padded sequence, no packing. A scene with no
  present human is summarised by the LSTM's initial state, zeros.
* **Ties** in ``da`` keep the input order (a stable sort).
* ``MLP_1`` ends with a ReLU (an embedding, as SARL's ``mlp1``).
"""

from __future__ import annotations

import torch
from torch import nn

from mibe_lab.config import NetConfig
from mibe_lab.nets.base import ValueNetwork, mlp, prepare_inputs
from mibe_lab.nets.layers import HUMAN_IN, ROBOT_IN, joint_state
from mibe_lab.state import HUMAN_FEATURES

EMBED_DIMS = (150, 100)
"""Per-human embedding widths (CrowdNav)."""
LSTM_HIDDEN = 50
"""LSTM hidden size (CrowdNav's ``global_state_dim``)."""
MLP_DIMS = (150, 100, 100, 1)
"""Value MLP widths (CrowdNav)."""
_DA = HUMAN_FEATURES.index("da")


class LSTMRL(ValueNetwork):
    """Per-human embeddings read by an LSTM in order of decreasing distance.

    Args:
        config: unused (LSTM-RL keeps CrowdNav's sizes); accepted for a uniform constructor.
        embed_dims: per-human embedding widths.
        lstm_hidden: LSTM hidden size.
        mlp_dims: value MLP widths after ``[robot, h]``.
    """

    def __init__(
        self,
        config: NetConfig | None = None,
        embed_dims: tuple[int, ...] = EMBED_DIMS,
        lstm_hidden: int = LSTM_HIDDEN,
        mlp_dims: tuple[int, ...] = MLP_DIMS,
    ) -> None:
        super().__init__()
        self.embedding = mlp([ROBOT_IN + HUMAN_IN, *embed_dims], last_activation=True)
        self.lstm = nn.LSTM(embed_dims[-1], lstm_hidden, batch_first=True)
        self.value_mlp = mlp([ROBOT_IN + lstm_hidden, *mlp_dims])

    def crowd_summary(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor | None
    ) -> torch.Tensor:
        """Final LSTM hidden state ``h``: ``(B, T, 6)``, ``(B, T, N, 7)`` -> ``(B, T, 50)``."""
        batch, steps, n = humans.shape[:3]
        embedded = self.embedding(joint_state(robot, humans)).reshape(batch * steps, n, -1)
        distance = humans[..., _DA].reshape(batch * steps, n)
        if mask is not None:
            distance = distance.masked_fill(~mask.reshape(batch * steps, n), float("-inf"))
        order = distance.argsort(dim=-1, descending=True, stable=True)
        embedded = embedded.gather(1, order[..., None].expand_as(embedded))
        outputs, _ = self.lstm(embedded)  # (B * T, N, hidden)
        if mask is None:
            return outputs[:, -1].reshape(batch, steps, -1)
        present = mask.reshape(batch * steps, n).sum(-1)
        last = (present - 1).clamp(min=0)
        summary = outputs.gather(1, last[:, None, None].expand(-1, 1, outputs.shape[-1]))[:, 0]
        summary = torch.where((present > 0)[:, None], summary, torch.zeros((), dtype=summary.dtype))
        return summary.reshape(batch, steps, -1)

    def value(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        """``MLP_2([s_0, h])``, ``(B, T)``.

        Args:
            robot: ``(B, T, 6)`` robot features.
            humans: ``(B, T, N, 7)`` human features.
            mask: ``(B, T, N)`` True for present humans, or None.

        Returns:
            ``(B, T)`` state values.
        """
        humans, mask = prepare_inputs(robot, humans, mask)
        if humans.shape[2] == 0:
            summary = robot.new_zeros(*robot.shape[:2], self.lstm.hidden_size)
        else:
            summary = self.crowd_summary(robot, humans, mask)
        return self.value_mlp(torch.cat([robot, summary], -1)).squeeze(-1)
