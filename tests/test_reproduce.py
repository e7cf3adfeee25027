import csv
import math

import pytest

from mibe_lab.naming import is_campaign_name, is_seed_copy
from mibe_lab.results.files import SCENES, Job, extension_seed_names, read_episodes, read_table
from mibe_lab.results.portability import NEAR_TIE, first_batch_jobs
from mibe_lab.results.reproduce import available_methods, evaluate_job, plan_jobs, reproduce, run_jobs
from mibe_lab.settings import DATA_DIR


def test_reproduce_writes_tables_and_figures(tmp_path, capsys):
    results = reproduce(tmp_path, episodes=4, scenes=("general_dense",))
    assert "orca" in results["general_dense"]
    for name in (
        "table1_general_dense.csv",
        "table1_general_dense.md",
        "metrics_general_dense.json",
        "fig7_general_dense.png",
        "episodes_general_dense.csv",
    ):
        assert (tmp_path / name).stat().st_size > 0
    rows = list(csv.DictReader((tmp_path / "table1_general_dense.csv").open()))
    assert [r["method"] for r in rows] == available_methods("general_dense")
    assert (
        float(rows[0]["success_rate"]) + float(rows[0]["collision_rate"]) + float(rows[0]["timeout_rate"])
        == 1.0
    )
    assert "| claim | published |" in (tmp_path / "claims.md").read_text()
    labels = {r["method"] for r in csv.DictReader((tmp_path / "episodes_general_dense.csv").open())}
    assert labels == {job.label for job in plan_jobs("general_dense")}
    # the seed tables: every row of Tables 1 and 3, over however many seeds it has
    seeds = read_table("table1_seeds_general_dense", tmp_path)
    extensions = list(extension_seed_names("general_dense"))  # beyond the paper, after its methods
    assert list(seeds) == available_methods("general_dense") + extensions
    assert all(row.endswith(" (extension)") for row in extensions)
    for name, row in seeds.items():
        assert (
            int(row["seeds"]) == len(row["runs"].split(" / ")) and row["pooled_episodes"] == 4 * row["seeds"]
        )
        assert math.isnan(row["success_rate_sd"]) == (row["seeds"] == 1), name
    ablation = read_table("table3_ablation_general_dense", tmp_path)
    assert list(read_table("table3_seeds_ablation_general_dense", tmp_path)) == list(ablation)
    _tables_only_rebuilds_the_scenes_a_folder_holds(tmp_path)
    _a_second_run_takes_the_extra_seeds_from_the_first(tmp_path)
    _only_new_evaluates_only_what_the_folder_lacks(tmp_path)
    _an_interrupted_run_resumes_where_it_stopped(tmp_path, capsys)
    _rows_shipped_since_are_left_out(tmp_path)


