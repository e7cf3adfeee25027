import matplotlib

matplotlib.use("Agg")

import dataclasses  # noqa: E402

import ipywidgets as widgets  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import torch  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from mibe_lab.config import NetConfig, RewardConfig, scenario_config  # noqa: E402
from mibe_lab.evaluate import run_episodes  # noqa: E402
from mibe_lab.inductive_bias.angular_grid import angular_grid  # noqa: E402
from mibe_lab.inductive_bias.apf import direction_reward, resultant_force  # noqa: E402
from mibe_lab.inductive_bias.graph_attention import GraphAttention  # noqa: E402
from mibe_lab.inductive_bias.rewards import TERMS, reward_terms  # noqa: E402
from mibe_lab.nets.base import featurize  # noqa: E402
from mibe_lab.policies import make_policy  # noqa: E402
from mibe_lab.sim.crowd import CrowdSim  # noqa: E402
from mibe_lab.sim.events import step_events  # noqa: E402
from mibe_lab.state import robot_centric  # noqa: E402
from mibe_lab.viz.apf_plot import apf_explorer, apf_view, force_field, heading_rewards  # noqa: E402
from mibe_lab.viz.attention_plot import attention_explorer, attention_view  # noqa: E402
from mibe_lab.viz.grid_plot import angular_grid_explorer, angular_grid_view  # noqa: E402
from mibe_lab.viz.reward_plot import (  # noqa: E402
    REWARD_KINDS_SHOWN,
    episode_reward_terms,
    reward_explorer,
    reward_view,
)

CONFIG = scenario_config("general_dense")
DT = CONFIG.time_step


@pytest.fixture(scope="module")
def scene():
    sim = CrowdSim(CONFIG, 1)
    sim.reset([2_000_000])
    for _ in range(8):
        sim.step(np.array([[0.0, 0.5]]))
    return sim.robot[0].copy(), sim.humans[0].copy()


@pytest.fixture(scope="module")
def records():
    return run_episodes(make_policy("orca", CONFIG), CONFIG, 4, record=True)


def test_force_field_matches_resultant_force_at_each_point(scene):
    robot, humans = scene
    config = RewardConfig(delta=0.7, phi=1.3, d_huma=2.0)
    xs, ys, field = force_field(config, robot, humans, extent=4.0, points=7)
    assert field.shape == (7, 7, 2)
    moved = robot.copy()
    moved[:2] = xs[5], ys[2]
    expected = resultant_force(moved[None], humans[None], delta=0.7, phi=1.3, d_huma=2.0)[0]
    np.testing.assert_allclose(field[2, 5], expected)


def test_heading_rewards_are_eq17_of_each_heading(scene):
    robot, humans = scene
    config = RewardConfig(zeta=0.3)
    headings, rewards = heading_rewards(config, robot, humans)
    assert headings.shape == rewards.shape == (16,)
    j = 5
    after = robot.copy()
    after[2:4] = np.cos(headings[j]), np.sin(headings[j])
    expected = direction_reward(config, robot[None], humans[None], after[None])[0]
    assert rewards[j] == pytest.approx(expected)
    assert rewards.min() >= -0.3 and rewards.max() <= 0.0


def test_apf_view_numbers_at_moved_robot(scene):
    robot, humans = scene
    fig, drawn = apf_view(robot, humans, delta=2.0, phi=0.5, d_huma=2.5, zeta=0.2, x=1.0, y=-1.0)
    assert isinstance(fig, Figure) and len(fig.axes) == 3  # field, colour bar, polar bars
    moved = robot.copy()
    moved[:2] = 1.0, -1.0
    force = resultant_force(moved[None], humans[None], delta=2.0, phi=0.5, d_huma=2.5)[0]
    np.testing.assert_allclose(drawn["force"], force)
    assert drawn["theta_resu"] == pytest.approx(np.arctan2(force[1], force[0]))
    config = RewardConfig(delta=2.0, phi=0.5, d_huma=2.5, zeta=0.2)
    np.testing.assert_allclose(drawn["rewards"], heading_rewards(config, moved, humans)[1])
    # the heading closest to the expected direction is the best one
    gap = np.abs(np.angle(np.exp(1j * (drawn["headings"] - drawn["theta_resu"]))))
    assert np.argmax(drawn["rewards"]) == np.argmin(gap)


