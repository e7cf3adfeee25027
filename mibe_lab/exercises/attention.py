"""Self-check for notebook 06: the attention weights of eq. 9-10 (``GraphAttentionLayer``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from mibe_lab.exercises.checks import Case, close, run_cases
from mibe_lab.inductive_bias.graph_attention import GraphAttentionLayer


def reference_attention(layer: GraphAttentionLayer, nodes: torch.Tensor, mask: torch.Tensor) -> np.ndarray:
    """``layer(nodes, mask)``'s weights ``chi`` for one scene, ``(K, K)``."""
    with torch.no_grad():
        return layer(nodes[None], mask[None])[1][0].numpy()


def check_attention_weights(fn: Callable) -> bool:
    """Check ``fn(layer, nodes (K, H), mask (K,) bool) -> chi (K, K)``, eq. 9-10 written out.

    Use the layer's own projections ``layer.f_q``, ``layer.f_k`` and ``layer.f_att`` on the literal
    concatenation ``q_m || k_n``, a LeakyReLU of slope 0.2, and a softmax over the *present* nodes
    of each row (absent nodes: weight 0 in every row, and a zero row of their own).
    """
    cases = []
    generator = torch.Generator().manual_seed(6)
    for k, dim, absent in ((3, 4, ()), (4, 4, (2,)), (6, 8, (1, 4)), (5, 3, ()), (6, 8, (5,))):
        torch.manual_seed(len(cases))
        layer = GraphAttentionLayer(dim)
        nodes = torch.randn(k, dim, generator=generator)
        mask = torch.ones(k, dtype=torch.bool)
        mask[list(absent)] = False
        hint = (
            "absent nodes get weight 0 and rows of present nodes sum to 1 over the present ones"
            if absent
            else "e_mn = LeakyReLU(f_att(q_m || k_n), 0.2), q = f_q(nodes), k = f_k(nodes); softmax over n"
        )
        cases.append(Case((layer, nodes, mask), reference_attention(layer, nodes, mask), hint))

    def compare(got, expected):
        if isinstance(got, torch.Tensor):
            got = got.detach().numpy()
        return close(got, expected, atol=1e-5)

    return run_cases(fn, cases, compare)
