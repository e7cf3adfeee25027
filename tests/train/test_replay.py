import numpy as np
import pytest

from mibe_lab.train.replay import HistoryTracker, ReplayBuffer


def test_ring_buffer_wraps_and_samples():
    buf = ReplayBuffer(5, num_humans=2, history=1)
    for k in range(3):
        robot = np.full((3, 2, 9), k, np.float32)
        humans = np.full((3, 2, 2, 5), k, np.float32)
        buf.add(robot, humans, np.full(3, k), np.full(3, float(k)), np.zeros(3, bool))
    assert len(buf) == 5
    # 9 added into 5 slots: the survivors are the last 5 (values 1, 2, 2, 2 and one 1)
    assert sorted(buf.reward.tolist()) == [1, 1, 2, 2, 2]
    batch = buf.sample(8, np.random.default_rng(0))
    assert batch.robot.shape == (8, 2, 9) and batch.humans.shape == (8, 2, 2, 5)


def test_window_length_checked_and_empty_sample():
    buf = ReplayBuffer(4, num_humans=1, history=3)
    with pytest.raises(ValueError, match="empty"):
        buf.sample(2, np.random.default_rng(0))
    with pytest.raises(ValueError, match="window length 2; expected 4"):
        buf.add(np.zeros((1, 2, 9)), np.zeros((1, 2, 1, 5)), np.zeros(1), np.zeros(1), np.zeros(1, bool))


def test_history_tracker_pads_with_first_state_and_shifts():
    tr = HistoryTracker(2, 1, history=3)
    robot = np.arange(18, dtype=np.float32).reshape(2, 9)
    humans = np.zeros((2, 1, 5), np.float32)
    tr.reset(np.arange(2), robot, humans)
    nxt = robot + 100
    r_w, _ = tr.windows(nxt, humans)
    assert r_w.shape == (2, 4, 9)
    np.testing.assert_array_equal(r_w[0, :3], np.repeat(robot[:1], 3, 0))
    np.testing.assert_array_equal(r_w[0, 3], nxt[0])
    tr.push(nxt, humans, np.arange(2))
    np.testing.assert_array_equal(tr.robot[1, -1], nxt[1])
    np.testing.assert_array_equal(tr.robot[1, 0], robot[1])
