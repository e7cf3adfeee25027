"""Pictures of the recorded crowds: a scene's tracks, one episode among them, and an explorer.

* ``plot_tracks(scene)``: every recorded track of a scene, its focus region (where episodes are
  drawn, ``mibe_lab.sim.replay``) and the pedestrians present at one step;
* ``real_episode(scene, case, method, mode)``: one test episode of a method among the recorded
  people (``mibe_lab.evaluate.run_case`` on the real scene), recorded for drawing; cached;
* ``plot_real_comparison``: one episode, one panel per method (the study's figure);
* ``real_episode_view`` / ``real_crowd_explorer``: that episode at one time, every pedestrian on the
  scene in grey, the ones the robot sees in colour (the nearest within range: the set the
  simulator's slots hold, ``RealCrowdSim``), its sensing range as a circle.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from typing import Any

import ipywidgets as widgets
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from mibe_lab.config import HUMAN_MODES, REAL_SCENES, scenario_config
from mibe_lab.evaluate import run_case
from mibe_lab.naming import checkpoint_path
from mibe_lab.policies import make_policy
from mibe_lab.policies.loading import sensed_humans
from mibe_lab.sim.replay import timeline
from mibe_lab.viz.explorer import controls_row, slider_explorer
from mibe_lab.viz.trajectories import GOAL_COLOR, ROBOT_COLOR, human_color

METHODS = ("orca", "sarl", "sg_dqn", "mibe")
"""The methods the explorer offers (``general_dense`` checkpoints)."""


def plot_tracks(scene: str, step: int | None = None, ax: Any = None) -> Figure:
    """Every track of ``scene`` (thin grey), its focus region (dashed) and who is there at ``step``."""
    line = timeline(scene)
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4.5))
    for p in range(line.positions.shape[1]):
        ax.plot(*line.positions[:, p].T, color="0.6", lw=0.4)
    x0, x1, y0, y1 = line.focus
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", ec="tab:blue", lw=1.5))
    if step is not None:
        here = line.positions[step][line.present(step)]
        ax.scatter(*here.T, s=18, color="tab:orange", zorder=3, label=f"present at step {step}")
        ax.legend(loc="upper right", fontsize=8)
    title = f"{scene}: recorded tracks, focus region dashed"
    ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)", title=title)
    return ax.figure


@lru_cache(maxsize=32)
def real_episode(scene: str, case: int, method: str, mode: str) -> Any:
    """Test episode ``case`` of ``method`` (its ``general_dense`` checkpoint) on ``scene`` in ``mode``.

    Returns the ``EpisodeRecords`` of ``evaluate.run_case`` with the whole crowd recorded.

    Raises:
        ValueError: an unknown scene, mode or method.
    """
    if scene not in REAL_SCENES or mode not in HUMAN_MODES or method not in METHODS:
        raise ValueError(
            f"scene={scene!r}, mode={mode!r}, method={method!r}; "
            f"allowed: {REAL_SCENES}, {HUMAN_MODES}, {METHODS}"
        )
    config = scenario_config(scene, human_mode=mode)
    checkpoint = None if method == "orca" else checkpoint_path("general_dense", method)
    config = dataclasses.replace(config, num_circle_humans=sensed_humans(method, config, checkpoint))
    kwargs = {} if checkpoint is None else {"checkpoint": checkpoint}
    return run_case(make_policy(method, config, **kwargs), config, case)


def real_episode_view(
    scene: str = "zara1", case: int = 0, method: str = "mibe", mode: str = "replay", time: float = 0.0
) -> tuple[Figure, dict]:
    """The episode of ``real_episode`` at ``time`` s: robot path, every pedestrian, those seen."""
    records = real_episode(scene, case, method, mode)
    robot, crowd = records.robot_path[0], records.human_path[0]
    step = int(min(round(time / 0.25), len(robot) - 1))
    config = scenario_config(scene)
    k = sensed_humans(method, config, None if method == "orca" else checkpoint_path("general_dense", method))
    here = crowd[step]
    present = np.isfinite(here[:, 0])
    distance = np.hypot(*(here[:, :2] - robot[step, :2]).T)
    order = np.argsort(np.where(present & (distance <= config.sensing_range), distance, np.inf))
    seen = [j for j in order[:k] if present[j] and distance[j] <= config.sensing_range]
    fig, ax = plt.subplots(figsize=(6.4, 5))
    for j in np.flatnonzero(present):
        color = human_color(seen.index(j)) if j in seen else (0.6, 0.6, 0.6, 1.0)
        ax.add_patch(Circle(tuple(here[j, :2]), here[j, 4], fc=(*color[:3], 0.35), ec=color, zorder=3))
        ax.arrow(*here[j, :2], *(here[j, 2:4] * 0.5), width=0.02, color=color, zorder=3)
    ax.plot(*robot[: step + 1, :2].T, color=ROBOT_COLOR, lw=1.5)
    ax.add_patch(Circle(tuple(robot[step, :2]), robot[step, 4], fc="0.25", ec=ROBOT_COLOR, zorder=4))
    ax.add_patch(Circle(tuple(robot[step, :2]), config.sensing_range, fill=False, ls=":", ec="0.4"))
    ax.plot(*robot[0, 5:7], ls="", marker="*", ms=14, color=GOAL_COLOR, mec="black", mew=0.6, zorder=4)
    centre = (robot[0, :2] + robot[0, 5:7]) / 2
    ax.set(
        xlim=(centre[0] - 7, centre[0] + 7),
        ylim=(centre[1] - 5.5, centre[1] + 5.5),
        aspect="equal",
        xlabel="x (m)",
        ylabel="y (m)",
        title=f"{scene}, {mode}: {method} at {step * 0.25:.2f} s "
        f"({records.outcome[0]} at {records.time[0]:.2f} s)",
    )
    plt.close(fig)
    numbers = {
        "outcome": str(records.outcome[0]),
        "time": float(records.time[0]),
        "present": int(present.sum()),
        "in_range": int((present & (distance <= config.sensing_range)).sum()),
        "seen": len(seen),
    }
    return fig, numbers


def caption(numbers: dict) -> str:
    """The explorer's line under the figure."""
    return (
        f"{numbers['present']} pedestrians on the scene, {numbers['in_range']} within sensing range, "
        f"{numbers['seen']} seen (coloured); episode: {numbers['outcome']} at {numbers['time']:.2f} s"
    )


