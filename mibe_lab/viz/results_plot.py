"""Figures of the result tables (notebooks 09-12) and the Network / Reward / Action explorer.

Rows are the dicts of ``mibe_lab.results.files.read_table`` (or ``compute_metrics``): rates with
``<key>_ci`` intervals, ``nav_time`` with ``nav_time_ci``. As every explorer (``viz.explorer``), it is a
plain view function (``ablation_view``: switches in, ``(figure, numbers)`` out) under a row of
``ipywidgets``; the episode it draws is simulated live from the shipped checkpoint.
"""

from __future__ import annotations

from typing import Any

import ipywidgets as widgets
import numpy as np
from matplotlib.figure import Figure

from mibe_lab.config import scenario_config
from mibe_lab.evaluate import run_case
from mibe_lab.naming import ABLATIONS, ablation_name, checkpoint_path
from mibe_lab.policies import make_policy
from mibe_lab.viz.explorer import slider_explorer
from mibe_lab.viz.trajectories import episode_case, plot_trajectory

METRIC_LABELS = {
    "success_rate": "success rate",
    "collision_rate": "collision rate",
    "timeout_rate": "timeout rate",
    "nav_time": "navigation time (s)",
    "safe_rate": "safety rate",
    "nav_time_std": "navigation time std (s)",
}


def plot_metric_bars(
    rows: dict[str, dict[str, Any]],
    keys: tuple[str, ...] = ("success_rate", "nav_time", "safe_rate"),
    title: str = "",
) -> Figure:
    """One bar panel per metric, one bar per row, with the 95% interval where the row has one."""
    unknown = [k for k in keys if k not in METRIC_LABELS]
    if unknown:
        raise ValueError(f"unknown metrics {unknown}; allowed: {list(METRIC_LABELS)}")
    if not rows:
        raise ValueError("rows is empty; give at least one method")
    fig = Figure(figsize=(3.6 * len(keys), 0.45 * len(rows) + 1.4), layout="constrained")
    axes = fig.subplots(1, len(keys), sharey=True, squeeze=False)[0]
    names = list(rows)
    y = np.arange(len(names))
    for ax, key in zip(axes, keys, strict=True):
        values = np.array([float(rows[n][key]) for n in names])
        err = None
        if all(isinstance(rows[n].get(f"{key}_ci"), tuple) for n in names):
            lo = np.array([rows[n][f"{key}_ci"][0] for n in names])
            hi = np.array([rows[n][f"{key}_ci"][1] for n in names])
            err = np.vstack([values - lo, hi - values]).clip(0)
        ax.barh(y, values, xerr=err, color="0.7", ecolor="black", capsize=3)
        for yi, v in zip(y, values, strict=True):
            ax.annotate(
                f"{v:.3f}" if key != "nav_time" else f"{v:.2f}",
                (v, yi),
                xytext=(3, 5),
                textcoords="offset points",
                fontsize=7,
            )
        ax.set_xlabel(METRIC_LABELS[key])
        ax.grid(axis="x", alpha=0.3)
        if key.endswith("rate"):
            ax.set_xlim(0, 1.08)
    axes[0].set_yticks(y, names, fontsize=8)
    axes[0].invert_yaxis()
    if title:
        fig.suptitle(title)
    return fig


