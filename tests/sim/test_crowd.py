import dataclasses

import numpy as np
import pytest

from mibe_lab.config import CROWDNAV_CLASSIC, DENSE, GENERAL_DENSE
from mibe_lab.sim.crowd import CrowdSim, preferred_velocity


def _run(config, seeds, steps=60, velocity=(0.0, 1.0)):
    sim = CrowdSim(config, len(seeds))
    sim.reset(seeds)
    history = []
    for _ in range(steps):
        sim.step(np.tile(velocity, (len(seeds), 1)))
        history.append(sim.humans.copy())
    return sim, np.stack(history)


def test_same_seed_identical_episodes_independent_of_batch():
    _, a = _run(DENSE, [3, 4, 5])
    _, b = _run(DENSE, [5])
    np.testing.assert_array_equal(a[:, 2], b[:, 0])


def test_reset_state_matches_contract():
    sim = CrowdSim(GENERAL_DENSE, 2)
    sim.reset([0, 1])
    np.testing.assert_allclose(sim.robot[0], [0, -4, 0, 0, 0.3, 0, 4, 1, np.pi / 2])
    assert sim.humans.shape == (2, 5, 5)
    assert (sim.humans[..., 4] == 0.3).all() and (sim.humans[..., 2:4] == 0).all()


def test_robot_moves_and_success_ends_episode():
    # no real crowd in the way: humans placed far off by hand after reset
    sim = CrowdSim(GENERAL_DENSE, 1)
    sim.reset([0])
    sim.humans[0, :, :2] = np.array([[8.0 + i, 8.0] for i in range(5)])
    sim.human_goals[0] = sim.humans[0, :, :2]
    steps = 0
    while not sim.done[0]:
        events = sim.step(np.array([[0.0, 1.0]]))
        steps += 1
    # 8 m at 1 m/s with dt 0.25; success once within 0.3 m of the goal: after 7.75 s = 31 steps
    assert events.success[0] and steps == 31
    np.testing.assert_allclose(sim.robot[0, :2], [0, 3.75])


def test_collision_detected_during_step_not_only_at_end():
    sim = CrowdSim(GENERAL_DENSE, 1)
    sim.reset([0])
    sim.humans[0, :, :2] = np.array([[8.0 + i, 8.0] for i in range(5)])
    sim.human_goals[0] = sim.humans[0, :, :2]
    # a human just ahead of the robot; a fast robot passes through it within one step
    sim.humans[0, 0, :2] = [0.0, -3.0]
    sim.human_goals[0, 0] = [0.0, -3.0]
    events = sim.step(np.array([[0.0, 8.0]]))  # ends at y = -2, beyond the human
    assert events.collision[0] and sim.done[0]
    assert events.min_separation[0] < 0


def test_timeout_and_frozen_after_done():
    config = dataclasses.replace(GENERAL_DENSE, time_limit=1.0)
    sim = CrowdSim(config, 1)
    sim.reset([0])
    for _ in range(4):
        events = sim.step(np.zeros((1, 2)))
    assert events.timeout[0] and sim.done[0] and sim.steps[0] == 4
    before = sim.humans.copy()
    events = sim.step(np.zeros((1, 2)))
    np.testing.assert_array_equal(before, sim.humans)
    assert not events.done[0]


def test_humans_resample_goals_and_record_turning_points():
    sim, _ = _run(GENERAL_DENSE, list(range(4)), steps=80, velocity=(5.0, 5.0))
    assert any(len(tp) > 0 for tp in sim.turning_points)
    for tp in sim.turning_points:
        for step, human, x, y in tp:
            assert 0 < step <= 80 and 0 <= human < 5 and abs(x) < 6 and abs(y) < 6


def test_classic_humans_stop_at_goal():
    sim, hist = _run(CROWDNAV_CLASSIC, [0, 1], steps=100, velocity=(5.0, 5.0))
    assert all(len(tp) == 0 for tp in sim.turning_points)


def test_human_speed_never_exceeds_v_pref():
    _, hist = _run(DENSE, list(range(8)), steps=60, velocity=(0.0, 0.0))
    speed = np.hypot(hist[..., 2], hist[..., 3])
    assert np.isfinite(hist).all() and speed.max() <= 1.0 + 1e-5


def test_preferred_velocity_capped():
    pv = preferred_velocity(np.array([[0.0, 0.0], [0.0, 0.0]]), np.array([[3.0, 4.0], [0.3, 0.4]]), 1.0)
    np.testing.assert_allclose(pv, [[0.6, 0.8], [0.3, 0.4]])


@pytest.mark.parametrize("batch", [0, -1, 1.5])
def test_bad_batch_size(batch):
    with pytest.raises(ValueError, match="batch_size"):
        CrowdSim(GENERAL_DENSE, batch)


def test_bad_velocity_and_seed_count():
    sim = CrowdSim(GENERAL_DENSE, 2)
    with pytest.raises(ValueError, match="2 seeds for 1"):
        sim.reset([0, 1], indices=[0])
    sim.reset([0, 1])
    with pytest.raises(ValueError, match="robot_velocity"):
        sim.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="robot_velocity"):
        sim.step(np.array([[np.nan, 0.0], [0.0, 0.0]]))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_refused_velocity_changes_nothing(bad):
    """Regression: the finiteness check runs inside the step kernel; the state must stay as it was."""
    sim = CrowdSim(GENERAL_DENSE, 2)
    sim.reset([0, 1])
    before = sim.robot.copy(), sim.humans.copy(), sim.steps.copy(), sim.done.copy()
    with pytest.raises(ValueError, match="robot_velocity must be finite"):
        sim.step(np.array([[0.5, 0.0], [0.0, bad]]))
    for kept, now in zip(before, (sim.robot, sim.humans, sim.steps, sim.done), strict=True):
        np.testing.assert_array_equal(kept, now)


def test_step_leaves_the_arrays_read_before_it_unchanged():
    sim = CrowdSim(GENERAL_DENSE, 3)
    sim.reset([0, 1, 2])
    robot, humans = sim.robot, sim.humans
    kept = robot.copy(), humans.copy()
    sim.step(np.full((3, 2), 0.5))
    assert sim.robot is not robot and sim.humans is not humans
    np.testing.assert_array_equal(robot, kept[0])
    np.testing.assert_array_equal(humans, kept[1])
