"""Writing the result tables: CSV and Markdown per table, per-episode outcomes, seed summaries.

``write_scene_tables`` turns one scene's metrics (keyed by ``Job.label``) into its main, seed,
shield and ablation tables (names in ``mibe_lab.results.files``); ``rewrite_tables`` rebuilds every table
of a results folder from its stored ``metrics_<scene>.json`` without evaluating anything.

Tables 1-4 give one row per method or ablation row, from its seed-0 run; their seed tables
(``SEED_TABLES``, ``ABLATION_SEED_TABLES``) give the same rows over every shipped training seed
(``seed_summary``): mean ± sd per metric, the pooled rates with Wilson intervals, and each run's
training budget.
"""

from __future__ import annotations

import csv
import math
import statistics
from pathlib import Path
from typing import Any

from mibe_lab.behaviour import COLUMNS as BEHAVIOUR
from mibe_lab.config import TRANSFER_FROM, ShieldConfig
from mibe_lab.evaluate import EpisodeRecords, format_table, save_metrics
from mibe_lab.naming import ABLATIONS, EXTENSION_MARK
from mibe_lab.results.behaviour import write_behaviour_tables
from mibe_lab.results.claims import claims_markdown
from mibe_lab.results.files import (
    ABLATION_FIELDS,
    ABLATION_SEED_TABLES,
    ABLATION_TABLES,
    BUDGET_FIELDS,
    CSV_FIELDS,
    CUMULATIVE,
    EPISODE_COLUMNS,
    POOLED_RATES,
    SCENES,
    SEED_FIELDS,
    SEED_METRICS,
    SEED_TABLES,
    SHIELD_FIELDS,
    SHIELD_TABLES,
    TABLE_NAMES,
    Job,
    ablation_names,
    ablation_seed_names,
    available_methods,
    extension_seed_names,
    run_budget,
    seed_names,
)
from mibe_lab.stats import wilson_interval


def write_table(
    rows: dict[str, dict[str, Any]], stem: Path, extra: tuple[str, ...] = (), note: str = ""
) -> None:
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
    md.write_text(
        format_table(rows, extra=extra, trailing=BUDGET_FIELDS) + ("\n\n" + note if note else "") + "\n"
    )
    md.replace(stem.with_suffix(".md"))


def stored_outcomes(rec: EpisodeRecords) -> list[tuple[int, str, str]]:
    """Each episode's (seed, outcome, time) as ``write_episodes`` stores it (time to 0.01 s).

    What a re-evaluation of stored episodes must repeat.
    """
    return [(int(s), str(o), f"{t:.2f}") for s, o, t in zip(rec.seeds, rec.outcome, rec.time, strict=True)]


def write_episodes(per_episode: dict[str, EpisodeRecords], path: Path) -> None:
    """Per-episode outcomes and behaviour as CSV, atomically (``EPISODE_COLUMNS``).

    Each row: method, seed, outcome, time, minimum separation, the steps within ``d_safe``
    (``unsafe_steps``, what the safety rate's clustered interval needs) and the behaviour metrics
    (``mibe_lab.behaviour.COLUMNS``, 4 significant digits; blank for records without them). Where
    records carry ``min_margin`` (each episode's nearest tie, from a live evaluation, which
    ``mibe-lab reproduce --check`` reads), it is written as a last column.
    """
    margins = any(rec.min_margin is not None for rec in per_episode.values())
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(list(EPISODE_COLUMNS) + ["min_margin"] * margins)
        for method, rec in per_episode.items():
            for i, (key, sep) in enumerate(zip(stored_outcomes(rec), rec.min_separation, strict=True)):
                unsafe = int(rec.unsafe_steps[i])
                moved = [""] * len(BEHAVIOUR)
                if rec.behaviour is not None:
                    moved = [f"{rec.behaviour[k][i]:.4g}" for k in BEHAVIOUR]
                margin = "" if rec.min_margin is None else f"{rec.min_margin[i]:.3g}"
                writer.writerow(
                    [method, *key, f"{sep:.6f}", "" if unsafe < 0 else unsafe, *moved] + [margin] * margins
                )
    tmp.replace(path)


