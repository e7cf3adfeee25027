"""The real-crowd study: its rows, what it stores, how it resumes and its tables."""

from __future__ import annotations

import math

import pytest

from mibe_lab.behaviour import COLUMNS as BEHAVIOUR
from mibe_lab.results import real_crowds as study


def fake(outcome: str, time: float = 10.0, crowded: int = 2, **behaviour: float) -> dict[str, str]:
    row = {"outcome": outcome, "time": f"{time:.2f}", "crowded_steps": str(crowded)}
    row.update({k: str(behaviour.get(k, 0.5)) for k in BEHAVIOUR})
    return row


def test_a_row_is_the_seed_mean_and_sd_with_a_pooled_interval():
    runs = {
        "sarl": [fake("success", 9.0), fake("success", 11.0), fake("collision", 3.0), fake("timeout", 25.0)],
        "sarl_seed1": [fake("success", 10.0)] * 4,
    }
    s = study.summary(runs)
    assert s["seeds"] == 2 and s["episodes"] == 8
    assert s["success_mean"] == pytest.approx(0.75) and s["success_sd"] == pytest.approx(math.sqrt(0.125))
    assert s["pooled_success"] == pytest.approx(6 / 8)
    lo, hi = s["pooled_success_ci"]
    assert lo < 0.75 < hi
    assert s["nav_time"] == pytest.approx(10.0)  # successes only
    steps = (37 + 45 + 13 + 101) + 4 * 41  # time / 0.25 + 1 states per episode
    assert s["crowded_share"] == pytest.approx(16 / steps)


def test_the_study_covers_orca_and_every_shipped_run_once():
    jobs = study.study_jobs("replay", ("eth",))
    runs = [(j.source, j.run) for j in jobs]
    assert len(runs) == len(set(runs)) and ("general_dense", "orca") in runs
    assert ("dense", "mibe_seed2") in runs and ("general_dense", "mibe_plain_position") in runs
    assert study.RealJob("dense", "sarl_seed1", "eth", "replay").row == "sarl (dense)"
    assert study.RealJob("dense", "sarl", "eth", "replay").config().num_humans == 10
    assert study.RealJob("general_dense", "sarl", "eth", "replay").config().num_humans == 5
    with pytest.raises(ValueError, match="mode='walk'"):
        study.study_jobs("walk")


def test_the_study_stores_each_evaluation_resumes_and_writes_its_table(tmp_path, monkeypatch):
    jobs = [
        study.RealJob("general_dense", "orca", "zara1", "orca"),
        study.RealJob("general_dense", "sarl", "zara1", "orca"),
    ]
    monkeypatch.setattr(study, "study_jobs", lambda mode, scenes: jobs)
    said: list[str] = []
    rows = study.run_study("orca", folder=tmp_path, episodes=3, report=said.append)
    assert said[0].endswith("2 evaluations to run") and len(rows) == 2
    again = study.run_study("orca", folder=tmp_path, episodes=3, report=said.append)
    assert said[-1].endswith("0 evaluations to run") and again == rows
    assert all(study.is_stored(j, again, 3) for j in jobs)
    assert not study.is_stored(jobs[0], again, 4)
    md = study.write_tables("orca", tmp_path).read_text()
    assert "| orca | 1 |" in md and "| sarl (general_dense) | 1 |" in md and "## zara1" in md
    assert (tmp_path / "table_real_orca.csv").read_text().startswith("scene,row,")
