"""The direction reward's extensions (``RewardConfig.attraction``, ``direction_form``), by hand."""

import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from mibe_lab.config import RewardConfig
from mibe_lab.inductive_bias import apf, fused_reward
from mibe_lab.inductive_bias.rewards import reward_terms
from mibe_lab.sim.events import step_events

PAPER = RewardConfig()
UNIT = RewardConfig(attraction="unit")
PROGRESS = RewardConfig(direction_form="progress")


def start_of_route(scenes):
    """Robot at (0, 0) heading for (0, 8); one human at (1.6, 0): surface distance 1.0 m."""
    robot = scenes.robot_state(0.0, 0.0, goal=(0.0, 8.0))
    return robot, scenes.human_states((1.6, 0.0))


def moved(scenes, vx, vy):
    return scenes.robot_state(0.25 * vx, 0.25 * vy, vx, vy, goal=(0.0, 8.0))


def test_the_paper_field_barely_bends_and_the_unit_one_does(scenes):
    robot, humans = start_of_route(scenes)
    push = 1.0 * (1 / 1.0 - 1 / 3.0) / 1.0**2  # eq. 15 at d = 1 m: 0.6667, along (-1, 0)
    np.testing.assert_allclose(apf.resultant_force(robot, humans)[0], [-push, 8.0])
    np.testing.assert_allclose(apf.resultant_force(robot, humans, attraction="unit")[0], [-push, 1.0])
    # the field's turn away from the goal: atan(0.667 / 8) = 4.8 degrees, atan(0.667 / 1) = 33.7
    assert math.degrees(math.atan2(push, 8.0)) == pytest.approx(4.76, abs=0.01)
    assert math.degrees(math.atan2(push, 1.0)) == pytest.approx(33.69, abs=0.01)
    # eq. 17 for straight at the goal: -0.1 * turn / pi
    straight = moved(scenes, 0.0, 1.0)
    for config, ahead in ((PAPER, 8.0), (UNIT, 1.0)):
        expected = -0.1 * math.atan2(push, ahead) / math.pi
        assert apf.direction_reward(config, robot, humans, straight)[0] == pytest.approx(expected)


def test_unit_attraction_is_delta_along_the_goal_and_zero_on_it(scenes):
    robot = scenes.robot_state(3.0, 0.0, goal=(0.0, 4.0))
    np.testing.assert_allclose(apf.attractive_force(robot, delta=2.0, attraction="unit")[0], [-1.2, 1.6])
    on_goal = scenes.robot_state(0.0, 4.0, goal=(0.0, 4.0))
    np.testing.assert_array_equal(apf.attractive_force(on_goal, attraction="unit")[0], [0.0, 0.0])


def test_progress_along_the_field_charges_stopping_and_sidesteps(scenes):
    robot, humans = start_of_route(scenes)  # no human: the field points at the goal, (0, 1)
    alone = humans[:, :0]
    cases = {
        (0.0, 1.0): 0.0,  # full speed along the field
        (0.0, 0.0): -0.1,  # standing still costs zeta
        (math.sqrt(0.5), math.sqrt(0.5)): 0.1 * math.sqrt(0.5) - 0.1,  # 45 degrees: -0.0293
        (0.0, -1.0): -0.2,  # full speed against it
        (0.0, 0.5): -0.05,  # half speed along it
    }
    for (vx, vy), expected in cases.items():
        got = apf.direction_reward(PROGRESS, robot, alone, moved(scenes, vx, vy))[0]
        assert got == pytest.approx(expected, abs=1e-12), (vx, vy)
    assert 0.1 * math.sqrt(0.5) - 0.1 == pytest.approx(-0.293 * 0.1, abs=1e-4)
    # the human bends the field: F_hat = (-0.667, 8) / 8.028, so straight ahead earns 0.1 * 0.99655 - 0.1
    got = apf.direction_reward(PROGRESS, robot, humans, moved(scenes, 0.0, 1.0))[0]
    assert got == pytest.approx(0.1 * 8.0 / math.hypot(2 / 3, 8.0) - 0.1)


def test_eq17_charges_a_creep_nothing_and_progress_charges_it(scenes):
    robot, humans = start_of_route(scenes)
    force = apf.resultant_force(robot, humans)[0]
    along = force / np.linalg.norm(force) * 0.05  # 0.05 m/s along the field
    creep = moved(scenes, *along)
    assert apf.direction_reward(PAPER, robot, humans, creep)[0] == pytest.approx(0.0, abs=1e-12)
    assert apf.direction_reward(PROGRESS, robot, humans, creep)[0] == pytest.approx(0.1 * 0.05 - 0.1)


