"""The environment model: integration, invariances, padding, and learning ORCA's crowd."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mibe_lab.config import scenario_config
from mibe_lab.nets import ConstantVelocityPredictor, StatePredictor
from mibe_lab.sim.crowd import CrowdSim


def crowd(batch=4, n=5, seed=0):
    g = torch.Generator().manual_seed(seed)
    humans = torch.empty(batch, n, 5)
    humans[..., :2] = (torch.rand(batch, n, 2, generator=g) - 0.5) * 8
    humans[..., 2:4] = torch.randn(batch, n, 2, generator=g) * 0.5
    humans[..., 4] = 0.3
    return humans


@pytest.mark.parametrize("cls", [ConstantVelocityPredictor, StatePredictor])
def test_integrates_like_the_simulator(cls):
    torch.manual_seed(0)
    predictor, humans = cls(dt=0.4), crowd()
    with torch.no_grad():
        nxt = predictor(humans)
    assert nxt.shape == humans.shape
    torch.testing.assert_close(nxt[..., :2], humans[..., :2] + 0.4 * nxt[..., 2:4])
    torch.testing.assert_close(nxt[..., 4], humans[..., 4])
    if cls is ConstantVelocityPredictor:
        torch.testing.assert_close(nxt[..., 2:4], humans[..., 2:4])
        assert not list(predictor.parameters())


def test_learned_predictor_is_translation_invariant_and_ignores_padding():
    torch.manual_seed(0)
    predictor, humans = StatePredictor(), crowd()
    shift = torch.tensor([3.0, -7.0])
    garbage = torch.full((4, 2, 5), float("nan"))
    padded = torch.cat([humans, garbage], 1)
    mask = torch.cat([torch.ones(4, 5, dtype=torch.bool), torch.zeros(4, 2, dtype=torch.bool)], 1)
    with torch.no_grad():
        nxt = predictor(humans)
        moved = humans.clone()
        moved[..., :2] += shift
        torch.testing.assert_close(predictor(moved)[..., :2], nxt[..., :2] + shift)
        out = predictor(padded, mask)
    torch.testing.assert_close(out[:, :5], nxt, atol=1e-6, rtol=1e-6)
    assert out[:, 5:].isnan().all()  # padded rows come back as they went in
    loss = predictor.loss(padded, padded, mask)
    assert torch.isfinite(loss)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="dt"):
        StatePredictor(dt=0.0)
    with pytest.raises(ValueError, match="humans"):
        StatePredictor()(torch.zeros(2, 5, 4))
    with pytest.raises(ValueError, match="mask"):
        ConstantVelocityPredictor()(torch.zeros(2, 5, 5), torch.ones(2, 4, dtype=torch.bool))


def orca_transitions(episodes=64, steps=40):
    """``(humans, next_humans, episode)`` of every live step, robot standing still."""
    sim = CrowdSim(scenario_config("general_dense"), episodes)
    sim.reset(np.arange(episodes))
    before, after, episode = [], [], []
    for _ in range(steps):
        live = ~sim.done
        state = sim.humans.copy()
        sim.step(np.zeros((episodes, 2)))
        before.append(state[live])
        after.append(sim.humans[live])
        episode.append(np.nonzero(live)[0])
    as_tensor = lambda x: torch.tensor(np.concatenate(x), dtype=torch.float32)  # noqa: E731
    return as_tensor(before), as_tensor(after), np.concatenate(episode)


def test_learned_predictor_beats_constant_velocity_on_orca():
    humans, next_humans, episode = orca_transitions()
    train, held_out = episode < 48, episode >= 48  # split by episode: unseen crowds
    torch.manual_seed(0)
    predictor = StatePredictor(dt=scenario_config("general_dense").time_step)
    optimizer = torch.optim.Adam(predictor.parameters(), lr=3e-3)
    x, y = humans[train], next_humans[train]
    g = torch.Generator().manual_seed(0)
    for _ in range(300):
        batch = torch.randint(0, len(x), (128,), generator=g)
        loss = predictor.loss(x[batch], y[batch])
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        learned = predictor.loss(humans[held_out], next_humans[held_out]).item()
        constant = ConstantVelocityPredictor().loss(humans[held_out], next_humans[held_out]).item()
    print(f"held-out MSE: learned {learned:.5f}, constant velocity {constant:.5f}")
    assert learned < 0.8 * constant
