import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from mibe_lab.config import RewardConfig
from mibe_lab.inductive_bias import apf

CFG = RewardConfig()


def scene_one_human(scenes):
    # robot at (0, 0) heading for (0, 4); one human at (1, 0); both radius 0.3
    return scenes.robot_state(0.0, 0.0), scenes.human_states((1.0, 0.0))


def test_hand_computed_fields(scenes):
    robot, humans = scene_one_human(scenes)
    # eq. 12: U_attr = 1/2 * delta * d_g^2 = 1/2 * 1 * 4^2
    assert apf.attractive_potential(robot)[0] == pytest.approx(8.0)
    # eq. 14 (as a vector): delta * (g - p_0) = (0, 4)
    np.testing.assert_allclose(apf.attractive_force(robot)[0], [0.0, 4.0])
    # d_1 = |p_0 - p_1| - r_0 - r_1 = 1 - 0.6 = 0.4 (surface distance)
    d = 1.0 - 0.6
    np.testing.assert_allclose(apf.surface_distance(robot, humans)[0], [d])
    # eq. 13: 1/2 * phi * (1/d - 1/d_huma)^2
    assert apf.repulsive_potential(robot, humans)[0, 0] == pytest.approx(0.5 * (1 / d - 1 / 3) ** 2)
    # eq. 15: phi * (1/d - 1/d_huma) / d^2 along the unit vector away from the human, (-1, 0)
    magnitude = (1 / d - 1 / 3) / d**2  # = 13.5417
    np.testing.assert_allclose(apf.repulsive_force(robot, humans)[0, 0], [-magnitude, 0.0])
    # eq. 16: sum of both
    force = apf.resultant_force(robot, humans)[0]
    np.testing.assert_allclose(force, [-magnitude, 4.0])
    # eq. 17 for a robot that moved straight up (theta_0 = pi/2): theta_resu = atan2(4, -13.54)
    theta_resu = math.atan2(4.0, -magnitude)  # pi - atan(4 / 13.5417) = 2.8542 rad
    next_robot = scenes.robot_state(0.0, 0.25, 0.0, 1.0)
    expected = -0.1 * abs(theta_resu - math.pi / 2) / math.pi  # -0.1 * 1.2834 / pi
    assert apf.direction_reward(CFG, robot, humans, next_robot)[0] == pytest.approx(expected)
    assert expected == pytest.approx(-0.04086, abs=1e-5)


def test_constants_come_from_config(scenes):
    robot, humans = scene_one_human(scenes)
    d = 0.4
    cfg = RewardConfig(delta=2.0, phi=3.0, d_huma=2.0, zeta=0.5)
    force = apf.resultant_force(robot, humans, delta=cfg.delta, phi=cfg.phi, d_huma=cfg.d_huma)[0]
    magnitude = 3.0 * (1 / d - 1 / 2.0) / d**2
    np.testing.assert_allclose(force, [-magnitude, 2.0 * 4.0])
    next_robot = scenes.robot_state(0.0, 0.25, 0.0, 1.0)
    expected = -0.5 * abs(math.atan2(8.0, -magnitude) - math.pi / 2) / math.pi
    assert apf.direction_reward(cfg, robot, humans, next_robot)[0] == pytest.approx(expected)


