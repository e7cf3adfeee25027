"""The equal-experience protocol: seed guard, config overrides, legacy configs, train/act consistency."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from mibe_lab.config import (
    LEGACY,
    ExperimentConfig,
    PlanConfig,
    apply_overrides,
    scenario_config,
)
from mibe_lab.evaluate import episode_seeds
from mibe_lab.nets import make_network
from mibe_lab.nets.state_predictor import StatePredictor
from mibe_lab.policies.learned import QPlanningPolicy
from mibe_lab.sim.crowd import CrowdSim
from mibe_lab.train.losses import window_features
from mibe_lab.train.methods import default_config
from mibe_lab.train.replay import HistoryTracker
from mibe_lab.train.trainer import Trainer


@pytest.mark.parametrize("seed", [10, -1, 12345, 2.0])
def test_seed_guard_names_the_allowed_range(seed):
    with pytest.raises(ValueError, match=r"seed=.*allowed: an int in 0\.\.9"):
        ExperimentConfig(seed=seed)


def test_phase_streams_never_overlap():
    train = set(range(9 * 100_000, 9 * 100_000 + 90_000))  # the largest root seed's training crowds
    val = set(episode_seeds("val", 1000, 0))
    assert not train & val and min(val) == 1_000_000
    with pytest.raises(ValueError, match="episodes=100001"):
        episode_seeds("val", 100_001)


def test_training_crowds_stop_before_the_imitation_crowds(tmp_path):
    trainer = Trainer(default_config("sg_dqn", episodes=4), tmp_path, progress=False)
    trainer.counters["next_seed"] = 89_999
    assert trainer._new_seeds(1).tolist() == [89_999]
    with pytest.raises(ValueError, match="imitation crowds"):
        trainer._new_seeds(1)


def test_overrides_apply_and_are_checked():
    config = apply_overrides(
        default_config("mibe"),
        ["reward.apf_distance=centre", "train.lr=3e-4", 'train.memory="episode"', "plan.enabled=false"],
    )
    assert config.reward.apf_distance == "centre" and config.train.lr == 3e-4
    assert config.train.memory == "episode" and config.plan.enabled is False
    with pytest.raises(ValueError, match="section.field=value"):
        apply_overrides(config, ["lr=3"])
    with pytest.raises(ValueError, match="train has no field 'learning_rate'"):
        apply_overrides(config, ["train.learning_rate=3"])
    with pytest.raises(ValueError, match="loss='l3'"):
        apply_overrides(config, ["train.loss=l3"])


LEGACY_CONFIG = Path(__file__).parent / "fixtures" / "legacy_mibe_config.json"
"""A config as shipped before the recipe's switches and the paper-constant names existed (the
general_dense MIBE-DRL of the wall-budget protocol), kept to test that such configs still load."""


def test_configs_that_predate_the_switches_keep_their_behaviour():
    stored = json.loads(LEGACY_CONFIG.read_text())
    stored = {k: v for k, v in stored.items() if k not in ("git_commit", "package_version")}
    assert "apf_distance" not in stored["reward"]
    config = ExperimentConfig.from_dict(stored)
    for section, values in LEGACY.items():
        for name, value in values.items():
            assert getattr(getattr(config, section), name) == value
    # a config that states the switches keeps what it states
    stored["reward"]["apf_distance"] = "centre"
    assert ExperimentConfig.from_dict(stored).reward.apf_distance == "centre"


def test_one_paper_constant_is_set_and_checked_together():
    config = apply_overrides(default_config("mibe"), ["reward.d_safe=0.3", "net.d_huma=2.5"])
    assert config.env.d_safe == config.reward.d_safe == 0.3
    assert config.reward.d_huma == config.net.d_huma == 2.5
    with pytest.raises(ValueError, match=r"'env.d_safe': 0.2, 'reward.d_safe': 0.3\} differ"):
        dataclasses.replace(config, env=dataclasses.replace(config.env, d_safe=0.2))
    with pytest.raises(ValueError, match="reward.d_huma.*net.d_huma.*one paper constant"):
        dataclasses.replace(config, reward=dataclasses.replace(config.reward, d_huma=3.0))
    with pytest.raises(ValueError, match=r"'reward.d_safe=0.4' contradicts env.d_safe=0.3"):
        apply_overrides(config, ["env.d_safe=0.3", "reward.d_safe=0.4"])
    assert apply_overrides(config, ["env.d_safe=0.3", "reward.d_safe=0.3"]).env.d_safe == 0.3


def test_configs_with_the_old_field_names_load():
    """Older configs name the two copies ``env.discomfort_dist`` and ``net.apg_radius``."""
    stored = json.loads(LEGACY_CONFIG.read_text())
    assert stored["env"]["discomfort_dist"] == 0.2 and stored["net"]["apg_radius"] == 3.0
    sections = {k: stored[k] for k in ("method", "seed", "env", "reward", "net", "plan", "train")}
    config = ExperimentConfig.from_dict(sections)
    assert config.env.d_safe == 0.2 and config.net.d_huma == 3.0
    assert ExperimentConfig.from_dict(config.to_dict()) == config
    sections["net"] = {**sections["net"], "d_huma": 2.0}  # both names: which one counts?
    with pytest.raises(ValueError, match="net config has both apg_radius and d_huma"):
        ExperimentConfig.from_dict(sections)


def test_published_planning_of_the_baselines():
    assert default_config("sg_dqn").plan == PlanConfig(width=10, depth=2)
    assert default_config("rgl").plan == PlanConfig(width=2, depth=2)
    assert default_config("mibe").plan == PlanConfig(width=2, depth=5)


def test_validation_plans_as_the_test_does(tmp_path):
    trainer = Trainer(default_config("mibe", episodes=4), tmp_path / "a", progress=False)
    policy = trainer.greedy_policy()
    assert policy.plan_config == trainer.config.plan and policy.memory == "window"
    proxy = Trainer(
        default_config("mibe", episodes=4, validate_with_planning=False, memory="episode"),
        tmp_path / "b",
        progress=False,
    ).greedy_policy()
    assert not proxy.plan_config.enabled and proxy.memory == "episode"


@torch.no_grad()
def test_window_memory_acts_on_exactly_the_training_input():
    """At every step, the Q the policy acts on is the Q that td_loss regresses for that transition."""
    history = 4
    env = scenario_config("general_dense")
    net = make_network("mibe", default_config("mibe").net).eval()
    policy = QPlanningPolicy(
        net,
        StatePredictor(dt=env.time_step),
        env,
        default_config("mibe").reward,
        PlanConfig(enabled=False, width=1, depth=1),
        gamma=0.9,
        memory="window",
        window=history,
    )
    sim = CrowdSim(env, 3)
    sim.reset(np.arange(3) + 7)
    tracker = HistoryTracker(3, env.num_humans, history)
    tracker.reset(np.arange(3), sim.robot, sim.humans)
    policy.reset(3)
    for _ in range(7):
        velocity = policy.act(sim.robot, sim.humans)
        acted_q = policy.last_plan.root_q
        sim.step(velocity)
        robot_w, humans_w = tracker.windows(sim.robot, sim.humans)
        robot_f, humans_f = window_features(robot_w, humans_w)
        trained_q = net.final_q(robot_f[:, :-1], humans_f[:, :-1])
        torch.testing.assert_close(acted_q, trained_q, atol=2e-5, rtol=1e-5)
        tracker.push(sim.robot, sim.humans, np.arange(3))
        assert not sim.done.any()


def test_final_q_is_the_last_step_of_the_window():
    for multi in (True, False):
        net = make_network(
            "mibe", default_config("mibe", multi_interaction=multi, reward_kind=None if multi else "mibe").net
        )
        robot, humans = torch.randn(5, 4, 6), torch.randn(5, 4, 3, 7)
        q, hidden = net.q_values(robot, humans)
        torch.testing.assert_close(net.final_q(robot, humans), q[:, -1])
        if multi:
            torch.testing.assert_close(net.memory_after(robot, humans), hidden)
        else:
            assert net.memory_after(robot, humans) is None


def test_huber_loss_is_used(tmp_path):
    small = dict(episodes=4, num_envs=2, warmup_transitions=8, batch_size=8)
    losses = {}
    for loss in ("mse", "huber"):
        trainer = Trainer(default_config("sg_dqn", loss=loss, **small), tmp_path / loss, progress=False)
        sim = CrowdSim(trainer.config.env, 2)
        sim.reset(np.arange(2))
        tracker = HistoryTracker(2, 5, 1)
        tracker.reset(np.arange(2), sim.robot, sim.humans)
        for _ in range(4):
            trainer.policy.act(sim.robot, sim.humans)
            sim.step(np.full((2, 2), 0.5))
            w = tracker.windows(sim.robot, sim.humans)
            trainer.replay.add(
                *w, np.zeros(2, dtype=np.int64), np.full(2, 50.0, np.float32), np.zeros(2, bool)
            )
            tracker.push(sim.robot, sim.humans, np.arange(2))
        torch.manual_seed(0)
        losses[loss] = float(trainer.td_loss(trainer.replay.sample(8, np.random.default_rng(0))).detach())
    # rewards of 50 make every TD error far above 1: Huber is linear there, MSE quadratic
    assert losses["huber"] < losses["mse"] / 10


def test_a_run_stopped_before_its_first_checkpoint_starts_its_logs_over(tmp_path):
    tmp_path.joinpath("train_log.csv").write_text("episode,env_steps\n1,40\n2,80\n")
    tmp_path.joinpath("val_log.csv").write_text("episode,success_rate\n")
    trainer = Trainer(
        default_config(
            "sg_dqn",
            episodes=2,
            num_envs=2,
            warmup_transitions=8,
            batch_size=8,
            eval_interval=10,
            val_episodes=2,
        ),
        tmp_path,
        progress=False,
    )
    trainer.train()
    rows = tmp_path.joinpath("train_log.csv").read_text().splitlines()
    assert rows[0].startswith("episode,env_steps,updates") and len(rows) == 1 + trainer.counters["episodes"]
