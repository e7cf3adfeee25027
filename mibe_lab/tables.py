"""Writing the result tables: CSV and Markdown per table, per-episode outcomes, seed summaries.

``write_scene_tables`` turns one scene's metrics (keyed by ``Job.label``) into its main, seed,
shield and ablation tables (names in ``mibe_lab.results``); ``rewrite_tables`` rebuilds every table
of a results folder from its stored ``metrics_<scene>.json`` without evaluating anything.
"""

from __future__ import annotations

import csv
import statistics
from pathlib import Path
from typing import Any

from mibe_lab.evaluate import EpisodeRecords, format_table, save_metrics
from mibe_lab.results import (
    ABLATION_FIELDS,
    ABLATION_TABLES,
    BUDGET_FIELDS,
    CSV_FIELDS,
    CUMULATIVE,
    SCENES,
    SEED_TABLES,
    SHIELD_FIELDS,
    SHIELD_TABLES,
    TABLE_NAMES,
    TRANSFER_FROM,
    Job,
    ablation_names,
    available_methods,
    run_budget,
    seed_names,
)
from mibe_lab.train.methods import ABLATIONS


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


def save_figure(fig: Any, path: Path) -> None:
    """Save a figure as a PNG atomically (temp file + rename) and close it."""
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
