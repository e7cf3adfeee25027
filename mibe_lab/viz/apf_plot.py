"""The APF and its direction reward in pictures (notebook 02, eq. 12-17), and their explorer.

Nothing is computed here: forces and rewards come from ``mibe_lab.inductive_bias.apf``.
"""

from __future__ import annotations

from typing import Any

import ipywidgets as widgets
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from mibe_lab.config import RewardConfig
from mibe_lab.inductive_bias.apf import direction_reward, resultant_force
from mibe_lab.sim.actions import holonomic_headings
from mibe_lab.viz.explorer import draw_scene, moved_robot, slider, slider_explorer
from mibe_lab.viz.trajectories import GOAL_COLOR, human_color


def force_field(
    config: RewardConfig, robot: np.ndarray, humans: np.ndarray, *, extent: float = 5.0, points: int = 21
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def heading_rewards(
    config: RewardConfig, robot: np.ndarray, humans: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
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


def apf_view(
    robot: np.ndarray,
    humans: np.ndarray,
    *,
    delta: float = 1.0,
    phi: float = 1.0,
    d_huma: float = 3.0,
    zeta: float = 0.1,
    x: float | None = None,
    y: float | None = None,
    extent: float = 5.0,
) -> tuple[Figure, dict[str, Any]]:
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
    robot = moved_robot(robot, x, y)
    force = resultant_force(robot[None], humans[None], delta=delta, phi=phi, d_huma=d_huma)[0]
    headings, rewards = heading_rewards(config, robot, humans)
    fig = Figure(figsize=(9, 4.1), layout="constrained")
    ax = fig.add_subplot(1, 2, 1)
    xs, ys, field = force_field(config, robot, humans, extent=extent)
    gx, gy = np.meshgrid(xs, ys)  # hide points where a robot would overlap a human
    gap = np.hypot(gx[..., None] - humans[:, 0], gy[..., None] - humans[:, 1]) - humans[:, 4] - robot[4]
    norm = np.where(gap.min(-1) > 0, np.linalg.norm(field, axis=-1).clip(1e-12), np.nan)
    quiver = ax.quiver(
        xs,
        ys,
        field[..., 0] / norm,
        field[..., 1] / norm,
        np.log10(norm),
        cmap="viridis",
        pivot="mid",
        scale=28,
        width=0.004,
    )
    fig.colorbar(quiver, ax=ax, label=r"$\log_{10}|F_{resu}|$", shrink=0.8)
    for i, (px, py, *_) in enumerate(humans):  # the influence disc (surface distance d_huma)
        reach = d_huma + humans[i, 4] + robot[4]
        ax.add_patch(Circle((px, py), reach, fill=False, ls=":", ec=human_color(i), lw=0.8))
    draw_scene(ax, robot, humans, extent=extent)
    theta = float(np.arctan2(force[1], force[0]))
    ax.annotate(
        "",
        xy=robot[:2] + 1.2 * np.array([np.cos(theta), np.sin(theta)]),
        xytext=robot[:2],
        arrowprops={"arrowstyle": "-|>", "color": GOAL_COLOR, "lw": 2},
        zorder=7,
    )
    ax.set_title(r"direction of $F_{resu}$ (eq. 16) at every robot position")
    polar = fig.add_subplot(1, 2, 2, projection="polar")
    polar.bar(
        headings,
        zeta + rewards,
        width=2 * np.pi / len(headings) * 0.85,
        color=[human_color(0)] * len(headings),
        alpha=0.75,
    )
    polar.plot([theta, theta], [0, zeta], color=GOAL_COLOR, lw=2, label=r"$\theta_{resu}$")
    polar.set_ylim(0, zeta)
    polar.set_yticks([zeta / 2, zeta], [rf"$-{zeta / 2:g}$", "0"], fontsize=7)
    polar.set_rlabel_position(247.5)
    polar.set_title(r"$r_{dire}$ of each heading (eq. 17; longer = better)", pad=18)
    polar.legend(loc="lower left", bbox_to_anchor=(-0.1, -0.1), fontsize=8)
    return fig, {"force": force, "theta_resu": theta, "headings": headings, "rewards": rewards}


def apf_explorer(robot: np.ndarray, humans: np.ndarray, extent: float = 5.0) -> widgets.VBox:
    """Sliders over delta, phi, d_huma, zeta and the robot position for ``apf_view``."""
    controls = {
        "delta": slider(0.0, 3.0, 1.0, 0.1, "delta"),
        "phi": slider(0.0, 3.0, 1.0, 0.1, "phi"),
        "d_huma": slider(0.5, 5.0, 3.0, 0.1, "d_huma (m)"),
        "zeta": slider(0.01, 0.5, 0.1, 0.01, "zeta"),
        "x": slider(-extent, extent, float(robot[0]), 0.1, "robot x"),
        "y": slider(-extent, extent, float(robot[1]), 0.1, "robot y"),
    }
    return slider_explorer(apf_view, controls, robot=robot, humans=humans, extent=extent)