def _tables_only_rebuilds_the_scenes_a_folder_holds(folder):
    """A results folder of one scene (a campaign part-way) rebuilds as written; none is an error."""
    from mibe_lab.results.tables import rewrite_tables

    written = {p.name: p.read_text() for p in folder.glob("*") if p.suffix in (".md", ".csv")}
    rewrite_tables(folder)
    assert {p.name: p.read_text() for p in folder.glob("*") if p.suffix in (".md", ".csv")} == written
    with pytest.raises(FileNotFoundError, match="metrics_dense.json; `mibe-lab reproduce"):
        rewrite_tables(folder, ("dense",))
    (folder / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no metrics_<scene>.json"):
        rewrite_tables(folder / "empty")


def _a_second_run_takes_the_extra_seeds_from_the_first(first):
    """Seed copies with unchanged weights are read back, and the tables come out the same."""
    from mibe_lab.results import reproduce as rp

    seeds = [j for j in plan_jobs("general_dense") if is_seed_copy(j.name)]
    if not seeds:
        pytest.skip("no extra training seeds shipped")
    assert set(rp.stored_evaluations(seeds, 4, first)) == set(seeds)
    assert rp.stored_evaluations(seeds, 5, first) == {}  # another number of episodes
    evaluated = []
    real = rp.evaluate_job
    second = first / "second"
    try:
        rp.evaluate_job = lambda job, episodes: evaluated.append(job) or real(job, episodes)
        reproduce(second, episodes=4, scenes=("general_dense",), stored=first)
    finally:
        rp.evaluate_job = real
    # the seed copies and the extensions are read back; the paper's seed-0 rows run again
    assert evaluated and all(
        j.name == "orca" or is_campaign_name(j.name) and not is_seed_copy(j.name) for j in evaluated
    )
    for name in (
        "table1_general_dense.csv",
        "table1_seeds_general_dense.md",
        "table3_ablation_general_dense.csv",
        "episodes_general_dense.csv",
        "claims.md",
    ):
        assert (second / name).read_text() == (first / name).read_text(), name
    # new weights behind a name: evaluated again
    from mibe_lab.results import stored

    real_sha = stored.checkpoint_sha
    try:
        stored.checkpoint_sha = lambda path: "0" * 16
        assert stored.stored_evaluations(seeds, 4, first) == {}
    finally:
        stored.checkpoint_sha = real_sha


def _only_new_evaluates_only_what_the_folder_lacks(first):
    """``only_new``: unchanged checkpoints are read back (the drawn ones re-run a first batch that
    must repeat the stored outcomes), ORCA runs in full, and the tables come out the same."""
    import shutil

    from mibe_lab.results import reproduce as rp

    folder = first / "only_new"
    shutil.copytree(first, folder, ignore=shutil.ignore_patterns("second", "only_new", "empty", "*.png"))
    evaluated = []
    real = rp.evaluate_job
    try:
        rp.evaluate_job = lambda job, episodes: evaluated.append((job, episodes)) or real(job, episodes)
        reproduce(folder, episodes=4, scenes=("general_dense",), stored=folder, only_new=True)
    finally:
        rp.evaluate_job = real
    full = [job.label for job, _ in evaluated if job.checkpoint is None]
    assert full == ["orca"]
    drawn = {job for job, _ in evaluated if job.checkpoint is not None}
    assert drawn == {j for j in rp._figure_jobs(("general_dense",)) if j.checkpoint is not None} - {
        Job("general_dense", "mibe", True)  # the same evaluation as Job("general_dense", "mibe")
    }
    assert (folder / "fig7_general_dense.png").stat().st_size > 0
    for name in (
        "table1_general_dense.csv",
        "table3_ablation_general_dense.csv",
        "episodes_general_dense.csv",
    ):
        assert (folder / name).read_text() == (first / name).read_text(), name
    with pytest.raises(ValueError, match="pick one"):
        reproduce(folder, episodes=4, scenes=("general_dense",), all_seeds=True, only_new=True)
    # a stored outcome that its checkpoint no longer repeats: refused, naming the row
    path = folder / "episodes_general_dense.csv"
    rows = list(csv.DictReader(path.open()))
    sarl = next(r for r in rows if r["method"] == "sarl")
    sarl["outcome"] = "timeout" if sarl["outcome"] != "timeout" else "success"
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    with pytest.raises(RuntimeError, match="general_dense sarl: its first 4 episodes no longer repeat"):
        reproduce(folder, episodes=4, scenes=("general_dense",), stored=folder, only_new=True)


def _an_interrupted_run_resumes_where_it_stopped(first, capsys):
    """Finished evaluations survive an interruption (``JOURNAL``); the rerun does only the rest."""
    from mibe_lab.results import reproduce as rp

    folder, nowhere = first / "interrupted", first / "nothing_stored"
    real = rp.evaluate_job
    calls = []

    def interrupted_after_three(job, episodes):
        if len(calls) == 3:
            raise KeyboardInterrupt
        calls.append(job)
        return real(job, episodes)

    try:
        rp.evaluate_job = interrupted_after_three
        with pytest.raises(KeyboardInterrupt):
            reproduce(folder, episodes=4, scenes=("general_dense",), stored=nowhere)
    finally:
        rp.evaluate_job = real
    journal = folder / rp.JOURNAL
    kept = {r["method"] for r in csv.DictReader((journal / "episodes_general_dense.csv").open())}
    assert kept == {job.label for job in calls}
    capsys.readouterr()
    reproduce(folder, episodes=4, scenes=("general_dense",), stored=nowhere)
    resumed = sum(job.checkpoint is not None for job in calls)  # ORCA has no weights to match: rerun
    assert f"{resumed} evaluations resumed from {journal}" in capsys.readouterr().out
    assert not journal.exists()
    for name in (
        "table1_general_dense.csv",
        "table3_ablation_general_dense.csv",
        "episodes_general_dense.csv",
    ):
        assert (folder / name).read_text() == (first / name).read_text(), name


def _rows_shipped_since_are_left_out(first):
    """A checkpoint shipped after its folder was evaluated has no row yet: the tables leave it out."""
    import json
    import shutil

    from mibe_lab.results.tables import rewrite_tables

    folder = first / "shipped_since"
    shutil.copytree(first / "interrupted", folder)
    path = folder / "metrics_general_dense.json"
    metrics = json.loads(path.read_text())
    seeds = read_table("table1_seeds_general_dense", folder)
    copy = next((n for n in metrics if n.startswith("mibe_seed")), None)
    dropped = ["sarl", "mibe_plain (tree search)"] + ([copy] if copy else [])
    path.write_text(json.dumps({k: v for k, v in metrics.items() if k not in dropped}))
    rewrite_tables(folder)
    assert "sarl" not in read_table("table1_general_dense", folder)
    assert "sarl" not in read_table("table1_seeds_general_dense", folder)
    assert not any(
        r.startswith("mibe_plain (tree search)") for r in read_table("table3_ablation_general_dense", folder)
    )
    if copy:
        assert (
            int(read_table("table1_seeds_general_dense", folder)["mibe"]["seeds"])
            == int(seeds["mibe"]["seeds"]) - 1
        )


def test_shipped_tables_rebuild_from_the_stored_outputs(tmp_path):
    """``mibe-lab reproduce --tables-only`` on a copy of data/results rewrites every table as shipped."""
    import shutil

    from mibe_lab.results.tables import rewrite_tables

    shipped = DATA_DIR / "results"
    if not (shipped / "metrics_general_dense.json").exists():
        pytest.skip("no shipped results")
    copy = tmp_path / "results"
    shutil.copytree(shipped, copy, ignore=shutil.ignore_patterns("*.png"))
    rewrite_tables(copy)
    for path in sorted(shipped.glob("*")):
        if path.suffix in (".csv", ".md", ".json") and (copy / path.name).exists():
            assert (copy / path.name).read_text() == path.read_text(), path.name


def test_seed_copies_of_the_ablation_are_planned_greedy_and_planning():
    from mibe_lab.results.files import ablation_seed_names

    jobs = plan_jobs("general_dense")
    for runs in ablation_seed_names("general_dense").values():
        for run in runs:
            assert Job("general_dense", run, False) in jobs and Job("general_dense", run, True) in jobs
    # a MIBE-DRL run forced to plan is that run: evaluated once
    from mibe_lab.results.reproduce import same_as

    assert same_as(Job("dense", "mibe_seed2", True)) == Job("dense", "mibe_seed2")
    assert same_as(Job("dense", "mibe_position_seed2", True)) is None


def test_reproduce_rejects_unknown_scene(tmp_path):
    with pytest.raises(ValueError, match="unknown scenes"):
        reproduce(tmp_path, episodes=1, scenes=("street",))


def test_parallel_evaluation_matches_serial():
    jobs = [Job("general_dense", "orca"), Job("dense", "orca")]
    serial, parallel = run_jobs(jobs, 3, 1), run_jobs(jobs, 3, 2)
    for job in jobs:
        assert list(serial[job][0].outcome) == list(parallel[job][0].outcome)
        assert serial[job][1]["nav_time"] == parallel[job][1]["nav_time"]


def test_forced_tree_search_on_mibe_reuses_its_evaluation(monkeypatch):
    import mibe_lab.results.reproduce as reproduce_module

    calls = []
    monkeypatch.setattr(
        reproduce_module, "evaluate_job", lambda job, episodes: calls.append(job) or (job, None, {"job": job})
    )
    plain, forced = Job("general_dense", "mibe"), Job("general_dense", "mibe", planning=True)
    results = run_jobs([plain, forced, Job("general_dense", "mibe", planning=False)], 5, 1)
    assert plain in calls and forced not in calls and len(calls) == 2
    assert results[forced] is results[plain]


def check_first_batches(scene: str, folder, complete: bool) -> list[str]:
    """Check the stored rows of ``folder`` against the checkpoints shipped now; the rows re-run.

    Every row with a checkpoint must carry that checkpoint's ``checkpoint_sha`` (the same weights).
    A row equivalent to another (``mibe (tree search)`` is ``mibe``) must store the same episodes.
    With ``complete``, every planned row must be stored (the shipped set); else a subset may be.
    Then the first batch of every seed-0 row and of the first seed copy is re-run exactly as
    ``reproduce`` simulated it, and each episode's path compared step by step with the stored one
    (``portability.check_paths``):

    * on a machine with the results' fingerprint (the same torch kernels), every path repeats bit
      for bit, so every outcome, time and separation does;
    * on any other, every episode repeats its stored path and row, or leaves the path at a decision
      that was a near-tie there (margin < ``NEAR_TIE``): the one way torch's last bits can change
      a run. Never a parting at a clear decision.
    """
    import json

    from mibe_lab.results.portability import check_paths, same_bits, stored_fingerprint
    from mibe_lab.results.reproduce import same_as
    from mibe_lab.results.stored import checkpoint_sha

    stored = {
        label: [(e["seed"], e["outcome"], f"{e['time']:.2f}") for e in rows]
        for label, rows in read_episodes(scene, folder).items()
    }
    metrics = json.loads((folder / f"metrics_{scene}.json").read_text())
    jobs = {j.label: j for j in plan_jobs(scene, shield=any(label.endswith("(shield)") for label in stored))}
    if complete:
        assert set(jobs) == set(stored), "shipped checkpoints and shipped results differ"
    assert set(stored) <= set(jobs), f"rows without a shipped checkpoint: {set(stored) - set(jobs)}"
    for label, job in jobs.items():
        if label not in stored:
            continue
        if job.checkpoint is not None:
            assert metrics[label]["checkpoint_sha"] == checkpoint_sha(job.checkpoint), (
                f"{scene} {label}: the stored results are of other weights than the shipped "
                "checkpoint; regenerate them (mibe-lab reproduce)"
            )
        twin = same_as(job)
        if twin is not None and twin.label in stored:
            assert stored[label] == stored[twin.label], label
    compared, partings = check_paths(scene, folder)
    assert compared > 0
    if same_bits(stored_fingerprint(folder)):
        assert partings == [], f"{scene}: paths left the stored ones on the machine that stored them"
    else:
        unexplained = [p for p in partings if not p.near_tie]
        assert unexplained == [], f"{scene}: paths left at clear decisions: {unexplained}"
    return sorted({j.label for j in first_batch_jobs(scene)})


@pytest.mark.parametrize("scene", SCENES)
def test_shipped_results_come_from_shipped_checkpoints(scene):
    """The shipped results are of the shipped checkpoints, and their first batches re-run along the
    stored paths: exactly on the machine that stored them, elsewhere apart from near-ties."""
    if not (DATA_DIR / "results" / f"episodes_{scene}.csv").exists():
        pytest.skip("no shipped results")
    rerun = check_first_batches(scene, DATA_DIR / "results", complete=True)
    assert "orca" in rerun


def test_shipped_tables_agree_with_shipped_episodes():
    path = DATA_DIR / "results" / "episodes_general_dense.csv"
    if not path.exists():
        pytest.skip("no shipped results")
    table = read_table("table1_general_dense")
    outcomes: dict[str, list[str]] = {}
    for r in csv.DictReader(path.open()):
        outcomes.setdefault(r["method"], []).append(r["outcome"])
    for method, row in table.items():
        assert row["success_rate"] == pytest.approx(outcomes[method].count("success") / len(outcomes[method]))


def test_shielded_rows_are_opt_in_and_report_the_shield(tmp_path):
    plain = plan_jobs("general_dense")
    both = plan_jobs("general_dense", shield=True)
    assert not any(j.shield for j in plain)
    assert {j.label for j in both} - {j.label for j in plain} == {
        f"{n} (shield)" for n in available_methods("general_dense")
    }
    job, records, metrics = evaluate_job(Job("general_dense", "orca", shield=True), 3)
    assert job.label == "orca (shield)" and len(records.outcome) == 3
    assert 0.0 <= float(metrics["override_fraction"]) <= 1.0 and float(metrics["shield_ms_per_call"]) > 0


def test_first_batch_check_refuses_other_weights_and_other_outcomes(tmp_path):
    """The check is not vacuous: a row of other weights, or a changed outcome, fails it."""
    import json
    import shutil

    folder = tmp_path / "results"
    folder.mkdir()
    src = DATA_DIR / "results"
    if not (src / "episodes_crowdnav_classic.csv").exists():
        pytest.skip("no shipped results")
    for name in (
        "episodes_crowdnav_classic.csv",
        "metrics_crowdnav_classic.json",
        "paths_crowdnav_classic.npz",
    ):
        shutil.copy(src / name, folder / name)
    metrics_path = folder / "metrics_crowdnav_classic.json"
    metrics = json.loads(metrics_path.read_text())
    label = next(k for k, v in metrics.items() if "checkpoint_sha" in v)
    metrics[label]["checkpoint_sha"] = "0" * 16
    metrics_path.write_text(json.dumps(metrics))
    with pytest.raises(AssertionError, match="other weights"):
        check_first_batches("crowdnav_classic", folder, complete=True)
    shutil.copy(src / "metrics_crowdnav_classic.json", metrics_path)
    rows = (folder / "episodes_crowdnav_classic.csv").read_text().splitlines()
    i = next(i for i, r in enumerate(rows) if r.startswith("orca,"))
    method, seed, outcome, *rest = rows[i].split(",")
    rows[i] = ",".join([method, seed, "timeout" if outcome != "timeout" else "success", *rest])
    (folder / "episodes_crowdnav_classic.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(AssertionError, match="orca"):
        check_first_batches("crowdnav_classic", folder, complete=True)
    # a stored path that an ORCA episode (no discrete choice, no near-tie) leaves: refused
    shutil.copy(src / "episodes_crowdnav_classic.csv", folder / "episodes_crowdnav_classic.csv")
    import numpy as np

    paths = dict(np.load(src / "paths_crowdnav_classic.npz"))
    key = next(k for k in paths if k.startswith("orca|"))
    paths[key] = paths[key].copy()
    paths[key][5] ^= 1
    np.savez(folder / "paths_crowdnav_classic.npz", **paths)
    with pytest.raises(AssertionError, match="clear decisions.*'orca'"):
        check_first_batches("crowdnav_classic", folder, complete=True)


def test_on_avx2_kernels_every_path_repeats_or_parts_at_a_near_tie():
    """This CPU running torch's AVX2 kernels (and MKL's) against the shipped AVX-512 paths.

    On an AVX2 CPU these are the kernels torch picks itself, and there the test above takes the
    near-tie branch; here it is forced, so that every machine checks what an AVX2 user gets."""
    import json
    import os
    import subprocess
    import sys

    if not (DATA_DIR / "results" / "paths_general_dense.npz").exists():
        pytest.skip("no shipped paths")
    env = {**os.environ, "ATEN_CPU_CAPABILITY": "avx2", "MKL_ENABLE_INSTRUCTIONS": "AVX2"}
    code = (
        "import json, torch; from mibe_lab.results.portability import check_paths; "
        "n, parts = check_paths('general_dense'); "
        "print(json.dumps([torch.backends.cpu.get_cpu_capability(), n, [[p.label, p.seed, p.step, p.margin] "
        "for p in parts]]))"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    capability, compared, parts = json.loads(out.stdout.splitlines()[-1])
    assert capability in ("AVX2", "DEFAULT") and compared > 500
    assert all(margin < NEAR_TIE for *_, margin in parts), parts


def test_cli_reproduce_scenes(monkeypatch, tmp_path, capsys):
    """``--scenes`` picks what is evaluated; with ``--tables-only`` what is rebuilt; others are refused.

    ``--only-new`` reuses the rows of the folder it writes."""
    from mibe_lab.cli import commands, main

    seen, paths = {}, []
    monkeypatch.setattr(commands, "reproduce", lambda out, **kw: seen.update(kw, out=out))
    monkeypatch.setattr(commands, "write_paths", lambda scene, out: paths.append((scene, out)))
    monkeypatch.setattr(commands, "results_dir", lambda: tmp_path / "shipped")
    assert main(["reproduce", "--out", str(tmp_path / "shipped"), "--scenes", "dense"]) == 0
    assert paths == [("dense", tmp_path / "shipped")]  # the shipped results: their paths with them
    assert main(["reproduce", "--out", str(tmp_path), "--scenes", "general_dense", "crowdnav_classic"]) == 0
    assert seen["scenes"] == ("general_dense", "crowdnav_classic") and seen["out"] == tmp_path
    assert seen["only_new"] is False and seen["stored"] is None  # the main job: seed-0 rows live
    assert main(["reproduce", "--out", str(tmp_path), "--only-new"]) == 0
    assert seen["only_new"] is True and seen["stored"] == tmp_path  # reused from the folder it rewrites
    assert len(paths) == 1  # another folder than the shipped results: no paths written
    rebuilt = []
    monkeypatch.setattr(commands, "rewrite_tables", lambda folder, scenes=None: rebuilt.append(scenes))
    main(["reproduce", "--tables-only", "--out", str(tmp_path)])
    main(["reproduce", "--tables-only", "--out", str(tmp_path), "--scenes", "dense"])
    assert rebuilt == [None, ("dense",)]  # default: every scene the folder holds
    with pytest.raises(SystemExit):
        main(["reproduce", "--scenes", "street"])
    assert "invalid choice: 'street'" in capsys.readouterr().err
