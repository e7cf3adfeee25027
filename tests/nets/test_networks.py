"""The contract every network keeps: shapes, validation, masking, invariance, gradients."""

from __future__ import annotations

import pytest
import torch

from mibe_lab.config import NetConfig
from mibe_lab.nets import NETWORKS, QNetwork, ValueNetwork, make_network
from mibe_lab.sim.actions import NUM_ACTIONS


@pytest.mark.parametrize("steps", [1, 4])
def test_output_shapes(nets, name, steps):
    net = nets.build(name)
    robot, humans = nets.features(batch=3, steps=steps)
    out = nets.output(net, robot, humans)
    expected = (3, steps) if net.kind == "value" else (3, steps, NUM_ACTIONS)
    assert out.shape == expected and out.dtype == torch.float32
    assert torch.isfinite(out).all()
    if net.kind == "q":
        _, hidden = net.q_values(robot, humans)
        if net.recurrent:
            assert hidden.shape == (3, humans.shape[2] + 1, NetConfig().hidden_dim)
        else:
            assert hidden is None


def test_registry_attributes():
    assert set(NETWORKS) == {"cadrl", "lstm_rl", "sarl", "rgl", "sg_dqn", "mibe"}
    for name, cls in NETWORKS.items():
        assert cls.kind in ("value", "q") and isinstance(cls.recurrent, bool)
        assert issubclass(cls, ValueNetwork if cls.kind == "value" else QNetwork)
        assert isinstance(make_network(name), cls)
    assert [n for n, c in NETWORKS.items() if c.recurrent] == ["mibe"]
    assert not make_network("mibe", NetConfig(multi_interaction=False)).recurrent
    with pytest.raises(ValueError, match="unknown network"):
        make_network("dwa")


def test_bad_inputs_raise(nets, name):
    net = nets.build(name)
    robot, humans = nets.features()
    with pytest.raises(ValueError, match="robot features"):
        nets.output(net, robot[..., :5], humans)
    with pytest.raises(ValueError, match="human features"):
        nets.output(net, robot, humans[0])
    with pytest.raises(ValueError, match="mask"):
        nets.output(net, robot, humans, torch.ones(3, 1, 4, dtype=torch.bool))
    with pytest.raises(ValueError, match="float32"):
        nets.output(net, robot.double(), humans.double())
    if net.kind == "q" and not net.recurrent:
        with pytest.raises(ValueError, match="not recurrent"):
            net.q_values(robot, humans, hidden=torch.zeros(3, 6, 64))


@pytest.mark.parametrize("where", ["end", "front"])
def test_padded_humans_change_nothing(nets, name, where):
    net = nets.build(name)
    robot, humans = nets.features(batch=4, steps=3)
    padded, mask = nets.with_padding(humans, where=where)
    with torch.no_grad():
        plain = nets.output(net, robot, humans)
        masked = nets.output(net, robot, padded, mask)
    torch.testing.assert_close(masked, plain, atol=1e-6, rtol=1e-6)


def test_partly_absent_humans(nets, name):
    """Padding that differs between samples and steps: each sample equals its unpadded self."""
    net = nets.build(name)
    robot, humans = nets.features(batch=2, steps=1, humans=6)
    mask = torch.tensor([[[True, False, True, True, False, True]], [[False, True, True, True, True, True]]])
    with torch.no_grad():
        out = nets.output(net, robot, humans, mask)
        for b in range(2):
            alone = nets.output(net, robot[b : b + 1], humans[b : b + 1, :, mask[b, 0]])
            torch.testing.assert_close(out[b : b + 1], alone, atol=1e-6, rtol=1e-6)


def test_permutation_invariance(nets, name):
    net = nets.build(name)
    robot, humans = nets.features(batch=3, steps=2, humans=6)
    order = torch.tensor([3, 0, 5, 1, 4, 2])
    with torch.no_grad():
        out = nets.output(net, robot, humans)
        permuted = nets.output(net, robot, humans[:, :, order])
    torch.testing.assert_close(permuted, out, atol=1e-5, rtol=1e-5)


def test_gradients_reach_every_parameter(nets, name):
    net = nets.build(name)
    robot, humans = nets.features(batch=3, steps=4)
    padded, mask = nets.with_padding(humans, extra=1)
    out = nets.output(net, robot, padded, mask)
    # a random projection: summing Q would cancel the advantage stream (its mean is subtracted)
    weights = torch.randn(out.shape, generator=torch.Generator().manual_seed(0))
    (out * weights).sum().backward()
    for pname, param in net.named_parameters():
        assert param.grad is not None, pname
        assert torch.isfinite(param.grad).all(), pname
        assert param.grad.abs().max() > 0, pname


@pytest.mark.parametrize("name", ["sarl", "mibe"])
def test_loss_falls_on_a_fixed_batch(nets, name):
    """A few hundred Adam steps fit a fixed target (a teacher network's outputs)."""
    net, teacher = nets.build(name, seed=0), nets.build(name, seed=1)
    robot, humans = nets.features(batch=32, steps=1, seed=3)
    with torch.no_grad():
        target = nets.output(teacher, robot, humans)
        target = (target - target.mean()) / target.std()
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    losses = []
    for _ in range(200):
        loss = torch.nn.functional.mse_loss(nets.output(net, robot, humans), target)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < losses[0] / 5, (losses[0], losses[-1])


def test_empty_crowds(nets, name):
    """No human at all, or none present: finite outputs (CADRL has no pair to score and says so)."""
    net = nets.build(name)
    robot, humans = nets.features(batch=2, steps=2, humans=3)
    cases = [(humans[:, :, :0], None), (humans, torch.zeros(2, 2, 3, dtype=torch.bool))]
    for crowd, mask in cases:
        if name == "cadrl":
            with pytest.raises(ValueError, match="at least one"):
                nets.output(net, robot, crowd, mask)
            continue
        with torch.no_grad():
            assert torch.isfinite(nets.output(net, robot, crowd, mask)).all()
