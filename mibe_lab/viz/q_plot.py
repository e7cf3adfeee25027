"""81 Q values of one decision as a polar heat map.

Rings are the 5 speeds (stop in the centre), the angle is the heading in the robot frame (the goal
straight up); index ``1 + 16 k + j`` is speed ``k`` and heading ``j`` (``mibe_lab.sim.actions``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import Normalize

from mibe_lab.sim.actions import NUM_HEADINGS, NUM_SPEEDS, speeds
from mibe_lab.viz.tree_plot import PATH_COLOR, TEXT_HALO, VALUE_CMAP, check_ax


def q_grid(q: Any) -> tuple[float, np.ndarray]:
    """81 Q values -> ``(stop, (5 speeds, 16 headings) grid)``; index ``1 + 16 k + j``."""
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (1 + NUM_SPEEDS * NUM_HEADINGS,):
        raise ValueError(f"q has shape {q.shape}; expected (81,)")
    return float(q[0]), q[1:].reshape(NUM_SPEEDS, NUM_HEADINGS)


def _action_polar_xy(action: int) -> tuple[float, float]:
    """Where an action sits in ``plot_q_polar``: (angle, ring centre)."""
    if action == 0:
        return 0.0, 0.0
    k, j = divmod(int(action) - 1, NUM_HEADINGS)
    return 2 * np.pi * j / NUM_HEADINGS, k + 1.5


def plot_q_polar(
    q: Any,
    ax: Axes | None = None,
    *,
    chosen: int | None = None,
    expanded: Any = (),
    v_pref: float = 1.0,
    title: str | None = None,
    colorbar: bool = True,
) -> Axes:
    """81 Q values as a polar heat map: rings = speeds (stop in the centre), angle = heading.

    Headings are robot-centric (``mibe_lab.nets.base``): 0 is the goal direction, drawn straight
    up, and angles grow counter-clockwise, as in a scene whose goal is up.

    Args:
        q: ``(81,)`` values (numpy or torch).
        ax: polar axes; a new figure when None.
        chosen: action to ring in red (e.g. the planner's choice); the argmax of ``q`` gets a white
            star (say so in the title: there is no legend).
        expanded: actions to mark with small black dots (e.g. the root's top-w).
        v_pref: preferred speed, m/s (ring labels).
        title: axes title.
        colorbar: add a colour bar.

    Returns:
        The polar axes; the heat map is ``ax.collections[0]`` with rows = stop then the 5 speeds.
    """
    stop, grid = q_grid(q)
    ax = check_ax(ax, (4.5, 4.5), polar=True)
    ax.set_theta_zero_location("N")
    theta = np.linspace(-np.pi / NUM_HEADINGS, 2 * np.pi - np.pi / NUM_HEADINGS, NUM_HEADINGS + 1)
    rings = np.arange(NUM_SPEEDS + 2, dtype=float)
    values = np.concatenate([np.full((1, NUM_HEADINGS), stop), grid])
    mesh = ax.pcolormesh(
        theta,
        rings,
        values,
        cmap=VALUE_CMAP,
        shading="flat",
        norm=Normalize(values.min(), values.max()),
        ec="white",
        lw=0.3,
    )
    ax.set_yticks(rings[1:-1] + 0.5, [f"{s:.2f}" for s in speeds(v_pref)], fontsize=6)
    for label in ax.get_yticklabels():
        label.set_path_effects(TEXT_HALO)
    ax.set_rlabel_position(-180 / NUM_HEADINGS)  # on a cell border, between two headings
    ax.set_xticks(
        np.radians(np.arange(0, 360, 45)),
        ["goal", "+45°", "+90°", "+135°", "180°", "-135°", "-90°", "-45°"],
        fontsize=7,
    )
    ax.set_ylim(0, rings[-1])
    ax.grid(False)
    q_flat = np.concatenate([[stop], grid.ravel()])
    ax.plot(
        *_action_polar_xy(int(np.argmax(q_flat))),
        marker="*",
        ms=12,
        color="white",
        mec="black",
        ls="",
        zorder=5,
    )
    dots = [_action_polar_xy(int(a)) for a in np.asarray(expanded, dtype=int).ravel()]
    ax.plot(*np.reshape(dots, (-1, 2)).T, marker="o", ms=4, color="black", mec="white", ls="", zorder=5)
    if chosen is not None:
        ax.plot(
            *_action_polar_xy(int(chosen)),
            marker="o",
            ms=13,
            mfc="none",
            mec=PATH_COLOR,
            mew=2,
            ls="",
            zorder=6,
        )
    if title:
        ax.set_title(title, fontsize=9, pad=12)
    if colorbar:
        ax.figure.colorbar(mesh, ax=ax, shrink=0.7, pad=0.1, label="Q")
    return ax
