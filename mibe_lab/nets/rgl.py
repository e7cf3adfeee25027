"""RGL (Chen et al. 2020, relational graph learning) as a dueling Q network.

The crowd is a fully connected graph, node 0 the robot and nodes 1..N the humans. A relation
matrix, learned from the node embeddings, says how much each agent matters to each other agent, and
graph convolutions propagate features along it (sizes are RGL's: width 32, embeddings 64 -> 32,
two layers):

    X     = [MLP_r(s_0); MLP_h(s_1); ...; MLP_h(s_N)]         (N + 1, 32)   common width
    A     = softmax_row(theta(X) phi(X)^T)                   (N + 1, N + 1) embedded Gaussian
    H_0   = X,   H_{l+1} = H_l + ReLU(A H_l W_l)             2 GCN layers with residual
    Q     = Dueling(H_2[0])                                  robot node -> 81 Q values

Choices:

* **Embedded Gaussian** ``exp(theta(x_m) . phi(x_n))`` normalised per row is the non-local-network
  similarity RGL names; theta and phi are bias-free linear maps (RGL's single bilinear matrix
  ``W_a`` is their product ``theta^T phi``), initialised by PyTorch's default so that the initial
  relation matrix is smooth rather than one-hot.
* **One relation matrix** computed from ``X`` serves both layers (RGL's default, no layer-wise graph).
* **Masking.** Padded humans are excluded from every row's softmax, so they receive zero relation
  and cannot reach the robot node.
* **Head.** RGL itself learns a state value with a 32 -> 100 -> 100 -> 1 MLP; here (as the paper
  compares it) it is a dueling Q network whose two streams use those hidden widths.
"""

from __future__ import annotations

import torch
from torch import nn

from mibe_lab.config import NetConfig
from mibe_lab.nets.base import DuelingHead, QNetwork, prepare_inputs
from mibe_lab.nets.layers import NodeEmbedding, masked_softmax, node_mask

WIDTH = 32
"""Node width X_dim (RGL)."""
EMBED_DIMS = (64, WIDTH)
"""Robot and human embedding MLP widths (RGL's ``wr_dims``, ``wh_dims``)."""
LAYERS = 2
"""GCN layers (RGL)."""
HEAD_DIMS = (100, 100)
"""Hidden widths of both dueling streams (RGL's value MLP)."""


class RGL(QNetwork):
    """Relation matrix + residual GCN over robot and humans, dueling Q on the robot node.

    Args:
        config: unused (RGL keeps its published sizes); accepted for a uniform constructor.
        layers: number of GCN layers.
    """

    def __init__(self, config: NetConfig | None = None, layers: int = LAYERS) -> None:
        super().__init__()
        self.embedding = NodeEmbedding(EMBED_DIMS)
        self.theta = nn.Linear(WIDTH, WIDTH, bias=False)
        self.phi = nn.Linear(WIDTH, WIDTH, bias=False)
        self.gcn = nn.ModuleList(nn.Linear(WIDTH, WIDTH, bias=False) for _ in range(layers))
        self.head = DuelingHead(WIDTH, HEAD_DIMS)

    def relation(self, nodes: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
        """Relation matrix ``A``: nodes ``(..., K, 32)`` -> ``(..., K, K)``, rows sum to 1.

        ``mask`` is the node mask ``(..., K)``; masked nodes get zero weight in every row.
        """
        scores = self.theta(nodes) @ self.phi(nodes).transpose(-1, -2)
        return masked_softmax(scores, None if mask is None else mask.unsqueeze(-2))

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
            hidden: must be None (RGL has no memory; every step is independent).

        Returns:
            ``(q (B, T, 81), None)``.
        """
        self._check_no_memory(hidden)
        humans, mask = prepare_inputs(robot, humans, mask)
        features = self.embedding(robot, humans)  # (B, T, N + 1, 32)
        relation = self.relation(features, node_mask(mask))
        for weight in self.gcn:
            features = features + torch.relu(relation @ weight(features))
        return self.head(features[..., 0, :]), None
