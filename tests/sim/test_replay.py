"""Replayed crowds: the timeline, the episodes, the grace time and what a policy senses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mibe_lab.sim import replay
from mibe_lab.sim.recordings import SECONDS_PER_FRAME_ID, Track, write_recording

DT = 0.25


def standing(pid: int, x: float, y: float, t0: float, t1: float) -> Track:
    times = np.arange(t0, t1 + 1e-9, 0.4)
    return Track(pid, times, np.tile([x, y], (len(times), 1)))


def hotel(tmp_path, extra=()):
    """A hand-built ``biwi_hotel``: six people standing 2 m apart on a line for 40 s, one walking."""
    tracks = {p: standing(p, 2.0 * p, 0.0, 0.0, 40.0) for p in range(6)}
    walker = np.arange(0.0, 20.0 + 1e-9, 0.4)
    tracks[9] = Track(9, walker + 8.0, np.stack([walker * 0.5, np.full_like(walker, 3.0)], -1))
    for track in extra:
        tracks[track.pedestrian] = track
    write_recording(tracks, tmp_path / "biwi_hotel.txt", SECONDS_PER_FRAME_ID["biwi_hotel"])
    return replay.build_timeline("hotel", DT, tmp_path)


def test_the_timeline_holds_each_piece_on_its_own_steps(tmp_path):
    line = hotel(tmp_path)
    assert line.steps == 161 and line.positions.shape == (161, 7, 2)  # 0 .. 40 s
    walker = int(np.flatnonzero(line.starts == 32)[0])  # it appears at 8 s = step 32
    assert np.isnan(line.positions[31, walker]).all() and line.present(32)[walker]
    np.testing.assert_allclose(line.positions[40, walker], [1.0, 3.0])  # 2 s later at 0.5 m/s
    np.testing.assert_allclose(line.velocities[40, walker], [0.5, 0.0])
    assert line.present(160).sum() == 6  # the walker left at 28 s


def test_the_focus_region_is_the_percentile_box_of_the_annotations(tmp_path):
    line = hotel(tmp_path)
    x0, x1, y0, y1 = line.focus
    assert x0 == pytest.approx(
        np.percentile(np.r_[np.repeat(2.0 * np.arange(6), 101), np.arange(51) * 0.2], 10)
    )
    assert y0 == 0.0 and y1 == pytest.approx(0.0)


def test_two_recordings_of_a_scene_never_meet(tmp_path):
    for stem in ("students001", "students003"):
        write_recording(
            {p: standing(p, 2.0 * p, 0.0, 0.0, 10.0) for p in range(5)},
            tmp_path / f"{stem}.txt",
            SECONDS_PER_FRAME_ID[stem],
        )
    line = replay.build_timeline("univ", DT, tmp_path)
    first, second = line.starts[:5], line.starts[5:]
    assert (first == 0).all() and (second >= 41 + replay.RECORDING_GAP / DT).all()
    assert line.present(first.max() + 10).sum() == 5


def test_an_episode_is_fixed_by_its_seed_and_keeps_every_rule():
    line = replay.timeline("zara2")
    for seed in range(2_000_000, 2_000_040):
        episode = replay.sample_episode(line, seed)
        again = replay.sample_episode(line, seed)
        assert episode.start_step == again.start_step
        np.testing.assert_array_equal(episode.robot_start, again.robot_start)
        assert np.hypot(*(episode.robot_goal - episode.robot_start)) == pytest.approx(replay.ROUTE_LENGTH)
        assert line.in_focus(episode.robot_start) and line.in_focus(episode.robot_goal)
        people = line.positions[episode.start_step][line.present(episode.start_step)]
        assert np.hypot(*(people - episode.robot_start).T).min() >= replay.START_CLEARANCE
        assert line.in_focus(people).sum() >= replay.MIN_PEOPLE
        assert episode.start_step + replay.TIME_LIMIT / DT <= line.steps


def numpy_episode(line, seed):
    """``replay.sample_episode`` in NumPy calls, as the shipped study's episodes were first drawn."""
    candidates = replay.start_steps(line)
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = line.focus
    n = replay.DRAWS
    for _ in range(0, replay.MAX_TRIES, n):
        steps = candidates[rng.integers(len(candidates), size=n)]
        sx, sy, angle = rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), rng.uniform(-np.pi, np.pi, n)
        gx = sx + replay.ROUTE_LENGTH * np.array([math.cos(a) for a in angle])
        gy = sy + replay.ROUTE_LENGTH * np.array([math.sin(a) for a in angle])
        for i in np.flatnonzero((gx >= x0) & (gx <= x1) & (gy >= y0) & (gy <= y1)):
            people = line.positions[steps[i]][line.present(steps[i])]
            if len(people) and np.hypot(*(people - [sx[i], sy[i]]).T).min() < replay.START_CLEARANCE:
                continue
            return steps[i], (sx[i], sy[i]), (gx[i], gy[i])
    raise AssertionError(f"no episode for seed {seed}")


