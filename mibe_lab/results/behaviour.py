"""How every shipped policy moved: the behaviour tables, and the direction reward's paired effect.

``behaviour_rows(scene)`` summarises each run's 500 test episodes with ``mibe_lab.behaviour.summary``
(from the columns of ``episodes_<scene>.csv``), then gives the mean and sample sd over the run's
training seeds: every method, the extensions beyond the paper (marked), and the four ablation
networks without and with tree search.
``write_behaviour_tables`` writes them as ``behaviour_<scene>.csv`` and ``.md``; ``make reproduce``
calls it. ``direction_effect(scene)`` pairs each network trained with the position reward alone
against the same network with the direction reward (eq. 17), seed k against seed k on the same
crowds: the navigation-time and success differences per seed and over the seeds.
"""

from __future__ import annotations

import csv
import math
import statistics
from pathlib import Path
from typing import Any

import numpy as np

from mibe_lab.behaviour import COLUMNS, speed_profile, summary
from mibe_lab.config import METHODS, scenario_config
from mibe_lab.evaluate import run_episodes
from mibe_lab.naming import ABLATIONS, checkpoint_path, extension_bases, extension_row
from mibe_lab.policies import make_policy
from mibe_lab.results.files import Job, read_episodes
from mibe_lab.results.pairing import Paired, paired, paired_differences, seed_runs
from mibe_lab.viz.results_plot import plot_speed_profiles

COLUMN_DIGITS = {
    "path_ratio": 2,
    "mean_speed": 2,
    "slow_fraction": 3,
    "heading_change": 1,
    "mean_jerk": 1,
    "apf_angle": 0,
    "first_third_time": 2,
    "intimate_fraction": 3,
    "personal_fraction": 3,
    "min_ttc": 2,
    "min_separation": 3,
}
"""Every column of the behaviour tables, with the digits the Markdown shows."""
HEADINGS = {
    "path_ratio": "path / straight",
    "mean_speed": "speed (m/s)",
    "slow_fraction": "slow steps",
    "heading_change": "turning (rad)",
    "mean_jerk": "jerk (m/s^3)",
    "apf_angle": "angle to APF force (deg)",
    "first_third_time": "first third (s)",
    "intimate_fraction": "steps < 0.45 m",
    "personal_fraction": "steps < 1.2 m",
    "min_ttc": "median min. TTC (s)",
    "min_separation": "min. distance (m)",
}
DIRECTION_PAIRS = {
    "plain GAT": ("mibe_plain_position", "mibe_plain"),
    "MIBE-DRL network": ("mibe_position", "mibe"),
}
"""Network -> (its run trained with the position reward alone, with the direction reward too)."""


def run_summary(episodes: list[dict[str, Any]], time_step: float) -> dict[str, float]:
    """``behaviour.summary`` of one run's episodes, plus the mean minimum separation.

    Raises:
        ValueError: the episodes carry no behaviour columns (results written before they existed).
    """
    if any(episodes[0].get(k) is None for k in COLUMNS):
        raise ValueError("these episodes have no behaviour columns; evaluate them again (make reproduce)")
    columns = {k: np.array([e[k] for e in episodes], dtype=float) for k in COLUMNS}
    steps = np.array([round(e["time"] / time_step) for e in episodes])
    success = np.array([e["outcome"] == "success" for e in episodes])
    out = summary(columns, steps, success)
    out["min_separation"] = float(np.mean([e["min_separation"] for e in episodes]))
    return out


def _over_seeds(runs: list[dict[str, float]]) -> dict[str, Any]:
    row: dict[str, Any] = {"seeds": len(runs)}
    for key in COLUMN_DIGITS:
        values = [r[key] for r in runs if math.isfinite(r[key])]
        row[f"{key}_mean"] = statistics.fmean(values) if values else math.nan
        row[f"{key}_sd"] = statistics.stdev(values) if len(values) > 1 else math.nan
    return row


def row_runs(episodes: dict, scene: str) -> dict[str, dict[int, str]]:
    """Row name -> its runs' labels by seed: every method, the extensions, the ablation networks x acting.

    An extension beyond the paper (``naming.extension_bases``) takes its marked row name
    (``naming.extension_row``), after the paper's methods.
    """
    rows = {m: seed_runs(episodes, scene, m) for m in METHODS}
    rows.update({extension_row(b): seed_runs(episodes, scene, b) for b in extension_bases(scene)})
    for name in ABLATIONS:
        for planning in (False, True):
            rows[Job(scene, name, planning).label] = seed_runs(episodes, scene, name, planning)
    return {name: runs for name, runs in rows.items() if runs}


