"""Trajectory plots and animations of recorded episodes, in the paper's style (Figs 1b, 7, 8, 9).

The style is CrowdNav's ``traj`` render: the robot in black, each human in its own colour, paths as
lines, an agent-sized circle every whole second, time labels beside some circles, a pentagon at each
start, a square where a human reached its goal and turned to a new one, the robot's goal as a star.

Inputs are what ``mibe_lab.evaluate.run_episodes(..., record=True)`` stores per episode:
``robot_path`` ``(T + 1, 9)`` robot states ``[px, py, vx, vy, radius, gx, gy, v_pref, theta]``,
``human_path`` ``(T + 1, N, 5)`` human states ``[px, py, vx, vy, radius]`` (m, m/s) and
``turning_points``, a list of ``(step, human, x, y)``. Step ``k`` happens at time ``k * dt``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import patheffects
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.axes import Axes
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

ROBOT_COLOR = "black"
GOAL_COLOR = "tab:red"
TurningPoints = Iterable[tuple[int, int, float, float]]
TEXT_HALO = [patheffects.withStroke(linewidth=2.5, foreground="white")]


def check_paths(robot_path: Any, human_path: Any) -> tuple[np.ndarray, np.ndarray]:
    """Return both paths as float arrays, or raise ``ValueError`` naming the bad shape."""
    robot = np.asarray(robot_path, dtype=float)
    humans = np.asarray(human_path, dtype=float)
    if robot.ndim != 2 or robot.shape[1] != 9 or len(robot) == 0:
        raise ValueError(f"robot_path has shape {robot.shape}; expected (T + 1, 9) with T >= 0")
    if humans.ndim != 3 or humans.shape[2] != 5:
        raise ValueError(f"human_path has shape {humans.shape}; expected (T + 1, N, 5)")
    if len(humans) != len(robot):
        raise ValueError(
            f"robot_path has shape {robot.shape} but human_path {humans.shape}; "
            "both need the same T + 1 states"
        )
    return robot, humans


def _check_turning_points(turning_points: TurningPoints, num_humans: int) -> list[tuple]:
    points = [tuple(p) for p in turning_points]
    for p in points:
        if len(p) != 4 or not 0 <= int(p[1]) < num_humans:
            raise ValueError(
                f"turning point {p!r}; expected (step, human, x, y) with 0 <= human < {num_humans}"
            )
    return points


def human_color(index: int) -> tuple[float, float, float, float]:
    """The colour of human ``index`` (tab10, cycling past 10 humans)."""
    return plt.get_cmap("tab10")(index % 10)


def circle_steps(num_states: int, dt: float) -> np.ndarray:
    """Steps at which circles are drawn: every whole second, and the last state.

    Args:
        num_states: T + 1, the number of recorded states.
        dt: time step, s.

    Returns:
        Sorted step indices, e.g. ``[0, 4, 8, 10]`` for 11 states at dt = 0.25 s.
    """
    t = np.arange(num_states) * dt
    # isclose, not %, because k * dt carries floating-point error for dt like 0.1
    whole = np.isclose(t, np.round(t), atol=1e-6)
    whole[-1] = True
    return np.flatnonzero(whole)


def label_steps(num_states: int, dt: float, label_every: float | None) -> np.ndarray:
    """Steps whose time gets a label: positive multiples of ``label_every`` s, and the last state.

    A periodic label less than 1 s before the end is dropped: at walking speed it would overlap the
    final label.
    """
    t = np.arange(num_states) * dt
    keep = np.zeros(num_states, dtype=bool)
    if label_every:
        ratio = t / label_every
        keep = np.isclose(ratio, np.round(ratio), atol=1e-6) & (t > 0) & (t < t[-1] - 1 + 1e-9)
    keep[-1] = True
    return np.flatnonzero(keep)


def _setup_axes(ax: Axes, robot: np.ndarray, humans: np.ndarray, extent: float) -> None:
    # Limits never shrink below the 10 x 10 square so panels of one comparison line up.
    xy = np.concatenate([robot[:, :2], humans[..., :2].reshape(-1, 2), robot[:1, 5:7]])
    reach = max(extent, float(np.abs(xy).max()) + float(robot[0, 4]))
    ax.set_xlim(-reach - 0.25, reach + 0.25)
    ax.set_ylim(-reach - 0.25, reach + 0.25)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _agents(robot: np.ndarray, humans: np.ndarray) -> list[tuple[str, Any, np.ndarray, float]]:
    """(name, colour, (T + 1, 2) positions, radius) of the robot then each human."""
    agents = [("robot", ROBOT_COLOR, robot[:, :2], float(robot[0, 4]))]
    for i in range(humans.shape[1]):
        agents.append((f"human {i}", human_color(i), humans[:, i, :2], float(humans[0, i, 4])))
    return agents


def legend_handles(turning: bool = True) -> list[Line2D]:
    """Proxy artists explaining the markers (for ``ax.legend`` or ``fig.legend``)."""
    handles = [
        Line2D([], [], color=ROBOT_COLOR, label="robot"),
        Line2D([], [], color=human_color(0), label="humans"),
        Line2D([], [], ls="", marker="p", color="0.4", label="start"),
        Line2D([], [], ls="", marker="*", color=GOAL_COLOR, ms=10, label="robot goal"),
    ]
    if turning:
        handles.append(Line2D([], [], ls="", marker="s", color="0.4", label="turning point"))
    return handles


def plot_trajectory(
    robot_path: np.ndarray,
    human_path: np.ndarray,
    turning_points: TurningPoints = (),
    *,
    dt: float = 0.25,
    ax: Axes | None = None,
    title: str | None = None,
    label_every: float | None = 4.0,
    show_goal: bool = True,
    legend: bool = True,
    extent: float = 5.0,
) -> Axes:
    """Draw one episode in the paper's trajectory style.

    Args:
        robot_path: ``(T + 1, 9)`` robot states.
        human_path: ``(T + 1, N, 5)`` human states.
        turning_points: ``(step, human, x, y)`` where a human reached its goal (x, y in m).
        dt: time step, s.
        ax: axes to draw on; a new 5 x 5 in figure when None.
        title: axes title.
        label_every: label circles every this many s (None: only the final time).
        show_goal: mark the robot's goal with a star.
        legend: add a small legend of the markers.
        extent: half-width in m the axes cover at least (the paper's square is 10 m wide).

    Returns:
        The axes. Circles carry gid ``"robot"`` or ``"human i"``; labels are ``ax.texts``.
    """
    robot, humans = check_paths(robot_path, human_path)
    points = _check_turning_points(turning_points, humans.shape[1])
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 5))
    _setup_axes(ax, robot, humans, extent)
    circles, labels = circle_steps(len(robot), dt), label_steps(len(robot), dt, label_every)
    # Humans first so the robot, the subject of the figure, is drawn on top.
    for order, (name, color, xy, radius) in reversed(list(enumerate(_agents(robot, humans)))):
        z = 3 - 0.01 * order
        ax.plot(xy[:, 0], xy[:, 1], color=color, lw=1.2, zorder=z)
        for k in circles:
            ax.add_patch(
                Circle(
                    tuple(xy[k]),
                    radius,
                    facecolor=(*to_rgb(color), 0.12),
                    edgecolor=color,
                    lw=1.0,
                    zorder=z,
                    gid=name,
                )
            )
        for k in labels:
            ax.annotate(
                f"{k * dt:g}",
                tuple(xy[k]),
                xytext=(5, 5),
                textcoords="offset points",
                color=color,
                fontsize=7,
                zorder=5,
                path_effects=TEXT_HALO,
            )
        ax.plot(*xy[0], ls="", marker="p", ms=9, color=color, mec="white", mew=0.6, zorder=4)
    for _, human, x, y in points:
        ax.plot(x, y, ls="", marker="s", ms=6, color=human_color(int(human)), mec="black", mew=0.6, zorder=4)
    if show_goal:
        ax.plot(*robot[0, 5:7], ls="", marker="*", ms=14, color=GOAL_COLOR, mec="black", mew=0.6, zorder=4)
    if legend:  # below the axes, where it never hides a path
        ax.legend(
            handles=legend_handles(bool(points)),
            loc="upper center",
            fontsize=7,
            bbox_to_anchor=(0.5, -0.11),
            ncol=5,
            frameon=False,
            handlelength=1.5,
        )
    if title:
        ax.set_title(title)
    return ax


def _atomic_path(path: str | Path) -> tuple[Path, Path]:
    """The final path (parents created) and a temp sibling with the same suffix."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Keep the suffix last: writers pick the format from it.
    return path, path.with_name(f"{path.stem}.tmp{path.suffix}")


def save_trajectory_png(
    path: str | Path,
    robot_path: np.ndarray,
    human_path: np.ndarray,
    turning_points: TurningPoints = (),
    *,
    dpi: int = 150,
    **kw: Any,
) -> Path:
    """Plot an episode (``plot_trajectory`` keywords in ``kw``) and write it as a PNG atomically."""
    fig = Figure(figsize=(5, 5))  # not pyplot: nothing stays open or pops up in a notebook
    plot_trajectory(robot_path, human_path, turning_points, ax=fig.add_subplot(), **kw)
    path, tmp = _atomic_path(path)  # after plotting, so bad input leaves no empty folder
    try:
        fig.savefig(tmp, format="png", dpi=dpi, bbox_inches="tight")
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def episode_case(records: Any, index: int) -> tuple[np.ndarray, np.ndarray, list]:
    """``(robot_path, human_path, turning_points)`` of episode ``index`` of ``EpisodeRecords``."""
    return records.robot_path[index], records.human_path[index], records.turning_points[index]


def plot_comparison(
    cases: dict[str, Sequence],
    ncols: int | None = None,
    *,
    dt: float = 0.25,
    panel_size: float = 4.0,
    **kw: Any,
) -> Figure:
    """Several methods on the same test case side by side (the paper's Figs 7-9).

    Args:
        cases: method name -> ``(robot_path, human_path[, turning_points])``.
        ncols: panels per row (default: all in one row, at most 4).
        dt: time step, s.
        panel_size: width and height of one panel, inches.
        **kw: passed to ``plot_trajectory``.

    Returns:
        The figure, one axes per case, each titled "method: navigation time".
    """
    if not cases:
        raise ValueError("cases is empty; give at least one method")
    ncols = ncols or min(len(cases), 4)
    nrows = math.ceil(len(cases) / ncols)
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(panel_size * ncols, panel_size * nrows), squeeze=False, layout="compressed"
    )
    turning = False
    for ax, (name, case) in zip(axes.flat, cases.items(), strict=False):
        robot_path, human_path, *rest = case
        turning |= bool(rest and len(rest[0]))
        t_end = (len(robot_path) - 1) * dt
        plot_trajectory(
            robot_path, human_path, *rest, dt=dt, ax=ax, legend=False, title=f"{name}: {t_end:g} s", **kw
        )
    for ax in axes.flat[len(cases) :]:
        fig.delaxes(ax)
    fig.legend(handles=legend_handles(turning), loc="outside lower center", ncol=5, fontsize=8, frameon=False)
    return fig


