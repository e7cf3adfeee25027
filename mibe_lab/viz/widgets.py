"""Interactive explorers of notebooks 02-06 and the figures they draw.

Every explorer is a row of ``ipywidgets`` sliders around a plain *view* function: parameter values
in, ``(figure, numbers)`` out, where ``numbers`` is a dict of what the figure draws (tested against
the library in ``tests/viz/test_widgets.py``). Views compute nothing of their own: forces, rewards,
grids and attention come from ``mibe_lab.inductive_bias``; this module only lays them out.

Scenes are one episode's world state: ``robot`` ``(9,)`` and ``humans`` ``(N, 5)`` (``frames``
layouts, m and m/s). Figures are ``matplotlib.figure.Figure`` objects, not pyplot ones, so nothing
is shown twice in a notebook and nothing stays open in tests.

Every explorer lays its controls out with ``controls_row``: each label shown whole, each slider
track ``CONTROL_WIDTH`` less its label and readout, sliders that recompute only when released
(``continuous_update=False``). ``tests/browser`` checks all of it in JupyterLab.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import ipywidgets as widgets
import numpy as np
from IPython.display import display
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Wedge

from mibe_lab.config import RewardConfig
from mibe_lab.frames import goal_heading, robot_centric
from mibe_lab.inductive_bias.angular_grid import angular_grid
from mibe_lab.inductive_bias.apf import direction_reward, resultant_force
from mibe_lab.inductive_bias.rewards import episode_reward_terms
from mibe_lab.sim.actions import holonomic_headings
from mibe_lab.viz.trajectories import GOAL_COLOR, ROBOT_COLOR, human_color

REWARD_KINDS_SHOWN = ("mibe", "crowdnav", "sg_dqn")
"""Rewards compared in notebook 03: the paper's and its two baselines'."""


def draw_scene(ax: Axes, robot: np.ndarray, humans: np.ndarray, *, extent: float = 5.0) -> None:
    """Robot (black), humans (tab10, numbered from 1 as graph nodes) and the goal (star) on ``ax``."""
    for i, (px, py, _, _, radius) in enumerate(humans):
        ax.add_patch(Circle((px, py), radius, fc=(*human_color(i)[:3], 0.3), ec=human_color(i), zorder=3))
        ax.annotate(str(i + 1), (px, py), ha="center", va="center", fontsize=8, zorder=6)
    ax.add_patch(Circle(tuple(robot[:2]), robot[4], fc="0.25", ec=ROBOT_COLOR, zorder=4))
    ax.plot(*robot[5:7], ls="", marker="*", ms=14, color=GOAL_COLOR, mec="black", mew=0.6, zorder=4)
    ax.set(xlim=(-extent, extent), ylim=(-extent, extent), aspect="equal", xlabel="x (m)",
           ylabel="y (m)")


def _moved(robot: np.ndarray, x: float | None, y: float | None) -> np.ndarray:
    """A copy of ``robot`` at ``(x, y)``; None keeps that coordinate."""
    moved = np.array(robot, dtype=float)
    moved[:2] = moved[0] if x is None else x, moved[1] if y is None else y
    return moved


# --- APF and the direction reward (eq. 12-17) ---------------------------------------------------

def force_field(config: RewardConfig, robot: np.ndarray, humans: np.ndarray, *,
                extent: float = 5.0, points: int = 21) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 16 with the robot placed at every point of a ``points x points`` grid.

    Returns:
        ``(xs (P,), ys (P,), force (P, P, 2))``; ``force[j, k]`` acts on a robot at
        ``(xs[k], ys[j])`` (same goal and radius), world axes.
    """
    xs = ys = np.linspace(-extent, extent, points)
    gx, gy = np.meshgrid(xs, ys)
    robots = np.repeat(np.asarray(robot, float)[None], gx.size, 0)
    robots[:, 0], robots[:, 1] = gx.ravel(), gy.ravel()
    crowd = np.repeat(np.asarray(humans, float)[None], gx.size, 0)
    force = resultant_force(robots, crowd, delta=config.delta, phi=config.phi, d_huma=config.d_huma)
    return xs, ys, force.reshape(points, points, 2)