def behaviour_rows(scene: str, folder: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """Every row's behaviour, mean and sd over its seeds (``<column>_mean``, ``<column>_sd``)."""
    episodes = read_episodes(scene, folder)
    dt = scenario_config(scene).time_step
    out = {}
    for name, runs in row_runs(episodes, scene).items():
        labels = list(dict.fromkeys(runs.values()))
        out[name] = _over_seeds([run_summary(episodes[label], dt) for label in labels])
    return out


def _cell(row: dict[str, Any], key: str) -> str:
    digits = COLUMN_DIGITS[key]
    mean, sd = row[f"{key}_mean"], row[f"{key}_sd"]
    if not math.isfinite(mean):
        return "inf" if mean == math.inf else "-"
    return f"{mean:.{digits}f}" + (f" ± {sd:.{digits}f}" if math.isfinite(sd) else "")


def behaviour_markdown(rows: dict[str, dict[str, Any]], keys: tuple[str, ...] = tuple(COLUMN_DIGITS)) -> str:
    """The rows as a Markdown table (mean ± sd over seeds) of the columns ``keys``."""
    lines = [
        "| row | seeds | " + " | ".join(HEADINGS[k] for k in keys) + " |",
        "|---|---|" + "---|" * len(keys),
    ]
    lines += [
        f"| {n} | {r['seeds']} | " + " | ".join(_cell(r, k) for k in keys) + " |" for n, r in rows.items()
    ]
    return "\n".join(lines)


def write_behaviour_tables(folder: Path, scene: str) -> dict[str, dict[str, Any]]:
    """Write ``behaviour_<scene>.csv`` (full precision) and ``.md`` into ``folder``, atomically."""
    rows = behaviour_rows(scene, folder)
    fields = ["row", "seeds"] + [f"{k}_{s}" for k in COLUMN_DIGITS for s in ("mean", "sd")]
    tmp = folder / f"behaviour_{scene}.csv.tmp"
    with tmp.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(fields)
        for name, row in rows.items():
            writer.writerow([name] + [row[f] for f in fields[1:]])
    tmp.replace(folder / f"behaviour_{scene}.csv")
    note = (
        f"{scene}: how each policy moved on the 500 test crowds (`mibe_lab.behaviour`), mean ± sd over "
        "its training seeds. Path ratio and first third: successful episodes; shares of steps and "
        "speed: every step; time to collision: the median over episodes.\n\n"
    )
    (folder / f"behaviour_{scene}.md").write_text(note + behaviour_markdown(rows) + "\n")
    return rows


def direction_effect(scene: str, folder: str | Path | None = None) -> dict[tuple[str, bool], dict[str, Any]]:
    """The direction reward's paired effect on each network, greedy and with tree search.

    For ``(network, planning)``: ``time`` (with the direction reward minus without, s, on the
    crowds both solved) and ``success`` as ``Paired`` over the seeds, and ``time_per_seed``.
    """
    episodes = read_episodes(scene, folder)
    out: dict[tuple[str, bool], dict[str, Any]] = {}
    for network, (without, with_) in DIRECTION_PAIRS.items():
        for planning in (False, True):
            a = seed_runs(episodes, scene, with_, planning)
            b = seed_runs(episodes, scene, without, planning)
            if not a or not b:
                continue
            time: Paired = paired(episodes, a, b, "time")
            per_seed = {k: float(d.mean()) for k, d in paired_differences(episodes, a, b, "time").items()}
            out[(network, planning)] = {
                "time": time,
                "success": paired(episodes, a, b, "success"),
                "time_per_seed": per_seed,
            }
    return out


SPEED_ROWS = {"MIBE-DRL": "mibe", "the same network, position reward only": "mibe_position"}
"""The two policies of the speed-along-the-route figure (seed 0, with tree search)."""


def speed_figure(scene: str, out: Path, crowds: int = 100, bins: int = 10) -> Path:
    """Mean speed along the route of ``SPEED_ROWS`` on the first ``crowds`` test crowds of ``scene``.

    Only the crowds that both policies solved count, so both lines average the same routes.
    Evaluates live (about a minute on two cores); writes ``fig_speed_along_route.png`` into ``out``.
    """
    config = scenario_config(scene)
    records = {}
    for label, name in SPEED_ROWS.items():
        policy = make_policy("mibe", config, checkpoint=checkpoint_path(scene, name))
        records[label] = run_episodes(policy, config, crowds, record=True)
    both = np.all([r.outcome == "success" for r in records.values()], axis=0)
    profiles = {
        f"{label} ({int(both.sum())} crowds)": np.array(
            [speed_profile(p, bins) for p, ok in zip(r.robot_path, both, strict=True) if ok]
        )
        for label, r in records.items()
    }
    fig = plot_speed_profiles(profiles, f"{scene}: speed along the route, seed 0, tree search")
    path = out / "fig_speed_along_route.png"
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=110)
    tmp.replace(path)
    return path