def seed_summary(rows: dict[str, dict[str, Any]], names: list[str]) -> dict[str, Any]:
    """One row over the training runs ``names`` (row labels of ``rows``, seed 0 first).

    ``SEED_FIELDS``: the mean and sample standard deviation over the runs of every ``SEED_METRICS``
    metric (the sd is nan for one run: no spread to show), the ``POOLED_RATES`` over all runs' test
    episodes together with their Wilson intervals (counting every episode as independent, so they
    leave the spread between seeds out), and each run's ``BUDGET_FIELDS`` joined by ``" / "``.

    Raises:
        ValueError: when ``names`` is empty or the runs were tested on different numbers of episodes.
    """
    if not names:
        raise ValueError("seed_summary needs at least one run")
    episodes = {int(rows[n]["episodes"]) for n in names}
    if len(episodes) != 1:
        raise ValueError(f"runs {names} have different numbers of test episodes {sorted(episodes)}")
    per_run = episodes.pop()
    out: dict[str, Any] = {"seeds": len(names), "runs": " / ".join(names), "episodes": per_run}
    for key in SEED_METRICS:
        values = [float(rows[n][key]) for n in names]
        out[f"{key}_mean"] = statistics.fmean(values)
        out[f"{key}_sd"] = statistics.stdev(values) if len(values) > 1 else float("nan")
    pooled = per_run * len(names)
    out["pooled_episodes"] = pooled
    for key in POOLED_RATES:
        count = sum(round(float(rows[n][key]) * per_run) for n in names)
        out[f"pooled_{key}"] = count / pooled
        out[f"pooled_{key}_ci"] = wilson_interval(count, pooled)
    for key in BUDGET_FIELDS:
        out[key] = " / ".join(str(rows[n].get(key, "-")) for n in names)
    return out


SEED_NOTE = (
    "mean ± sample standard deviation over the training seeds, one run per seed (seeds = 1: a single "
    "run, no spread shown); pooled: the rate over every seed's test episodes together (episodes x "
    "seeds) with its 95% Wilson interval, which counts every episode as independent and so leaves "
    "the spread between seeds out; budgets: one value per run, seed 0 / 1 / 2 (`runs` in the CSV); "
    "ORCA is not trained (one deterministic row)"
)
EXTENSION_NOTE = (
    "; a row marked (extension) goes beyond the paper (MIBE-DRL with the direction reward chosen on "
    "validation crowds, `direction_study.md`), trained and tested with the same protocol"
)


def _seed_cell(s: dict[str, Any], key: str, digits: int) -> str:
    mean, sd = s[f"{key}_mean"], s[f"{key}_sd"]
    return f"{mean:.{digits}f}" if math.isnan(sd) else f"{mean:.{digits}f} ± {sd:.{digits}f}"


def seed_markdown(summaries: dict[str, dict[str, Any]], extra: tuple[str, ...] = ()) -> str:
    """A seed table (``seed_summary`` rows keyed by row name) as Markdown, without its note."""
    names = "".join(f" {k} |" for k in extra)
    lines = [
        f"| method |{names} seeds | success | collision | timeout | nav. time (s) | safety rate | "
        "time std | pooled success | pooled collision | pooled timeout | train episodes | env steps | "
        "updates | wall min |",
        "|---|" + "---|" * (len(extra) + 1 + len(SEED_METRICS) + len(POOLED_RATES) + len(BUDGET_FIELDS)),
    ]
    for method, s in summaries.items():
        cells = "".join(f" {s[k]} |" for k in extra)
        digits = {"nav_time": 2}
        metrics = " | ".join(_seed_cell(s, key, digits.get(key, 3)) for key in SEED_METRICS)
        pooled = " | ".join(
            f"{s[f'pooled_{key}']:.3f} [{s[f'pooled_{key}_ci'][0]:.3f}, {s[f'pooled_{key}_ci'][1]:.3f}]"
            for key in POOLED_RATES
        )
        budget = " | ".join(str(s[key]) for key in BUDGET_FIELDS)
        lines.append(f"| {method} |{cells} {int(s['seeds'])} | {metrics} | {pooled} | {budget} |")
    return "\n".join(lines)


