"""The short training recipe of lesson 16 and how a run is judged against the shipped checkpoint."""

from __future__ import annotations

import math
import shutil

import pytest

from mibe_lab.naming import checkpoint_path
from mibe_lab.train import quick
from mibe_lab.train.methods import default_config


def test_the_quick_recipe_is_mibe_drl_s_with_a_shorter_schedule(monkeypatch):
    monkeypatch.setattr(quick.settings, "FAST", False)
    config, base = quick.quick_config(seed=1), default_config("mibe", "general_dense", 1)
    assert config.net == base.net and config.reward == base.reward and config.plan == base.plan
    assert config.train.updates_per_step == base.train.updates_per_step
    for field, value in quick.QUICK.items():
        assert getattr(config.train, field) == value
    assert config.train.epsilon_decay_episodes * 2 == config.train.episodes  # decayed over half
    assert quick.quick_config(max_minutes=3).train.max_minutes == 3
    monkeypatch.setattr(quick.settings, "FAST", True)
    assert quick.quick_config().train.episodes == quick.FAST_QUICK["episodes"]


def test_validations_read_the_log_with_inf_where_nothing_succeeded(tmp_path):
    (tmp_path / "val_log.csv").write_text(
        "episode,env_steps,updates,success_rate,collision_rate,timeout_rate,nav_time,safe_rate,wall_s\n"
        "250,1,1,0.0,1.0,0.0,nan,0.9,10\n500,2,2,0.9,0.1,0.0,12.5,0.9,20\n"
    )
    assert quick.validations(tmp_path) == ([250, 500], [0.0, 0.9], [math.inf, 12.5])
    with pytest.raises(FileNotFoundError, match="train the run first"):
        quick.validations(tmp_path / "none")


def test_the_shipped_checkpoint_judged_against_itself_agrees_on_every_crowd(tmp_path):
    with pytest.raises(FileNotFoundError, match="best.pt"):
        quick.judge(tmp_path)
    shutil.copy(checkpoint_path("general_dense", "mibe"), tmp_path / "best.pt")
    verdict = quick.judge(tmp_path, episodes=6)
    assert verdict["yours"]["outcomes"] == verdict["shipped"]["outcomes"]
    successes = verdict["shipped"]["outcomes"].count("success")
    assert verdict["paired"] == {"only_yours": 0, "only_shipped": 0, "both": successes}
    text = quick.describe(verdict)
    assert text.count("\n") == 2 and f"both: {successes}" in text and text.startswith("yours    success")
