"""Graph attention in pictures (notebook 06, eq. 9-11; notebook 07's layers), and its explorer.

The weights come from the caller's ``attention(robot, humans)``; this module only draws them.
"""

from __future__ import annotations

from collections.abc import Callable

import ipywidgets as widgets
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from mibe_lab.viz.explorer import draw_scene, moved_robot, slider, slider_explorer
from mibe_lab.viz.trajectories import GOAL_COLOR


def plot_attention(
    ax: Axes, robot: np.ndarray, humans: np.ndarray, weights: np.ndarray, *, extent: float = 5.0
) -> None:
    """Edges from the robot to every human with width and opacity growing with ``chi_0n``.

    ``weights`` is the robot's row ``(N + 1,)`` of eq. 10 (node 0 = the robot, its self-loop).
    """
    draw_scene(ax, robot, humans, extent=extent)
    for n, w in enumerate(weights[1:]):
        offset = humans[n, :2] - robot[:2]
        length = max(float(np.hypot(*offset)), 1e-12)
        end = humans[n, :2] - humans[n, 4] * offset / length  # stop at the human's edge
        ax.plot(
            *np.stack([robot[:2], end]).T,
            color=GOAL_COLOR,
            lw=0.5 + 8 * w,
            alpha=0.15 + 0.85 * w,
            solid_capstyle="butt",
            zorder=2,
        )
        ax.annotate(
            f"{w:.2f}",
            robot[:2] + 0.6 * offset,
            xytext=(4, 4),
            textcoords="offset points",
            fontsize=8,
            color=GOAL_COLOR,
            zorder=6,
        )
    ax.annotate(
        f"self {weights[0]:.2f}",
        robot[:2],
        xytext=(0, -16),
        textcoords="offset points",
        ha="center",
        fontsize=8,
        zorder=6,
    )


def attention_view(
    attention: Callable[[np.ndarray, np.ndarray], np.ndarray],
    robot: np.ndarray,
    humans: np.ndarray,
    *,
    x: float | None = None,
    y: float | None = None,
    extent: float = 5.0,
) -> tuple[Figure, dict]:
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
    robot = moved_robot(robot, x, y)
    weights = np.asarray(attention(robot[None], humans[None]), dtype=float)
    fig = Figure(figsize=(10, 4.4), layout="constrained")
    ax, matrix = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    plot_attention(ax, robot, humans, weights[0], extent=extent)
    ax.set_title(r"robot's attention $\chi_{0,n}$ (eq. 10)")
    image = matrix.imshow(weights, cmap="Reds", vmin=0, vmax=1)
    names = ["robot", *(str(n) for n in range(1, len(humans) + 1))]
    matrix.set(
        xticks=range(len(names)),
        yticks=range(len(names)),
        xticklabels=names,
        yticklabels=names,
        xlabel="neighbour n",
        ylabel="node m",
        title=r"all weights $\chi_{m,n}$ (rows sum to 1)",
    )
    fig.colorbar(image, ax=matrix, shrink=0.8)
    return fig, {"weights": weights}


def attention_explorer(
    attention: Callable[[np.ndarray, np.ndarray], np.ndarray],
    robot: np.ndarray,
    humans: np.ndarray,
    extent: float = 5.0,
) -> widgets.VBox:
    """Sliders over the robot position for ``attention_view``."""
    controls = {
        "x": slider(-extent, extent, float(robot[0]), 0.1, "robot x"),
        "y": slider(-extent, extent, float(robot[1]), 0.1, "robot y"),
    }
    return slider_explorer(
        attention_view, controls, attention=attention, robot=robot, humans=humans, extent=extent
    )
