import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from mibe_lab.config import RewardConfig
from mibe_lab.inductive_bias import rewards
from mibe_lab.inductive_bias.apf import direction_reward

DT = 0.25
UP = (0.0, 1.0)  # every hand-made step: the robot moves 0.25 m towards its goal at (0, 4)
KINDS = ("mibe", "mibe_position", "crowdnav", "sg_dqn")


def scene(scenes, name):
    """Hand-made steps; each comment gives the geometry the expected values below rely on."""
    robot, human = scenes.robot_state, scenes.human_states
    if name == "progress":  # (0, -4) -> (0, -3.75): d_g 8 -> 7.75; nearest human 8.3 m away
        return scenes.transition(robot(0.0, -4.0), human((4.0, 4.0)), UP)
    if name == "success":  # (0, 3.8) -> (0, 4.05): d_g 0.2 -> 0.05 < r = 0.3
        return scenes.transition(robot(0.0, 3.8), human((4.0, -4.0)), UP)
    if name == "collision":  # into a human at (0, 0.8): closest centres 0.55, separation -0.05
        return scenes.transition(robot(0.0, 0.0), human((0.0, 0.8)), UP)
    if name == "discomfort":  # passes a human at (0.7, 0.25): closest centres 0.7, separation 0.1
        return scenes.transition(robot(0.0, 0.0), human((0.7, 0.25)), UP)
    if name == "two_close":  # as discomfort plus a human at (-0.75, 0.25): separation 0.15
        return scenes.transition(robot(0.0, 0.0), human((0.7, 0.25), (-0.75, 0.25)), UP)
    raise KeyError(name)


def discomfort_direction():
    # eq. 12-17 at the state before the "discomfort" step: robot (0, 0), human (0.7, 0.25)
    offset = np.array([-0.7, -0.25])
    centre = math.hypot(0.7, 0.25)  # 0.7433
    d = centre - 0.6  # 0.1433
    force = (1 / d - 1 / 3) / d**2 * offset / centre + np.array([0.0, 4.0])
    # F ~ (-304.7, -104.8): theta_resu ~ -2.81 rad, 4.38 rad from pi/2 one way, 1.90 the other
    gap = abs(math.atan2(force[1], force[0]) - math.pi / 2)
    return -0.1 * min(gap, 2 * math.pi - gap) / math.pi


EXPECTED = {
    # mibe: direction + goal + collision + safety (eq. 24, 23, 18-22)
    ("progress", "mibe"): 0.0 + 0.1 * (8.0 - 7.75),
    ("success", "mibe"): 0.0 + 1.0,
    # collision: goal and safety terms 0; the direction reward sees F = (0, 4 - (1/0.2 - 1/3)/0.04)
    # = (0, -112.7), pointing down while the robot moved up: gap pi -> -0.1
    ("collision", "mibe"): -0.1 - 0.25,
    ("discomfort", "mibe"): discomfort_direction() + 0.1 * 0.25 + (0.1 - 0.2),
    ("two_close", "mibe"): None,  # direction differs; checked through the safety term below
    ("progress", "mibe_position"): 0.1 * 0.25,
    ("success", "mibe_position"): 1.0,
    ("collision", "mibe_position"): -0.25,
    ("discomfort", "mibe_position"): 0.1 * 0.25 + (0.1 - 0.2),
    ("two_close", "mibe_position"): 0.1 * 0.25 + (0.1 - 0.2) + (0.15 - 0.2),
    # crowdnav: one case per step; discomfort (d_min - 0.2) * 0.5 * dt with the minimum only
    ("progress", "crowdnav"): 0.0,
    ("success", "crowdnav"): 1.0,
    ("collision", "crowdnav"): -0.25,
    ("discomfort", "crowdnav"): (0.1 - 0.2) * 0.5 * 0.25,
    ("two_close", "crowdnav"): (0.1 - 0.2) * 0.5 * 0.25,
    # sg_dqn: terminal + 0.2 * progress + 1.0 * sum of (d - 0.2), on every step
    ("progress", "sg_dqn"): 0.2 * 0.25,
    ("success", "sg_dqn"): 0.25 + 0.2 * (0.2 - 0.05),
    ("collision", "sg_dqn"): -0.25 + 0.2 * 0.25 + (-0.05 - 0.2),
    ("discomfort", "sg_dqn"): 0.2 * 0.25 + (0.1 - 0.2),
    ("two_close", "sg_dqn"): 0.2 * 0.25 + (0.1 - 0.2) + (0.15 - 0.2),
}


