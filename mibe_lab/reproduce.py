"""The main job: evaluate every available method on the paper's scenes; write tables and figures.

Every method meets the same fixed test episodes (``mibe_lab.evaluate.PHASE_SEEDS``). Output folder:
``table_<scene>.csv|md``, ``metrics_<scene>.json`` and ``fig_<scene>.png`` (one test case drawn in
the paper's trajectory style).
"""

from __future__ import annotations

import csv
import time
from pathlib import Path
from typing import Any

from mibe_lab.config import scenario_config
from mibe_lab.evaluate import compute_metrics, format_table, run_episodes, save_metrics
from mibe_lab.policies import make_policy

SCENES = ("general_dense", "dense", "crowdnav_classic")
CSV_FIELDS = ("method", "episodes", "success_rate", "success_rate_ci", "collision_rate",
              "collision_rate_ci", "timeout_rate", "timeout_rate_ci", "nav_time", "nav_time_ci",
              "safe_rate", "safe_rate_ci", "nav_time_std", "min_separation",
              "discomfort_frequency")
FIGURE_CASE = 0
"""Index of the test episode drawn in each scene's figure."""


def write_table(rows: dict[str, dict[str, Any]], stem: Path) -> None:
    """Write ``stem.csv`` and ``stem.md`` (atomically) for metrics rows keyed by method."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    tmp = stem.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=CSV_FIELDS)
        writer.writeheader()
        for method, m in rows.items():
            row = {k: m.get(k) for k in CSV_FIELDS}
            row["method"] = method
            for k in CSV_FIELDS:
                if isinstance(row[k], tuple):
                    row[k] = f"{row[k][0]:.4f}-{row[k][1]:.4f}"
                elif isinstance(row[k], float):
                    row[k] = f"{row[k]:.4f}"
            writer.writerow(row)
    tmp.replace(stem.with_suffix(".csv"))
    md = stem.with_suffix(".md.tmp")
    md.write_text(format_table(rows) + "\n")
    md.replace(stem.with_suffix(".md"))


def reproduce(out: Path, episodes: int = 500, methods: tuple[str, ...] = ("orca",)) -> dict:
    """Evaluate ``methods`` on every scene, print and write the tables and figures into ``out``."""
    from mibe_lab.viz.trajectories import save_trajectory_png

    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict[str, dict[str, Any]]] = {}
    for scene in SCENES:
        config = scenario_config(scene)
        rows: dict[str, dict[str, Any]] = {}
        for method in methods:
            start = time.perf_counter()
            records = run_episodes(make_policy(method, config), config, episodes, record=True)
            rows[method] = compute_metrics(records)
            rows[method]["wall_s"] = time.perf_counter() - start
            case = FIGURE_CASE
            save_trajectory_png(out / f"fig_{scene}_{method}.png", records.robot_path[case],
                                records.human_path[case], records.turning_points[case],
                                dt=config.time_step,
                                title=f"{method} - {scene} - test case {case} "
                                      f"({records.outcome[case]}, {records.time[case]:.2f} s)")
        write_table(rows, out / f"table_{scene}")
        save_metrics(rows, out / f"metrics_{scene}.json")
        print(f"\n{scene}: {episodes} test episodes")
        print(format_table(rows))
        results[scene] = rows
    print(f"\nwrote tables and figures to {out}")
    return results
