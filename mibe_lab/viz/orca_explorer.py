"""ORCA's velocity-space picture as an explorer: move one agent and see its half-planes change.

``orca_view`` draws ``orca_plot.plot_half_planes`` for one agent placed by position, heading and
speed; ``orca_explorer`` puts sliders on it (notebook 01).
"""

from __future__ import annotations

from typing import Any

import ipywidgets as widgets
import numpy as np
from matplotlib.figure import Figure

from mibe_lab.viz.explorer import slider_explorer
from mibe_lab.viz.orca_plot import check_scene, plot_half_planes


def orca_view(
    positions: Any,
    velocities: Any,
    radii: Any,
    agent: int,
    *,
    x: float | None = None,
    y: float | None = None,
    heading: float | None = None,
    speed: float | None = None,
    pref_velocity: Any = None,
    max_speed: float = 1.0,
    **plot_kwargs: Any,
) -> tuple[Figure, dict[str, Any]]:
    """The explorer's update: move / re-aim ``agent``, then draw its half-planes and the scene.

    Args:
        positions: ``(N, 2)`` agent centres, m.
        velocities: ``(N, 2)`` current velocities, m/s.
        radii: ``(N,)`` agent radii, m.
        agent: the agent to move and whose decision is drawn.
        x: its new x position, m (default: unchanged).
        y: its new y position, m (default: unchanged).
        heading: direction of its current velocity, degrees (default: unchanged).
        speed: magnitude of its current velocity, m/s (default: unchanged).
        pref_velocity: ``(2,)`` its preferred velocity, m/s (default: its current one).
        max_speed: its speed limit, m/s.
        **plot_kwargs: passed to ``plot_half_planes`` (colours, labels, extents, ORCA settings).

    Returns:
        The figure and ``plot_half_planes``' dict (with ``positions``/``velocities`` as drawn).
    """
    pos, vel, rad = check_scene(positions, velocities, radii, agent)
    pos, vel = pos.copy(), vel.copy()
    pos[agent] = (pos[agent, 0] if x is None else x, pos[agent, 1] if y is None else y)
    old_heading = np.degrees(np.arctan2(vel[agent, 1], vel[agent, 0]))
    heading = old_heading if heading is None else heading
    speed = float(np.linalg.norm(vel[agent])) if speed is None else speed
    vel[agent] = speed * np.array([np.cos(np.radians(heading)), np.sin(np.radians(heading))])
    drawn = plot_half_planes(pos, vel, rad, agent, pref_velocity, max_speed, show_scene=True, **plot_kwargs)
    return drawn["figure"], {**drawn, "positions": pos, "velocities": vel}


def orca_explorer(
    positions: Any,
    velocities: Any,
    radii: Any,
    agent: int,
    *,
    pref_velocity: Any = None,
    max_speed: float = 1.0,
    extent: float = 5.0,
    **plot_kwargs: Any,
) -> widgets.VBox:
    """Sliders over the agent's position, heading and speed around ``orca_view``."""
    pos, vel, _ = check_scene(positions, velocities, radii, agent)

    def slider(low: float, high: float, value: float, step: float, label: str) -> Any:
        return widgets.FloatSlider(
            value=float(np.clip(value, low, high)),
            min=low,
            max=high,
            step=step,
            description=label,
            continuous_update=False,
        )

    controls = {
        "x": slider(-extent, extent, pos[agent, 0], 0.05, "x (m)"),
        "y": slider(-extent, extent, pos[agent, 1], 0.05, "y (m)"),
        "heading": slider(
            -180.0, 180.0, np.degrees(np.arctan2(vel[agent, 1], vel[agent, 0])), 5.0, "heading (deg)"
        ),
        "speed": slider(0.0, 2.0 * max_speed, np.linalg.norm(vel[agent]), 0.05, "speed (m/s)"),
    }
    return slider_explorer(
        orca_view,
        controls,
        positions=positions,
        velocities=velocities,
        radii=radii,
        agent=agent,
        pref_velocity=pref_velocity,
        max_speed=max_speed,
        **plot_kwargs,
    )