def heading_rewards(config: RewardConfig, robot: np.ndarray,
                    humans: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 17 for a step at ``v_pref`` along each of the 16 world headings of the action set.

    Returns:
        ``(headings (16,) rad, rewards (16,))``.
    """
    headings = holonomic_headings()
    before = np.repeat(np.asarray(robot, float)[None], len(headings), 0)
    after = before.copy()
    after[:, 2], after[:, 3] = before[:, 7] * np.cos(headings), before[:, 7] * np.sin(headings)
    after[:, 8] = headings
    crowd = np.repeat(np.asarray(humans, float)[None], len(headings), 0)
    return headings, direction_reward(config, before, crowd, after)


def apf_view(robot: np.ndarray, humans: np.ndarray, *, delta: float = 1.0, phi: float = 1.0,
             d_huma: float = 3.0, zeta: float = 0.1, x: float | None = None, y: float | None = None,
             extent: float = 5.0) -> tuple[Figure, dict[str, Any]]:
    """The force field around the crowd (quiver) and the direction reward of the 16 headings.

    Args:
        robot: ``(9,)`` robot state.
        humans: ``(N, 5)`` human states.
        delta: attractive constant (eq. 12).
        phi: repulsive constant (eq. 13).
        d_huma: influence radius (surface distance), m (eq. 13).
        zeta: direction reward weight (eq. 17).
        x: robot x position, m (default: where it is).
        y: robot y position, m (default: where it is).
        extent: half-width of the drawn square, m.

    Returns:
        The figure and ``{"force" (2,), "theta_resu" rad, "headings" (16,), "rewards" (16,)}`` at
        the robot.
    """
    config = RewardConfig(delta=delta, phi=phi, d_huma=d_huma, zeta=zeta)
    robot = _moved(robot, x, y)
    force = resultant_force(robot[None], humans[None], delta=delta, phi=phi, d_huma=d_huma)[0]
    headings, rewards = heading_rewards(config, robot, humans)
    fig = Figure(figsize=(9, 4.1), layout="constrained")
    ax = fig.add_subplot(1, 2, 1)
    xs, ys, field = force_field(config, robot, humans, extent=extent)
    gx, gy = np.meshgrid(xs, ys)  # hide points where a robot would overlap a human
    gap = np.hypot(gx[..., None] - humans[:, 0], gy[..., None] - humans[:, 1]) - humans[:, 4] - robot[4]
    norm = np.where(gap.min(-1) > 0, np.linalg.norm(field, axis=-1).clip(1e-12), np.nan)
    quiver = ax.quiver(xs, ys, field[..., 0] / norm, field[..., 1] / norm, np.log10(norm),
                       cmap="viridis", pivot="mid", scale=28, width=0.004)
    fig.colorbar(quiver, ax=ax, label=r"$\log_{10}|F_{resu}|$", shrink=0.8)
    for i, (px, py, *_) in enumerate(humans):  # the influence disc (surface distance d_huma)
        reach = d_huma + humans[i, 4] + robot[4]
        ax.add_patch(Circle((px, py), reach, fill=False, ls=":", ec=human_color(i), lw=0.8))
    draw_scene(ax, robot, humans, extent=extent)
    theta = float(np.arctan2(force[1], force[0]))
    ax.annotate("", xy=robot[:2] + 1.2 * np.array([np.cos(theta), np.sin(theta)]), xytext=robot[:2],
                arrowprops={"arrowstyle": "-|>", "color": GOAL_COLOR, "lw": 2}, zorder=7)
    ax.set_title(r"direction of $F_{resu}$ (eq. 16) at every robot position")
    polar = fig.add_subplot(1, 2, 2, projection="polar")
    polar.bar(headings, zeta + rewards, width=2 * np.pi / len(headings) * 0.85,
              color=[human_color(0)] * len(headings), alpha=0.75)
    polar.plot([theta, theta], [0, zeta], color=GOAL_COLOR, lw=2, label=r"$\theta_{resu}$")
    polar.set_ylim(0, zeta)
    polar.set_yticks([zeta / 2, zeta], [rf"$-{zeta / 2:g}$", "0"], fontsize=7)
    polar.set_rlabel_position(247.5)
    polar.set_title(r"$r_{dire}$ of each heading (eq. 17; longer = better)", pad=18)
    polar.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.1), fontsize=8)
    return fig, {"force": force, "theta_resu": theta, "headings": headings, "rewards": rewards}


CONTROL_WIDTH = "330px"
"""Width of one slider in an explorer: the longest label (``"human (0-based)"``, 112 px in
JupyterLab's font) plus the readout leaves a track of at least 120 px."""


def controls_row(controls: list[widgets.Widget]) -> widgets.HBox:
    """The explorers' row of controls, wrapping onto more lines where the notebook is narrow.

    Sliders get ``CONTROL_WIDTH``, a label as wide as its text (``description_width: initial``;
    the default 80 px cuts ``"heading (deg)"`` to ``"heading (..."``) and ``continuous_update=False``
    (a redraw takes up to seconds; a drag would queue one per value passed); check boxes lose the
    indent that would make each as wide as a slider and squeeze the sliders' tracks. The widgets
    are changed in place.
    """
    for control in controls:
        if isinstance(control, widgets.Checkbox):
            control.indent = False
            control.layout.width = "auto"
            control.layout.margin = "2px 16px 2px 2px"  # apart from the next control's label
        elif isinstance(control, (widgets.FloatSlider, widgets.IntSlider)):
            control.continuous_update = False
            control.style.description_width = "initial"
            control.layout.width = CONTROL_WIDTH
    return widgets.HBox(list(controls), layout={"flex_flow": "row wrap"})


def _slider(low: float, high: float, value: float, step: float, label: str) -> widgets.FloatSlider:
    return widgets.FloatSlider(value=value, min=low, max=high, step=step, description=label,
                               continuous_update=False)


def slider_explorer(view: Callable[..., tuple[Figure, dict]], controls: dict[str, widgets.Widget],
              **fixed: Any) -> widgets.VBox:
    """Sliders in a row (``controls_row``) above an output that shows ``view(**fixed, **slider values)``."""
    out = widgets.Output()

    def update(_: Any = None) -> None:
        with out:
            out.clear_output(wait=True)
            display(view(**fixed, **{k: w.value for k, w in controls.items()})[0])

    row = controls_row(list(controls.values()))
    for control in controls.values():
        control.observe(update, "value")
    update()
    return widgets.VBox([row, out])


def apf_explorer(robot: np.ndarray, humans: np.ndarray, extent: float = 5.0) -> widgets.VBox:
    """Sliders over delta, phi, d_huma, zeta and the robot position for ``apf_view``."""
    controls = {"delta": _slider(0.0, 3.0, 1.0, 0.1, "delta"), "phi": _slider(0.0, 3.0, 1.0, 0.1, "phi"),
                "d_huma": _slider(0.5, 5.0, 3.0, 0.1, "d_huma (m)"),
                "zeta": _slider(0.01, 0.5, 0.1, 0.01, "zeta"),
                "x": _slider(-extent, extent, float(robot[0]), 0.1, "robot x"),
                "y": _slider(-extent, extent, float(robot[1]), 0.1, "robot y")}
    return slider_explorer(apf_view, controls, robot=robot, humans=humans, extent=extent)


# --- the reward system (eq. 18-24) --------------------------------------------------------------

def reward_view(records: Any, *, episode: int = 0, zeta: float = 0.1, vartheta: float = 0.1,
                tau: float = -0.25, d_safe: float = 0.2, dt: float = 0.25) -> tuple[Figure, dict]:
    """The MIBE terms along one recorded episode, and the three rewards' totals on the same steps.

    Args:
        records: ``EpisodeRecords`` with paths (``run_episodes(..., record=True)``).
        episode: which episode.
        zeta: direction reward weight (eq. 17).
        vartheta: progress scale (eq. 18).
        tau: collision penalty (eq. 20).
        d_safe: safety distance, m (eq. 22; every kind uses it).
        dt: time step, s.

    Returns:
        The figure and ``{"terms": MIBE's {term: (T,)}, "returns": {kind: undiscounted sum}}``.
    """
    timed_out = records.outcome[episode] == "timeout"
    paths = records.robot_path[episode], records.human_path[episode]
    base = RewardConfig(zeta=zeta, vartheta=vartheta, tau=tau, d_safe=d_safe)
    by_kind = {kind: episode_reward_terms(dataclasses.replace(base, kind=kind), *paths, dt,
                                          timed_out=timed_out) for kind in REWARD_KINDS_SHOWN}
    t = dt * np.arange(1, len(paths[0]))
    fig = Figure(figsize=(10, 3.6), layout="constrained")
    ax, cmp = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for term in ("direction", "goal", "collision", "safety"):
        ax.plot(t, by_kind["mibe"][term], lw=1.2, label=term)
    ax.plot(t, by_kind["mibe"]["total"], "k", lw=2, label="total (eq. 24)")
    ax.set(xlabel="time (s)", ylabel="reward per step",
           title=f"MIBE terms, episode {episode} ({records.outcome[episode]})")
    for kind, terms in by_kind.items():
        cmp.plot(t, terms["total"], lw=1.5, label=kind)
    cmp.set(xlabel="time (s)", title="total reward of the three systems on the same steps")
    for a in (ax, cmp):
        a.axhline(0, color="0.6", lw=0.6)
        a.legend(fontsize=8)
    returns = {kind: float(terms["total"].sum()) for kind, terms in by_kind.items()}
    return fig, {"terms": by_kind["mibe"], "returns": returns}


def reward_explorer(records: Any, dt: float = 0.25) -> widgets.VBox:
    """Sliders over the episode and the MIBE constants for ``reward_view``."""
    controls = {"episode": widgets.IntSlider(0, 0, len(records.outcome) - 1, description="episode",
                                             continuous_update=False),
                "zeta": _slider(0.0, 0.5, 0.1, 0.01, "zeta"),
                "vartheta": _slider(0.0, 1.0, 0.1, 0.05, "vartheta"),
                "tau": _slider(-1.0, 0.0, -0.25, 0.05, "tau"),
                "d_safe": _slider(0.05, 0.5, 0.2, 0.05, "d_safe (m)")}
    return slider_explorer(reward_view, controls, records=records, dt=dt)


# --- the angular pedestrian grid (eq. 5-6) ------------------------------------------------------

def angular_grid_view(robot: np.ndarray, humans: np.ndarray, *, human: int = 0, sectors: int = 12,
                      radius: float = 3.0, extent: float = 5.0) -> tuple[Figure, dict]:
    """The paper's Fig. 3 over the scene: the APG of ``human`` (0-based) and its vector.

    Sector 0 starts along the robot's goal direction (the robot-centric x-axis the grid is computed
    in); each wedge is shaded by how close its nearest neighbour is, and an arc marks ``I_{i,u}``.

    Returns:
        The figure and ``{"grid": (U,) I_i, "sector_start": world angle of sector 0, rad}``.
    """
    positions = robot_centric(robot[None], humans[None])[1][..., :2]
    grid = angular_grid(positions, sectors=sectors, radius=radius)[0, human]
    start = float(goal_heading(robot[None])[0])
    fig = Figure(figsize=(10, 4.4), layout="constrained")
    ax, bars = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    centre, width = humans[human, :2], 360.0 / sectors
    for u, value in enumerate(grid):
        a0 = np.degrees(start) + u * width
        closeness = 0.15 + 0.6 * (1 - value / radius) if value < radius else 0.0
        ax.add_patch(Wedge(centre, radius, a0, a0 + width, fc=(*human_color(human)[:3], closeness),
                           ec="0.5", lw=0.5, zorder=2))
        if value < radius:
            ax.add_patch(Wedge(centre, value, a0, a0 + width, width=0.001, ec="k", lw=1.5, zorder=5))
    for j in range(len(humans)):
        if j != human:
            ax.plot(*np.stack([centre, humans[j, :2]]).T, ":", color="0.4", lw=0.8, zorder=2)
    draw_scene(ax, robot, humans, extent=extent)
    mid = start + np.pi / sectors
    ax.annotate("u=0", centre + 0.8 * radius * np.array([np.cos(mid), np.sin(mid)]), ha="center",
                va="center", fontsize=7, color="0.3", zorder=6)
    ax.set_title(f"APG of human {human + 1} (U = {sectors}, $d_{{huma}}$ = {radius:g} m)")
    bars.bar(np.arange(sectors), grid, color=human_color(human))
    bars.axhline(radius, color="0.5", ls="--", lw=0.8)
    bars.set(xlabel="sector u (0 = goal direction, counter-clockwise)", ylabel=r"$I_{i,u}$ (m)",
             title=rf"the vector $I_{{{human + 1}}}$ appended to the human's state", ylim=(0, radius * 1.05))
    return fig, {"grid": grid, "sector_start": start}


def angular_grid_explorer(robot: np.ndarray, humans: np.ndarray) -> widgets.VBox:
    """Sliders over U, d_huma and the human for ``angular_grid_view``."""
    controls = {"human": widgets.IntSlider(0, 0, len(humans) - 1, description="human (0-based)",
                                           continuous_update=False),
                "sectors": widgets.IntSlider(12, 4, 24, description="U", continuous_update=False),
                "radius": _slider(1.0, 6.0, 3.0, 0.25, "d_huma (m)")}
    return slider_explorer(angular_grid_view, controls, robot=robot, humans=humans)


# --- graph attention (eq. 9-11) -----------------------------------------------------------------

def plot_attention(ax: Axes, robot: np.ndarray, humans: np.ndarray, weights: np.ndarray, *,
                   extent: float = 5.0) -> None:
    """Edges from the robot to every human with width and opacity growing with ``chi_0n``.

    ``weights`` is the robot's row ``(N + 1,)`` of eq. 10 (node 0 = the robot, its self-loop).
    """
    draw_scene(ax, robot, humans, extent=extent)
    for n, w in enumerate(weights[1:]):
        offset = humans[n, :2] - robot[:2]
        length = max(float(np.hypot(*offset)), 1e-12)
        end = humans[n, :2] - humans[n, 4] * offset / length  # stop at the human's edge
        ax.plot(*np.stack([robot[:2], end]).T, color=GOAL_COLOR, lw=0.5 + 8 * w, alpha=0.15 + 0.85 * w,
                solid_capstyle="butt", zorder=2)
        ax.annotate(f"{w:.2f}", robot[:2] + 0.6 * offset, xytext=(4, 4), textcoords="offset points",
                    fontsize=8, color=GOAL_COLOR, zorder=6)
    ax.annotate(f"self {weights[0]:.2f}", robot[:2], xytext=(0, -16), textcoords="offset points",
                ha="center", fontsize=8, zorder=6)


def attention_view(attention: Callable[[np.ndarray, np.ndarray], np.ndarray], robot: np.ndarray,
                   humans: np.ndarray, *, x: float | None = None, y: float | None = None,
                   extent: float = 5.0) -> tuple[Figure, dict]:
    """The robot's attention over the scene with the robot moved to ``(x, y)``.

    Args:
        attention: ``(robot (1, 9), humans (1, N, 5)) -> (N + 1, N + 1)`` weights of eq. 10 (e.g.
            one layer of ``GraphAttention`` after ``TemporalModule``).
        robot: ``(9,)`` robot state.
        humans: ``(N, 5)`` human states.
        x: robot x position, m (default: where it is).
        y: robot y position, m (default: where it is).
        extent: half-width of the drawn square, m.

    Returns:
        The figure (scene with the robot's edges, and the full matrix) and ``{"weights": (N + 1,
        N + 1)}``.
    """
    robot = _moved(robot, x, y)
    weights = np.asarray(attention(robot[None], humans[None]), dtype=float)
    fig = Figure(figsize=(10, 4.4), layout="constrained")
    ax, matrix = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    plot_attention(ax, robot, humans, weights[0], extent=extent)
    ax.set_title(r"robot's attention $\chi_{0,n}$ (eq. 10)")
    image = matrix.imshow(weights, cmap="Reds", vmin=0, vmax=1)
    names = ["robot", *(str(n) for n in range(1, len(humans) + 1))]
    matrix.set(xticks=range(len(names)), yticks=range(len(names)), xticklabels=names,
               yticklabels=names, xlabel="neighbour n", ylabel="node m",
               title=r"all weights $\chi_{m,n}$ (rows sum to 1)")
    fig.colorbar(image, ax=matrix, shrink=0.8)
    return fig, {"weights": weights}


def attention_explorer(attention: Callable[[np.ndarray, np.ndarray], np.ndarray], robot: np.ndarray,
                       humans: np.ndarray, extent: float = 5.0) -> widgets.VBox:
    """Sliders over the robot position for ``attention_view``."""
    controls = {"x": _slider(-extent, extent, float(robot[0]), 0.1, "robot x"),
                "y": _slider(-extent, extent, float(robot[1]), 0.1, "robot y")}
    return slider_explorer(attention_view, controls, attention=attention, robot=robot, humans=humans,
                     extent=extent)
