"""The real-crowd study: its rows, what it stores, how it resumes and its tables."""

from __future__ import annotations

import math

import numpy as np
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
    runs = [(j.source, j.label) for j in jobs]
    assert len(runs) == len(set(runs)) and ("general_dense", "orca") in runs
    assert ("dense", "mibe_seed2") in runs and ("general_dense", "mibe_plain_position") in runs
    assert ("dense", "mibe (shield)") in runs and ("dense", "mibe_seed1 (shield)") not in runs
    assert study.RealJob.from_key("dense", "sarl (shield)", "eth", "replay").row == "sarl (dense) (shield)"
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
    monkeypatch.setattr(study, "study_jobs", lambda mode, scenes=(): jobs)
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


def stored(source, run, scene, outcomes, unsafe=0, separation=0.5):
    rows = []
    for i, outcome in enumerate(outcomes):
        row = {k: "0.5" for k in BEHAVIOUR}
        row.update(source=source, run=run, scene=scene, seed=str(2_000_000 + i), outcome=outcome)
        row.update(time="10.00", min_separation=f"{separation:.6f}", unsafe_steps=str(unsafe))
        row.update(crowded_steps="0", checkpoint_sha="x")
        rows.append(row)
    return rows


def test_real_claims_judge_the_simulated_order_and_the_safety_family(tmp_path):
    from mibe_lab.naming import run_name
    from mibe_lab.results import real_claims

    rng = np.random.default_rng(0)
    rows = {}
    for k in range(3):
        for scene in ("eth", "zara1"):
            for method, p_success, unsafe in (("sg_dqn", 0.95, 4), ("lstm_rl", 0.3, 4), ("mibe", 0.6, 0)):
                run = run_name(method, k)
                outcomes = np.where(rng.random(40) < p_success, "success", "collision")
                rows[("general_dense", run, scene)] = stored("general_dense", run, scene, outcomes, unsafe)
    study.write_rows("replay", rows, tmp_path)
    ranking = real_claims.ranking_claim("replay", "general_dense", tmp_path)
    first = ranking[0]
    assert (first["above"], first["below"]) == ("sg_dqn", "lstm_rl") and first["verdict"] == "holds"
    assert first["paired"].seeds == 3 and first["paired"].pairs == 240
    safety = real_claims.safety_claim("replay", "general_dense", tmp_path)
    assert safety["others"] == ["lstm_rl", "sg_dqn"] and safety["level"] == pytest.approx(0.975)
    assert safety["safety"]["verdict"] == "holds"  # no unsafe step against 4 of 41
    assert safety["separation"]["verdict"] == "not resolved"  # the same separations everywhere
    text = real_claims.claims_markdown("replay", tmp_path)
    assert "| sg_dqn > lstm_rl |" in text and "a family of 2 per metric" in text


def test_the_shield_claim_pairs_a_run_with_and_without_it(tmp_path):
    from mibe_lab.results import real_claims

    rows = {}
    for scene in ("eth", "hotel"):
        plain = ["collision"] * 20 + ["success"] * 20
        rows[("general_dense", "sarl", scene)] = stored("general_dense", "sarl", scene, plain)
        shielded = stored("general_dense", "sarl (shield)", scene, ["success"] * 40)
        rows[("general_dense", "sarl (shield)", scene)] = shielded
    study.write_rows("replay", rows, tmp_path)
    (claim,) = real_claims.shield_claim("replay", "general_dense", tmp_path)
    assert claim["method"] == "sarl" and claim["verdict"] == "holds (1 seed)"
    assert claim["paired"].estimate == pytest.approx(0.5) and claim["rate"] == 0.0
    assert 0 <= claim["simulated"] <= 1  # the shipped simulated shield table's row


def test_reproduce_takes_the_stored_study_and_checks_its_first_batch(tmp_path, monkeypatch):
    from mibe_lab.results import real_claims

    jobs = [study.RealJob("general_dense", "orca", real_claims.FIGURE_SCENE, "replay")]
    monkeypatch.setattr(study, "study_jobs", lambda mode, scenes=(): jobs)
    monkeypatch.setattr(real_claims, "study_jobs", lambda mode: jobs)
    monkeypatch.setattr(real_claims, "write_figure", lambda mode, out: out / "fig.png")
    stored = tmp_path / "stored"
    study.run_study("replay", folder=stored, episodes=study.BATCH, report=lambda _: None)
    assert real_claims.reproduce_real(tmp_path / "out", stored, episodes=study.BATCH) == (0, [])
    assert (tmp_path / "out" / "table_real_replay.md").exists()
    assert (tmp_path / "out" / "claims_real_replay.md").exists()
    rows = study.read_rows("replay", stored)
    key = jobs[0].key
    rows[key][0]["outcome"] = "timeout" if rows[key][0]["outcome"] != "timeout" else "success"
    study.write_rows("replay", rows, stored)
    assert real_claims.reproduce_real(tmp_path / "again", stored, episodes=study.BATCH) == (0, ["orca"])


def test_the_reading_is_written_from_the_stored_study(tmp_path, monkeypatch):
    from mibe_lab.naming import run_name
    from mibe_lab.results import real_reading

    rows = {}
    for scene in ("eth", "zara1"):
        rows[("general_dense", "orca", scene)] = stored(
            "general_dense", "orca", scene, ["collision", "success"] * 20
        )
        for k in range(3):
            for method, outcomes in (
                ("sg_dqn", ["success"] * 30 + ["collision"] * 10),
                ("lstm_rl", ["success"] * 10 + ["collision"] * 20 + ["timeout"] * 10),
            ):
                run = run_name(method, k)
                rows[("general_dense", run, scene)] = stored("general_dense", run, scene, outcomes)
    study.write_rows("replay", rows, tmp_path)
    assert "No evaluation is stored yet" in real_reading.mode_reading("replay", tmp_path)  # 40, not 200
    monkeypatch.setattr(real_reading, "stored_share", lambda mode, folder=None: (335, 335))
    text = real_reading.mode_reading("replay", tmp_path)
    assert "collide in 0.250-0.500 of the episodes" in text and "ORCA in 0.500" in text
    assert "time out in 0.000-0.250" in text and "spend 0.50 of their steps slower" in text
    assert "general_dense: 1 hold" in text  # SG-D3QN above LSTM-RL, as in the simulator
    assert "shield" not in text and "safest" not in text  # no such rows stored
    monkeypatch.setattr(real_reading, "stored_share", lambda mode, folder=None: (3, 335))
    assert "Incomplete: 3 of 335" in real_reading.mode_reading("replay", tmp_path)
