import numpy as np
import pytest
import torch
from torch import nn

from mibe_lab.config import NetConfig
from mibe_lab.inductive_bias.graph_attention import (
    NEGATIVE_SLOPE,
    GraphAttention,
    GraphAttentionLayer,
)

H = 8
CFG = NetConfig(hidden_dim=H, gat_layers=2)


def nodes(batch=2, count=5, seed=0):
    return torch.randn(batch, count, H, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)


def model(seed=0, config=CFG):
    torch.manual_seed(seed)
    return GraphAttention(config).double()


def test_hand_computed_layer():
    # H = 2, f_Q = f_K = W = identity, a_q = (-2, 0), a_k = (0, 1):
    # e_mn = LeakyReLU(-2 M_m[0] + M_n[1])
    layer = GraphAttentionLayer(2).double()
    with torch.no_grad():
        for linear in (layer.f_q, layer.f_k):
            linear.weight.copy_(torch.eye(2))
            linear.bias.zero_()
        layer.value.weight.copy_(torch.eye(2))
        layer.f_att.weight.copy_(torch.tensor([[-2.0, 0.0, 0.0, 1.0]]))
    m = torch.tensor([[[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]], dtype=torch.float64)
    # row 0: -2 + (0, 1, 1) = (-2, -1, -1) -> LeakyReLU 0.2 -> (-0.4, -0.2, -0.2)
    # row 1:  0 + (0, 1, 1) = ( 0,  1,  1)
    # row 2: as row 0
    e = np.array([[-0.4, -0.2, -0.2], [0.0, 1.0, 1.0], [-0.4, -0.2, -0.2]])
    chi = np.exp(e) / np.exp(e).sum(1, keepdims=True)  # eq. 10
    h = np.maximum(chi @ m[0].numpy(), 0.0)  # eq. 11 with W = I, sigma = ReLU
    response, weights = layer(m)
    np.testing.assert_allclose(weights[0].detach().numpy(), chi)
    np.testing.assert_allclose(response[0].detach().numpy(), h)
    # row 1 by hand: chi = (1, e, e) / (1 + 2e); h = (1 (1, 0) + e (0, 1) + e (1, 1)) / (1 + 2e)
    z = 1 + 2 * np.e
    np.testing.assert_allclose(h[1], [(1 + np.e) / z, 2 * np.e / z])


def test_scores_equal_the_literal_concatenation():
    layer = GraphAttentionLayer(H).double()
    x = nodes()
    q, k = layer.f_q(x), layer.f_k(x)
    k_nodes = x.shape[1]
    pairs = torch.cat(
        [q[:, :, None].expand(-1, -1, k_nodes, -1), k[:, None, :].expand(-1, k_nodes, -1, -1)], -1
    )  # (B, K, K, 2H): q_m || k_n
    literal = nn.functional.leaky_relu(layer.f_att(pairs)[..., 0], NEGATIVE_SLOPE)
    torch.testing.assert_close(layer.scores(x), literal)


def test_shapes_and_rows_sum_to_one():
    out, weights = model()(nodes())
    assert out.shape == (2, 5, H)
    assert weights.shape == (2, CFG.gat_layers, 5, 5)
    torch.testing.assert_close(weights.sum(-1), torch.ones(2, 2, 5, dtype=torch.float64))
    assert (weights >= 0).all()


def test_residual_stack():
    g = model()
    x = nodes()
    expected = x
    for layer in g.layers:
        expected = expected + layer(expected)[0]
    torch.testing.assert_close(g(x)[0], expected)


def test_humans_are_permutation_equivariant():
    g = model()
    x = nodes()
    order = torch.tensor([0, 3, 1, 4, 2])  # robot stays node 0, humans shuffled
    out, weights = g(x)
    out_p, weights_p = g(x[:, order])
    torch.testing.assert_close(out_p, out[:, order])
    torch.testing.assert_close(weights_p, weights[:, :, order][:, :, :, order])


def test_masked_nodes_change_nothing():
    g = model()
    x = nodes()
    mask = torch.tensor([[True, True, False, True, False], [True, False, True, True, True]])
    out, weights = g(x, mask)
    garbage = x.clone()
    garbage[~mask] = float("nan")  # whatever padding holds cannot leak
    out_g, weights_g = g(garbage, mask)
    torch.testing.assert_close(out_g, out)
    torch.testing.assert_close(weights_g, weights)
    # masked nodes give no attention and receive none; their own output is 0
    assert (weights.transpose(-1, -2)[~mask[:, None].expand(-1, 2, -1)] == 0).all()
    assert (weights[~mask[:, None].expand(-1, 2, -1)] == 0).all()
    assert (out[~mask] == 0).all()
    # present nodes: exactly as if the masked ones were not in the graph at all
    for b in range(2):
        alone, alone_weights = g(x[b : b + 1, mask[b]])
        torch.testing.assert_close(out[b : b + 1, mask[b]], alone)
        present = weights[b][:, mask[b]][:, :, mask[b]]
        torch.testing.assert_close(present, alone_weights[0])


def test_leading_dims_are_batched():
    g = model()
    x = torch.randn(2, 3, 4, H, dtype=torch.float64)  # (B, T, N + 1, H)
    out, weights = g(x)
    assert weights.shape == (2, 3, CFG.gat_layers, 4, 4)
    torch.testing.assert_close(out[:, 1], g(x[:, 1])[0])


def test_every_parameter_gets_a_gradient():
    g = model(seed=3)
    x = nodes(seed=3)
    out, _ = g(x, torch.ones(2, 5, dtype=torch.bool))
    weights = torch.randn(out.shape, generator=torch.Generator().manual_seed(4), dtype=out.dtype)
    (out * weights).sum().backward()
    for name, parameter in g.named_parameters():
        assert parameter.grad is not None and parameter.grad.abs().sum() > 0, name


def test_bad_shapes_raise_naming_the_shape():
    g = model()
    with pytest.raises(ValueError, match=r"\(2, 5, 7\)"):
        g(torch.zeros(2, 5, 7, dtype=torch.float64))
    with pytest.raises(ValueError, match=r"\(2, 4\)"):
        g(nodes(), torch.ones(2, 4, dtype=torch.bool))
