"""The shield sweep's rule, by hand-built rows, and its resumable store."""

from __future__ import annotations

import pytest

from mibe_lab.config import LEARNED_METHODS, ShieldConfig
from mibe_lab.results import shield_sweep as sweep


def row(method, setting, success=495, collision=5, timeout=0, nav_time=10.0, episodes=500):
    counts = dict(success=str(success), collision=str(collision), timeout=str(timeout))
    return dict(scene="general_dense", method=method, setting=setting, episodes=str(episodes), **counts,
                nav_time=f"{nav_time:.6f}", sha="x")  # fmt: skip


def complete(changes=None):
    """Every method and setting at 495 / 5 / 0, 10 s, except ``changes[(method, label)]``."""
    rows = {(m, s.label): row(m, s.label) for m, s in sweep.planned("general_dense")}
    for (method, label), values in (changes or {}).items():
        rows[(method, label)] = row(method, label, **values)
    return rows


def test_the_fewest_collisions_among_admissible_settings_win():
    # h6-latest removes collisions but one method's success drops by 0.006: not admissible
    rows = complete({("sarl", "h6-latest"): dict(success=492, collision=1, timeout=7)})
    rows.update({(m, "h8-widest"): row(m, "h8-widest", success=497, collision=3) for m in LEARNED_METHODS})
    judged = sweep.judge(rows, sweep.Setting(6, "latest"))
    assert judged["violations"] == [("sarl", "success"), ("sarl", "timeout")]
    chosen = sweep.choose_setting(rows)
    assert chosen["setting"] == sweep.Setting(8, "widest") and chosen["collisions"] == 18


def test_ties_go_to_success_then_the_shorter_horizon_then_widest():
    assert sweep.choose_setting(complete())["setting"] == sweep.Setting(4, "widest")  # all equal
    better = {("cadrl", "h8-latest"): dict(success=496, collision=5, timeout=0)}  # one more success
    assert sweep.choose_setting(complete(better))["setting"] == sweep.Setting(8, "latest")


def test_a_slower_setting_is_not_admissible():
    rows = complete({("mibe", "h4-widest"): dict(collision=0, nav_time=10.51)})
    assert sweep.judge(rows, sweep.Setting(4, "widest"))["violations"] == [("mibe", "time")]
    assert sweep.choose_setting(rows)["setting"] == sweep.Setting(4, "latest")


def test_where_nothing_is_admissible_the_fewest_violations_compete():
    rows = complete()
    for s in sweep.SETTINGS:  # every setting times out too often for one method; h6-widest for two
        rows[("rgl", s.label)] = row("rgl", s.label, success=492, timeout=2, collision=5)
    rows[("sg_dqn", "h6-widest")] = row("sg_dqn", "h6-widest", success=494, timeout=6, collision=0)
    chosen = sweep.choose_setting(rows)
    assert chosen["setting"] == sweep.Setting(4, "widest") and len(chosen["violations"]) == 1


def test_an_incomplete_sweep_chooses_nothing(tmp_path):
    rows = complete()
    del rows[("mibe", "h8-latest")]
    with pytest.raises(ValueError, match="1 evaluations missing"):
        sweep.choose_setting(rows)
    sweep.write_sweep("general_dense", rows, tmp_path)
    assert "Incomplete: 41 of 42" in sweep.sweep_markdown(tmp_path)
    assert sweep.chosen_settings(tmp_path) == {}


def test_the_sweep_resumes_and_writes_its_choice(tmp_path, monkeypatch):
    calls = []

    def fake(scene, method, setting, episodes=sweep.EPISODES):
        calls.append((scene, method, setting.label))
        collision = 2 if setting.label == "h6-latest" else 5
        return row(method, setting.label, collision=collision) | {"scene": scene}

    monkeypatch.setattr(sweep, "evaluate_setting", fake)
    monkeypatch.setattr(sweep, "checkpoint_sha", lambda path: "x")
    sweep.run_sweep(("general_dense",), folder=tmp_path)
    assert len(calls) == len(sweep.planned("general_dense"))
    sweep.run_sweep(("general_dense",), folder=tmp_path)  # everything stored: nothing runs again
    assert len(calls) == len(sweep.planned("general_dense"))
    assert sweep.chosen_settings(tmp_path) == {
        "general_dense": ShieldConfig(horizon_steps=6, fallback="latest")
    }
    text = (tmp_path / "shield_sweep.md").read_text()
    assert "| h6-latest | 12 | 0.990 | none | **yes** |" in text and "## dense" in text