def test_force_vanishes_outside_influence_radius(scenes):
    robot = scenes.robot_state(0.0, 0.0)
    # surface distance 3.0 (the edge: (1/3 - 1/3) = 0) and 3.01 (outside): no force either way
    humans = scenes.human_states((3.6, 0.0), (0.0, -3.61))
    np.testing.assert_allclose(apf.repulsive_force(robot, humans)[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(apf.repulsive_potential(robot, humans)[0], 0.0, atol=1e-12)


def test_force_is_minus_gradient_of_potential(scenes):
    # oracle: autograd of U_attr + sum U_rep with respect to the robot position
    rng = np.random.default_rng(0)
    for _ in range(20):
        robot = scenes.robot_state(*rng.uniform(-2, 2, 2), goal=tuple(rng.uniform(-4, 4, 2)))
        humans = scenes.human_states(*[(x, y) for x, y in rng.uniform(-3, 3, (4, 2))])
        robot_t, humans_t = scenes.to_torch(robot, humans)
        if apf.surface_distance(robot_t, humans_t).min() < 2 * apf.CONTACT_EPS:
            continue
        position = robot_t[:, :2].clone().requires_grad_(True)
        state = torch.cat([position, robot_t[:, 2:]], -1)
        energy = apf.attractive_potential(state) + apf.repulsive_potential(state, humans_t).sum(-1)
        (gradient,) = torch.autograd.grad(energy.sum(), position)
        torch.testing.assert_close(apf.resultant_force(robot_t, humans_t), -gradient)


def test_contact_is_clamped_and_coincident_centres_exert_no_force(scenes):
    robot = scenes.robot_state(0.0, 0.0)
    at_eps = scenes.human_states((0.6 + apf.CONTACT_EPS, 0.0))
    overlapping = scenes.human_states((0.3, 0.0))  # surface distance -0.3
    np.testing.assert_allclose(apf.repulsive_force(robot, overlapping), apf.repulsive_force(robot, at_eps))
    eps = apf.CONTACT_EPS
    assert apf.repulsive_force(robot, overlapping)[0, 0, 0] == pytest.approx(-(1 / eps - 1 / 3) / eps**2)
    coincident = scenes.human_states((0.0, 0.0))
    np.testing.assert_allclose(apf.repulsive_force(robot, coincident), 0.0)
    assert np.isfinite(apf.repulsive_potential(robot, coincident)).all()


def test_standing_still_uses_heading(scenes):
    robot = scenes.robot_state(0.0, 0.0)
    humans = scenes.human_states((10.0, 10.0))  # out of range: the force points at the goal, +y
    # stopped robot facing +x (theta = 0): gap pi/2 -> -zeta / 2
    stopped = scenes.robot_state(0.0, 0.0, 0.0, 0.0, theta=0.0)
    assert apf.motion_direction(stopped)[0] == 0.0
    assert apf.direction_reward(CFG, robot, humans, stopped)[0] == pytest.approx(-0.05)
    # stopped robot facing the goal: no penalty
    facing = scenes.robot_state(0.0, 0.0, 0.0, 0.0, theta=math.pi / 2)
    assert apf.direction_reward(CFG, robot, humans, facing)[0] == pytest.approx(0.0)


def test_moving_towards_and_away_from_the_force(scenes):
    robot = scenes.robot_state(0.0, 0.0)
    humans = scenes.human_states((10.0, 10.0))
    towards = scenes.robot_state(0.0, 0.25, 0.0, 1.0, theta=0.0)  # velocity wins over theta
    away = scenes.robot_state(0.0, -0.25, 0.0, -1.0)
    assert apf.direction_reward(CFG, robot, humans, towards)[0] == pytest.approx(0.0)
    assert apf.direction_reward(CFG, robot, humans, away)[0] == pytest.approx(-0.1)


def test_angle_difference_wraps(scenes):
    a, b = np.radians([179.0, 10.0]), np.radians([-179.0, 350.0])
    np.testing.assert_allclose(apf.angle_difference(a, b), np.radians([2.0, 20.0]))


def test_zero_resultant_gives_zero_reward(scenes):
    robot = scenes.robot_state(0.0, 4.0)  # on the goal, nobody near
    humans = scenes.human_states((10.0, 10.0))
    moving = scenes.robot_state(0.0, 3.75, 0.0, -1.0)
    assert apf.direction_reward(CFG, robot, humans, moving)[0] == 0.0


def test_mask_removes_humans(scenes):
    robot = scenes.robot_state(0.0, 0.0)
    both = scenes.human_states((1.0, 0.0), (-0.8, 0.5))
    only_first = both[:, :1]
    mask = np.array([[True, False]])
    np.testing.assert_allclose(
        apf.resultant_force(robot, both, mask=mask), apf.resultant_force(robot, only_first)
    )
    np.testing.assert_allclose(apf.repulsive_potential(robot, both, mask=mask)[:, 1], 0.0)


def test_batch_matches_single_scenes(scenes):
    rng = np.random.default_rng(1)
    robots = np.concatenate([scenes.robot_state(*rng.uniform(-2, 2, 2)) for _ in range(5)])
    humans = rng.uniform(-2, 2, (5, 3, 5))
    humans[..., 4] = 0.3
    next_robots = robots.copy()
    next_robots[:, 2:4] = rng.uniform(-1, 1, (5, 2))
    batch = apf.direction_reward(CFG, robots, humans, next_robots)
    for b in range(5):
        single = apf.direction_reward(CFG, robots[b : b + 1], humans[b : b + 1], next_robots[b : b + 1])
        assert batch[b] == pytest.approx(single[0])


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_numpy_and_torch_agree(scenes, dtype):
    rng = np.random.default_rng(2)
    robots = np.concatenate([scenes.robot_state(*rng.uniform(-2, 2, 2)) for _ in range(8)])
    humans = rng.uniform(-2, 2, (8, 4, 5))
    humans[..., 4] = 0.3
    next_robots = robots.copy()
    next_robots[:, 2:4] = rng.uniform(-1, 1, (8, 2))
    expected = apf.direction_reward(CFG, robots, humans, next_robots)
    got = apf.direction_reward(CFG, *scenes.to_torch(robots, humans, next_robots, dtype=dtype))
    assert got.dtype == dtype
    np.testing.assert_allclose(got.numpy(), expected, rtol=1e-4, atol=1e-6)
    force = apf.resultant_force(*scenes.to_torch(robots, humans, dtype=dtype))
    np.testing.assert_allclose(force.numpy(), apf.resultant_force(robots, humans), rtol=1e-4)


coordinate = st.floats(-4, 4, allow_nan=False)
speed = st.floats(-1, 1, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(
    robot_xy=st.tuples(coordinate, coordinate),
    goal=st.tuples(coordinate, coordinate),
    velocity=st.tuples(speed, speed),
    theta=st.floats(-7, 7),
    humans=st.lists(st.tuples(coordinate, coordinate, st.floats(0, 0.5)), max_size=4),
    coincide=st.booleans(),
    float32=st.booleans(),
)
def test_property_finite_and_bounded(scenes, robot_xy, goal, velocity, theta, humans, coincide, float32):
    # coincident positions and overlap included: a human exactly on the robot or the goal
    rows = [(x, y, 0.0, 0.0, r) for x, y, r in humans]
    if coincide:
        rows.append((robot_xy[0], robot_xy[1], 0.0, 0.0, 0.3))
    robot = scenes.robot_state(*robot_xy, goal=goal)
    crowd = np.array([rows], dtype=np.float64).reshape(1, len(rows), 5)
    next_robot = scenes.robot_state(*robot_xy, *velocity, goal=goal, theta=theta)
    arrays = (robot, crowd, next_robot)
    if float32:
        arrays = scenes.to_torch(*arrays, dtype=torch.float32)
    force = apf.resultant_force(*arrays[:2])
    reward = apf.direction_reward(CFG, *arrays)
    assert bool(np.isfinite(np.asarray(force)).all())
    value = float(reward[0])
    assert -CFG.zeta <= value <= 0.0
    assert np.isfinite(np.asarray(apf.repulsive_potential(*arrays[:2]))).all()


def test_bad_input_raises_naming_the_value(scenes):
    robot, humans = scene_one_human(scenes)
    with pytest.raises(ValueError, match=r"\(1, 8\)"):
        apf.resultant_force(robot[:, :8], humans)
    with pytest.raises(ValueError, match=r"\(1, 1, 4\)"):
        apf.resultant_force(robot, humans[..., :4])
    negative = humans.copy()
    negative[0, 0, 4] = -0.5
    with pytest.raises(ValueError, match="-0.5"):
        apf.repulsive_force(robot, negative)
    bad_robot = robot.copy()
    bad_robot[0, 4] = -0.1
    with pytest.raises(ValueError, match="-0.1"):
        apf.direction_reward(CFG, bad_robot, humans, robot)
    with pytest.raises(ValueError, match=r"\(1, 3\)"):
        apf.resultant_force(robot, humans, mask=np.ones((1, 3), bool))
    with pytest.raises(ValueError, match=r"\(1, 7\)"):
        apf.direction_reward(CFG, robot, humans, robot[:, :7])
