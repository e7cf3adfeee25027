"""The main job: evaluate every available method on the paper's scenes; write tables and figures.

Available methods are ORCA and every learned method whose trained checkpoint is shipped in
``data/checkpoints/<scene>/<method>.pt``.

Every method meets the same fixed test episodes (``mibe_lab.evaluate.PHASE_SEEDS``). Output folder:
``table_<scene>.csv|md``, ``metrics_<scene>.json`` and ``fig_<scene>.png`` (one test case drawn in
the paper's trajectory style).
"""

from __future__ import annotations

import csv
import time
from pathlib import Path
from typing import Any

from mibe_lab import settings
from mibe_lab.config import scenario_config
from mibe_lab.evaluate import compute_metrics, format_table, run_episodes, save_metrics
from mibe_lab.policies import METHODS, make_policy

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


def shipped_checkpoint(scene: str, method: str) -> Path:
    """Where the trained checkpoint of ``method`` for ``scene`` is shipped."""
    return settings.DATA_DIR / "checkpoints" / scene / f"{method}.pt"


def available_methods(scene: str) -> list[str]:
    """ORCA plus every learned method with a shipped checkpoint for ``scene``, in table order."""
    return ["orca"] + [m for m in METHODS if m != "orca" and shipped_checkpoint(scene, m).exists()]


def reproduce(out: Path, episodes: int = 500, scenes: tuple[str, ...] = SCENES) -> dict:
    """Evaluate every available method on every scene; print and write tables and figures."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from mibe_lab.viz.trajectories import plot_comparison

    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict[str, dict[str, Any]]] = {}
    for scene in scenes:
        config = scenario_config(scene)
        rows: dict[str, dict[str, Any]] = {}
        cases: dict[str, tuple] = {}
        for method in available_methods(scene):
            start = time.perf_counter()
            kwargs = {} if method == "orca" else {"checkpoint": shipped_checkpoint(scene, method)}
            policy = make_policy(method, config, **kwargs)
            records = run_episodes(policy, config, episodes, record=True)
            rows[method] = compute_metrics(records)
            rows[method]["wall_s"] = time.perf_counter() - start
            case = FIGURE_CASE
            cases[f"{method} ({records.outcome[case]})"] = (
                records.robot_path[case], records.human_path[case], records.turning_points[case])
        fig = plot_comparison(cases, ncols=min(4, len(cases)), dt=config.time_step)
        fig.suptitle(f"{scene}: test case {FIGURE_CASE}, every method")
        tmp = out / f"fig_{scene}.tmp.png"
        fig.savefig(tmp, dpi=110)
        plt.close(fig)
        tmp.replace(out / f"fig_{scene}.png")
        write_table(rows, out / f"table_{scene}")
        save_metrics(rows, out / f"metrics_{scene}.json")
        print(f"\n{scene}: {episodes} test episodes")
        print(format_table(rows))
        results[scene] = rows
    print(f"\nwrote tables and figures to {out}")
    return results
