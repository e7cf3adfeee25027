import json

import numpy as np
import pytest

from mibe_lab.behaviour import COLUMNS, batch_behaviour, summary
from mibe_lab.cli import main
from mibe_lab.config import GENERAL_DENSE, ExperimentConfig
from mibe_lab.evaluate import EpisodeRecords, behaviour, compute_metrics, episode_seeds, run_episodes
from mibe_lab.policies import make_policy
from mibe_lab.stats import wilson_interval


def test_wilson_interval_known_values():
    # p = 0.5, n = 100: centre 0.5, half-width z*sqrt(0.25/100 + z^2/40000)/(1 + z^2/100)
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)
    lo, hi = wilson_interval(0, 500)
    assert lo == pytest.approx(0.0, abs=1e-12) and hi == pytest.approx(0.00762, abs=1e-4)


def test_metrics_by_hand():
    rec = EpisodeRecords(
        seeds=np.arange(4),
        outcome=np.array(["success", "success", "collision", "timeout"]),
        time=np.array([10.0, 12.0, 5.0, 25.0]),
        steps=np.array([40, 48, 20, 100]),
        unsafe_steps=np.array([4, 0, 6, 0]),
        min_separation=np.array([0.1, 0.5, -0.1, 1.0]),
    )
    m = compute_metrics(rec)
    assert m["success_rate"] == 0.5 and m["collision_rate"] == 0.25 and m["timeout_rate"] == 0.25
    assert m["nav_time"] == 11.0 and m["nav_time_std"] == 1.0
    assert m["safe_rate"] == pytest.approx(1 - 10 / 208)
    assert m["discomfort_frequency"] == pytest.approx(10 / 208)


def test_behaviour_of_an_evaluation_is_the_summary_of_its_episodes():
    policy = make_policy("orca", GENERAL_DENSE)
    rec = run_episodes(policy, GENERAL_DENSE, 6, batch_size=4, record=True)
    again = batch_behaviour(rec.robot_path, rec.human_path, GENERAL_DENSE.time_step)
    for key in COLUMNS:  # computed from the same trajectories, batch by batch
        np.testing.assert_array_equal(rec.behaviour[key], again[key])
    assert behaviour(rec) == summary(again, rec.steps, rec.outcome == "success")
    rec.behaviour = None
    with pytest.raises(ValueError, match="no behaviour columns"):
        behaviour(rec)


def test_fixed_seeds_same_crowds_any_batch():
    policy = make_policy("orca", GENERAL_DENSE)
    a = run_episodes(policy, GENERAL_DENSE, 6, batch_size=6)
    b = run_episodes(policy, GENERAL_DENSE, 6, batch_size=4)
    np.testing.assert_array_equal(a.outcome, b.outcome)
    np.testing.assert_array_equal(a.time, b.time)
    np.testing.assert_array_equal(episode_seeds("test", 3, seed=1), [2_100_000, 2_100_001, 2_100_002])


def test_bad_phase_and_seed():
    with pytest.raises(ValueError, match="phase='dev'"):
        episode_seeds("dev", 3)
    with pytest.raises(ValueError, match="seed=12"):
        episode_seeds("test", 3, seed=12)


def test_cli_evaluate_writes_json(tmp_path, capsys):
    out = tmp_path / "m.json"
    assert (
        main(
            [
                "evaluate",
                "--method",
                "orca",
                "--scenario",
                "general_dense",
                "--episodes",
                "20",
                "--json",
                str(out),
            ]
        )
        == 0
    )
    data = json.loads(out.read_text())
    for key in (
        "success_rate",
        "collision_rate",
        "timeout_rate",
        "nav_time",
        "nav_time_std",
        "safe_rate",
        "success_rate_ci",
    ):
        assert key in data
    assert "| orca |" in capsys.readouterr().out


def test_cli_unknown_method_clear_error(capsys):
    assert main(["evaluate", "--method", "magic", "--episodes", "2"]) == 2
    assert "unknown method 'magic'" in capsys.readouterr().err
    assert main(["evaluate", "--method", "sarl", "--episodes", "2"]) == 2
    assert "pass --checkpoint" in capsys.readouterr().err


def test_config_json_round_trip():
    cfg = ExperimentConfig(seed=3)
    assert ExperimentConfig.from_json(cfg.to_json()) == cfg
    with pytest.raises(ValueError, match="unknown config key 'colour'"):
        ExperimentConfig.from_dict({"colour": 1})
