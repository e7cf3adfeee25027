"""The main job: evaluate every shipped checkpoint on the paper's scenes; write tables and figures.

Every row meets the same fixed test episodes (``mibe_lab.evaluate.PHASE_SEEDS``) of its scene:

* ``table1_general_dense`` / ``table2_dense``: ORCA and each learned method with a shipped
  checkpoint ``data/checkpoints/<scene>/<method>.pt`` (Tables 1-2);
* ``table1_seeds_general_dense``: the extra training seeds ``<method>_seed<k>.pt`` beside seed 0,
  with mean and spread across seeds;
* ``table3_ablation_general_dense`` / ``table4_ablation_dense``: the ablation networks
  (``train.methods.ABLATIONS``), each with tree search off and on: the 8 Network / Reward / Action
  combinations (Tables 3-4);
* ``table_crowdnav_classic``: ORCA and the ``general_dense`` checkpoints acting where humans stop at
  their goals (the SARL paper's invisible-robot setting; the models are not retrained there).

Also per-episode outcomes ``episodes_<scene>.csv`` (every row), ``metrics_<scene>.json`` and the
figures ``fig7_general_dense.png``, ``fig8_dense.png`` (one test case, every method),
``fig9_ablation.png`` (the same case without / with every inductive bias, both scenes) and
``fig_crowdnav_classic.png``, and ``claims.md`` (``mibe_lab.comparison``). Evaluations run
``jobs`` processes side by side; each is deterministic, so the tables do not depend on ``jobs``.
"""

from __future__ import annotations

import csv
import statistics
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from mibe_lab import settings
from mibe_lab.config import scenario_config
from mibe_lab.evaluate import EpisodeRecords, compute_metrics, format_table, run_episodes, save_metrics
from mibe_lab.policies import METHODS, make_policy
from mibe_lab.results import (
    ABLATION_FIELDS,
    ABLATION_TABLES,
    BUDGET_FIELDS,
    CSV_FIELDS,
    CUMULATIVE,
    FIGURE_CASE,
    FIGURE_NAMES,
    SCENES,
    SEED_TABLES,
    SEEDS,
    SHIELD_FIELDS,
    SHIELD_TABLES,
    TABLE_NAMES,
    TRANSFER_FROM,
    Job,
    checkpoint_path,
    training_summary,
)
from mibe_lab.train.methods import ABLATIONS

BATCH = 25
"""Episodes simulated together. Fixed, so that re-evaluating the first batch reproduces the stored
per-episode outcomes exactly (batched matrix products may round differently at other sizes)."""

def available_methods(scene: str) -> list[str]:
    """ORCA plus every learned method with a shipped checkpoint for ``scene``, in table order."""
    source = TRANSFER_FROM.get(scene, scene)
    return ["orca"] + [m for m in METHODS if m != "orca" and checkpoint_path(source, m).exists()]


def seed_names(scene: str) -> dict[str, list[str]]:
    """Method -> its shipped seed checkpoints (seed 0 first), for methods with extra seeds."""
    if scene not in SEED_TABLES:
        return {}
    found = {}
    for method in METHODS:
        extra = [f"{method}_seed{k}" for k in SEEDS
                 if checkpoint_path(scene, f"{method}_seed{k}").exists()]
        if extra and checkpoint_path(scene, method).exists():
            found[method] = [method, *extra]
    return found


def ablation_names(scene: str) -> list[str]:
    """The shipped ablation networks of ``scene``, in ``ABLATIONS`` order."""
    if scene not in ABLATION_TABLES:
        return []
    return [n for n in ABLATIONS if checkpoint_path(scene, n).exists()]


def plan_jobs(scene: str, shield: bool = False) -> list[Job]:
    """Every evaluation ``scene`` needs, without repeats (and each main row shielded if asked)."""
    jobs = [Job(scene, name) for name in available_methods(scene)]
    if shield and scene in SHIELD_TABLES:
        jobs += [Job(scene, name, shield=True) for name in available_methods(scene)]
    jobs += [Job(scene, n) for names in seed_names(scene).values() for n in names[1:]]
    for name in ablation_names(scene):
        jobs += [Job(scene, name, planning=False), Job(scene, name, planning=True)]
    return list(dict.fromkeys(jobs))


def run_budget(scene: str, label: str) -> dict[str, Any]:
    """``BUDGET_FIELDS`` of a table row (``-`` for ORCA or a checkpoint without shipped logs)."""
    name = label.split(" (")[0]
    try:
        summary = training_summary(TRANSFER_FROM.get(scene, scene), name)
    except FileNotFoundError:
        return dict.fromkeys(BUDGET_FIELDS, "-")
    return {"train_episodes": summary["episodes"], "env_steps": summary["env_steps"],
            "updates": summary["updates"], "wall_min": f"{summary['wall_min']:.1f}"}


