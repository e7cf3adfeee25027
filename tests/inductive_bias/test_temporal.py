import pytest
import torch
from torch import nn

from mibe_lab.config import NetConfig
from mibe_lab.inductive_bias.temporal import TemporalModule

CFG = NetConfig(embed_dim=16, hidden_dim=8)
B, T, N = 3, 4, 5
D_H = 7 + CFG.apg_sectors


def inputs(seed=0, steps=T):
    g = torch.Generator().manual_seed(seed)
    return (
        torch.randn(B, steps, 6, generator=g, dtype=torch.float64),
        torch.randn(B, steps, N, D_H, generator=g, dtype=torch.float64),
    )


def module(seed=0):
    torch.manual_seed(seed)
    return TemporalModule(CFG).double()


def test_sizes_come_from_config():
    m = TemporalModule(NetConfig(embed_dim=5, hidden_dim=7, apg_sectors=4))
    assert m.human_dim == 7 + 4 and m.robot_dim == 6
    assert m.gru.input_size == 5 and m.gru.hidden_size == 7
    memory, hidden = m.step(torch.zeros(2, 6), torch.zeros(2, 3, 11))
    assert memory.shape == hidden.shape == (2, 4, 7)


def test_step_by_step_equals_window():
    m = module()
    robot, humans = inputs()
    hidden0 = torch.randn(B, N + 1, CFG.hidden_dim, dtype=torch.float64)
    for start in (None, hidden0):
        window = m.forward_window(robot, humans, start)
        assert window.shape == (B, T, N + 1, CFG.hidden_dim)
        hidden = start
        for t in range(T):
            memory, hidden = m.step(robot[:, t], humans[:, t], hidden)
            torch.testing.assert_close(memory, window[:, t], atol=1e-6, rtol=0)


def test_one_step_matches_a_hand_built_gru_cell():
    # oracle: eq. 7-8 written out with nn.GRUCell carrying the module's weights
    m = module()
    robot, humans = inputs(steps=1)
    cell = nn.GRUCell(CFG.embed_dim, CFG.hidden_dim).double()
    for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh"):
        getattr(cell, name).data.copy_(getattr(m.gru, f"{name}_l0").data)
    hidden = torch.randn(B, N + 1, CFG.hidden_dim, dtype=torch.float64)
    memory, _ = m.step(robot[:, 0], humans[:, 0], hidden)
    # robot node: M_0 = G(M_0^{t-1}, F_robot(s_0)); humans: M_i = G(M_i^{t-1}, F_human(s~_i))
    robot_memory = cell(m.robot_embedding(robot[:, 0]), hidden[:, 0])
    human_memory = cell(
        m.human_embedding(humans[:, 0]).reshape(B * N, -1), hidden[:, 1:].reshape(B * N, -1)
    ).reshape(B, N, -1)
    torch.testing.assert_close(memory[:, 0], robot_memory)
    torch.testing.assert_close(memory[:, 1:], human_memory)


def test_memory_is_carried():
    m = module()
    robot, humans = inputs()
    _, hidden = m.step(robot[:, 0], humans[:, 0])
    fresh, _ = m.step(robot[:, 1], humans[:, 1])
    carried, _ = m.step(robot[:, 1], humans[:, 1], hidden)
    assert not torch.allclose(fresh, carried)


def test_humans_are_permutation_equivariant():
    m = module()
    robot, humans = inputs()
    perm = torch.tensor([3, 0, 4, 1, 2])
    out = m.forward_window(robot, humans)
    out_perm = m.forward_window(robot, humans[:, :, perm])
    torch.testing.assert_close(out_perm[:, :, 0], out[:, :, 0])
    torch.testing.assert_close(out_perm[:, :, 1:], out[:, :, 1:][:, :, perm])


def test_every_parameter_gets_a_gradient():
    m = module()
    robot, humans = inputs()
    out = m(robot, humans)
    weights = torch.randn(out.shape, generator=torch.Generator().manual_seed(1), dtype=out.dtype)
    (out * weights).sum().backward()
    for name, parameter in m.named_parameters():
        assert parameter.grad is not None and parameter.grad.abs().sum() > 0, name


def test_bad_shapes_raise_naming_the_shape():
    m = module()
    robot, humans = inputs()
    with pytest.raises(ValueError, match=r"\(3, 4, 5\)"):
        m.forward_window(robot[..., :5], humans)
    with pytest.raises(ValueError, match=r"\(3, 4, 5, 18\)"):
        m.forward_window(robot, humans[..., :18])
    with pytest.raises(ValueError, match=r"\(3, 6\)"):
        m.step(robot[:, 0], humans[:, 0], torch.zeros(3, 6))
    with pytest.raises(ValueError, match=r"\(3, 4, 6\)"):
        m.step(robot, humans[:, 0])
    with pytest.raises(ValueError, match="leading shapes"):
        m.step(robot[:2, 0], humans[:, 0])