def test_the_targets_pool_every_seed_against_the_same_runs_unshielded(tmp_path):
    import csv

    from mibe_lab.naming import SEEDS, run_name
    from mibe_lab.results import shield_targets

    plain, shielded = [], []
    for method in LEARNED_METHODS:
        for k in SEEDS:
            run = run_name(method, k)
            for i in range(100):
                collided = i < (2 if method == "rgl" else 1)  # 1% unshielded, RGL 2%
                outcome = "collision" if collided else "success"
                plain.append(dict(method=run, seed=str(i), outcome=outcome, time="10.00"))
                late = method == "sarl" and i >= 95  # the shield makes SARL time out in 5%
                after = (
                    "timeout"
                    if late
                    else ("collision" if method == "rgl" and i == 0 and k == 0 else "success")
                )
                time = "10.40" if method != "cadrl" else "10.60"  # CADRL 0.6 s slower
                shielded.append(dict(run=run, setting="s", sha="x", seed=str(i), outcome=after, time=time))
    with (tmp_path / "episodes_general_dense.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, ("method", "seed", "outcome", "time"))
        writer.writeheader()
        writer.writerows(plain)
    with shield_targets.rows_path("general_dense", tmp_path).open("w", newline="") as handle:
        writer = csv.DictWriter(handle, shield_targets.COLUMNS)
        writer.writeheader()
        writer.writerows(shielded)
    found = shield_targets.targets("general_dense", tmp_path)
    assert found["rgl"]["shielded"]["collision"] == pytest.approx(1 / 300)  # above 0.2%
    missed = {m: sorted(k for k, ok in t["met"].items() if not ok) for m, t in found.items()}
    assert missed == {
        "cadrl": ["time"],
        "lstm_rl": [],
        "sarl": ["success", "timeout"],
        "rgl": ["collision"],
        "sg_dqn": [],
        "mibe": [],
    }
    text = shield_targets.targets_markdown(tmp_path)
    assert "| rgl | 300 | 0.0200 -> 0.0033" in text
    claims = found["rgl"]["paired"]  # each seed's run with itself: 2, 2, 2 collisions -> 1, 0, 0
    assert claims["collision"].estimate == pytest.approx(5 / 300) and claims["collision"].pairs == 300
    assert found["sarl"]["paired"]["success"].estimate == pytest.approx(-0.04)  # 5 timeouts, 1 collision less
    assert found["cadrl"]["paired"]["time"].estimate == pytest.approx(0.6)  # on the crowds both solved
    assert shield_targets.paired_verdict(found["cadrl"]["paired"]["time"], better_above=False) == "worse"
    assert "| sarl | +0.0100 [" in text and "| cadrl | +0.0100 [" in text
    reading = shield_targets.shield_reading(tmp_path)
    assert "3 of 6 methods meet every target (cadrl misses time; sarl misses success, timeout; rgl" in reading
    assert "0.0117 unshielded and 0.0006 shielded" in reading and "**dense**: 0 of 6" in reading


def test_the_shipped_settings_are_what_the_stored_sweep_chooses():
    from mibe_lab.config import SHIELD_SETTINGS, shield_config

    chosen = sweep.chosen_settings()
    assert set(SHIELD_SETTINGS) == set(chosen)  # a scene takes a setting once its sweep is complete
    for scene, config in chosen.items():
        assert shield_config(scene) == config, scene


def _square(x):
    if x < 0:
        raise ValueError(f"negative {x}")
    return x * x


@pytest.mark.parametrize("processes", [1, 2])
def test_each_evaluation_is_kept_as_it_finishes_serial_or_spawned(processes):
    from mibe_lab.results.stored import evaluate_each

    kept = {}
    evaluate_each(_square, [(k,) for k in range(5)], lambda job, out: kept.__setitem__(job, out), processes)
    assert kept == {(k,): k * k for k in range(5)}
    done = []
    with pytest.raises(ValueError, match="negative -1"):  # a failed evaluation is raised, not lost
        evaluate_each(_square, [(2,), (-1,)], lambda job, out: done.append(job), 1)
    assert done == [(2,)]  # what finished before it was kept


def test_the_targets_resume_and_store_each_run(tmp_path, monkeypatch):
    from mibe_lab.naming import SEEDS
    from mibe_lab.results import shield_targets

    calls = []

    def fake(scene, run, episodes=shield_targets.EPISODES):
        calls.append((scene, run))
        return [
            dict(run=run, setting="s", sha="x", seed=str(i), outcome="success", time="10.00")
            for i in range(3)
        ]

    monkeypatch.setattr(shield_targets, "evaluate_run", fake)
    monkeypatch.setattr(shield_targets, "is_current", lambda scene, run, rows, episodes: bool(rows))
    monkeypatch.setattr(shield_targets, "targets_markdown", lambda folder: "table")
    shield_targets.run_targets(("general_dense",), folder=tmp_path)
    assert len(calls) == len(LEARNED_METHODS) * len(SEEDS)
    shield_targets.run_targets(("general_dense",), folder=tmp_path)  # all stored: nothing again
    assert len(calls) == len(LEARNED_METHODS) * len(SEEDS)
    stored = shield_targets.read_runs("general_dense", tmp_path)
    assert sorted(stored) == sorted(run for _, run in calls) and all(len(v) == 3 for v in stored.values())
    assert (tmp_path / "shield_targets.md").read_text() == "table"


def test_a_transfer_scene_carries_the_setting_of_its_robots_training_scene():
    from mibe_lab.config import TRANSFER_FROM, ShieldConfig, shield_config

    assert TRANSFER_FROM == {"crowdnav_classic": "general_dense"}
    assert shield_config("crowdnav_classic") == shield_config("general_dense") != ShieldConfig()
    assert shield_config("eth") == ShieldConfig()  # a scene with no setting takes the default


def test_the_transfer_line_reads_both_tables_of_the_scene(tmp_path):
    from mibe_lab.results import shield_targets

    def table(stem, rates):
        lines = ["method,success_rate,collision_rate,timeout_rate"]
        lines += [f"{m},{s},{c},{t}" for m, (s, c, t) in rates.items()]
        (tmp_path / f"{stem}.csv").write_text("\n".join(lines) + "\n")

    assert "not evaluated with the shield yet" in shield_targets.transfer_line("crowdnav_classic", tmp_path)
    plain = {m: (0.96, 0.02, 0.02) for m in LEARNED_METHODS} | {"orca": (0.4, 0.6, 0.0)}
    shielded = {m: (0.97, 0.00, 0.03) for m in LEARNED_METHODS}
    shielded["rgl"] = (0.90, 0.00, 0.10)  # the shield freezes RGL into timeouts
    table("table_crowdnav_classic", plain)
    table("table_shield_crowdnav_classic", shielded)
    line = shield_targets.transfer_line("crowdnav_classic", tmp_path)
    assert "6 learned methods" in line and "averaged 0.0200 unshielded and 0.0000 shielded" in line
    assert "timeouts 0.0200 and 0.0417" in line and line.endswith("for rgl.")


def test_reproduce_with_the_shield_runs_the_targets_of_its_scenes(tmp_path, monkeypatch):
    from mibe_lab.cli import commands, main
    from mibe_lab.results import shield_targets

    calls = []
    monkeypatch.setattr(commands, "reproduce", lambda *a, **k: {})
    monkeypatch.setattr(commands, "store_paths_with_shipped_results", lambda *a: None)
    monkeypatch.setattr(shield_targets, "run_targets", lambda *a, **k: calls.append((a, k)))
    out = str(tmp_path / "r")
    assert main(["reproduce", "--out", out, "--scenes", "dense", "crowdnav_classic", "--episodes", "7"]) == 0
    assert calls == []  # without --shield: no targets
    args = ["reproduce", "--out", out, "--shield", "--scenes", "dense", "crowdnav_classic", "--episodes", "7"]
    assert main(args) == 0
    assert calls == [((("dense",),), {"jobs": 2, "folder": tmp_path / "r", "episodes": 7})]  # --jobs 2
