"""The angular pedestrian grid in pictures (notebook 04, eq. 5-6; the paper's Fig. 3), and its explorer.

The grid comes from ``mibe_lab.inductive_bias.angular_grid``.
"""

from __future__ import annotations

from typing import Any

import ipywidgets as widgets
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Wedge

from mibe_lab.inductive_bias.angular_grid import angular_grid
from mibe_lab.state import goal_heading, robot_centric
from mibe_lab.viz.explorer import draw_scene, slider, slider_explorer
from mibe_lab.viz.trajectories import human_color


def angular_grid_view(
    robot: np.ndarray,
    humans: np.ndarray,
    *,
    human: int = 0,
    sectors: int = 12,
    radius: float = 3.0,
    extent: float = 5.0,
) -> tuple[Figure, dict]:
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
        ax.add_patch(
            Wedge(
                centre,
                radius,
                a0,
                a0 + width,
                fc=(*human_color(human)[:3], closeness),
                ec="0.5",
                lw=0.5,
                zorder=2,
            )
        )
        if value < radius:
            ax.add_patch(Wedge(centre, value, a0, a0 + width, width=0.001, ec="k", lw=1.5, zorder=5))
    for j in range(len(humans)):
        if j != human:
            ax.plot(*np.stack([centre, humans[j, :2]]).T, ":", color="0.4", lw=0.8, zorder=2)
    draw_scene(ax, robot, humans, extent=extent)
    mid = start + np.pi / sectors
    ax.annotate(
        "u=0",
        centre + 0.8 * radius * np.array([np.cos(mid), np.sin(mid)]),
        ha="center",
        va="center",
        fontsize=7,
        color="0.3",
        zorder=6,
    )
    ax.set_title(f"APG of human {human + 1} (U = {sectors}, $d_{{huma}}$ = {radius:g} m)")
    bars.bar(np.arange(sectors), grid, color=human_color(human))
    bars.axhline(radius, color="0.5", ls="--", lw=0.8)
    bars.set(
        xlabel="sector u (0 = goal direction, counter-clockwise)",
        ylabel=r"$I_{i,u}$ (m)",
        title=rf"the vector $I_{{{human + 1}}}$ appended to the human's state",
        ylim=(0, radius * 1.05),
    )
    return fig, {"grid": grid, "sector_start": start}


def angular_grid_explorer(robot: np.ndarray, humans: np.ndarray) -> widgets.VBox:
    """Sliders over U, d_huma and the human for ``angular_grid_view``.

    The human slider counts from 1, as the lesson's text and printouts do (``human = 1`` is row 0).
    """

    def view(*, human: int, **kwargs: Any) -> tuple[Figure, dict]:
        return angular_grid_view(human=human - 1, **kwargs)

    controls = {
        "human": widgets.IntSlider(1, 1, len(humans), description="human", continuous_update=False),
        "sectors": widgets.IntSlider(12, 4, 24, description="U", continuous_update=False),
        "radius": slider(1.0, 6.0, 3.0, 0.25, "d_huma (m)"),
    }
    return slider_explorer(view, controls, robot=robot, humans=humans)
