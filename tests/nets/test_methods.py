"""Each method's defining detail: min over pairs, distance order, attention, dueling, memory."""

from __future__ import annotations

import pytest
import torch

from mibe_lab.nets import CADRL, LSTMRL, MIBE, SARL, DuelingHead
from mibe_lab.nets.lstm_rl import _DA


def test_dueling_head_subtracts_each_samples_own_mean():
    """Regression: SG-D3QN's code subtracted the batch mean, coupling samples."""
    head = DuelingHead(81, hidden=())  # one linear layer per stream: advantage = x, value = 0
    with torch.no_grad():
        head.advantage[0].weight.copy_(torch.eye(81))
        head.advantage[0].bias.zero_()
        head.value[0].weight.zero_()
        head.value[0].bias.fill_(2.0)
    ramp = torch.arange(81.0)
    x = torch.stack([ramp / 81, 1000.0 + 10 * ramp])  # advantages of very different size
    with torch.no_grad():
        q = head(x)
        expected = 2.0 + x - x.mean(-1, keepdim=True)  # hand-computed, per sample
        torch.testing.assert_close(q, expected)
        torch.testing.assert_close(q[:1], head(x[:1]))  # a sample's Q ignores its batch mates
        torch.testing.assert_close(q.mean(-1), torch.full((2,), 2.0))


def test_cadrl_takes_the_minimum_over_present_humans(nets):
    net = nets.build("cadrl")
    robot, humans = nets.features(batch=2, steps=3)
    with torch.no_grad():
        pairs = net.pair_values(robot, humans)
        torch.testing.assert_close(net.value(robot, humans), pairs.amin(-1))
        mask = torch.ones(2, 3, 5, dtype=torch.bool)
        mask[..., 0] = False
        torch.testing.assert_close(net.value(robot, humans, mask), pairs[..., 1:].amin(-1))
    with pytest.raises(ValueError, match="at least one"):
        net.value(robot, humans, torch.zeros(2, 3, 5, dtype=torch.bool))


def test_lstm_rl_reads_the_closest_human_last(nets):
    net = nets.build("lstm_rl")
    robot, humans = nets.features(batch=1, steps=1, humans=4)
    humans[..., _DA] = torch.tensor([2.0, 5.0, 1.0, 3.0])
    with torch.no_grad():
        sequence = net.embedding(
            torch.cat([robot.expand(1, 1, 6).unsqueeze(2).expand(1, 1, 4, 6), humans], -1)
        )[0, 0, [1, 3, 0, 2]]  # 5, 3, 2, 1 m
        _, (h, _) = net.lstm(sequence[None])
        expected = net.value_mlp(torch.cat([robot[0, 0], h[0, 0]]))
        torch.testing.assert_close(net.value(robot, humans)[0, 0], expected[0])
        # no present human: the summary is the LSTM's zero initial state
        empty = net.value(robot, humans, torch.zeros(1, 1, 4, dtype=torch.bool))
        zero = net.value_mlp(torch.cat([robot[0, 0], torch.zeros(net.lstm.hidden_size)]))
        torch.testing.assert_close(empty[0, 0], zero[0])


def test_sarl_attention_is_a_distribution_over_present_humans(nets):
    net = nets.build("sarl")
    robot, humans = nets.features(batch=2, steps=2)
    padded, mask = nets.with_padding(humans, extra=2)
    with torch.no_grad():
        value, alpha = net.value_and_attention(robot, padded, mask)
        torch.testing.assert_close(value, net.value(robot, humans), atol=1e-6, rtol=1e-6)
    assert alpha.shape == (2, 2, 7)
    torch.testing.assert_close(alpha.sum(-1), torch.ones(2, 2))
    assert (alpha[..., 5:] == 0).all() and (alpha[..., :5] > 0).all()


@pytest.mark.parametrize("start", ["zeros", "carried"])
def test_mibe_steps_match_the_window(nets, start):
    net = nets.build("mibe")
    robot, humans = nets.features(batch=3, steps=4, humans=5)
    hidden0 = None if start == "zeros" else torch.randn(3, 6, net.config.hidden_dim)
    with torch.no_grad():
        q_window, hidden_window = net.q_values(robot, humans, hidden=hidden0)
        hidden, q_steps = hidden0, []
        for t in range(4):
            q, hidden = net.q_values(robot[:, t : t + 1], humans[:, t : t + 1], hidden=hidden)
            q_steps.append(q)
    torch.testing.assert_close(torch.cat(q_steps, 1), q_window, atol=1e-6, rtol=1e-6)
    torch.testing.assert_close(hidden, hidden_window, atol=1e-6, rtol=1e-6)


def test_mibe_memory_matters_and_the_ablation_has_none(nets):
    net, plain = nets.build("mibe"), nets.build("mibe_plain")
    robot, humans = nets.features(batch=2, steps=3)
    with torch.no_grad():
        q_window, _ = net.q_values(robot, humans)
        q_last, _ = net.q_values(robot[:, -1:], humans[:, -1:])
        assert (q_window[:, -1:] - q_last).abs().max() > 1e-4  # history changes the present
        q_plain, hidden = plain.q_values(robot, humans)
        assert hidden is None
        torch.testing.assert_close(q_plain[:, -1:], plain.q_values(robot[:, -1:], humans[:, -1:])[0])
    assert not hasattr(plain, "temporal") and not hasattr(net, "embedding")


def test_mibe_attention_weights(nets):
    net = nets.build("mibe")
    robot, humans = nets.features(batch=2, steps=2)
    padded, mask = nets.with_padding(humans, extra=1)
    with torch.no_grad():
        chi = net.attention(robot, padded, mask)
    assert chi.shape == (2, 2, net.config.gat_layers, 7, 7)
    torch.testing.assert_close(chi[..., :6, :].sum(-1), torch.ones(2, 2, 2, 6))
    assert (chi[..., 6] == 0).all()


def test_classes_are_modules():
    for cls in (CADRL, LSTMRL, SARL, MIBE):
        assert issubclass(cls, torch.nn.Module)
