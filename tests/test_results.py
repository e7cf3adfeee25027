import csv
import math

import pytest

from mibe_lab.config import scenario_config
from mibe_lab.evaluate import compute_metrics, run_case, run_episodes
from mibe_lab.naming import shipped_names
from mibe_lab.policies import make_policy
from mibe_lab.results.files import read_episodes, read_table
from mibe_lab.results.tables import write_table
from mibe_lab.results.training_logs import training_log, training_summary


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


@pytest.mark.parametrize(("rule", "best"), [("success_then_time", 1500), ("success", 1000), (None, 1000)])
def test_training_summary_names_the_validation_best_pt_holds(tmp_path, monkeypatch, rule, best):
    """Ties on success go to the shorter time under today's rule; configs without it: the first."""
    import json

    from mibe_lab import settings

    folder = tmp_path / "checkpoints/general_dense"
    folder.mkdir(parents=True)
    head = "episode,env_steps,updates,success_rate,collision_rate,timeout_rate,nav_time,safe_rate,wall_s\n"
    (folder / "m_val_log.csv").write_text(
        head
        + "500,100,10,0.00,0.0,1.0,nan,0.9,60\n"
        + "1000,200,20,1.00,0.0,0.0,12.5,0.9,120\n"
        + "1500,300,30,1.00,0.0,0.0,11.0,0.9,180\n"
        + "2000,400,40,0.99,0.01,0.0,10.0,0.9,240\n"
    )
    (folder / "m_train_log.csv").write_text(
        "episode,env_steps,updates,outcome,time,return,loss,epsilon,wall_s\n2000,400,40,success,10,0.5,0.1,0.1,250\n"
    )
    train = {} if rule is None else {"checkpoint_select": rule}
    config = {"method": "mibe", "seed": 0, "train": train, "net": {"multi_interaction": True}}
    config["reward"] = {"kind": "mibe"}
    (folder / "m.json").write_text(json.dumps(config))
    monkeypatch.setattr(settings, "DATA_DIR", tmp_path)
    summary = training_summary("general_dense", "m")
    assert summary["best_episode"] == best and summary["best_val_success"] == 1.0
    assert summary["episodes"] == 2000 and summary["best_wall_min"] == best / 500.0


def test_late_trend_compares_the_last_validations_with_those_before(tmp_path, monkeypatch):
    """Hand-computed: k = 2 over six validations; a validation without successes has no time."""
    from mibe_lab import settings
    from mibe_lab.results.training_logs import late_trend

    folder = tmp_path / "checkpoints/dense"
    folder.mkdir(parents=True)
    head = "episode,env_steps,updates,success_rate,collision_rate,timeout_rate,nav_time,safe_rate,wall_s\n"
    rows = [(500, 0.2, 14.0), (1000, 0.4, 13.0), (1500, 0.6, 12.0), (2000, 0.0, "nan"), (2500, 0.9, 11.0)]
    rows.append((3000, 0.7, 10.0))
    (folder / "m_val_log.csv").write_text(head + "".join(f"{e},1,1,{s},0,0,{t},0.9,1\n" for e, s, t in rows))
    monkeypatch.setattr(settings, "DATA_DIR", tmp_path)
    trend = late_trend("dense", "m", k=2)
    # last two: success (0.9 + 0.7) / 2 = 0.8, time (11 + 10) / 2 = 10.5
    # two before: success (0.6 + 0.0) / 2 = 0.3, time 12.0 (the nan validation has no time)
    assert trend["success_change"] == pytest.approx(0.5) and trend["time_change"] == pytest.approx(-1.5)
    assert trend["before"] == (1500, 2000) and trend["last"] == (2500, 3000)
    # k = 3: (0.0 + 0.9 + 0.7) / 3 against (0.2 + 0.4 + 0.6) / 3
    assert late_trend("dense", "m", k=3)["success_change"] == pytest.approx((1.6 - 1.2) / 3)
    with pytest.raises(ValueError, match="has 6 validations; k=4 needs at least 8"):
        late_trend("dense", "m", k=4)
    with pytest.raises(ValueError, match="k=0"):
        late_trend("dense", "m", k=0)
    with pytest.raises(FileNotFoundError, match="dense/other"):
        late_trend("dense", "other")


