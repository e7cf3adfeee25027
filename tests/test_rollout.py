import numpy as np
import pytest

from mibe_lab.config import RewardConfig, scenario_config
from mibe_lab.inductive_bias.rewards import reward
from mibe_lab.policies import make_policy
from mibe_lab.rollout import REFERENCE_CROWD, reference_scene, rollout
from mibe_lab.sim.crowd import CrowdSim

CONFIG = scenario_config("general_dense")


def test_rollout_runs_every_episode_to_its_end():
    sim = CrowdSim(CONFIG, 3)
    sim.reset([REFERENCE_CROWD + i for i in range(3)])
    ended = np.zeros(3, dtype=bool)
    count = 0
    for step in rollout(sim, make_policy("orca", CONFIG), RewardConfig()):
        count += 1
        assert np.array_equal(step.live, ~ended)  # an ended episode never runs again
        assert np.all(step.velocity[~step.live] == 0)
        expected = reward(
            RewardConfig(), step.robot, step.humans, sim.robot, sim.humans, step.events, CONFIG.time_step
        )
        np.testing.assert_array_equal(step.reward[step.live], np.asarray(expected)[step.live])
        ended |= step.events.done
    assert ended.all() and sim.done.all() and count == sim.steps.max()


def test_an_endless_rollout_goes_on_with_reset_episodes():
    sim = CrowdSim(CONFIG, 2)
    sim.reset([0, 1])
    resets = 0
    steps = rollout(sim, make_policy("orca", CONFIG), until_done=False)
    for i, step in enumerate(steps):
        assert step.reward is None and step.live.all()
        ended = np.nonzero(step.events.done)[0]
        if len(ended):
            sim.reset(np.arange(10 + resets, 10 + resets + len(ended)), ended)
            resets += len(ended)
        if resets >= 3 or i > 2000:
            break
    assert resets >= 3


def test_reference_scene_is_test_crowd_0_after_8_orca_steps():
    sim = reference_scene()
    manual, orca = CrowdSim(CONFIG, 1), make_policy("orca", CONFIG)
    manual.reset([2_000_000])
    for _ in range(8):
        manual.step(orca.act(manual.robot, manual.humans))
    np.testing.assert_array_equal(sim.robot, manual.robot)
    np.testing.assert_array_equal(sim.humans, manual.humans)
    assert sim.steps[0] == 8
    np.testing.assert_array_equal(reference_scene(steps=0).robot, _first([2_000_000]))
    with pytest.raises(ValueError, match="steps=-1"):
        reference_scene(steps=-1)


def _first(seeds):
    sim = CrowdSim(CONFIG, 1)
    sim.reset(seeds)
    return sim.robot