def animate_episode(
    robot_path: np.ndarray,
    human_path: np.ndarray,
    turning_points: TurningPoints = (),
    *,
    dt: float = 0.25,
    fps: float = 8,
    extent: float = 5.0,
) -> FuncAnimation:
    """An animation of the episode, one frame per step (``T + 1`` frames).

    Frames move existing artists (trail data, circle centres, the clock) instead of redrawing.

    Args:
        robot_path: ``(T + 1, 9)`` robot states.
        human_path: ``(T + 1, N, 5)`` human states.
        turning_points: ``(step, human, x, y)``; each square appears at its step.
        dt: time step, s.
        fps: playback frames per second (dt = 0.25 s at 8 fps plays at twice real time).
        extent: half-width in m the axes cover at least.

    Returns:
        The animation; show it with ``animation_html`` or write it with ``save_gif``.
    """
    robot, humans = check_paths(robot_path, human_path)
    points = _check_turning_points(turning_points, humans.shape[1])
    fig = Figure(figsize=(5, 5), dpi=80, layout="compressed")  # not pyplot: no stray copy shown
    ax = fig.add_subplot()
    _setup_axes(ax, robot, humans, extent)
    agents = _agents(robot, humans)
    trails, bodies = [], []
    for z, (_, color, xy, radius) in enumerate(agents):
        trails.append(ax.plot([], [], color=color, lw=1.2, zorder=3 - 0.01 * z)[0])
        bodies.append(
            ax.add_patch(
                Circle(
                    tuple(xy[0]),
                    radius,
                    facecolor=(*to_rgb(color), 0.35),
                    edgecolor=color,
                    zorder=3 - 0.01 * z,
                )
            )
        )
        ax.plot(*xy[0], ls="", marker="p", ms=9, color=color, mec="white", mew=0.6, zorder=4)
    ax.plot(*robot[0, 5:7], ls="", marker="*", ms=14, color=GOAL_COLOR, mec="black", zorder=4)
    squares = [
        (
            int(step),
            ax.plot(
                x,
                y,
                ls="",
                marker="s",
                ms=6,
                color=human_color(int(h)),
                mec="black",
                mew=0.6,
                zorder=4,
                visible=False,
            )[0],
        )
        for step, h, x, y in points
    ]
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)

    def update(k: int) -> list:
        for trail, body, (_, _, xy, _) in zip(trails, bodies, agents, strict=True):
            trail.set_data(xy[: k + 1, 0], xy[: k + 1, 1])
            body.set_center(tuple(xy[k]))
        for step, square in squares:
            square.set_visible(step <= k)
        clock.set_text(f"t = {k * dt:.2f} s")
        return [*trails, *bodies, *(s for _, s in squares), clock]

    return FuncAnimation(fig, update, frames=len(robot), interval=1000 / fps, blit=False)


def animation_html(anim: FuncAnimation) -> str:
    """HTML + JavaScript player of the animation, for ``IPython.display.HTML`` in notebooks.

    Uses ``to_jshtml`` (frames embedded as PNGs) because it needs no ffmpeg, which the lab machines
    lack; ``to_html5_video`` would fail there.
    """
    return anim.to_jshtml()


def save_gif(anim: FuncAnimation, path: str | Path, *, fps: float = 8, dpi: int = 80) -> Path:
    """Write the animation as a GIF with Pillow (no ffmpeg needed), atomically.

    Args:
        anim: an animation from ``animate_episode``.
        path: where to write, parent folders created.
        fps: GIF frame rate (the default matches ``animate_episode``'s).
        dpi: resolution; 80 dpi keeps a 25 s episode at a few MB.
    """
    path, tmp = _atomic_path(path)
    try:
        anim.save(tmp, writer=PillowWriter(fps=fps), dpi=dpi)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