# ----------------------------------------------------------------------------- seed tables
def _run(success, collision, nav_time, safe=0.99, std=1.5, budget=(10000, 500000, 30000, "12.0")):
    timeout = round(1.0 - success - collision, 10)
    return {
        "episodes": 500,
        "success_rate": success,
        "collision_rate": collision,
        "timeout_rate": timeout,
        "nav_time": nav_time,
        "safe_rate": safe,
        "nav_time_std": std,
        **dict(zip(("train_episodes", "env_steps", "updates", "wall_min"), budget, strict=True)),
    }


def _three_seeds():
    return {
        "m": _run(0.98, 0.02, 12.0, budget=(10000, 500000, 30000, "12.0")),
        "m_seed1": _run(0.99, 0.01, 13.0, budget=(9000, 450000, 28000, "11.5")),
        "m_seed2": _run(0.97, 0.02, 14.0, budget=(8000, 400000, 25000, "10.0")),
    }


def test_seed_summary_by_hand():
    from mibe_lab.results.tables import seed_summary

    s = seed_summary(_three_seeds(), ["m", "m_seed1", "m_seed2"])
    assert s["seeds"] == 3 and s["runs"] == "m / m_seed1 / m_seed2" and s["episodes"] == 500
    # mean and sample sd: (0.98, 0.99, 0.97) -> 0.98 ± 0.01; (12, 13, 14) s -> 13 ± 1
    assert s["success_rate_mean"] == pytest.approx(0.98) and s["success_rate_sd"] == pytest.approx(0.01)
    assert s["nav_time_mean"] == pytest.approx(13.0) and s["nav_time_sd"] == pytest.approx(1.0)
    # timeouts 0, 0, 0.01: mean 1/300, sd sqrt(((1/300)^2 * 2 + (2/300)^2) / 2) = 0.005774
    assert s["timeout_rate_sd"] == pytest.approx(0.0057735, abs=1e-6)
    # pooled: 490 + 495 + 485 = 1470 successes of 1500 episodes; Wilson by hand
    assert s["pooled_episodes"] == 1500 and s["pooled_success_rate"] == pytest.approx(0.98)
    assert s["pooled_success_rate_ci"] == pytest.approx((0.971593, 0.985955), abs=1e-6)
    # the pooled interval is narrower than the one of 490 / 500 alone
    assert s["pooled_success_rate_ci"][1] - s["pooled_success_rate_ci"][0] < 0.989101 - 0.963580
    assert s["pooled_collision_rate"] == pytest.approx(25 / 1500)
    assert s["pooled_timeout_rate"] == pytest.approx(5 / 1500)
    # every run's budget, seed 0 / 1 / 2
    assert s["train_episodes"] == "10000 / 9000 / 8000" and s["wall_min"] == "12.0 / 11.5 / 10.0"


def test_seed_summary_rejects_mixed_episode_counts():
    from mibe_lab.results.tables import seed_summary

    runs = _three_seeds()
    runs["m_seed2"]["episodes"] = 400
    with pytest.raises(ValueError, match="different numbers of test episodes"):
        seed_summary(runs, list(runs))
    with pytest.raises(ValueError, match="at least one run"):
        seed_summary(runs, [])