def test_episode_reward_terms_match_reward_terms_step_by_step(records):
    i = 0
    robot_path, human_path = records.robot_path[i], records.human_path[i]
    config = RewardConfig()
    terms = episode_reward_terms(config, robot_path, human_path, DT)
    assert set(terms) == set(TERMS) and len(terms["total"]) == len(robot_path) - 1
    k = 3
    before, after = slice(k, k + 1), slice(k + 1, k + 2)
    events = step_events(robot_path[before], human_path[before], robot_path[after], human_path[after])
    single = reward_terms(
        config, robot_path[before], human_path[before], robot_path[after], human_path[after], events, DT
    )
    for term in TERMS:
        assert terms[term][k] == pytest.approx(single[term][0])


def test_recomputed_events_agree_with_the_simulator(records):
    for i, outcome in enumerate(records.outcome):
        terms = episode_reward_terms(RewardConfig(), records.robot_path[i], records.human_path[i], DT)
        collided = terms["collision"] < 0
        assert collided.any() == (outcome == "collision")
        if outcome == "collision":
            assert collided[-1] and collided.sum() == 1


def test_reward_view_returns_per_kind(records):
    i = int(np.flatnonzero(records.outcome == "success")[0])
    fig, drawn = reward_view(records, episode=i, zeta=0.2, tau=-0.5, dt=DT)
    assert isinstance(fig, Figure)
    base = RewardConfig(zeta=0.2, tau=-0.5)
    for kind in REWARD_KINDS_SHOWN:
        terms = episode_reward_terms(
            dataclasses.replace(base, kind=kind), records.robot_path[i], records.human_path[i], DT
        )
        assert drawn["returns"][kind] == pytest.approx(terms["total"].sum())
    assert drawn["terms"]["goal"][-1] == pytest.approx(base.varsigma)  # success pays varsigma


def test_angular_grid_view_is_the_robot_centric_grid(scene):
    robot, humans = scene
    fig, drawn = angular_grid_view(robot, humans, human=3, sectors=8, radius=2.5)
    assert isinstance(fig, Figure)
    positions = robot_centric(robot[None], humans[None])[1][..., :2]
    np.testing.assert_allclose(drawn["grid"], angular_grid(positions, sectors=8, radius=2.5)[0, 3])
    assert drawn["sector_start"] == pytest.approx(np.pi / 2)  # goal straight up


def _gat_attention():
    torch.manual_seed(0)
    gat = GraphAttention(NetConfig(hidden_dim=7, gat_layers=1))

    def attention(robot, humans):
        with torch.no_grad():
            f = featurize(robot, humans)
            nodes = torch.cat([f.robot[:, None, :].new_zeros(1, 1, 7), f.humans], 1)
            return gat(nodes)[1][0, 0].numpy()

    return attention


def test_attention_view_draws_the_robot_row(scene):
    robot, humans = scene
    attention = _gat_attention()
    fig, drawn = attention_view(attention, robot, humans, x=1.0, y=0.0)
    moved = robot.copy()
    moved[:2] = 1.0, 0.0
    np.testing.assert_allclose(drawn["weights"], attention(moved[None], humans[None]))
    np.testing.assert_allclose(drawn["weights"].sum(-1), 1.0, rtol=1e-6)
    edges = [line for line in fig.axes[0].lines if len(line.get_xdata()) == 2]
    widths = [line.get_linewidth() for line in edges]
    assert np.argmax(widths) == np.argmax(drawn["weights"][0, 1:])


def test_explorers_build_and_update_without_a_browser(scene, records):
    robot, humans = scene
    built = [
        apf_explorer(robot, humans),
        reward_explorer(records, DT),
        angular_grid_explorer(robot, humans),
        attention_explorer(_gat_attention(), robot, humans),
    ]
    for box in built:
        assert isinstance(box, widgets.VBox)
        sliders, out = box.children
        assert isinstance(out, widgets.Output) and sliders.children
        first = sliders.children[0]
        first.value = first.max  # triggers the view again; must not raise


def test_the_grid_explorer_counts_humans_from_one_as_the_lesson_does(scene):
    """Regression: the slider counted from 0 while notebook 04's text counts from 1."""
    robot, humans = scene
    box = angular_grid_explorer(robot, humans)
    human = box.children[0].children[0]
    assert (human.description, human.min, human.max) == ("human", 1, len(humans))
    human.value = 2
    _, expected = angular_grid_view(robot, humans, human=1)
    np.testing.assert_array_equal(box.update()["grid"], expected["grid"])
