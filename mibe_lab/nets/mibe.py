"""MIBE's multi-interaction network (Fig. 2a): APG -> GRU -> GAT -> dueling Q.

Three modules, each an inductive bias of the paper, assembled in order:

    s~_i^t  = [s_i^t, I_i^t]                          eq. 5-6  pedestrian interaction (APG)
    M^t     = G(M^{t-1}, F(s^t))                      eq. 7-8  temporal interaction (GRU)
    h^t     = GAT(M^t)                                eq. 9-11 spatial interaction
    Q^t     = Dueling(h_0^t)                          robot node -> 81 Q values

The pieces live in ``mibe_lab.inductive_bias`` (``append_angular_grid``, ``TemporalModule``,
``GraphAttention``); this file only wires them.

Choices:

* **APG frame.** The grid is computed on the robot-centric human positions ``px, py`` (features 0
  and 1), so sector 0 points at the goal and the grid is invariant to the scene's orientation.
  Padded humans appear in no grid (``angular_grid``'s mask).
* **Memory.** ``hidden`` is the GRU state ``(B, N + 1, H)``, node 0 the robot and node ``i`` the
  ``i``-th human slot: the caller keeps human slots stable over an episode (the simulator does).
  A window ``T > 1`` runs the GRU over the window from ``hidden`` (None = zeros, an episode start)
  and returns Q for every step, so ``T`` calls with ``T = 1`` carrying ``hidden`` give the same
  numbers as one call on the window.
* **Head.** The paper gives no sizes: SG-D3QN's dueling streams (128, 128) on the robot node's
  ``H = 64`` features, with the mean advantage subtracted per sample.
* **Ablation** (``NetConfig.multi_interaction=False``): "plain GAT over robot/human states" drops
  the APG and the GRU. The embeddings ``F`` become the node features directly (same widths
  ``embed_dim -> hidden_dim``); the network has no memory and returns ``hidden = None``.
"""

from __future__ import annotations

import torch

from mibe_lab.config import NetConfig
from mibe_lab.inductive_bias.angular_grid import append_angular_grid
from mibe_lab.inductive_bias.graph_attention import GraphAttention
from mibe_lab.inductive_bias.temporal import TemporalModule
from mibe_lab.nets.base import DuelingHead, QNetwork, prepare_inputs
from mibe_lab.nets.layers import NodeEmbedding, node_mask

HEAD_DIMS = (128, 128)
"""Hidden widths of both dueling streams (SG-D3QN's, the paper gives none)."""


class MIBE(QNetwork):
    """The multi-interaction Q network, or its plain-GAT ablation.

    Args:
        config: sizes and the ``multi_interaction`` switch (``NetConfig``).

    Attributes:
        recurrent: True with the GRU (``multi_interaction``), False for the ablation.
    """

    recurrent = True

    def __init__(self, config: NetConfig | None = None) -> None:
        super().__init__()
        self.config = NetConfig() if config is None else config
        self.recurrent = self.config.multi_interaction
        if self.recurrent:
            self.temporal = TemporalModule(self.config)
        else:
            self.embedding = NodeEmbedding((self.config.embed_dim, self.config.hidden_dim))
        self.spatial = GraphAttention(self.config)
        self.head = DuelingHead(self.config.hidden_dim, HEAD_DIMS)

    def extended_humans(self, humans: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        """Eq. 5-6 at every step: ``(B, T, N, 7)`` -> ``s~`` of shape ``(B, T, N, 7 + U)``."""
        batch, steps, n, width = humans.shape
        flat_mask = None if mask is None else mask.reshape(batch * steps, n)
        extended = append_angular_grid(
            humans.reshape(batch * steps, n, width),
            flat_mask,
            sectors=self.config.apg_sectors,
            radius=self.config.d_huma,
        )
        return extended.reshape(batch, steps, n, width + self.config.apg_sectors)

    def interactions(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor | None,
        hidden: torch.Tensor | None,
        last_steps: int | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor]:
        """The three modules: node features, the memory after the window and attention weights.

        Args:
            robot: ``(B, T, 6)`` robot features.
            humans: ``(B, T, N, 7)`` human features.
            mask: ``(B, T, N)`` True for present humans, or None.
            hidden: ``(B, N + 1, H)`` GRU memory before the window, or None (zeros).
            last_steps: run the spatial module on the last ``last_steps`` steps only (the GRU still
                reads the whole window); None = every step.

        Returns:
            ``(h (B, T', N + 1, H), hidden (B, N + 1, H) or None, chi (B, T', layers, N + 1, N + 1))``
            with ``T' = T`` or ``last_steps``.
        """
        humans, mask = prepare_inputs(robot, humans, mask)
        if self.recurrent:
            memory = self.temporal.forward_window(robot, self.extended_humans(humans, mask), hidden)
            last = memory[:, -1]
        else:
            self._check_no_memory(hidden)
            if last_steps is not None:  # memoryless: earlier steps are not needed at all
                robot, humans = robot[:, -last_steps:], humans[:, -last_steps:]
            memory, last = self.embedding(robot, humans), None
        if last_steps is not None:
            memory = memory[:, -last_steps:]
            mask = None if mask is None else mask[:, -last_steps:]
        features, attention = self.spatial(memory, node_mask(mask))
        return features, last, attention

    def final_q(
        self, robot: torch.Tensor, humans: torch.Tensor, mask: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Q ``(B, 81)`` after the GRU has read the whole window from zero memory (see ``QNetwork``)."""
        features, _, _ = self.interactions(robot, humans, mask, None, last_steps=1)
        return self.head(features[:, 0, 0, :])

    def memory_after(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor | None = None,
        hidden: torch.Tensor | None = None,
    ) -> torch.Tensor | None:
        """The GRU memory ``(B, N + 1, H)`` after the window (eq. 7-8 only; None for the ablation)."""
        if not self.recurrent:
            return super().memory_after(robot, humans, mask, hidden)
        humans, mask = prepare_inputs(robot, humans, mask)
        return self.temporal.forward_window(robot, self.extended_humans(humans, mask), hidden)[:, -1]

    def q_values(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor | None = None,
        hidden: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Q values of every action at every step of the window.

        Args:
            robot: ``(B, T, 6)`` robot features, oldest step first.
            humans: ``(B, T, N, 7)`` human features.
            mask: ``(B, T, N)`` True for present humans, or None.
            hidden: ``(B, N + 1, H)`` memory before the window, or None (an episode start); must be
                None for the ablation.

        Returns:
            ``(q (B, T, 81), hidden (B, N + 1, H))``; ``hidden`` is None for the ablation.
        """
        features, last, _ = self.interactions(robot, humans, mask, hidden)
        return self.head(features[..., 0, :]), last

    def attention(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor | None = None,
        hidden: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """GAT weights ``chi`` (eq. 10), ``(B, T, layers, N + 1, N + 1)``, for plotting."""
        return self.interactions(robot, humans, mask, hidden)[2]
