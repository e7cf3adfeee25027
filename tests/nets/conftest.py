"""Inputs and network factories shared by the network tests (reached through fixtures)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
import torch

from mibe_lab.config import NetConfig
from mibe_lab.nets import make_network

NAMES = ("cadrl", "lstm_rl", "sarl", "rgl", "sg_dqn", "mibe", "mibe_plain")


def build(name: str, seed: int = 0) -> torch.nn.Module:
    """Network ``name`` with fixed initial weights; ``mibe_plain`` is the plain-GAT ablation."""
    torch.manual_seed(seed)
    if name == "mibe_plain":
        return make_network("mibe", NetConfig(multi_interaction=False))
    return make_network(name)


def features(batch: int = 3, steps: int = 1, humans: int = 5, seed: int = 0):
    """Plausible robot-centric features ``(B, T, 6)``, ``(B, T, N, 7)`` (da, radius_sum consistent)."""
    g = torch.Generator().manual_seed(seed)
    robot = torch.rand(batch, steps, 6, generator=g)
    robot[..., 0] *= 8.0  # dg
    human = torch.empty(batch, steps, humans, 7)
    human[..., :2] = (torch.rand(batch, steps, humans, 2, generator=g) - 0.5) * 8.0
    human[..., 2:4] = torch.randn(batch, steps, humans, 2, generator=g) * 0.5
    human[..., 4] = 0.3
    human[..., 5] = human[..., :2].norm(dim=-1)
    human[..., 6] = 0.6
    return robot, human


def output(net: torch.nn.Module, robot, humans, mask=None, hidden=None) -> torch.Tensor:
    """Values ``(B, T)`` or Q values ``(B, T, 81)``, whichever the network gives."""
    if net.kind == "value":
        return net.value(robot, humans, mask)
    return net.q_values(robot, humans, mask, hidden)[0]


def with_padding(humans, extra: int = 3, seed: int = 1, where: str = "end"):
    """Insert ``extra`` garbage humans (at the end or at the front); returns humans and mask."""
    g = torch.Generator().manual_seed(seed)
    b, t, n, d = humans.shape
    garbage = torch.randn(b, t, extra, d, generator=g) * 1e3
    garbage[..., 0, 0] = float("nan")
    garbage[..., -1, 1] = float("inf")
    mask = torch.ones(b, t, n, dtype=torch.bool)
    pad = torch.zeros(b, t, extra, dtype=torch.bool)
    if where == "end":
        return torch.cat([humans, garbage], 2), torch.cat([mask, pad], 2)
    return torch.cat([garbage, humans], 2), torch.cat([pad, mask], 2)


@pytest.fixture(autouse=True)
def one_thread():
    """Tiny models run fastest (and measure fairly) on one thread; restore afterwards."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="session")
def nets():
    """The helpers above as one namespace."""
    return SimpleNamespace(
        NAMES=NAMES, build=build, features=features, output=output, with_padding=with_padding
    )


def pytest_generate_tests(metafunc):
    """Every test that takes ``name`` runs once per network."""
    marked = any("name" in m.args[0] for m in metafunc.definition.iter_markers("parametrize"))
    if "name" in metafunc.fixturenames and not marked:
        metafunc.parametrize("name", NAMES)