@pytest.mark.parametrize(("name", "kind"), [k for k, v in EXPECTED.items() if v is not None])
def test_hand_computed_rewards(scenes, name, kind):
    step = scene(scenes, name)
    events = step[-1]
    assert bool(events.collision[0]) == (name == "collision")
    assert bool(events.success[0]) == (name == "success")
    value = rewards.reward(RewardConfig(kind=kind), *step, DT)
    assert value.shape == (1,)
    assert value[0] == pytest.approx(EXPECTED[(name, kind)], abs=1e-9)


def test_mibe_terms_are_named_and_add_up(scenes):
    terms = rewards.reward_terms(RewardConfig(), *scene(scenes, "two_close"), DT)
    assert tuple(terms) == rewards.TERMS
    assert terms["goal"][0] == pytest.approx(0.025)
    assert terms["collision"][0] == 0.0
    assert terms["safety"][0] == pytest.approx(-0.1 - 0.05)  # eq. 21 sums over both humans
    assert terms["position"][0] == pytest.approx(0.025 - 0.15)
    assert terms["total"][0] == pytest.approx(terms["direction"][0] + terms["position"][0])
    collision = rewards.reward_terms(RewardConfig(), *scene(scenes, "collision"), DT)
    assert (collision["goal"][0], collision["safety"][0]) == (0.0, 0.0)
    assert collision["collision"][0] == -0.25


def test_timeout_has_no_reward_of_its_own(scenes):
    robot, humans = scenes.robot_state(0.0, 0.0), scenes.human_states((0.7, 0.25))
    timed = scenes.transition(robot, humans, UP, timed_out=np.array([True]))
    plain = scenes.transition(robot, humans, UP)
    assert bool(timed[-1].timeout[0])
    # CrowdNav's if/elif chain checks timeout first: no discomfort penalty on that step
    assert rewards.reward(RewardConfig(kind="crowdnav"), *timed, DT)[0] == 0.0
    for kind in ("mibe", "mibe_position", "sg_dqn"):
        cfg = RewardConfig(kind=kind)
        assert rewards.reward(cfg, *timed, DT)[0] == rewards.reward(cfg, *plain, DT)[0]


def test_safety_threshold_is_inclusive_and_zero_at_d_safe(scenes):
    # separation exactly d_safe: human at (0.8, 0.25) -> 0.8 - 0.6 = 0.2
    step = scenes.transition(scenes.robot_state(0.0, 0.0), scenes.human_states((0.8, 0.25)), UP)
    assert rewards.safety_reward(RewardConfig(), step[-1])[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("kind", "expected"), [("mibe", 0.025), ("mibe_position", 0.025), ("crowdnav", 0.0), ("sg_dqn", 0.05)]
)
def test_empty_crowd(scenes, kind, expected):
    # (0, -4) -> (0, -3.75) with no humans at all: progress only
    step = scenes.transition(scenes.robot_state(0.0, -4.0), np.zeros((1, 0, 5)), UP)
    assert rewards.reward(RewardConfig(kind=kind), *step, DT)[0] == pytest.approx(expected)


def test_padded_humans_change_nothing(scenes):
    robot = scenes.robot_state(0.0, 0.0)
    real = scenes.human_states((0.7, 0.25))
    # a padded slot sitting on the robot: it would be a collision if it were real
    padded = scenes.human_states((0.7, 0.25), (0.0, 0.0))
    mask = np.array([[True, False]])
    for kind in KINDS:
        cfg = RewardConfig(kind=kind)
        alone = rewards.reward(cfg, *scenes.transition(robot, real, UP), DT)
        step = scenes.transition(robot, padded, UP, mask=mask)
        assert rewards.reward(cfg, *step, DT)[0] == pytest.approx(alone[0])
        assert rewards.reward(cfg, *step, DT, mask=mask)[0] == pytest.approx(alone[0])


def batch_of_scenes(scenes):
    """All hand-made scenes stacked into one batch of 2 humans each (a far human pads)."""
    parts = []
    for name in ("progress", "success", "collision", "discomfort", "two_close"):
        robot, humans, next_robot, next_humans, _ = scene(scenes, name)
        if humans.shape[1] == 1:
            far = scenes.human_states((-4.0, -4.0))
            humans, next_humans = (np.concatenate([h, far], 1) for h in (humans, next_humans))
        parts.append((robot, humans, next_robot, next_humans))
    return [np.concatenate(p) for p in zip(*parts, strict=True)]