@pytest.mark.parametrize("scene", ["eth", "hotel", "univ", "zara1", "zara2"])
def test_the_compiled_draw_gives_the_numpy_draw_s_episodes_bit_for_bit(scene):
    line = replay.timeline(scene)
    for seed in [*range(2_000_000, 2_000_100), *range(0, 100)]:
        episode = replay.sample_episode(line, seed)
        step, start, goal = numpy_episode(line, seed)
        assert episode.start_step == step
        assert tuple(episode.robot_start) == start and tuple(episode.robot_goal) == goal


@pytest.mark.parametrize("scene", ["eth", "hotel", "univ", "zara1", "zara2"])
def test_each_protocol_scene_supplies_the_study_s_episodes(scene):
    line = replay.timeline(scene)
    assert len(replay.start_steps(line)) >= 200
    assert len(replay.episodes(line, 3, 2_000_000)) == 3


def test_asking_for_more_episodes_than_a_scene_has_is_refused(tmp_path):
    line = hotel(tmp_path)
    capacity = len(replay.start_steps(line))
    with pytest.raises(ValueError, match=rf"count={capacity + 1}; scene 'hotel' supplies 1 to {capacity}"):
        replay.episodes(line, capacity + 1, 0)


def test_a_scene_without_a_start_is_refused(tmp_path):
    write_recording({0: standing(0, 0.0, 0.0, 0.0, 40.0)}, tmp_path / "biwi_eth.txt", 0.0667)
    with pytest.raises(ValueError, match="scene 'eth' has no step with 5 pedestrians"):
        replay.sample_episode(replay.build_timeline("eth", DT, tmp_path), 0)


def test_bad_scene_and_step_are_named(tmp_path):
    with pytest.raises(ValueError, match="scene='mall'; allowed: eth, hotel"):
        replay.build_timeline("mall")
    with pytest.raises(ValueError, match="dt=0; must be > 0"):
        replay.build_timeline("hotel", 0)


def test_grace_covers_the_first_steps_of_a_piece_only(tmp_path):
    line = hotel(tmp_path)
    walker = int(np.flatnonzero(line.starts == 32)[0])
    assert [bool(line.in_grace(s)[walker]) for s in (31, 32, 35, 36)] == [False, True, True, False]
    assert not line.in_grace(32)[:6].any()  # the standing people started at step 0


def test_the_policy_sees_the_nearest_k_in_range():
    robot = np.zeros((1, 2))
    positions = np.array([[[3.0, 0.0], [0.0, 1.0], [np.nan, np.nan], [0.0, -2.0], [11.0, 0.0]]])
    velocities = np.arange(10.0).reshape(1, 5, 2)
    two = replay.sense(robot, positions, velocities, 2)
    np.testing.assert_array_equal(two.humans[0, :, :2], [[0.0, 1.0], [0.0, -2.0]])
    np.testing.assert_array_equal(two.humans[0, :, 2:4], [[2.0, 3.0], [6.0, 7.0]])
    assert two.mask.all() and two.in_range[0] == 3 and two.crowded[0]
    five = replay.sense(robot, positions, velocities, 5)
    assert five.mask[0].tolist() == [True, True, True, False, False] and not five.crowded[0]
    assert (five.humans[0, 3:] == 0).all() and (five.humans[0, :3, 4] == replay.HUMAN_RADIUS).all()
    wider = replay.sense(robot, positions, velocities, 5, sensing_range=12.0)
    assert wider.in_range[0] == 4


def test_more_slots_than_pedestrians_on_the_timeline_are_masked():
    sensed = replay.sense(np.zeros((2, 2)), np.ones((2, 1, 2)), np.zeros((2, 1, 2)), 3)
    assert sensed.humans.shape == (2, 3, 5) and sensed.mask.sum(1).tolist() == [1, 1]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(k=0), r"k=0; must be an int >= 1"),
        (dict(k=2.5), r"k=2.5; must be an int >= 1"),
        (dict(k=5, sensing_range=0.0), r"sensing_range=0.0; must be > 0 m"),
        (dict(k=5, sensing_range=-1.0), r"sensing_range=-1.0; must be > 0 m"),
    ],
)
def test_bad_sensing_is_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        replay.sense(np.zeros((1, 2)), np.zeros((1, 1, 2)), np.zeros((1, 1, 2)), **kwargs)


@settings(max_examples=80, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-15, 15), st.floats(-15, 15), st.booleans()), min_size=0, max_size=20),
    st.integers(1, 8),
    st.floats(0.5, 12.0),
)
def test_sensing_keeps_the_nearest_in_range_and_misses_no_nearer_one(people, k, sensing_range):
    positions = np.array([[(x, y) if here else (np.nan, np.nan) for x, y, here in people]]).reshape(1, -1, 2)
    sensed = replay.sense(np.zeros((1, 2)), positions, np.zeros_like(positions), k, sensing_range)
    distance = np.hypot(*positions[0].T)
    in_range = np.sort(distance[np.isfinite(distance) & (distance <= sensing_range)])
    seen = np.hypot(*sensed.humans[0, sensed.mask[0], :2].T)
    np.testing.assert_allclose(seen, in_range[:k])  # nearest first, none nearer left out
    assert sensed.in_range[0] == len(in_range) and sensed.crowded[0] == (len(in_range) > k)
