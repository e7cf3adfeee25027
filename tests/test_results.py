import math

import pytest

from mibe_lab.config import scenario_config
from mibe_lab.evaluate import compute_metrics, run_case, run_episodes
from mibe_lab.policies import make_policy
from mibe_lab.results import read_episodes, read_table, shipped_names, training_log, training_summary
from mibe_lab.tables import write_table


def _rows():
    config = scenario_config("general_dense")
    rec = run_episodes(make_policy("orca", config), config, 6)
    return {"orca": compute_metrics(rec)}


def test_table_round_trip(tmp_path):
    rows = _rows()
    write_table(rows, tmp_path / "t")
    back = read_table("t", tmp_path)["orca"]
    for key in ("success_rate", "nav_time", "safe_rate", "nav_time_std"):
        assert back[key] == pytest.approx(rows["orca"][key], abs=5e-5)
    for key in ("success_rate_ci", "nav_time_ci", "safe_rate_ci"):
        assert back[key] == pytest.approx(rows["orca"][key], abs=5e-5)


def test_tables_read_at_full_precision_beside_their_metrics(tmp_path):
    """A safety rate of 0.99546 is 0.995, not the CSV's 0.9955 rounded again to 0.996."""
    from mibe_lab.evaluate import save_metrics

    rows = _rows()
    rows["orca"].update(safe_rate=0.99546, safe_rate_ci=(0.99444, 0.99648))
    write_table(rows, tmp_path / "table1_general_dense")
    assert read_table("table1_general_dense", tmp_path)["orca"]["safe_rate"] == 0.9955  # CSV alone
    save_metrics({"orca": rows["orca"]}, tmp_path / "metrics_general_dense.json")
    back = read_table("table1_general_dense", tmp_path)["orca"]
    assert back["safe_rate"] == 0.99546 and f"{back['safe_rate']:.3f}" == "0.995"
    assert back["safe_rate_ci"] == (0.99444, 0.99648)
    # metrics of another number of episodes do not describe the table's rows
    save_metrics({"orca": {**rows["orca"], "episodes": 7}}, tmp_path / "metrics_general_dense.json")
    assert read_table("table1_general_dense", tmp_path)["orca"]["safe_rate"] == 0.9955


def test_table_with_nan_interval_and_extra_columns(tmp_path):
    rows = _rows()
    rows["orca"].update(nav_time_ci=(math.nan, math.nan), network="yes", reward="-", action="yes")
    write_table(rows, tmp_path / "t", extra=("network", "reward", "action"))
    back = read_table("t", tmp_path)["orca"]
    assert all(math.isnan(v) for v in back["nav_time_ci"])
    assert (back["network"], back["reward"], back["action"]) == ("yes", "-", "yes")
    assert "| network | reward | action |" in (tmp_path / "t.md").read_text()


def test_missing_table_names_the_command(tmp_path):
    with pytest.raises(FileNotFoundError, match="make reproduce"):
        read_table("table9", tmp_path)
    with pytest.raises(FileNotFoundError, match="make reproduce"):
        read_episodes("dense", tmp_path)
    with pytest.raises(ValueError, match="which="):
        training_log("dense", "mibe", "test")


def test_run_case_is_that_episode_of_run_episodes():
    config = scenario_config("general_dense")
    orca = make_policy("orca", config)
    batch = run_episodes(orca, config, 4, batch_size=1)
    alone = run_case(orca, config, 3)
    assert alone.seeds[0] == batch.seeds[3] and alone.outcome[0] == batch.outcome[3]
    assert alone.time[0] == batch.time[3] and len(alone.robot_path) == 1
    with pytest.raises(ValueError, match="case="):
        run_case(orca, config, -1)


@pytest.mark.skipif("mibe" not in shipped_names("general_dense"), reason="no shipped MIBE")
def test_training_summary_of_the_shipped_mibe():
    summary = training_summary("general_dense", "mibe")
    val = training_log("general_dense", "mibe")
    assert summary["best_val_success"] == max(float(r["success_rate"]) for r in val)
    assert summary["method"] == "mibe" and summary["episodes"] >= summary["best_episode"]
