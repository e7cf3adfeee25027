"""The main job: evaluate every shipped checkpoint on the paper's scenes; write tables and figures.

Every row meets the same fixed test episodes (``mibe_lab.evaluate.PHASE_SEEDS``) of its scene:

* ``table1_general_dense`` / ``table2_dense``: ORCA and each learned method with a shipped
  checkpoint ``data/checkpoints/<scene>/<method>.pt`` (Tables 1-2);
* ``table3_ablation_general_dense`` / ``table4_ablation_dense``: the ablation networks
  (``naming.ABLATIONS``), each with tree search off and on: the 8 Network / Reward / Action
  combinations (Tables 3-4);
* ``table1_seeds_general_dense``, ``table2_seeds_dense``, ``table3_seeds_ablation_general_dense``,
  ``table4_seeds_ablation_dense``: the rows of Tables 1-4 over every shipped training seed
  (``<name>_seed<k>.pt`` beside seed 0): mean ± sd per metric, pooled rates with Wilson intervals,
  each run's budget (``mibe_lab.results.tables.seed_summary``); Tables 1-2's also hold the
  extensions beyond the paper (``files.extension_seed_names``, marked ``naming.EXTENSION_MARK``);
* ``table_crowdnav_classic``: ORCA and the ``general_dense`` checkpoints acting where humans stop at
  their goals (the SARL paper's invisible-robot setting; the models are not retrained there).

Also per-episode outcomes ``episodes_<scene>.csv`` (every row), ``metrics_<scene>.json`` and the
figures ``fig7_general_dense.png``, ``fig8_dense.png`` (one test case, every method),
``fig9_ablation.png`` (the same case without / with every inductive bias, both scenes) and
``fig_crowdnav_classic.png``, and ``claims.md`` (``mibe_lab.results.claims``). Evaluations run
``jobs`` processes side by side; each is deterministic, so the tables do not depend on ``jobs``.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import matplotlib
from tqdm.auto import tqdm

from mibe_lab import settings
from mibe_lab.config import HUMAN_MODES, scenario_config, shield_config
from mibe_lab.evaluate import EpisodeRecords, compute_metrics, run_episodes, save_metrics
from mibe_lab.naming import is_campaign_name, is_seed_copy, shipped_base
from mibe_lab.policies import make_policy
from mibe_lab.policies.shield import Shielded
from mibe_lab.results.behaviour import write_behaviour_tables
from mibe_lab.results.claims import claims_markdown
from mibe_lab.results.files import (
    FIGURE_CASE,
    FIGURE_NAMES,
    SCENES,
    SHIELD_TABLES,
    Job,
    ablation_seed_names,
    available_methods,
    extension_seed_names,
    results_dir,
    run_budget,
    seed_names,
)
from mibe_lab.results.real_claims import reproduce_real
from mibe_lab.results.stored import checkpoint_sha, journal, stored_evaluations, with_drawn_paths
from mibe_lab.results.tables import (
    BEHAVIOUR_SCENES,
    rewrite_tables,
    save_figure,
    write_episodes,
    write_scene_tables,
)
from mibe_lab.viz.trajectories import episode_case, plot_comparison

__all__ = ["BATCH", "Job", "evaluate_job", "plan_jobs", "reproduce", "rewrite_tables", "run_jobs"]

Mapper = Callable[[Callable[..., Any], Sequence[tuple]], Iterator[Any]]
"""``mapper(fn, calls)``: ``fn(*args)`` for every ``args`` of ``calls``, yielded as they finish."""
JOURNAL = "unfinished"
"""Sub-folder of a results folder that keeps each finished evaluation of a run in progress (in the
results' own layout), so that an interrupted ``reproduce`` resumes instead of starting over; removed
once the run has written its tables."""
BATCH = 25
"""Episodes simulated together. Fixed, so that re-evaluating the first batch reproduces the stored
per-episode outcomes exactly (batched matrix products may round differently at other sizes)."""


def plan_jobs(scene: str, shield: bool = False) -> list[Job]:
    """Every evaluation ``scene`` needs, without repeats (and each main row shielded if asked)."""
    jobs = [Job(scene, name) for name in available_methods(scene)]
    if shield and scene in SHIELD_TABLES:
        jobs += [Job(scene, name, shield=True) for name in available_methods(scene)]
    jobs += [Job(scene, n) for names in seed_names(scene).values() for n in names[1:]]
    jobs += [Job(scene, n) for names in extension_seed_names(scene).values() for n in names]
    for runs in ablation_seed_names(scene).values():
        jobs += [Job(scene, run, planning) for run in runs for planning in (False, True)]
    return list(dict.fromkeys(jobs))


def evaluate_job(
    job: Job, episodes: int, keep_paths: bool = False
) -> tuple[Job, EpisodeRecords, dict[str, Any]]:
    """Run ``job``'s test episodes.

    The records keep the trajectory of ``FIGURE_CASE`` only (every trajectory and per-step margin
    with ``keep_paths``: ``mibe_lab.results.portability``).
    """
    import torch

    torch.set_num_threads(settings.TORCH_THREADS)
    config = scenario_config(job.scene)
    start = time.perf_counter()
    kwargs: dict[str, Any] = {}
    if job.checkpoint is not None:
        kwargs["checkpoint"] = job.checkpoint
        if job.planning is not None:
            kwargs["planning"] = job.planning
    policy = make_policy(job.method, config, **kwargs)
    if job.shield:
        policy = Shielded(policy, config, shield_config(job.scene))
    records = run_episodes(policy, config, episodes, record=True, batch_size=BATCH)
    metrics = compute_metrics(records)
    metrics["wall_s"] = time.perf_counter() - start
    if job.checkpoint is not None:
        metrics["checkpoint_sha"] = checkpoint_sha(job.checkpoint)
    if job.shield:
        stats = policy.stats()
        metrics.update(
            override_fraction=f"{stats['override_fraction']:.3f}",
            shield_ms_per_call=f"{stats['ms_per_call']:.2f}",
            shield_setting=policy.config.label,
        )
    if keep_paths:
        return job, records, metrics
    keep = slice(FIGURE_CASE, FIGURE_CASE + 1)
    records = replace(
        records,
        robot_path=records.robot_path[keep],
        human_path=records.human_path[keep],
        turning_points=records.turning_points[keep],
        margins=records.margins[keep],
    )
    return job, records, metrics


def same_as(job: Job) -> Job | None:
    """An equivalent evaluation: planning forced to what the checkpoint does anyway.

    MIBE-DRL's runs (every seed) plan by themselves; the other ablation networks act as told.
    """
    if job.planning is True and shipped_base(job.name) == "mibe":
        return Job(job.scene, job.name)
    return None


def run_jobs(
    jobs: list[Job],
    episodes: int,
    n_procs: int,
    progress: bool = True,
    mapper: Mapper | None = None,
    on_done: Callable[[Job, EpisodeRecords, dict[str, Any]], None] | None = None,
) -> dict[Job, tuple[EpisodeRecords, dict]]:
    """Evaluate ``jobs`` (``n_procs`` processes; 1 runs here), reusing equivalent evaluations.

    A progress bar counts the evaluations (with its ETA) and prints one line per finished one;
    ``on_done(job, records, metrics)`` is called as each one finishes (``reproduce`` journals it).
    ``mapper(evaluate_job, [(job, episodes), ...])`` runs the evaluations elsewhere and yields
    their results as they finish (``mibe_lab.train.cluster.ray_mapper``: one Ray task each); by
    default they run in ``n_procs`` local processes.
    """
    unique = [j for j in jobs if same_as(j) not in jobs]
    bar = tqdm(total=len(unique), desc="evaluations", unit="eval", disable=not progress, dynamic_ncols=True)

    def report(job: Job, metrics: dict[str, Any]) -> None:
        if on_done is not None:
            on_done(*done[-1])
        nan = float("nan")
        bar.write(
            f"{job.scene:15} {job.label:32} success {metrics.get('success_rate', nan):.3f}  "
            f"time {metrics.get('nav_time', nan):.2f} s  ({metrics.get('wall_s', nan):.0f} s)"
        )
        bar.update(1)

    done = []
    # slowest first (tree search, then many humans) so the processes finish together
    order = sorted(
        unique,
        key=lambda j: (j.planning is False, j.method not in ("mibe", "sg_dqn", "rgl"), j.scene != "dense"),
    )
    if mapper is not None:
        for result in mapper(evaluate_job, [(j, episodes) for j in order]):
            done.append(result)
            report(result[0], result[2])
    elif n_procs <= 1:
        for j in unique:
            done.append(evaluate_job(j, episodes))
            report(j, done[-1][2])
    else:
        # spawn: forking a process that already runs torch threads can deadlock
        with ProcessPoolExecutor(max_workers=n_procs, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(evaluate_job, j, episodes) for j in order]
            for future in as_completed(futures):
                done.append(future.result())
                report(done[-1][0], done[-1][2])
    bar.close()
    results = {job: (records, metrics) for job, records, metrics in done}
    for job in jobs:
        twin = same_as(job)
        if job not in results and twin is not None:
            results[job] = results[twin]
    return results


def _figure_jobs(scenes: tuple[str, ...]) -> list[Job]:
    """The rows whose ``FIGURE_CASE`` episode the figures draw (Figs. 7-9)."""
    jobs = [Job(scene, n) for scene in scenes for n in available_methods(scene)]
    jobs += [
        Job(s, n, planning)
        for s in scenes
        for n, planning in (("mibe_plain_position", False), ("mibe", True))
    ]
    return list(dict.fromkeys(jobs))


def reproduce(
    out: Path,
    episodes: int = 500,
    scenes: tuple[str, ...] = SCENES,
    jobs: int = 1,
    mapper: Mapper | None = None,
    shield: bool = False,
    all_seeds: bool = False,
    stored: Path | None = None,
    only_new: bool = False,
) -> dict:
    """Evaluate every shipped checkpoint on ``scenes``; print and write the tables and figures.

    The extra training seeds' rows (``naming.is_seed_copy``) and the extensions'
    (``files.extension_seed_names``) are taken from ``stored`` (default ``data/results``) where it
    holds them for the same weights and episodes (``stored_evaluations``), so that the main job stays
    quick as seeds accumulate; ``all_seeds=True`` evaluates every one. Every seed-0 row of the
    paper's methods is evaluated (``tests/test_reproduce.py`` checks them against the shipped
    outcomes), unless ``only_new=True``: then every checkpoint row ``stored`` holds for the same
    weights is taken from it, and only new or changed checkpoints (and ORCA) run in full. A
    campaign's results folder grows this way as its runs ship. The figures still need the drawn
    episode's path, so each reused row they show re-runs its first batch (``BATCH`` episodes),
    which must repeat the stored outcomes. Each finished evaluation is kept in ``out/unfinished``
    (``JOURNAL``) until the tables are written, so a rerun after an interruption evaluates only
    what had not finished.

    Raises:
        ValueError: ``all_seeds`` and ``only_new`` together, or an unknown scene.
        RuntimeError: ``only_new`` and a reused row's first batch differs from its stored outcomes
            (the simulator or a policy changed since ``stored`` was written: evaluate everything).

    Returns ``{scene: {row: metrics}}`` for the main tables and ``{"<scene>/ablation": ...}``
    for the ablation tables.
    """
    matplotlib.use("Agg")
    unknown = [s for s in scenes if s not in SCENES]
    if unknown:
        raise ValueError(f"unknown scenes {unknown}; allowed: {SCENES}")
    if all_seeds and only_new:
        raise ValueError("all_seeds=True evaluates every row and only_new=True reuses them: pick one")
    out.mkdir(parents=True, exist_ok=True)
    all_jobs = [job for scene in scenes for job in plan_jobs(scene, shield)]
    start = time.perf_counter()
    extra = [
        j for j in all_jobs if is_seed_copy(j.name) or not (is_campaign_name(j.name) or j.name == "orca")
    ]
    candidates = all_jobs if only_new else extra
    reused = {} if all_seeds else stored_evaluations(candidates, episodes, Path(stored or results_dir()))
    if reused:
        kind = "checkpoint" if only_new else "extra-seed and extension"
        again = "without --only-new" if only_new else "--all-seeds"
        print(
            f"{len(reused)} {kind} rows taken from {stored or results_dir()} (same weights and "
            f"episodes; {again} evaluates them again)"
        )
    journal_dir = out / JOURNAL
    resumed = (
        stored_evaluations([j for j in all_jobs if j not in reused], episodes, journal_dir)
        if journal_dir.exists()
        else {}
    )
    if resumed:
        print(
            f"{len(resumed)} evaluations resumed from {journal_dir} "
            "(an interrupted run's, same weights and episodes)"
        )
    reused.update(resumed)
    print(f"finished evaluations are kept in {journal_dir} until the tables are written: rerun to resume")
    results = run_jobs(
        [j for j in all_jobs if j not in reused],
        episodes,
        jobs,
        mapper=mapper,
        on_done=journal(journal_dir, resumed),
    )
    drawn = [j for j in _figure_jobs(scenes) if j in reused]
    if drawn:
        print(f"the first batch of {len(drawn)} reused rows, for the figures:")
        first = run_jobs(drawn, min(BATCH, episodes), jobs, mapper=mapper)
        reused.update(with_drawn_paths(reused, first))
    results.update(reused)
    for job, (_, metrics) in results.items():
        metrics.update(run_budget(job.scene, job.label))
    tables: dict[str, dict[str, dict[str, Any]]] = {}
    fig9: dict[str, tuple] = {}
    for scene in scenes:
        dt = scenario_config(scene).time_step
        late = [j.label for j in plan_jobs(scene, shield) if j not in results]
        if late:
            print(f"{scene}: shipped while this ran, so not in these tables: {late} (--only-new adds them)")
        main = {n: results[Job(scene, n)] for n in available_methods(scene) if Job(scene, n) in results}
        scene_tables = write_scene_tables(
            out, scene, {j.label: results[j][1] for j in all_jobs if j.scene == scene}, episodes
        )
        tables.update(scene_tables)
        fig = plot_comparison(
            {f"{n} ({r.outcome[FIGURE_CASE]})": episode_case(r, 0) for n, (r, _) in main.items()},
            ncols=min(4, len(main)),
            dt=dt,
        )
        fig.suptitle(f"{scene}: test case {FIGURE_CASE}, every method")
        save_figure(fig, out / f"{FIGURE_NAMES[scene]}.png")
        if f"{scene}/ablation" in scene_tables:
            base, full = Job(scene, "mibe_plain_position", False), Job(scene, "mibe", True)
            if base in results and full in results:
                for title, job in (("baseline", base), ("MIBE-DRL", full)):
                    rec = results[job][0]
                    fig9[f"{scene}, {title} ({rec.outcome[FIGURE_CASE]})"] = episode_case(rec, 0)
        scene_jobs = [j for j in all_jobs if j.scene == scene]
        write_episodes({j.label: results[j][0] for j in scene_jobs}, out / f"episodes_{scene}.csv")
        save_metrics({j.label: results[j][1] for j in scene_jobs}, out / f"metrics_{scene}.json")
        if scene in BEHAVIOUR_SCENES:
            write_behaviour_tables(out, scene)
    if fig9:
        fig = plot_comparison(fig9, ncols=2, dt=scenario_config(scenes[0]).time_step, panel_size=5.0)
        fig.suptitle(f"test case {FIGURE_CASE}: without (left) and with (right) the inductive biases")
        save_figure(fig, out / "fig9_ablation.png")
    if "general_dense" in scenes:
        text = claims_markdown(out)
        (out / "claims.md").write_text(text + "\n")
        print(f"\nthe paper's claims against these tables (mibe_lab.results.claims)\n{text}")
    for mode in HUMAN_MODES if "general_dense" in scenes else ():
        missing, differ = reproduce_real(out, stored, mode)
        print(
            f"real crowds ({mode}): tables, claims and figure from the stored study, its first batch "
            f"re-run ({missing} evaluations not stored yet: python -m mibe_lab.results.real_crowds)"
        )
        if differ:
            print(f"real crowds ({mode}): the re-run first batch differs from the stored one for {differ}")
    shutil.rmtree(journal_dir, ignore_errors=True)
    print(
        f"\n{len(results) - len(reused)} evaluations in {(time.perf_counter() - start) / 60:.1f} min; "
        f"wrote tables and figures to {out}"
    )
    return tables