def evaluate_job(job: Job, episodes: int) -> tuple[Job, EpisodeRecords, dict[str, Any]]:
    """Run ``job``'s test episodes; records keep the trajectory of ``FIGURE_CASE`` only."""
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
        from mibe_lab.policies.shield import Shielded

        policy = Shielded(policy, config)
    records = run_episodes(policy, config, episodes, record=True, batch_size=BATCH)
    metrics = compute_metrics(records)
    metrics["wall_s"] = time.perf_counter() - start
    if job.shield:
        stats = policy.stats()
        metrics.update(override_fraction=f"{stats['override_fraction']:.3f}",
                       shield_ms_per_call=f"{stats['ms_per_call']:.2f}")
    keep = slice(FIGURE_CASE, FIGURE_CASE + 1)
    records = replace(records, robot_path=records.robot_path[keep],
                      human_path=records.human_path[keep], turning_points=records.turning_points[keep])
    return job, records, metrics


def _same_as(job: Job) -> Job | None:
    """An equivalent evaluation: planning forced to what the checkpoint does anyway."""
    if job.planning is True and job.name == "mibe":
        return Job(job.scene, "mibe")
    return None


def run_jobs(jobs: list[Job], episodes: int, n_procs: int, progress: bool = True,
             backend: str = "local",
             address: str | None = None) -> dict[Job, tuple[EpisodeRecords, dict]]:
    """Evaluate ``jobs`` (``n_procs`` processes; 1 runs here), reusing equivalent evaluations.

    A progress bar counts the evaluations (with its ETA) and prints one line per finished one.
    ``backend="ray"`` makes each evaluation a Ray task (``mibe_lab.cluster``) on the cluster at
    ``address``, or on a local Ray with ``n_procs`` CPUs when ``address`` is None.
    """
    from tqdm.auto import tqdm

    if backend not in ("local", "ray"):
        raise ValueError(f"backend={backend!r}; allowed: ('local', 'ray')")
    if address is not None and backend != "ray":
        raise ValueError(f"address={address!r} needs backend='ray' (got {backend!r})")
    unique = [j for j in jobs if _same_as(j) not in jobs]
    bar = tqdm(total=len(unique), desc="evaluations", unit="eval", disable=not progress,
               dynamic_ncols=True)

    def report(job: Job, metrics: dict[str, Any]) -> None:
        nan = float("nan")
        bar.write(f"{job.scene:15} {job.label:32} success {metrics.get('success_rate', nan):.3f}  "
                  f"time {metrics.get('nav_time', nan):.2f} s  ({metrics.get('wall_s', nan):.0f} s)")
        bar.update(1)

    done = []
    # slowest first (tree search, then many humans) so the processes finish together
    order = sorted(unique, key=lambda j: (j.planning is False, j.method not in ("mibe", "sg_dqn",
                                          "rgl"), j.scene != "dense"))
    if backend == "ray":
        from mibe_lab.cluster import map_unordered

        for result in map_unordered(evaluate_job, [(j, episodes) for j in order], address=address,
                                    num_cpus=n_procs):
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
        twin = _same_as(job)
        if job not in results and twin is not None:
            results[job] = results[twin]
    return results