def write_seed_table(
    summaries: dict[str, dict[str, Any]],
    stem: Path,
    extra: tuple[str, ...] = (),
    runs: dict[str, dict[str, Any]] | None = None,
) -> None:
    """Write a seed table ``stem.csv`` / ``stem.md`` (atomically) from ``seed_summary`` rows.

    The CSV has one row per method or ablation row (``SEED_FIELDS``, a blank sd for one seed); the
    Markdown adds the note and, from ``runs`` (metrics keyed by run label), every run of the rows
    with more than one seed, as the main tables show them.
    """
    stem.parent.mkdir(parents=True, exist_ok=True)
    fields = ("method", *extra, *SEED_FIELDS, *BUDGET_FIELDS)
    tmp = stem.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        for method, s in summaries.items():
            row = {"method": method, **{k: s[k] for k in fields[1:]}}
            for k, v in row.items():
                if isinstance(v, tuple):
                    row[k] = f"{v[0]:.4f}-{v[1]:.4f}"
                elif isinstance(v, float):
                    row[k] = "" if math.isnan(v) and k.endswith("_sd") else f"{v:.4f}"
            writer.writerow(row)
    tmp.replace(stem.with_suffix(".csv"))
    marked = any(m.endswith(EXTENSION_MARK) for m in summaries)
    text = seed_markdown(summaries, extra) + "\n\n" + SEED_NOTE + (EXTENSION_NOTE if marked else "")
    several = [label for s in summaries.values() if s["seeds"] > 1 for label in s["runs"].split(" / ")]
    if runs and several:
        text += "\n\nevery run of the rows with more than one seed:\n\n" + format_table(
            {label: runs[label] for label in several}, trailing=BUDGET_FIELDS
        )
    md = stem.with_suffix(".md.tmp")
    md.write_text(text + "\n")
    md.replace(stem.with_suffix(".md"))


def _switches(name: str, planning: bool) -> dict[str, str]:
    multi_interaction, kind = ABLATIONS[name]
    return {
        "network": "yes" if multi_interaction else "-",
        "reward": "yes" if kind == "mibe" else "-",
        "action": "yes" if planning else "-",
    }


def ablation_row_name(scene: str, name: str, planning: bool) -> str:
    """A Table 3-4 row: the seed-0 job label, `` = <row>`` for the paper's cumulative rows."""
    label = Job(scene, name, planning).label
    return label + (f" = {CUMULATIVE[(name, planning)]}" if (name, planning) in CUMULATIVE else "")


def _evaluated(labels: list[str], results: dict[str, Any]) -> list[str]:
    """The ``labels`` that ``results`` holds, or none if it lacks the first (seed 0's row).

    A checkpoint shipped after an evaluation began, or since a results folder was written, has no
    row yet: the tables show what was evaluated (``mibe-lab reproduce --only-new`` adds the rest).
    """
    return [x for x in labels if x in results] if labels and labels[0] in results else []


def _ablation_rows(results: dict[str, dict[str, Any]], scene: str) -> dict[str, dict[str, Any]]:
    rows = {}
    for name in ablation_names(scene):
        for planning in (False, True):
            if Job(scene, name, planning).label not in results:
                continue
            metrics = dict(results[Job(scene, name, planning).label])
            metrics.update(_switches(name, planning))
            rows[ablation_row_name(scene, name, planning)] = metrics
    return rows


def _ablation_seed_rows(results: dict[str, dict[str, Any]], scene: str) -> dict[str, dict[str, Any]]:
    rows = {}
    for name, runs in ablation_seed_names(scene).items():
        for planning in (False, True):
            labels = _evaluated([Job(scene, run, planning).label for run in runs], results)
            if not labels:
                continue
            rows[ablation_row_name(scene, name, planning)] = {
                **seed_summary(results, labels),
                **_switches(name, planning),
            }
    return rows


def shielded_setting(rows: dict[str, dict[str, Any]]) -> str:
    """The shield setting the rows of a shield table were made with (``ShieldConfig.label``)."""
    default = ShieldConfig().label  # rows from before the setting was recorded were the default
    found = sorted({str(r.get("shield_setting", default)) for r in rows.values()})
    return found[0] if len(found) == 1 else "mixed: " + "; ".join(found)


def save_figure(fig: Any, path: Path) -> None:
    """Save a figure as a PNG atomically (temp file + rename) and close it."""
    import matplotlib.pyplot as plt

    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)


BEHAVIOUR_SCENES = ("general_dense", "dense")
"""The scenes with behaviour tables (``crowdnav_classic`` is a transfer check)."""