def test_no_field_direction_gives_zero_in_every_form(scenes):
    on_goal = scenes.robot_state(0.0, 4.0, goal=(0.0, 4.0))
    alone = scenes.human_states((9.0, 9.0))
    for config in (PAPER, UNIT, PROGRESS, RewardConfig(attraction="unit", direction_form="progress")):
        assert apf.direction_reward(config, on_goal, alone, on_goal)[0] == 0.0


def test_weaker_weight_scales_every_form(scenes):
    robot, humans = start_of_route(scenes)
    step = moved(scenes, 0.6, 0.6)
    for form in ("heading", "progress"):
        full = apf.direction_reward(RewardConfig(direction_form=form), robot, humans, step)[0]
        weak = apf.direction_reward(RewardConfig(direction_form=form, zeta=0.025), robot, humans, step)[0]
        assert weak == pytest.approx(full / 4)


@pytest.mark.parametrize(
    "config", [UNIT, PROGRESS, RewardConfig(attraction="unit", direction_form="progress")]
)
def test_compiled_torch_and_reference_paths_agree(monkeypatch, config):
    rng = np.random.default_rng(5)
    robot = np.column_stack(
        [
            rng.uniform(-4, 4, (32, 2)),
            rng.uniform(-1, 1, (32, 2)),
            np.full(32, 0.3),
            rng.uniform(-4, 4, (32, 2)),
            np.ones(32),
            rng.uniform(-3, 3, 32),
        ]
    )
    humans = np.concatenate([rng.uniform(-4, 4, (32, 6, 4)), np.full((32, 6, 1), 0.3)], axis=-1)
    nxt = robot.copy()
    nxt[:, 2:4] = rng.uniform(-1, 1, (32, 2)) * 0.7
    fast = apf.direction_reward(config, robot, humans, nxt)
    as_torch = apf.direction_reward(config, *(torch.as_tensor(a) for a in (robot, humans, nxt)))
    np.testing.assert_allclose(as_torch.numpy(), fast, rtol=1e-12, atol=1e-15)
    monkeypatch.setattr(apf, "compiled", lambda *a: False)
    np.testing.assert_array_equal(apf.direction_reward(config, robot, humans, nxt), fast)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(0.0, 1.0),
    st.floats(-math.pi, math.pi),
)
def test_progress_lies_in_its_range(px, py, gx, gy, speed, heading):
    robot = np.array([[px, py, 0.0, 0.0, 0.3, gx, gy, 1.0, 0.0]])
    humans = np.array([[[px + 0.9, py, 0.0, 0.0, 0.3]]])
    nxt = robot.copy()
    nxt[0, 2:4] = speed * math.cos(heading), speed * math.sin(heading)
    for config in (PROGRESS, RewardConfig(attraction="unit", direction_form="progress")):
        value = apf.direction_reward(config, robot, humans, nxt)[0]
        assert -0.2 - 1e-12 <= value <= 1e-12


def test_the_fused_kernel_gives_the_unit_field_bit_for_bit():
    rng = np.random.default_rng(2)
    robot = np.column_stack(
        [
            rng.uniform(-4, 4, (20, 2)),
            np.zeros((20, 2)),
            np.full(20, 0.3),
            rng.uniform(-4, 4, (20, 2)),
            np.ones(20),
            np.zeros(20),
        ]
    )
    robot[0, 5:7] = robot[0, 0:2]  # on the goal
    humans = np.concatenate([rng.uniform(-4, 4, (20, 5, 4)), np.full((20, 5, 1), 0.3)], axis=-1)
    mask = rng.random((20, 5)) < 0.7
    force = fused_reward.resultant_force(
        robot, humans, mask, 1.0, 3.0, 1.0, False, apf._TINY, apf.CONTACT_EPS, True
    )
    np.testing.assert_array_equal(force, apf.resultant_force(robot, humans, mask=mask, attraction="unit"))


def test_reward_terms_carry_the_variant_into_the_total(scenes):
    robot, humans = start_of_route(scenes)
    step = moved(scenes, 0.0, 0.0)
    events = step_events(robot, humans, step, humans)
    terms = reward_terms(PROGRESS, robot, humans, step, humans, events, 0.25)
    assert terms["direction"][0] == pytest.approx(-0.1)
    assert terms["total"][0] == pytest.approx(terms["direction"][0] + terms["position"][0])


def test_unknown_switches_are_refused_with_the_allowed_values():
    with pytest.raises(ValueError, match=r"attraction='conic'; allowed: \('linear', 'unit'\)"):
        RewardConfig(attraction="conic")
    with pytest.raises(ValueError, match=r"direction_form='speed'; allowed: \('heading', 'progress'\)"):
        RewardConfig(direction_form="speed")
    with pytest.raises(ValueError, match="attraction='x'"):
        apf.attractive_force(np.zeros((1, 9)), attraction="x")
