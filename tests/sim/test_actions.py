import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from mibe_lab.sim.actions import (
    NUM_ACTIONS,
    action_table,
    action_velocities,
    next_robot,
    robot_frame_velocities,
    speeds,
    velocities,
)


def test_speeds_match_crowdnav_exponential_spacing():
    # (e^{k/5} - 1) / (e - 1) for k = 1..5
    expected = [(np.exp(k / 5) - 1) / (np.e - 1) for k in range(1, 6)]
    np.testing.assert_allclose(speeds(1.0), expected)
    np.testing.assert_allclose(speeds(1.0), [0.13, 0.29, 0.48, 0.71, 1.0], atol=5e-3)


def test_table_has_81_actions_with_stop_first():
    table = action_table()
    assert table.shape == (NUM_ACTIONS, 2) == (81, 2)
    assert (table[0] == 0).all()
    # index 1 + k*16 + j: speed k, heading j; index 1 + 4*16 + 4 is full speed at 90 degrees
    np.testing.assert_allclose(table[1 + 4 * 16 + 4], [1.0, np.pi / 2])


def test_holonomic_velocity_and_heading():
    vel, theta = action_velocities(np.array([0, 1 + 4 * 16 + 4]), np.array([0.3, 0.0]))
    np.testing.assert_allclose(vel, [[0, 0], [0, 1]], atol=1e-12)
    np.testing.assert_allclose(theta, [0.3, np.pi / 2])  # stop keeps its heading


def test_unicycle_turns_then_moves():
    vel, theta = action_velocities(np.array([1 + 4 * 16 + 15]), np.array([0.0]), kinematics="unicycle")
    np.testing.assert_allclose(theta, [np.pi / 4])
    np.testing.assert_allclose(vel, [[np.cos(np.pi / 4), np.sin(np.pi / 4)]])


@pytest.mark.parametrize("bad", [np.array([81]), np.array([-1]), np.array([0.5])])
def test_bad_action_rejected(bad):
    with pytest.raises(ValueError, match="integers in"):
        action_velocities(bad, np.zeros(1))


def test_bad_kinematics_and_speed():
    with pytest.raises(ValueError, match="kinematics"):
        action_table(kinematics="car")
    with pytest.raises(ValueError, match="v_pref"):
        action_table(v_pref=0.0)


def test_robot_frame_actions_rotate_with_goal_direction():
    import torch

    from mibe_lab.sim.actions import robot_frame_velocities

    # goal straight up: robot-frame heading 0 (towards the goal) is world +y
    robot = np.array([[0, -4, 0, 0, 0.3, 0, 4, 1, 0.0], [0, 0, 0, 0, 0.3, 4, 0, 1, 0.0]])
    a = np.array([1 + 4 * 16 + 0, 1 + 4 * 16 + 4])  # full speed, heading 0 and 90 deg
    v = robot_frame_velocities(a, robot)
    np.testing.assert_allclose(v, [[0, 1], [0, 1]], atol=1e-12)  # 2nd: goal +x, +90 deg is +y
    vt = robot_frame_velocities(torch.tensor(a), torch.tensor(robot))
    np.testing.assert_allclose(vt.numpy(), v, atol=1e-12)
    assert np.allclose(robot_frame_velocities(np.array([0, 0]), robot), 0)


def _robots(seed, b=81):
    g = np.random.default_rng(seed)
    robot = np.zeros((b, 9))
    robot[:, :2] = g.uniform(-3, 3, (b, 2))
    robot[:, 2:4] = g.uniform(-0.7, 0.7, (b, 2))
    robot[:, 4] = 0.3
    robot[:, 5:7] = g.uniform(-4, 4, (b, 2))
    robot[:, 7] = g.uniform(0.5, 1.5, b)
    robot[:, 8] = g.uniform(-math.pi, math.pi, b)
    return robot