def real_crowd_explorer(scene: str = "zara1", method: str = "mibe") -> widgets.VBox:
    """Scene, test episode, method, mode and time: ``real_episode_view`` under widgets."""
    controls = {
        "scene": widgets.Dropdown(options=REAL_SCENES, value=scene, description="scene"),
        "case": widgets.IntSlider(value=0, min=0, max=19, description="test episode"),
        "method": widgets.Dropdown(options=METHODS, value=method, description="method"),
        "mode": widgets.Dropdown(options=HUMAN_MODES, value="replay", description="humans"),
        "time": widgets.FloatSlider(value=4.0, min=0.0, max=25.0, step=0.25, description="time (s)"),
    }
    controls_row(list(controls.values()))
    return slider_explorer(real_episode_view, controls, caption=caption)


def plot_real_comparison(episodes: dict[str, Any], scene: str, mode: str) -> Figure:
    """One replayed episode, one panel per method: every pedestrian's path in grey, the robot's in black.

    ``episodes`` maps a method to the ``EpisodeRecords`` of its run of the episode (``run_case``
    with ``record=True``; the crowd recorded whole).
    """
    names = list(episodes)
    cols = min(4, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.9 * rows), squeeze=False)
    for ax, name in zip(axes.flat, names, strict=False):
        records = episodes[name]
        robot, crowd = records.robot_path[0], records.human_path[0]
        for j in range(crowd.shape[1]):
            ax.plot(*crowd[:, j, :2].T, color="0.7", lw=0.8)
            here = np.flatnonzero(np.isfinite(crowd[:, j, 0]))
            if len(here):
                ax.plot(*crowd[here[-1], j, :2], "o", color="0.6", ms=3)
        ax.plot(*robot[:, :2].T, color=ROBOT_COLOR, lw=1.8)
        ax.add_patch(Circle(tuple(robot[-1, :2]), robot[-1, 4], fc="0.25", ec=ROBOT_COLOR, zorder=4))
        ax.plot(*robot[0, 5:7], ls="", marker="*", ms=11, color=GOAL_COLOR, mec="black", mew=0.6, zorder=4)
        centre = (robot[0, :2] + robot[0, 5:7]) / 2
        ax.set(xlim=(centre[0] - 6, centre[0] + 6), ylim=(centre[1] - 5, centre[1] + 5), aspect="equal")
        ax.set_title(f"{name}: {records.outcome[0]} at {records.time[0]:.2f} s", fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes.flat[len(names) :]:
        ax.axis("off")
    fig.suptitle(f"{scene}, {mode}: the same replayed crowd, every method (pedestrians grey, ends dotted)")
    fig.tight_layout()
    return fig