def write_table(rows: dict[str, dict[str, Any]], stem: Path, extra: tuple[str, ...] = (),
                note: str = "") -> None:
    """Write ``stem.csv`` and ``stem.md`` (atomically) for metrics rows keyed by row name."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    tmp = stem.with_suffix(".csv.tmp")
    fields = ("method", *extra, *CSV_FIELDS[1:], *BUDGET_FIELDS)
    with tmp.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        for method, m in rows.items():
            row = {k: m.get(k, "-") if k in BUDGET_FIELDS else m.get(k) for k in fields}
            row["method"] = method
            for k in fields:
                if isinstance(row[k], tuple):
                    row[k] = f"{row[k][0]:.4f}-{row[k][1]:.4f}"
                elif isinstance(row[k], float):
                    row[k] = f"{row[k]:.4f}"
            writer.writerow(row)
    tmp.replace(stem.with_suffix(".csv"))
    md = stem.with_suffix(".md.tmp")
    md.write_text(format_table(rows, extra=extra, trailing=BUDGET_FIELDS)
                  + ("\n\n" + note if note else "") + "\n")
    md.replace(stem.with_suffix(".md"))


def write_episodes(per_episode: dict[str, EpisodeRecords], path: Path) -> None:
    """Per-episode outcomes (method, seed, outcome, time, min separation) as CSV, atomically."""
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["method", "seed", "outcome", "time", "min_separation"])
        for method, rec in per_episode.items():
            for seed, outcome, t, sep in zip(rec.seeds, rec.outcome, rec.time, rec.min_separation,
                                             strict=True):
                writer.writerow([method, int(seed), outcome, f"{t:.2f}", f"{sep:.6f}"])
    tmp.replace(path)


def seed_summary(rows: dict[str, dict[str, Any]], names: list[str]) -> dict[str, float]:
    """Mean and sample standard deviation across seeds of the headline metrics."""
    out: dict[str, float] = {"seeds": len(names)}
    for key in ("success_rate", "collision_rate", "timeout_rate", "nav_time", "safe_rate",
                "nav_time_std"):
        values = [rows[n][key] for n in names]
        out[f"{key}_mean"] = statistics.fmean(values)
        out[f"{key}_sd"] = statistics.stdev(values) if len(values) > 1 else float("nan")
    return out


def _seed_markdown(summaries: dict[str, dict[str, float]]) -> str:
    lines = ["| method | seeds | success | collision | nav. time (s) | safety rate | time std |",
             "|---|---|---|---|---|---|---|"]
    for method, s in summaries.items():
        def cell(key: str, digits: int = 3, s: dict = s) -> str:
            return f"{s[key + '_mean']:.{digits}f} ± {s[key + '_sd']:.{digits}f}"
        lines.append(f"| {method} | {int(s['seeds'])} | {cell('success_rate')} | "
                     f"{cell('collision_rate')} | {cell('nav_time', 2)} | {cell('safe_rate')} | "
                     f"{cell('nav_time_std')} |")
    return "\n".join(lines) + "\n\nmean ± sample standard deviation across training seeds"


def _ablation_rows(results: dict[str, dict[str, Any]], scene: str) -> dict[str, dict[str, Any]]:
    rows = {}
    for name in ablation_names(scene):
        multi_interaction, kind = ABLATIONS[name]
        for planning in (False, True):
            metrics = dict(results[Job(scene, name, planning).label])
            metrics.update(network="yes" if multi_interaction else "-",
                           reward="yes" if kind == "mibe" else "-", action="yes" if planning else "-")
            label = Job(scene, name, planning).label
            if (name, planning) in CUMULATIVE:
                label += f" = {CUMULATIVE[(name, planning)]}"
            rows[label] = metrics
    return rows


def _save_figure(fig: Any, path: Path) -> None:
    import matplotlib.pyplot as plt

    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


def write_scene_tables(out: Path, scene: str, metrics: dict[str, dict[str, Any]],
                       episodes: int) -> dict[str, dict[str, dict[str, Any]]]:
    """Write (and print) ``scene``'s main, seed and ablation tables from metrics keyed by row label.

    Returns ``{scene: rows}`` plus ``{"<scene>/ablation": rows}`` when the scene has an ablation.
    """
    out.mkdir(parents=True, exist_ok=True)
    rows = {n: metrics[Job(scene, n).label] for n in available_methods(scene)}
    note = ("" if scene not in TRANSFER_FROM else
            f"learned methods: checkpoints trained on {TRANSFER_FROM[scene]}, not retrained here")
    write_table(rows, out / TABLE_NAMES[scene], note=note)
    print(f"\n{scene}: {episodes} test episodes ({note or 'Tables 1-2'})")
    print(format_table(rows))
    tables = {scene: rows}
    seeds = seed_names(scene)
    if seeds:
        seed_rows = {n: metrics[Job(scene, n).label] for names in seeds.values() for n in names}
        summaries = {m: seed_summary(seed_rows, names) for m, names in seeds.items()}
        write_table(seed_rows, out / SEED_TABLES[scene], note=_seed_markdown(summaries))
        save_metrics(summaries, out / f"seeds_{scene}.json")
        print(f"\n{scene}: training seeds\n{_seed_markdown(summaries)}")
    shielded = {n: metrics[Job(scene, n, shield=True).label] for n in available_methods(scene)
                if Job(scene, n, shield=True).label in metrics}
    if shielded:
        write_table(shielded, out / SHIELD_TABLES[scene], extra=SHIELD_FIELDS,
                    note="every method wrapped in the safety shield (mibe_lab.policies.shield, default "
                         "ShieldConfig); compare with the table without it")
        print(f"\n{scene}: with the safety shield")
        print(format_table(shielded, extra=SHIELD_FIELDS))
        tables[f"{scene}/shield"] = shielded
    ablation = _ablation_rows(metrics, scene)
    if ablation:
        write_table(ablation, out / ABLATION_TABLES[scene], extra=ABLATION_FIELDS)
        print(f"\n{scene}: ablation (Network / Reward / Action)")
        print(format_table(ablation, extra=ABLATION_FIELDS))
        tables[f"{scene}/ablation"] = ablation
    return tables


def rewrite_tables(folder: Path, scenes: tuple[str, ...] = SCENES) -> None:
    """Rebuild every table and ``claims.md`` in ``folder`` from its ``metrics_<scene>.json``.

    No evaluation runs: the stored metrics (full precision) get the current table layout and the
    training budgets of the shipped logs (``BUDGET_FIELDS``).
    """
    import json

    for scene in scenes:
        path = folder / f"metrics_{scene}.json"
        if not path.exists():
            raise FileNotFoundError(f"no {path}; `mibe-lab reproduce --out {folder}` writes it")
        metrics = json.loads(path.read_text())
        for label, m in metrics.items():
            for key in [k for k, v in m.items() if k.endswith("_ci")]:
                m[key] = tuple(m[key])
            m.update(run_budget(scene, label))
        write_scene_tables(folder, scene, metrics, int(next(iter(metrics.values()))["episodes"]))
        save_metrics(metrics, path)
    if "general_dense" in scenes:
        from mibe_lab.comparison import claims_markdown

        (folder / "claims.md").write_text(claims_markdown(folder) + "\n")


def reproduce(out: Path, episodes: int = 500, scenes: tuple[str, ...] = SCENES,
              jobs: int = 1, backend: str = "local", address: str | None = None,
              shield: bool = False) -> dict:
    """Evaluate every shipped checkpoint on ``scenes``; print and write the tables and figures.

    Returns ``{scene: {row: metrics}}`` for the main tables and ``{"<scene>/ablation": ...}``
    for the ablation tables.
    """
    import matplotlib

    matplotlib.use("Agg")

    from mibe_lab.viz.trajectories import episode_case, plot_comparison

    unknown = [s for s in scenes if s not in SCENES]
    if unknown:
        raise ValueError(f"unknown scenes {unknown}; allowed: {SCENES}")
    out.mkdir(parents=True, exist_ok=True)
    all_jobs = [job for scene in scenes for job in plan_jobs(scene, shield)]
    start = time.perf_counter()
    results = run_jobs(all_jobs, episodes, jobs, backend=backend, address=address)
    for job, (_, metrics) in results.items():
        metrics.update(run_budget(job.scene, job.label))
    tables: dict[str, dict[str, dict[str, Any]]] = {}
    fig9: dict[str, tuple] = {}
    for scene in scenes:
        dt = scenario_config(scene).time_step
        main = {n: results[Job(scene, n)] for n in available_methods(scene)}
        scene_tables = write_scene_tables(out, scene, {j.label: results[j][1] for j in all_jobs
                                                       if j.scene == scene}, episodes)
        tables.update(scene_tables)
        fig = plot_comparison({f"{n} ({r.outcome[FIGURE_CASE]})": episode_case(r, 0)
                               for n, (r, _) in main.items()},
                              ncols=min(4, len(main)), dt=dt)
        fig.suptitle(f"{scene}: test case {FIGURE_CASE}, every method")
        _save_figure(fig, out / f"{FIGURE_NAMES[scene]}.png")
        if f"{scene}/ablation" in scene_tables:
            base, full = Job(scene, "mibe_plain_position", False), Job(scene, "mibe", True)
            if base in results and full in results:
                for title, job in (("baseline", base), ("MIBE-DRL", full)):
                    rec = results[job][0]
                    fig9[f"{scene}, {title} ({rec.outcome[FIGURE_CASE]})"] = episode_case(rec, 0)
        scene_jobs = [j for j in all_jobs if j.scene == scene]
        write_episodes({j.label: results[j][0] for j in scene_jobs}, out / f"episodes_{scene}.csv")
        save_metrics({j.label: results[j][1] for j in scene_jobs}, out / f"metrics_{scene}.json")
    if fig9:
        fig = plot_comparison(fig9, ncols=2, dt=scenario_config(scenes[0]).time_step, panel_size=5.0)
        fig.suptitle(f"test case {FIGURE_CASE}: without (left) and with (right) the inductive biases")
        _save_figure(fig, out / "fig9_ablation.png")
    if "general_dense" in scenes:
        from mibe_lab.comparison import claims_markdown

        text = claims_markdown(out)
        (out / "claims.md").write_text(text + "\n")
        print(f"\nthe paper's claims against these tables (mibe_lab.comparison)\n{text}")
    print(f"\n{len(results)} evaluations in {(time.perf_counter() - start) / 60:.1f} min; "
          f"wrote tables and figures to {out}")
    return tables