def ablation_view(
    scene: str,
    network: bool,
    reward: bool,
    action: bool,
    case: int = 0,
    table: dict[str, dict[str, Any]] | None = None,
) -> tuple[Figure, dict[str, Any]]:
    """One test episode of the ablation network with these switches, drawn; its table row if given.

    Args:
        scene: ``general_dense`` or ``dense``.
        network: multi-interaction network (else plain GAT over robot/human states).
        reward: direction + position reward (else the position reward alone).
        action: tree search (else greedy on Q).
        case: index of the test episode (the tables' episodes, ``PHASE_SEEDS["test"] + case``).
        table: the scene's ablation table (``read_table``); its row for the combination is returned.

    Returns:
        The figure and ``{"name", "planning", "outcome", "time", "seed", "row"}`` (``row`` None
        without a table). The episode runs alone (``evaluate.run_case``).

    Raises:
        FileNotFoundError: if that ablation network is not shipped for ``scene``.
    """
    if case < 0:
        raise ValueError(f"case={case!r}; must be >= 0")
    name = ablation_name(network, "mibe" if reward else "mibe_position")
    path = checkpoint_path(scene, name)
    if not path.exists():
        raise FileNotFoundError(f"ablation network {name!r} is not shipped for {scene} ({path})")
    config = scenario_config(scene)
    policy = make_policy("mibe", config, checkpoint=path, planning=action)
    records = run_case(policy, config, case)
    fig = Figure(figsize=(5, 5), layout="constrained")
    ax = fig.subplots()
    plot_trajectory(*episode_case(records, 0), dt=config.time_step, ax=ax, legend=False)
    switches = ", ".join(
        f"{k} {'on' if v else 'off'}"
        for k, v in (("Network", network), ("Reward", reward), ("Action", action))
    )
    ax.set_title(f"{switches}\n{records.outcome[0]} in {records.time[0]:.2f} s", fontsize=9)
    row = None
    if table is not None:
        row = next(
            (
                r
                for label, r in table.items()
                if label.split(" = ")[0] == f"{name} ({'tree search' if action else 'greedy'})"
            ),
            None,
        )
    numbers = {
        "name": name,
        "planning": action,
        "outcome": str(records.outcome[0]),
        "time": float(records.time[0]),
        "seed": int(records.seeds[0]),
        "row": row,
    }
    return fig, numbers


def ablation_explorer(
    scene: str, table: dict[str, dict[str, Any]] | None = None, max_case: int = 19
) -> widgets.VBox:
    """Check boxes for Network / Reward / Action and a test-case slider around ``ablation_view``."""
    switches = ("Network", "Reward", "Action")
    controls = {k.lower(): widgets.Checkbox(value=True, description=k) for k in switches}
    controls["case"] = widgets.IntSlider(
        value=0, min=0, max=max_case, description="test case", continuous_update=False
    )

    def view(network: bool, reward: bool, action: bool, case: int) -> tuple[Figure, dict[str, Any]]:
        fig, numbers = ablation_view(scene, network, reward, action, case, table)
        return fig, {**numbers, "case": case}

    def caption(numbers: dict[str, Any]) -> str:
        line = (
            f"test case {numbers['case']} (seed {numbers['seed']}): {numbers['outcome']} in "
            f"{numbers['time']:.2f} s"
        )
        row = numbers["row"]
        if row is not None:
            line += (
                f"\nthe table's row, all {int(row['episodes'])} test episodes: success "
                f"{row['success_rate']:.3f}, nav. time {row['nav_time']:.2f} s, safety "
                f"{row['safe_rate']:.3f}"
            )
        return line

    return slider_explorer(view, controls, caption=caption)


__all__ = ["ABLATIONS", "ablation_explorer", "ablation_view", "plot_metric_bars"]


def plot_speed_profiles(profiles: dict[str, np.ndarray], title: str = "") -> Figure:
    """Mean speed along the route, one line per policy (``profiles``: label -> ``(episodes, bins)``).

    Each line is the mean over episodes of ``mibe_lab.behaviour.speed_profile``, with the band of
    plus or minus one standard error.
    """
    fig = Figure(figsize=(6.4, 3.4))
    ax = fig.add_subplot()
    for label, rows in profiles.items():
        rows = np.asarray(rows, dtype=float)
        bins = rows.shape[1]
        x = (np.arange(bins) + 0.5) / bins
        mean = np.nanmean(rows, axis=0)
        err = np.nanstd(rows, axis=0, ddof=1) / np.sqrt(np.sum(np.isfinite(rows), axis=0))
        ax.plot(x, mean, marker="o", label=label)
        ax.fill_between(x, mean - err, mean + err, alpha=0.2)
    ax.set_xlabel("share of the route covered")
    ax.set_ylabel("mean speed (m/s)")
    ax.set_xlim(0, 1)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower center", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    return fig