@pytest.mark.parametrize("frame", ["world", "robot"])
def test_next_robot_moves_by_the_velocity_and_faces_it(frame):
    robot, actions = _robots(4), np.arange(NUM_ACTIONS)
    moved = next_robot(robot, actions, 0.25, frame=frame)
    velocity, theta = velocities(actions, robot, frame=frame)
    np.testing.assert_array_equal(moved[:, 2:4], velocity)
    np.testing.assert_allclose(moved[:, :2], robot[:, :2] + 0.25 * velocity)
    np.testing.assert_array_equal(moved[:, 4:8], robot[:, 4:8])
    assert moved[0, 8] == robot[0, 8]  # stop keeps the heading
    faced = np.arctan2(velocity[1:, 1], velocity[1:, 0])
    np.testing.assert_allclose(np.remainder(moved[1:, 8] - faced + np.pi, 2 * np.pi) - np.pi, 0, atol=1e-12)
    assert (np.abs(moved[:, 8]) <= np.pi).all()  # in (-pi, pi], as the simulator keeps it
    # each row's own v_pref scales the speed: the fastest action runs at v_pref
    np.testing.assert_allclose(
        np.linalg.norm(velocity[1:], axis=-1), speeds(1.0)[(actions[1:] - 1) // 16] * robot[1:, 7]
    )


def test_one_model_for_the_env_the_planner_and_the_lookahead():
    """World-frame indices give the env's velocities; robot-frame ones rotate by the goal direction;
    NumPy and torch agree; broadcasting all 81 actions over a batch gives ``(B, 81, 9)``."""
    robot = _robots(5, b=7)
    world, theta = velocities(np.arange(7), robot, v_pref=1.0)
    env_velocity, env_theta = action_velocities(np.arange(7), robot[:, 8], 1.0)
    np.testing.assert_array_equal(world, env_velocity)
    np.testing.assert_array_equal(theta, env_theta)
    np.testing.assert_array_equal(
        robot_frame_velocities(np.arange(7), robot, v_pref=None),
        velocities(np.arange(7), robot, frame="robot")[0],
    )
    every = next_robot(robot[:, None], np.arange(NUM_ACTIONS), 0.25, v_pref=1.0)
    assert every.shape == (7, NUM_ACTIONS, 9)
    np.testing.assert_array_equal(every[:, 3], next_robot(robot, np.full(7, 3), 0.25, v_pref=1.0))
    for frame in ("world", "robot"):
        mine = next_robot(robot, np.arange(7), 0.25, frame=frame)
        theirs = next_robot(torch.tensor(robot), torch.arange(7), 0.25, frame=frame)
        np.testing.assert_allclose(theirs.numpy(), mine, atol=1e-12)
    unicycle = next_robot(robot[:, None], np.arange(NUM_ACTIONS), 0.25, kinematics="unicycle")
    velocity, theta = action_velocities(
        np.tile(np.arange(NUM_ACTIONS), 7), np.repeat(robot[:, 8], NUM_ACTIONS), 1.0, "unicycle"
    )
    np.testing.assert_allclose(
        unicycle[..., 2:4].reshape(-1, 2),
        velocity * robot[0, 7] / robot[0, 7] * np.repeat(robot[:, 7], NUM_ACTIONS)[:, None],
    )
    np.testing.assert_allclose(unicycle[..., 8].reshape(-1), theta)


def test_bad_frame_and_kinematics_are_named():
    robot = _robots(1, b=1)
    with pytest.raises(ValueError, match="frame='sideways'"):
        velocities(np.zeros(1, int), robot, frame="sideways")
    with pytest.raises(ValueError, match="kinematics='unicycle'"):
        next_robot(robot, np.zeros(1, int), 0.25, frame="robot", kinematics="unicycle")
    with pytest.raises(ValueError, match="integers in"):
        next_robot(robot, np.array([81]), 0.25)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(0, NUM_ACTIONS - 1),
    st.floats(-4, 4),
    st.floats(-4, 4),
    st.floats(0.2, 2.0),
)
def test_robot_frame_heading_is_measured_from_the_goal(action, gx, gy, v_pref):
    robot = np.array([[0.0, 0.0, 0.0, 0.0, 0.3, gx, gy, v_pref, 0.0]])
    if math.hypot(gx, gy) < 1e-3:
        return
    velocity = robot_frame_velocities(np.array([action]), robot, v_pref=None)[0]
    speed, angle = action_table(1.0)[action]
    assert np.linalg.norm(velocity) == pytest.approx(speed * v_pref, abs=1e-9)
    if speed > 0:  # the angle between goal direction and velocity is the action's heading
        between = math.atan2(velocity[1], velocity[0]) - math.atan2(gy, gx)
        assert math.remainder(between - angle, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("batch", [1, 3, 81, 256])
def test_the_env_lookup_is_the_computed_action_model(batch):
    """The env reads world-frame holonomic velocities from a table of the 81; they are bit for bit
    what the action model computes for any batch (stop keeps the heading)."""
    from mibe_lab.sim.actions import _velocities

    g = np.random.default_rng(batch)
    actions, theta = g.integers(0, NUM_ACTIONS, batch), g.uniform(-math.pi, math.pi, batch)
    for v_pref in (1.0, 0.7):
        looked_up = action_velocities(actions, theta, v_pref)
        computed = _velocities(actions, theta, None, None, v_pref, "holonomic")
        for mine, theirs in zip(looked_up, computed, strict=True):
            np.testing.assert_array_equal(mine, theirs)
