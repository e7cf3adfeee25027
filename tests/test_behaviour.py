"""Hand-computed cases for every behaviour metric (``mibe_lab.behaviour``)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mibe_lab.behaviour import COLUMNS, batch_behaviour, episode_behaviour, summary, time_to_collision

DT = 0.25


def robot(*rows, goal=(4.0, 0.0)):
    """Robot states ``(x, y, vx, vy)``, radius 0.3, goal (4, 0)."""
    return np.array([[x, y, vx, vy, 0.3, goal[0], goal[1], 1.0, 0.0] for x, y, vx, vy in rows], dtype=float)


def humans(path_rows, n=1):
    """One human per entry of each row: ``(x, y, vx, vy)``, radius 0.3."""
    return np.array([[[x, y, vx, vy, 0.3] for x, y, vx, vy in row] for row in path_rows], dtype=float)


def far_crowd(steps):
    return humans([[(50.0, 50.0, 0.0, 0.0)]] * (steps + 1))


STRAIGHT = robot((0, 0, 0, 0), (1, 0, 4, 0), (2, 0, 4, 0), (3, 0, 4, 0), (4, 0, 4, 0))
# a detour over (2, 1) with a slow first and last step
DETOUR = robot((0, 0, 0, 0), (1, 0, 0.2, 0), (2, 1, 1, 1), (3, 0, 1, -1), (4, 0, 0.2, 0))


def test_path_ratio_speed_and_slow_steps():
    b = episode_behaviour(DETOUR, far_crowd(4), DT)
    assert b["path_ratio"] == pytest.approx((2 + 2 * math.sqrt(2)) / 4)
    assert b["mean_speed"] == pytest.approx((0.2 + 2 * math.sqrt(2) + 0.2) / 4)
    assert b["slow_fraction"] == pytest.approx(2 / 4)  # the two 0.2 m/s steps
    straight = episode_behaviour(STRAIGHT, far_crowd(4), DT)
    assert straight["path_ratio"] == pytest.approx(1.0) and straight["slow_fraction"] == 0.0


def test_heading_change_sums_the_turns_of_moving_steps():
    # headings 0, +45 deg, -45 deg, 0: turns of 45, 90 and 45 deg
    assert episode_behaviour(DETOUR, far_crowd(4), DT)["heading_change"] == pytest.approx(math.pi)
    # a stop in between has no heading: 0 -> (stop) -> 90 deg counts one 90 deg turn
    stop = robot((0, 0, 0, 0), (1, 0, 1, 0), (1, 0, 0, 0), (1, 1, 0, 1))
    assert episode_behaviour(stop, far_crowd(3), DT)["heading_change"] == pytest.approx(math.pi / 2)


def test_jerk_from_executed_velocities():
    # velocities 4, 4, 4, 4 from rest: a = 16, 0, 0, 0 m/s^2; jerk = |0 - 16|/dt, 0, 0 -> mean 64/3
    assert episode_behaviour(STRAIGHT, far_crowd(4), DT)["mean_jerk"] == pytest.approx(64 / 3)
    one_step = robot((0, 0, 0, 0), (1, 0, 4, 0))
    assert math.isnan(episode_behaviour(one_step, far_crowd(1), DT)["mean_jerk"])


def test_apf_angle_against_the_field_of_eq_16():
    # no human in range: the field points at the goal, so a straight run is at 0 deg and the detour
    # at 0, 45, 45, 0 over its moving steps
    assert episode_behaviour(STRAIGHT, far_crowd(4), DT)["apf_angle"] == pytest.approx(0.0, abs=1e-9)
    b = episode_behaviour(DETOUR, far_crowd(4), DT)
    # step 3 starts at (2, 1): the goal lies at -26.57 deg, the velocity at -45 deg
    expected = [0.0, 45.0, 45 - math.degrees(math.atan2(1, 2)), 0.0]
    assert b["apf_angle"] == pytest.approx(np.mean(expected))


def test_first_third_of_the_route():
    # 4 m to go, so the first third ends 2.667 m from the goal: 3 m at step 1, 2 m at step 2 (0.5 s)
    assert episode_behaviour(STRAIGHT, far_crowd(4), DT)["first_third_time"] == pytest.approx(0.5)
    stuck = robot((0, 0, 0, 0), (0, 0, 0, 0))
    assert math.isnan(episode_behaviour(stuck, far_crowd(1), DT)["first_third_time"])


def test_proxemic_zones_count_steps_by_the_nearest_edge():
    # robot at x = 0..4 on y = 0; a human still at (2, 1.0): edge distance 1 - 0.6 = 0.4 m at x = 2,
    # sqrt(2) - 0.6 = 0.81 m at x = 1 and 3, sqrt(5) - 0.6 = 1.64 m at x = 4
    crowd = humans([[(2.0, 1.0, 0.0, 0.0)]] * 5)
    b = episode_behaviour(STRAIGHT, crowd, DT)
    assert b["intimate_fraction"] == pytest.approx(1 / 4)
    assert b["personal_fraction"] == pytest.approx(3 / 4)


def test_time_to_collision_by_hand():
    # head-on at 2 m/s closing speed, centres 3 m apart, reach 0.6: (3 - 0.6) / 2 = 1.2 s
    t = time_to_collision(np.array([3.0, 0.0]), np.array([-2.0, 0.0]), np.array(0.6))
    assert t == pytest.approx(1.2)
    assert time_to_collision(np.array([3.0, 0.0]), np.array([2.0, 0.0]), np.array(0.6)) == math.inf
    assert time_to_collision(np.array([0.5, 0.0]), np.array([1.0, 0.0]), np.array(0.6)) == 0.0
    # passing 1 m to the side never comes within 0.6
    assert time_to_collision(np.array([3.0, 1.0]), np.array([-2.0, 0.0]), np.array(0.6)) == math.inf
    # a human walking into the robot's straight run: at step 1 the robot is at (1, 0) at 4 m/s and
    # the human at (4, 0) still: (3 - 0.6) / 4 = 0.6 s
    crowd = humans([[(4.0, 0.0, 0.0, 0.0)]] * 2)
    b = episode_behaviour(robot((0, 0, 0, 0), (1, 0, 4, 0)), crowd, DT)
    assert b["min_ttc"] == pytest.approx(0.6)


@given(
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.floats(0.1, 1.0),
)
def test_time_to_collision_is_where_the_discs_meet(x, y, vx, vy, reach):
    t = float(time_to_collision(np.array([x, y]), np.array([vx, vy]), np.array(reach)))
    assert t >= 0
    if math.hypot(x, y) <= reach:
        assert t == 0.0
    elif math.isfinite(t):
        assert math.hypot(x + vx * t, y + vy * t) == pytest.approx(reach, rel=1e-6, abs=1e-6)
        before = max(t - 1e-3, 0.0)
        assert math.hypot(x + vx * before, y + vy * before) >= reach - 1e-9
    else:  # closest approach stays outside
        speed2 = vx * vx + vy * vy
        s = max(-(x * vx + y * vy) / speed2, 0.0) if speed2 > 0 else 0.0
        assert math.hypot(x + vx * s, y + vy * s) >= reach - 1e-9


def test_summary_weights_steps_and_uses_successes_for_route_metrics():
    cols = batch_behaviour([STRAIGHT, DETOUR], [far_crowd(4), far_crowd(4)], DT)
    assert set(cols) == set(COLUMNS)
    s = summary(cols, np.array([4, 4]), np.array([True, False]))
    assert s["path_ratio"] == pytest.approx(1.0)  # the detour failed: not counted
    assert s["mean_speed"] == pytest.approx((16 + 0.4 + 2 * math.sqrt(2)) / 8)
    assert s["slow_fraction"] == pytest.approx(2 / 8)
    assert s["min_ttc"] == math.inf


def test_bad_paths_name_the_shape():
    with pytest.raises(ValueError, match=r"robot_path has shape \(3, 4\)"):
        episode_behaviour(np.zeros((3, 4)), far_crowd(2), DT)
    with pytest.raises(ValueError, match="human_path has shape"):
        episode_behaviour(STRAIGHT, far_crowd(2), DT)
    with pytest.raises(ValueError, match="time_step=0"):
        episode_behaviour(STRAIGHT, far_crowd(4), 0)


def test_speed_profile_bins_by_route_covered():
    from mibe_lab.behaviour import speed_profile

    # the detour: steps start 4, 3, 2.24 and 1 m from the goal (0, 0.25, 0.44, 0.75 covered)
    profile = speed_profile(DETOUR, bins=4)
    assert profile[0] == pytest.approx(0.2)
    assert profile[1] == pytest.approx(math.sqrt(2))  # the steps from 0.25 and 0.44 covered
    assert math.isnan(profile[2]) and profile[3] == pytest.approx(0.2)
    with pytest.raises(ValueError, match="bins=0"):
        speed_profile(DETOUR, bins=0)
