"""A replayed crowd with the simulator's contract: events, grace, sensing, slots and evaluation."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mibe_lab import behaviour
from mibe_lab.config import REAL_SCENES, scenario_config
from mibe_lab.evaluate import compute_metrics, run_episodes
from mibe_lab.policies.orca import OrcaPolicy
from mibe_lab.sim import real_crowd, recordings
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.sim.replay import GRACE_STEPS, Episode, Timeline, start_steps

DT = 0.25
CONFIG = scenario_config("hotel", time_limit=5.0)  # 20 steps


def hand_timeline(tracks: dict[int, tuple[int, np.ndarray]], steps: int = 60) -> Timeline:
    """A timeline of pieces ``column: (first step, (K, 2) positions)``; velocities forward differences."""
    positions = np.full((steps, len(tracks), 2), np.nan)
    velocities = np.full((steps, len(tracks), 2), np.nan)
    starts = np.zeros(len(tracks), dtype=np.int64)
    for column, (first, path) in tracks.items():
        positions[first : first + len(path), column] = path
        velocities[first : first + len(path) - 1, column] = np.diff(path, axis=0) / DT
        velocities[first + len(path) - 1, column] = velocities[first + len(path) - 2, column]
        starts[column] = first
    return Timeline("hotel", DT, positions, velocities, starts, (-20.0, 20.0, -20.0, 20.0))


def walker(start, velocity, steps):
    return np.asarray(start, float) + np.arange(steps)[:, None] * np.asarray(velocity, float) * DT


def still(x, y, steps=60):
    return np.tile([x, y], (steps, 1)).astype(float)


def replay(tracks, config=CONFIG, batch=1, start_step=0, robot=(0.0, 0.0), goal=(8.0, 0.0)):
    sim = real_crowd.RealCrowdSim(config, batch, hand_timeline(tracks))
    episode = Episode(0, start_step, np.asarray(robot, float), np.asarray(goal, float))
    sim.start([episode] * batch)
    return sim


def stand(sim):
    return sim.step(np.zeros((sim.batch_size, 2)))


def test_slots_keep_their_pedestrian_and_newcomers_fill_the_free_ones():
    previous = np.array([[7, 3, -1], [5, 6, 8]])
    chosen = np.array([[3, 9, 7], [4, -1, -1]])  # nearest first
    np.testing.assert_array_equal(real_crowd.keep_slots(previous, chosen), [[7, 3, 9], [4, -1, -1]])


def test_a_pedestrian_walking_into_a_standing_robot_collides_on_the_step_of_contact():
    # 3 m ahead at 1 m/s: the edges (0.3 + 0.3) meet after 2.4 m, during the 10th step
    sim = replay({0: (0, walker([3.0, 0.0], [-1.0, 0.0], 60))})
    for step in range(1, 10):
        events = stand(sim)
        assert not events.collision[0], step
    events = stand(sim)
    assert events.collision[0] and sim.done[0] and sim.steps[0] == 10


def test_contact_within_the_grace_time_does_not_count_and_after_it_does():
    # appears 0.1 m from the robot's edge at step 2 and stands there
    sim = replay({0: (2, still(0.7, 0.0, 40))})
    for _ in range(2 + GRACE_STEPS):
        events = stand(sim)
        assert not events.collision[0] and not events.discomfort[0]
    assert np.isinf(events.min_separation[0])
    events = stand(sim)  # grace is over: 0.1 m is discomfort
    assert events.discomfort[0] and events.min_separation[0] == pytest.approx(0.1)


def test_events_count_pedestrians_the_robot_does_not_see():
    config = dataclasses.replace(CONFIG, num_circle_humans=1)
    near = (0, still(0.0, 2.0))  # the nearest: seen
    runner = (0, walker([3.0, 0.0], [-1.0, 0.0], 60))  # farther at first: not seen
    sim = replay({0: near, 1: runner}, config)
    assert sim.slots[0].tolist() == [0]
    while not sim.done[0]:
        events = stand(sim)
    assert events.collision[0]


def test_the_robot_sees_the_nearest_with_the_last_step_s_velocity():
    sim = replay({0: (0, walker([0.0, 2.0], [0.0, 1.0], 60)), 1: (1, walker([4.0, 0.0], [0.5, 0.0], 59))})
    assert sim.mask[0].tolist() == [True] + [False] * 4
    np.testing.assert_allclose(sim.humans[0, 0], [0.0, 2.0, 0.0, 0.0, 0.3])  # no step before the first
    assert (sim.humans[0, 1:] == 0).all()
    stand(sim)
    np.testing.assert_allclose(sim.humans[0, 0], [0.0, 2.25, 0.0, 1.0, 0.3])
    np.testing.assert_allclose(sim.humans[0, 1], [4.0, 0.0, 0.0, 0.0, 0.3])  # its first step
    stand(sim)
    np.testing.assert_allclose(sim.humans[0, 1, 2:4], [0.5, 0.0])
    assert sim.slots[0, :2].tolist() == [0, 1]


def test_crowded_states_are_counted_and_the_crowd_holds_everyone():
    config = dataclasses.replace(CONFIG, num_circle_humans=1)
    sim = replay({0: (0, still(0.0, 2.0)), 1: (0, still(0.0, -3.0)), 2: (0, still(30.0, 0.0))}, config)
    assert sim.crowded_steps[0] == 1  # two in range, one slot
    assert np.isfinite(sim.crowd[0, :, 0]).sum() == 3


def test_the_robot_moves_and_succeeds_or_times_out_like_the_simulator():
    sim = replay({0: (0, still(0.0, 5.0))}, goal=(1.0, 0.0))
    for _ in range(2):
        events = sim.step(np.array([[1.0, 0.0]]))
    np.testing.assert_allclose(sim.robot[0, :4], [0.5, 0.0, 1.0, 0.0])
    assert not events.success[0]
    events = sim.step(np.array([[1.0, 0.0]]))  # 0.25 m from the goal: within the robot's radius
    assert events.success[0] and sim.done[0]
    events = sim.step(np.array([[1.0, 0.0]]))  # finished: frozen, no events
    assert not events.success[0] and sim.robot[0, 0] == pytest.approx(0.75)
    sim = replay({0: (0, still(0.0, 5.0))})
    for _ in range(CONFIG.max_steps):
        events = stand(sim)
    assert events.timeout[0] and sim.time[0] == CONFIG.time_limit


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="is simulated"):
        real_crowd.RealCrowdSim(scenario_config("general_dense"), 1)
    with pytest.raises(ValueError, match="start_step=55"):
        replay({0: (0, still(0.0, 5.0))}, start_step=55)
    sim = replay({0: (0, still(0.0, 5.0))})
    with pytest.raises(ValueError, match="finite"):
        sim.step(np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="sensing_range"):
        scenario_config("eth", sensing_range=0.0)
    with pytest.raises(ValueError, match="simulated scene"):
        scenario_config("general_dense", human_mode="replay")
    with pytest.raises(ValueError, match="human_mode='walk'"):
        scenario_config("eth", human_mode="walk")


ORCA = dataclasses.replace(CONFIG, human_mode="orca")


def test_orca_pedestrians_head_for_their_last_recorded_position_at_their_own_speed():
    # recorded: 0.5 m/s along y, from (5, -3) for 12 s (to (5, 3)); seeded, it walks the same line
    sim = replay({0: (0, walker([5.0, -3.0], [0.0, 0.5], 49))}, ORCA)
    np.testing.assert_allclose(sim.goals[0, 0], [5.0, 3.0])
    assert sim.speeds[0, 0] == pytest.approx(0.5)
    for _ in range(4):
        stand(sim)
    np.testing.assert_allclose(sim.crowd[0, 0, :4], [5.0, -2.5, 0.0, 0.5], atol=1e-6)


def test_orca_pedestrians_enter_on_their_step_and_wait_at_their_goal_until_their_time_is_over():
    standing = (0, still(3.0, 3.0, 30))  # a standing person: goal = start, recorded for 30 steps
    late = (6, walker([-3.0, 3.0], [0.5, 0.0], 10))  # enters at step 6
    sim = replay({0: standing, 1: late}, dataclasses.replace(ORCA, time_limit=12.0))
    assert np.isnan(sim.crowd[0, 1, 0])
    for _ in range(6):
        stand(sim)
    np.testing.assert_allclose(sim.crowd[0, 1, :2], [-3.0, 3.0])
    for _ in range(23):
        stand(sim)
    np.testing.assert_allclose(sim.crowd[0, 0, :2], [3.0, 3.0], atol=1e-6)  # still there at step 29
    stand(sim)
    assert np.isnan(sim.crowd[0, 0, 0])  # gone once its recorded time is over


def test_orca_pedestrians_avoid_the_robot_only_when_it_is_visible():
    head_on = {0: (0, walker([3.0, 0.0], [-1.0, 0.0], 49))}  # walks straight through the robot's spot
    for visible, collides in ((False, True), (True, False)):
        sim = replay(head_on, dataclasses.replace(ORCA, robot_visible=visible))
        while not sim.done[0]:
            events = stand(sim)
        assert bool(events.collision[0]) is collides, visible


def test_simulator_picks_the_scene_s_simulator():
    assert isinstance(real_crowd.simulator(scenario_config("dense"), 2), CrowdSim)
    assert isinstance(real_crowd.simulator(scenario_config("zara1"), 2), real_crowd.RealCrowdSim)
    assert set(REAL_SCENES) <= set(recordings.SCENES)


def test_behaviour_ignores_a_pedestrian_at_the_steps_it_is_absent():
    robot = np.zeros((3, 9))
    robot[:, 4], robot[:, 5], robot[:, 0] = 0.3, 8.0, [0.0, 0.25, 0.5]
    humans = np.full((3, 1, 5), np.nan)
    humans[2] = [0.5, 0.5, 0.0, 0.0, 0.3]  # only after the second step, 0.5 m away centre to centre
    got = behaviour.episode_behaviour(robot, humans, DT)
    assert got["intimate_fraction"] == 0.5 and got["min_ttc"] == 0.0


def test_an_evaluation_runs_on_a_shipped_recording():
    config = scenario_config("zara1", num_circle_humans=10)
    records = run_episodes(OrcaPolicy(config), config, 6, batch_size=3)
    again = run_episodes(OrcaPolicy(config), config, 6, batch_size=6)
    np.testing.assert_array_equal(records.outcome, again.outcome)
    metrics = compute_metrics(records)
    assert metrics["episodes"] == 6 and len(records.crowded_steps) == 6
    assert np.isfinite(records.behaviour["mean_speed"]).all()


def test_the_shield_and_a_learned_policy_run_on_a_recording():
    from mibe_lab.config import ShieldConfig
    from mibe_lab.policies import make_policy
    from mibe_lab.policies.shield import Shielded

    config = scenario_config("eth")
    policy = make_policy("sarl", config, checkpoint="data/checkpoints/general_dense/sarl.pt")
    shielded = Shielded(policy, config, ShieldConfig())
    records = run_episodes(shielded, config, 4, batch_size=4)
    assert set(records.outcome) <= {"success", "collision", "timeout"} and shielded.stats()["decisions"] > 0


def test_the_shield_ignores_a_masked_human():
    from mibe_lab.config import GENERAL_DENSE, ShieldConfig
    from mibe_lab.policies.shield import Shielded

    sim = CrowdSim(GENERAL_DENSE, 3)
    sim.reset([5, 6, 7])
    robot, humans = sim.robot.copy(), sim.humans.copy()
    blocker = np.zeros((3, 1, 5))
    blocker[:, 0, :2], blocker[:, 0, 4] = robot[:, :2] + [0.0, 0.7], 0.3  # right ahead, not present
    padded = np.concatenate([humans, blocker], 1)
    mask = np.ones(padded.shape[:2], dtype=bool)
    mask[:, -1] = False
    want = Shielded(OrcaPolicy(GENERAL_DENSE), GENERAL_DENSE, ShieldConfig()).act(robot, humans)
    shield = Shielded(OrcaPolicy(GENERAL_DENSE), GENERAL_DENSE, ShieldConfig())
    np.testing.assert_array_equal(shield.act(robot, padded, mask=mask), want)
    seen = Shielded(OrcaPolicy(GENERAL_DENSE), GENERAL_DENSE, ShieldConfig()).act(robot, padded)
    assert not np.array_equal(seen, want)  # present, the same human does change the choice


def random_crowd(rng, b=6, w=9):
    present = rng.random((b, w)) < 0.7
    ids = np.where(rng.random((b, w)) < 0.9, rng.permutation(b * w).reshape(b, w), -1)
    crowd = np.full((b, w, 5), np.nan)
    n = int(present.sum())
    crowd[present] = np.c_[rng.uniform(-12, 12, (n, 2)), rng.normal(0, 1, (n, 2)), np.full(n, 0.3)]
    crowd[ids < 0] = np.nan
    return crowd, ids


@pytest.mark.parametrize("seed", range(5))
def test_the_compiled_observation_is_sense_then_keep_slots(seed):
    from mibe_lab.sim import fused_replay
    from mibe_lab.sim.replay import sense

    rng = np.random.default_rng(seed)
    crowd, ids = random_crowd(rng)
    robot = np.zeros((len(ids), 9))
    robot[:, :2] = rng.uniform(-3, 3, (len(ids), 2))
    k = 4
    previous = np.where(rng.random((len(ids), k)) < 0.5, ids[:, :k], -1)
    seen = sense(robot[:, :2], crowd[..., :2], crowd[..., 2:4], k, 10.0)
    chosen = np.where(seen.columns >= 0, np.take_along_axis(ids, np.maximum(seen.columns, 0), 1), -1)
    want_slots = real_crowd.keep_slots(previous, chosen)
    slots, humans = previous.copy(), np.full((len(ids), k, 5), 7.0)
    mask, crowded = np.zeros((len(ids), k), dtype=bool), np.zeros(len(ids), dtype=np.int64)
    fused_replay.observe(robot, crowd, ids, np.arange(len(ids)), 10.0, 0.3, slots, humans, mask, crowded)
    np.testing.assert_array_equal(slots, want_slots)
    np.testing.assert_array_equal(mask, want_slots >= 0)
    np.testing.assert_array_equal(crowded, seen.crowded)
    for b in range(len(ids)):
        for slot, pid in enumerate(want_slots[b]):
            if pid < 0:
                assert (humans[b, slot] == 0).all()
            else:
                where = int(np.flatnonzero(ids[b] == pid)[0])
                np.testing.assert_array_equal(humans[b, slot], crowd[b, where])


@pytest.mark.parametrize("seed", range(5))
def test_the_compiled_events_are_step_events_on_the_counted_pedestrians(seed):
    from mibe_lab.sim import fused_replay
    from mibe_lab.sim.events import step_events

    rng = np.random.default_rng(seed)
    before, ids = random_crowd(rng)
    after = before.copy()
    after[..., :2] += rng.normal(0, 0.3, after[..., :2].shape)
    after[rng.random(ids.shape) < 0.1] = np.nan  # some leave
    b = len(ids)
    robot = np.zeros((b, 9))
    robot[:, :2], robot[:, 4], robot[:, 5:7] = rng.uniform(-1, 1, (b, 2)), 0.3, rng.uniform(-1, 1, (b, 2))
    next_robot = robot.copy()
    next_robot[:, :2] += rng.normal(0, 0.25, (b, 2))
    starts = rng.integers(0, 12, ids.size)
    now, live = np.full(b, 10), rng.random(b) < 0.8
    timed_out = rng.random(b) < 0.3
    grace = (starts[np.maximum(ids, 0)] <= 10) & (10 < starts[np.maximum(ids, 0)] + GRACE_STEPS)
    counted = np.isfinite(before[..., 0]) & np.isfinite(after[..., 0]) & (ids >= 0) & ~grace
    want = step_events(
        robot,
        np.where(counted[..., None], before, 0.0),
        next_robot,
        np.where(counted[..., None], after, 0.0),
        d_safe=0.2,
        timed_out=timed_out,
        mask=counted,
    )
    separation, out = np.empty(ids.shape), np.empty((6, b))
    fused_replay.crowd_events(
        robot, next_robot, before, after, ids, starts, now, GRACE_STEPS, live, timed_out, 0.2, separation, out
    )
    np.testing.assert_array_equal(separation[live], want.separation[live])
    np.testing.assert_array_equal(out[4][live], want.min_separation[live])
    assert np.isinf(separation[~live]).all() and np.isinf(out[4][~live]).all()  # finished: frozen
    np.testing.assert_array_equal(out[5], want.goal_distance)
    for row, name in enumerate(("collision", "success", "timeout", "discomfort")):
        np.testing.assert_array_equal(out[row] > 0.5, getattr(want, name) & live, err_msg=name)


def test_the_one_call_replay_step_repeats_the_step_by_parts():
    """A replayed step in one compiled call and by its parts (heading passed in) give the same bits."""
    from mibe_lab.sim.angles import atan2

    config = scenario_config("zara1")
    fused, parts = real_crowd.RealCrowdSim(config, 4), real_crowd.RealCrowdSim(config, 4)
    fused.reset([11, 12, 13, 14])
    parts.reset([11, 12, 13, 14])
    rng = np.random.default_rng(0)
    while not fused.done.all():
        velocity = rng.uniform(-1, 1, (4, 2)) * (rng.random((4, 1)) < 0.9)
        moving = (velocity**2).sum(-1) > 0
        heading = np.where(moving, atan2(velocity[:, 1], velocity[:, 0]), parts.robot[:, 8])
        a, b = fused.step(velocity), parts.step(velocity, np.where(parts.done, parts.robot[:, 8], heading))
        for name in ("collision", "success", "timeout", "discomfort", "separation", "min_separation"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        for name in ("robot", "humans", "mask", "slots", "crowd", "steps", "done", "crowded_steps"):
            np.testing.assert_array_equal(getattr(fused, name), getattr(parts, name), err_msg=name)


def test_replayed_people_walk_into_a_standing_robot_and_seeing_orca_humans_do_not():
    from mibe_lab.policies.base import Standing

    rates = {}
    for mode, visible in (("replay", False), ("orca", True)):
        config = scenario_config("zara2", human_mode=mode, robot_visible=visible)
        rates[mode] = compute_metrics(run_episodes(Standing(), config, 20, batch_size=20))["collision_rate"]
    assert rates["replay"] > 0.5 and rates["orca"] <= 0.05


def test_more_episodes_than_a_scene_supplies_are_refused():
    config = scenario_config("zara1")
    supply = len(start_steps(real_crowd.timeline("zara1")))
    with pytest.raises(ValueError, match=f"supplies at most {supply}"):
        run_episodes(OrcaPolicy(config), config, supply + 1)


@pytest.mark.filterwarnings("ignore:.*infinity")
def test_the_gymnasium_env_runs_a_real_scene_with_its_mask():
    from gymnasium.utils.env_checker import check_env

    from mibe_lab.env import CrowdNavEnv, CrowdNavVectorEnv

    env = CrowdNavEnv(scenario_config("zara1"))
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs["mask"].shape == (5,) and env.observation_space.contains(obs)
    vector = CrowdNavVectorEnv(3, scenario_config("eth"))
    obs, _ = vector.reset(seed=1)
    for _ in range(5):
        obs, reward, *_ = vector.step(np.zeros(3, dtype=int))
    assert obs["mask"].shape == (3, 5) and np.isfinite(reward).all()


@pytest.mark.parametrize("mode", ["replay", "orca"])
def test_a_finished_episode_at_the_recording_s_end_is_frozen_and_reads_nothing_past_it(mode):
    """Regression: a row that timed out at the recording's last step was read one step past it."""
    config = dataclasses.replace(CONFIG, human_mode=mode)
    steps = 30
    line = hand_timeline({0: (0, still(0.0, 3.0, steps))}, steps=steps)
    sim = real_crowd.RealCrowdSim(config, 2, line)
    last = steps - 1 - config.max_steps
    episode = Episode(0, last, np.zeros(2), np.array([8.0, 0.0]))
    sim.start([episode, dataclasses.replace(episode, start_step=0)])
    for _ in range(config.max_steps):
        stand(sim)
    assert sim.done.all()
    before = (sim.robot.copy(), sim.crowd.copy())
    events = stand(sim)  # a finished batch stepped on (the vector env does this before its reset)
    assert not events.done.any() and np.isinf(events.min_separation).all()
    np.testing.assert_array_equal(sim.robot, before[0])
    np.testing.assert_array_equal(sim.crowd, before[1])
