"""The main job: evaluate every available method on the paper's scenes; write tables and figures.

Available methods are ORCA and every learned method whose trained checkpoint is shipped in
``data/checkpoints/<scene>/<method>.pt``.

Every method meets the same fixed test episodes (``mibe_lab.evaluate.PHASE_SEEDS``). Output folder:
``table1_general_dense.csv|md`` (and ``table2_dense``, ``table_crowdnav_classic``), per-episode
outcomes ``episodes_<scene>.csv``, ``metrics_<scene>.json`` and ``fig7_general_dense.png`` /
``fig8_dense.png`` / ``fig_crowdnav_classic.png`` (one test case, every method, the paper's style).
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
BATCH = 25
"""Episodes simulated together. Fixed, so that re-evaluating the first batch reproduces the stored
per-episode outcomes exactly (batched matrix products may round differently at other sizes)."""
TABLE_NAMES = {"general_dense": "table1_general_dense", "dense": "table2_dense",
               "crowdnav_classic": "table_crowdnav_classic"}
FIGURE_NAMES = {"general_dense": "fig7_general_dense", "dense": "fig8_dense",
                "crowdnav_classic": "fig_crowdnav_classic"}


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


def write_episodes(per_episode: dict[str, Any], path: Path) -> None:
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
        per_episode: dict[str, Any] = {}
        for method in available_methods(scene):
            start = time.perf_counter()
            kwargs = {} if method == "orca" else {"checkpoint": shipped_checkpoint(scene, method)}
            policy = make_policy(method, config, **kwargs)
            records = run_episodes(policy, config, episodes, record=True, batch_size=BATCH)
            per_episode[method] = records
            rows[method] = compute_metrics(records)
            rows[method]["wall_s"] = time.perf_counter() - start
            case = FIGURE_CASE
            cases[f"{method} ({records.outcome[case]})"] = (
                records.robot_path[case], records.human_path[case], records.turning_points[case])
        fig = plot_comparison(cases, ncols=min(4, len(cases)), dt=config.time_step)
        fig.suptitle(f"{scene}: test case {FIGURE_CASE}, every method")
        tmp = out / f"{FIGURE_NAMES[scene]}.tmp.png"
        fig.savefig(tmp, dpi=110)
        plt.close(fig)
        tmp.replace(out / f"{FIGURE_NAMES[scene]}.png")
        write_table(rows, out / TABLE_NAMES[scene])
        write_episodes(per_episode, out / f"episodes_{scene}.csv")
        save_metrics(rows, out / f"metrics_{scene}.json")
        print(f"\n{scene}: {episodes} test episodes")
        print(format_table(rows))
        results[scene] = rows
    print(f"\nwrote tables and figures to {out}")
    return results