def write_scene_tables(
    out: Path, scene: str, metrics: dict[str, dict[str, Any]], episodes: int
) -> dict[str, dict[str, dict[str, Any]]]:
    """Write (and print) ``scene``'s main, seed and ablation tables from metrics keyed by row label.

    Returns ``{scene: rows}``, plus ``"<scene>/seeds"`` (``seed_summary`` rows), ``"<scene>/shield"``,
    ``"<scene>/ablation"`` and ``"<scene>/ablation seeds"`` where the scene has them.
    """
    out.mkdir(parents=True, exist_ok=True)
    rows = {
        n: metrics[Job(scene, n).label] for n in available_methods(scene) if Job(scene, n).label in metrics
    }
    note = (
        ""
        if scene not in TRANSFER_FROM
        else f"learned methods: checkpoints trained on {TRANSFER_FROM[scene]}, not retrained here"
    )
    write_table(rows, out / TABLE_NAMES[scene], note=note)
    print(f"\n{scene}: {episodes} test episodes ({note or 'Tables 1-2'})")
    print(format_table(rows))
    tables = {scene: rows}
    seeds = {
        m: _evaluated([Job(scene, n).label for n in names], metrics) for m, names in seed_names(scene).items()
    }
    for row, names in extension_seed_names(scene).items():
        seeds[row] = _evaluated([Job(scene, n).label for n in names], metrics)
    seeds = {m: labels for m, labels in seeds.items() if labels}
    if seeds:
        summaries = {m: seed_summary(metrics, labels) for m, labels in seeds.items()}
        write_seed_table(summaries, out / SEED_TABLES[scene], runs=metrics)
        save_metrics(summaries, out / f"seeds_{scene}.json")
        print(f"\n{scene}: over the training seeds\n{seed_markdown(summaries)}")
        tables[f"{scene}/seeds"] = summaries
    shielded = {
        n: metrics[Job(scene, n, shield=True).label]
        for n in available_methods(scene)
        if Job(scene, n, shield=True).label in metrics
    }
    if shielded:
        write_table(
            shielded,
            out / SHIELD_TABLES[scene],
            extra=SHIELD_FIELDS,
            note="every method wrapped in the safety shield (mibe_lab.policies.shield), the setting "
            f"{shielded_setting(shielded)}; compare with the table without it",
        )
        print(f"\n{scene}: with the safety shield")
        print(format_table(shielded, extra=SHIELD_FIELDS))
        tables[f"{scene}/shield"] = shielded
    ablation = _ablation_rows(metrics, scene)
    if ablation:
        write_table(ablation, out / ABLATION_TABLES[scene], extra=ABLATION_FIELDS)
        print(f"\n{scene}: ablation (Network / Reward / Action)")
        print(format_table(ablation, extra=ABLATION_FIELDS))
        tables[f"{scene}/ablation"] = ablation
        summaries = _ablation_seed_rows(metrics, scene)
        write_seed_table(summaries, out / ABLATION_SEED_TABLES[scene], extra=ABLATION_FIELDS, runs=metrics)
        save_metrics(summaries, out / f"seeds_ablation_{scene}.json")
        print(f"\n{scene}: ablation over the training seeds")
        print(seed_markdown(summaries, extra=ABLATION_FIELDS))
        tables[f"{scene}/ablation seeds"] = summaries
    return tables


def rewrite_tables(folder: Path, scenes: tuple[str, ...] | None = None) -> None:
    """Rebuild every table and ``claims.md`` in ``folder`` from its ``metrics_<scene>.json``.

    No evaluation runs: the stored metrics (full precision) get the current table layout and the
    training budgets of the shipped logs (``BUDGET_FIELDS``). ``scenes`` defaults to every scene
    ``folder`` holds metrics of (a campaign's results may not have every scene yet).

    Raises:
        FileNotFoundError: a scene asked for has no metrics in ``folder``, or (by default) none has.
    """
    import json

    if scenes is None:
        scenes = tuple(s for s in SCENES if (folder / f"metrics_{s}.json").exists())
        if not scenes:
            raise FileNotFoundError(
                f"no metrics_<scene>.json in {folder} (scenes {SCENES}); "
                f"`mibe-lab reproduce --out {folder}` writes them"
            )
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
        if scene in BEHAVIOUR_SCENES and (folder / f"episodes_{scene}.csv").exists():
            write_behaviour_tables(folder, scene)
    if "general_dense" in scenes:
        (folder / "claims.md").write_text(claims_markdown(folder) + "\n")
