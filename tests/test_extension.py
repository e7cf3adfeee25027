"""The extension beyond the paper on the test crowds (``mibe_lab.results.extension``)."""

import csv
import json
import math

import pytest

from mibe_lab.results import extension
from mibe_lab.results.pairing import Paired


def _paired(lo, hi, seeds=2):
    return Paired((lo + hi) / 2, (lo, hi), seeds, 10)


@pytest.mark.parametrize(
    ("metric", "interval", "expected"),
    [
        ("success", (0.01, 0.03), "better"),
        ("success", (-0.03, -0.01), "worse"),
        ("success", (-0.01, 0.02), "not resolved"),
        ("time", (-0.9, -0.2), "better"),  # shorter is better
        ("time", (0.2, 0.9), "worse"),
        ("separation", (0.05, 0.10), "better"),
        ("safety", (-0.02, -0.001), "worse"),
    ],
)
def test_the_verdict_reads_each_metric_the_right_way_round(metric, interval, expected):
    assert extension.verdict(_paired(*interval), metric) == expected


def test_a_verdict_decided_on_one_seed_says_so_and_an_empty_one_is_not_resolved():
    assert extension.verdict(_paired(0.1, 0.2, seeds=1), "success") == "better (1 seed)"
    assert extension.verdict(Paired(math.nan, (math.nan, math.nan), 0, 0), "time") == "not resolved"


def _seed_rows(folder, scene, rows):
    (folder / f"seeds_{scene}.json").write_text(json.dumps(rows))


def test_the_goals_use_sg_dqn_s_time_as_the_bound_and_the_fixed_rates(tmp_path):
    row = dict(seeds=2, nav_time_mean=10.80, success_rate_mean=0.992, safe_rate_mean=0.985)
    _seed_rows(
        tmp_path,
        "general_dense",
        {"mibe_x (extension)": row, "sg_dqn": dict(seeds=3, nav_time_mean=10.99)},
    )
    goals = extension.goal_checks("general_dense", "mibe_x", tmp_path)
    assert [(g["key"], g["limit"], g["met"]) for g in goals] == [
        ("nav_time", 10.99, True),
        ("success_rate", 0.99, True),
        ("safe_rate", 0.99, False),
    ]
    text = extension._goal_text(goals[0])
    assert text == "navigation time (s) 10.80 (goal <= sg_dqn's 10.99): met"


def test_the_goals_need_the_extension_s_row(tmp_path):
    _seed_rows(tmp_path, "dense", {"mibe": dict(seeds=3)})
    with pytest.raises(KeyError):
        extension.goal_checks("dense", "mibe_x", tmp_path)


def _episodes(folder, scene, rows):
    fields = ("method", "seed", "outcome", "time", "min_separation", "unsafe_steps")
    with (folder / f"episodes_{scene}.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(fields)
        writer.writerows(rows)


def test_the_paired_claims_pair_seed_k_with_seed_k_on_the_same_crowds(tmp_path):
    # extension seed 0 and 1 against MIBE-DRL seed 0 and 1: times on crowds both solved
    rows = [
        ("mibe_x", 1, "success", 10.0, 0.5, 0),
        ("mibe_x", 2, "success", 11.0, 0.4, 0),
        ("mibe_x_seed1", 1, "success", 12.0, 0.3, 0),
        ("mibe_x_seed1", 2, "collision", 3.0, 0.0, 2),
        ("mibe", 1, "success", 11.0, 0.4, 0),
        ("mibe", 2, "success", 13.0, 0.4, 0),
        ("mibe_seed1", 1, "success", 12.5, 0.2, 0),
        ("mibe_seed1", 2, "success", 12.0, 0.2, 0),
        ("sg_dqn", 1, "success", 9.0, 0.3, 0),
    ]
    _episodes(tmp_path, "general_dense", rows)
    claims = extension.paired_claims("general_dense", "mibe_x", tmp_path)
    time = claims[("mibe", "time")]
    # seed 0: -1, -2; seed 1: -0.5 (crowd 2 not solved by both): mean over the 3 pairs
    assert time.seeds == 2 and time.pairs == 3
    assert time.estimate == pytest.approx((-1 - 2 - 0.5) / 3)
    assert time.seed_means == pytest.approx((-1.5, -0.5))
    success = claims[("mibe", "success")]
    assert success.pairs == 4 and success.estimate == pytest.approx(-0.25)
    assert claims[("mibe", "separation")].estimate == pytest.approx((0.1 + 0.0 + 0.1 - 0.2) / 4)
    # SG-D3QN has seed 0 only, and crowd 1 only
    assert claims[("sg_dqn", "time")].seeds == 1 and claims[("sg_dqn", "time")].pairs == 1
    assert set(claims) == {(r, m) for r in extension.REFERENCES for m in extension.PAIRED}


def test_with_no_extension_shipped_the_reading_says_so(tmp_path, monkeypatch):
    monkeypatch.setattr(extension, "extension_bases", lambda scene: [])
    monkeypatch.setattr(extension, "chosen", lambda: None)
    assert extension.extension_reading(tmp_path) == "No extension beyond the paper is shipped yet."
    assert extension.extension_markdown(tmp_path).startswith("# Beyond the paper")


def test_a_shipped_but_unevaluated_extension_is_named_not_hidden(tmp_path, monkeypatch):
    monkeypatch.setattr(extension, "extension_bases", lambda scene: ["mibe_x"] if scene == "dense" else [])
    monkeypatch.setattr(extension, "chosen", lambda: "x")
    _seed_rows(tmp_path, "dense", {"mibe": dict(seeds=3)})
    assert extension.extension_reading(tmp_path).splitlines() == [
        "The study chose `x` (variants ranked on validation crowds only), shipped as `mibe_x`:",
        "",
        "* **general_dense**: `mibe_x` not shipped on general_dense yet (0 of 3 seeds; "
        "`python -m mibe_lab.train.direction_study --extension` trains it).",
        "* **dense**: `mibe_x` shipped, not evaluated yet.",
    ]
    text = extension.extension_markdown(tmp_path)
    assert "not evaluated yet" in text and "## general_dense\n\n`mibe_x` not shipped on general_dense" in text


def test_a_missed_goal_never_prints_as_its_bound():
    goal = dict(key="safe_rate", value=0.98962, limit=0.99, bound=0.99, op=">=", met=False)
    assert extension._goal_text(goal) == "safety 0.9896 (goal >= 0.99): missed"
    goal = dict(goal, value=0.99, met=True)
    assert extension._goal_text(goal) == "safety 0.990 (goal >= 0.99): met"
