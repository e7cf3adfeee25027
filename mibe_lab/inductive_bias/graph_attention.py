"""Spatial interaction module (eq. 9-11): graph attention over the robot and the humans.

Every agent is a node with feature ``M_m`` (from ``temporal``). One layer computes

    q_m = f_Q(M_m),  k_n = f_K(M_n),  e_mn = LeakyReLU(f_att(q_m || k_n))          (eq. 9)
    chi_mn = softmax_n(e_mn) over the neighbourhood of m                              (eq. 10)
    h_m = sigma(sum_n chi_mn W M_n)                                                   (eq. 11)

Choices:

* **Eq. 9 prints ``q_m || k_m``**: a typo, since ``e_mn`` must depend on ``n`` and the text defines
  ``k_n = f_K(M_n)``; the pair is ``q_m || k_n``. ``f_att`` is a linear map of the concatenation
  without bias (GAT's attention vector ``a``); it is applied as ``a_q . q_m + a_k . k_n``, the same
  number, so no ``(N + 1)^2`` concatenation is built (the test compares with the literal
  concatenation). LeakyReLU has GAT's negative slope 0.2.
* **Neighbourhood** = every present agent, the node itself included: eq. 10 takes "all
  pedestrians", and the robot node and the self-loop are GAT's convention (a node alone in the
  scene still attends to something, itself).
* **Value projection W.** Eq. 11 as printed sums ``M_n`` directly, which restricts every layer to
  convex combinations of its input features; the GAT the paper cites (and RGL/SG-D3QN) weigh
  ``W M_n``, so a bias-free linear ``W`` is used. ``sigma`` is ReLU (SG-D3QN's choice).
* **Stacking.** ``GraphAttention`` stacks ``gat_layers`` layers with a residual connection,
  ``X_{l+1} = X_l + h(X_l)``, so the robot node keeps its own memory however little it attends to
  it.
* **Masking** (``(B, N + 1)`` bool, True = present): masked nodes get ``-inf`` scores as neighbours
  (weight exactly 0, so their features cannot reach any other node), their own attention row is all
  zeros and their output is 0.

Inputs may carry any leading dimensions, ``(..., N + 1, H)``, e.g. ``(B, T, N + 1, H)``.
"""

from __future__ import annotations

import torch
from torch import nn

from mibe_lab.config import NetConfig

NEGATIVE_SLOPE = 0.2
"""LeakyReLU slope in eq. 9 (GAT's value)."""


class GraphAttentionLayer(nn.Module):
    """One graph-attention layer, eq. 9-11.

    Args:
        dim: node feature width ``H`` (input and output).
    """

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.dim = dim
        self.f_q = nn.Linear(dim, dim)
        self.f_k = nn.Linear(dim, dim)
        self.f_att = nn.Linear(2 * dim, 1, bias=False)
        self.value = nn.Linear(dim, dim, bias=False)

    def scores(self, nodes: torch.Tensor) -> torch.Tensor:
        """Eq. 9: ``e_mn`` for every ordered pair, ``(..., K, H)`` -> ``(..., K, K)``."""
        a_q, a_k = self.f_att.weight[0, : self.dim], self.f_att.weight[0, self.dim :]
        # f_att(q_m || k_n) = a_q . q_m + a_k . k_n: a row term plus a column term
        row = self.f_q(nodes) @ a_q
        col = self.f_k(nodes) @ a_k
        return nn.functional.leaky_relu(row[..., :, None] + col[..., None, :], NEGATIVE_SLOPE)

    def forward(
        self, nodes: torch.Tensor, mask: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Eq. 9-11 for all nodes.

        Args:
            nodes: ``(..., K, H)`` node features ``M`` (K = N + 1, robot first).
            mask: optional ``(..., K)`` bool, True for present nodes.

        Returns:
            ``(h (..., K, H), chi (..., K, K))``: responses and attention weights; rows of present
            nodes sum to 1, rows of masked nodes are 0 and so are their responses.
        """
        scores = self.scores(nodes)
        if mask is not None:
            scores = scores.masked_fill(~mask[..., None, :], float("-inf"))
            # a masked row may have no finite score at all; give it a harmless one and zero it after
            scores = scores.masked_fill(~mask[..., :, None], 0.0)
        weights = torch.softmax(scores, -1)  # eq. 10
        if mask is not None:
            weights = weights * mask[..., :, None]
        response = torch.relu(weights @ self.value(nodes))  # eq. 11
        return response, weights


class GraphAttention(nn.Module):
    """``gat_layers`` stacked graph-attention layers with residual connections.

    Args:
        config: sizes (``hidden_dim`` = node width, ``gat_layers``).
    """

    def __init__(self, config: NetConfig | None = None) -> None:
        super().__init__()
        config = NetConfig() if config is None else config
        self.dim = config.hidden_dim
        self.layers = nn.ModuleList(GraphAttentionLayer(self.dim) for _ in range(config.gat_layers))

    def forward(
        self, nodes: torch.Tensor, mask: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Run every layer.

        Args:
            nodes: ``(B, N + 1, H)`` node features (any leading dims), robot first.
            mask: optional ``(B, N + 1)`` bool, True for present nodes.

        Returns:
            ``(features (B, N + 1, H), weights (B, layers, N + 1, N + 1))``; masked nodes' features
            are 0.
        """
        if nodes.ndim < 2 or nodes.shape[-1] != self.dim:
            raise ValueError(f"nodes have shape {tuple(nodes.shape)}; expected (B, N + 1, {self.dim})")
        if mask is not None and tuple(mask.shape) != tuple(nodes.shape[:-1]):
            raise ValueError(f"mask has shape {tuple(mask.shape)}; expected {tuple(nodes.shape[:-1])}")
        if mask is not None:
            # where, not multiply: padding may hold inf/nan, and 0 * inf would leak nan
            nodes = torch.where(mask[..., None], nodes, torch.zeros((), dtype=nodes.dtype))
        all_weights = []
        for layer in self.layers:
            response, weights = layer(nodes, mask)
            nodes = nodes + response
            all_weights.append(weights)
        return nodes, torch.stack(all_weights, -3)
