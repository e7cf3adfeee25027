"""SG-DQN (Zhou et al. 2022, SG-D3QN's network): graph attention and a dueling Q head.

The robot and the humans are nodes of a fully connected graph; two graph-attention layers mix them,
and the robot node feeds a dueling head (sizes are SG-D3QN's: width 32, embeddings 64 -> 32, head
32 -> 128 -> 128):

    X   = [MLP_r(s_0); MLP_h(s_1); ...; MLP_h(s_N)]          (N + 1, 32)
    H_1 = GAT_1(X),   H_2 = GAT_2(H_1)                        eq. 9-11 layers
    Z   = H_1 + H_2 + X                                        SG-D3QN's residual
    Q   = Dueling(Z[0])                                        robot node -> 81 Q values

Choices:

* **GAT layer.** ``inductive_bias.graph_attention.GraphAttentionLayer`` (GAT scores
  ``LeakyReLU(a . [q_m || k_n])``, value projection, ReLU output) serves as SG-D3QN's GAT layer; the
  two differ only in that MIBE's layer uses separate query and key maps where GAT shares one.
  Unlike ``GraphAttention``'s stack (``X_{l+1} = X_l + h(X_l)``), SG-D3QN chains the layers
  without a residual in between and adds all three at the end, so the layers are composed here.
* **Dueling head** subtracts each sample's own mean advantage (``base.DuelingHead``), not the
  batch mean of SG-D3QN's code (a known fault, see ``docs/reference_facts.md``).
"""

from __future__ import annotations

import torch
from torch import nn

from mibe_lab.config import NetConfig
from mibe_lab.inductive_bias.graph_attention import GraphAttentionLayer
from mibe_lab.nets.base import DuelingHead, QNetwork, prepare_inputs
from mibe_lab.nets.layers import NodeEmbedding, node_mask

WIDTH = 32
"""Node width X_dim (SG-D3QN)."""
EMBED_DIMS = (64, WIDTH)
"""Robot and human embedding MLP widths."""
HEAD_DIMS = (128, 128)
"""Hidden widths of both dueling streams (SG-D3QN)."""


class SGDQN(QNetwork):
    """Two GAT layers with the ``H1 + H2 + X`` residual, dueling Q on the robot node.

    Args:
        config: unused (SG-DQN keeps its published sizes); accepted for a uniform constructor.
    """

    def __init__(self, config: NetConfig | None = None) -> None:
        super().__init__()
        self.embedding = NodeEmbedding(EMBED_DIMS)
        self.gat = nn.ModuleList([GraphAttentionLayer(WIDTH), GraphAttentionLayer(WIDTH)])
        self.head = DuelingHead(WIDTH, HEAD_DIMS)

    def q_values(
        self,
        robot: torch.Tensor,
        humans: torch.Tensor,
        mask: torch.Tensor | None = None,
        hidden: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, None]:
        """Q values of every action.

        Args:
            robot: ``(B, T, 6)`` robot features.
            humans: ``(B, T, N, 7)`` human features.
            mask: ``(B, T, N)`` True for present humans, or None.
            hidden: must be None (SG-DQN has no memory; every step is independent).

        Returns:
            ``(q (B, T, 81), None)``.
        """
        self._check_no_memory(hidden)
        humans, mask = prepare_inputs(robot, humans, mask)
        nodes = node_mask(mask)
        x = self.embedding(robot, humans)  # (B, T, N + 1, 32)
        h1, _ = self.gat[0](x, nodes)
        h2, _ = self.gat[1](h1, nodes)
        return self.head((h1 + h2 + x)[..., 0, :]), None