def test_seed_table_round_trip_and_a_one_seed_row(tmp_path):
    from mibe_lab.results.tables import seed_summary, write_seed_table

    runs = {**_three_seeds(), "solo": _run(0.9, 0.1, 11.0), "orca": _run(0.4, 0.6, 10.0, budget=("-",) * 4)}
    for row in runs.values():  # the per-run listing shows intervals
        row.update(nav_time_ci=(row["nav_time"] - 0.1, row["nav_time"] + 0.1))
        for key in ("success_rate", "collision_rate", "timeout_rate", "safe_rate"):
            row[f"{key}_ci"] = (max(0.0, row[key] - 0.01), min(1.0, row[key] + 0.01))
    summaries = {
        "m": seed_summary(runs, ["m", "m_seed1", "m_seed2"]),
        "solo": seed_summary(runs, ["solo"]),
        "orca": seed_summary(runs, ["orca"]),
    }
    write_seed_table(summaries, tmp_path / "table2_seeds_dense", runs=runs)
    text = (tmp_path / "table2_seeds_dense.md").read_text()
    rows = list(csv.DictReader((tmp_path / "table2_seeds_dense.csv").open()))
    solo = next(r for r in rows if r["method"] == "solo")
    # one seed says so: seeds = 1, every sd blank, the mean is the run itself
    assert solo["seeds"] == "1" and all(solo[k] == "" for k in solo if k.endswith("_sd"))
    assert float(solo["success_rate_mean"]) == 0.9 and solo["pooled_episodes"] == "500"
    assert "| solo | 1 | 0.900 | 0.100 | 0.000 | 11.00 |" in text
    head = text.split("\n\n")[0].splitlines()  # header, delimiter, one line per row: as many columns
    assert len(head) == 5 and len({line.count("|") for line in head}) == 1
    assert "| m | 3 | 0.980 ± 0.010 |" in text and "13.00 ± 1.00" in text
    assert "0.980 [0.972, 0.986]" in text and "10000 / 9000 / 8000" in text
    # the runs of the multi-seed row are listed, the one-seed rows are not listed again
    assert "| m_seed2 |" in text and "| solo | 0.900" not in text
    back = read_table("table2_seeds_dense", tmp_path)
    assert back["m"]["pooled_success_rate_ci"] == pytest.approx((0.9716, 0.9860), abs=1e-4)
    assert back["m"]["updates"] == "30000 / 28000 / 25000" and back["orca"]["updates"] == "-"
    assert math.isnan(back["solo"]["success_rate_sd"]) and back["m"]["nav_time_sd"] == pytest.approx(1.0)


def test_seed_rows_of_every_method_and_ablation():
    """Every main-table method is a seed-table row, one run or several, seed 0 first."""
    from mibe_lab.naming import run_name, seed_of
    from mibe_lab.results.files import ablation_seed_names, available_methods, seed_names

    assert run_name("mibe", 0) == "mibe" and run_name("mibe_position", 2) == "mibe_position_seed2"
    assert seed_of("mibe_position_seed2") == 2 and seed_of("sg_dqn") == 0
    names = seed_names("general_dense")
    assert list(names) == available_methods("general_dense") and names.get("orca", ["orca"]) == ["orca"]
    for base, runs in {**names, **ablation_seed_names("general_dense")}.items():
        assert runs[0] == base and [seed_of(r) for r in runs] == sorted(seed_of(r) for r in runs)
    assert seed_names("crowdnav_classic") == {}


def test_shield_table_reads_the_shielded_rows_at_full_precision(tmp_path):
    """Regression: a shield table's row ``orca`` took the unshielded ``orca`` of the metrics JSON
    (same episodes), so every shield table read back as the table without the shield."""
    from mibe_lab.evaluate import save_metrics

    plain = _rows()["orca"]
    shielded = {**plain, "success_rate": 0.91234, "collision_rate": 0.08766, "override_fraction": 0.25}
    write_table({"orca": shielded}, tmp_path / "table_shield_general_dense", extra=("override_fraction",))
    save_metrics({"orca": plain, "orca (shield)": shielded}, tmp_path / "metrics_general_dense.json")
    back = read_table("table_shield_general_dense", tmp_path)["orca"]
    assert back["success_rate"] == 0.91234 and back["collision_rate"] == 0.08766
    assert read_table("table_shield_general_dense", tmp_path)["orca"]["override_fraction"] == 0.25


def test_metrics_that_disagree_with_the_csv_leave_the_csv_numbers(tmp_path):
    """Metrics of other evaluations (same episodes, other outcomes) do not describe the rows."""
    from mibe_lab.evaluate import save_metrics

    rows = _rows()
    rows["orca"].update(success_rate=0.5, collision_rate=0.5, safe_rate=0.99546)
    write_table(rows, tmp_path / "table1_general_dense")
    save_metrics(
        {"orca": {**rows["orca"], "success_rate": 0.25, "safe_rate": 0.5}},
        tmp_path / "metrics_general_dense.json",
    )
    back = read_table("table1_general_dense", tmp_path)["orca"]
    assert (back["success_rate"], back["safe_rate"]) == (0.5, 0.9955)
