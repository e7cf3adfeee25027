import numpy as np
import pytest

from mibe_lab.sim.actions import NUM_ACTIONS, action_table, action_velocities, speeds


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
    vel, theta = action_velocities(np.array([1 + 4 * 16 + 15]), np.array([0.0]),
                                   kinematics="unicycle")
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