@pytest.mark.parametrize("kind", KINDS)
def test_batch_matches_single_and_torch_matches_numpy(scenes, kind):
    from mibe_lab.sim.events import step_events

    cfg = RewardConfig(kind=kind)
    states = batch_of_scenes(scenes)
    events = step_events(*states, d_safe=0.2)
    batch = rewards.reward_terms(cfg, *states, events, DT)
    for b in range(states[0].shape[0]):
        single = [s[b : b + 1] for s in states]
        value = rewards.reward(cfg, *single, step_events(*single, d_safe=0.2), DT)
        assert batch["total"][b] == pytest.approx(value[0])
    for dtype in (torch.float64, torch.float32):
        tensors = scenes.to_torch(*states, dtype=dtype)
        got = rewards.reward_terms(cfg, *tensors, step_events(*tensors, d_safe=0.2), DT)
        for term in rewards.TERMS:
            assert got[term].dtype == dtype
            np.testing.assert_allclose(got[term].numpy(), batch[term], rtol=1e-4, atol=1e-6)


coordinate = st.floats(-3, 3, allow_nan=False)


@settings(max_examples=100, deadline=None)
@given(
    start=st.tuples(coordinate, coordinate),
    velocity=st.tuples(st.floats(-1, 1), st.floats(-1, 1)),
    humans=st.lists(
        st.tuples(coordinate, coordinate, st.floats(-1, 1), st.floats(-1, 1)), min_size=1, max_size=4
    ),
    on_robot=st.booleans(),
    kind=st.sampled_from(KINDS),
)
def test_property_terms_finite_and_consistent(scenes, start, velocity, humans, on_robot, kind):
    rows = list(humans) + ([(start[0], start[1], 0.0, 0.0)] if on_robot else [])
    step = scenes.transition(scenes.robot_state(*start), scenes.human_states(*rows), velocity)
    cfg = RewardConfig(kind=kind)
    terms = rewards.reward_terms(cfg, *step, DT)
    for term in rewards.TERMS:
        assert np.isfinite(terms[term]).all(), term
    assert terms["position"] == pytest.approx(terms["goal"] + terms["collision"] + terms["safety"])
    assert terms["total"] == pytest.approx(terms["direction"] + terms["position"])
    assert -cfg.zeta <= terms["direction"][0] <= 0.0
    if kind == "mibe":
        assert terms["direction"][0] == pytest.approx(direction_reward(cfg, *step[:3])[0])
    else:
        assert terms["direction"][0] == 0.0


def test_bad_input_raises_naming_the_value(scenes):
    step = scene(scenes, "progress")
    with pytest.raises(ValueError, match="bogus"):
        RewardConfig(kind="bogus")
    cfg = RewardConfig()
    object.__setattr__(cfg, "kind", "bogus")  # bypass the frozen config's own check
    with pytest.raises(ValueError, match="bogus"):
        rewards.reward(cfg, *step, DT)
    with pytest.raises(ValueError, match="dt=0"):
        rewards.reward(RewardConfig(), *step, 0)
    robot, humans, next_robot, next_humans, events = step
    with pytest.raises(ValueError, match=r"\(1, 8\)"):
        rewards.reward(RewardConfig(), robot, humans, next_robot[:, :8], next_humans, events, DT)
    short = events._replace(separation=events.separation[:, :0])
    with pytest.raises(ValueError, match=r"\(1, 0\)"):
        rewards.reward(RewardConfig(), robot, humans, next_robot, next_humans, short, DT)
    negative = humans.copy()
    negative[0, 0, 4] = -0.3
    with pytest.raises(ValueError, match="-0.3"):
        rewards.reward(RewardConfig(), robot, negative, next_robot, next_humans, events, DT)


def test_discounted_terms_by_hand():
    from mibe_lab.inductive_bias.rewards import discounted_terms, episode_reward_terms

    # robot walks 0.25 m/step straight at its goal, one far human: progress 0.1 * 0.25 per step
    robot = np.array([[0.0, -4.0 + 0.25 * k, 0.0, 1.0, 0.3, 0.0, 4.0, 1.0, np.pi / 2] for k in range(3)])
    humans = np.tile(np.array([[4.0, 4.0, 0.0, 0.0, 0.3]]), (3, 1, 1))
    config = RewardConfig()
    per_step = episode_reward_terms(config, robot, humans, 0.25)
    assert per_step["goal"] == pytest.approx([0.025, 0.025])
    sums = discounted_terms(config, robot, humans, 0.25, gamma_bar=0.5)
    assert sums["goal"] == pytest.approx(0.025 + 0.5 * 0.025)
    assert sums["total"] == pytest.approx(per_step["total"][0] + 0.5 * per_step["total"][1])
    with pytest.raises(ValueError, match="gamma_bar"):
        discounted_terms(config, robot, humans, 0.25, gamma_bar=1.5)
    with pytest.raises(ValueError, match="T >= 1"):
        episode_reward_terms(config, robot[:1], humans[:1], 0.25)
