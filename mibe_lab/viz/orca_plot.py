"""ORCA in pictures: one agent's half-planes in velocity space, and an explorer around them.

In velocity space every neighbour ``j`` of the agent forbids one half-plane: the line through
``v + u / 2`` (``u``: the smallest change of the relative velocity that clears the velocity obstacle
truncated at the time horizon), with the permitted side to the left of its direction. The agent
takes the velocity closest to its preferred one in the max-speed disc and on every permitted side;
when no velocity is permitted, the one that violates the lines the least (RVO2's linearProgram3).

Nothing is computed here: lines come from ``mibe_lab.sim.orca.orca_half_planes`` (the kernel's own
helpers) and the chosen velocity from the same kernel as ``orca_velocities``. Scenes are one set of
agents: ``positions (N, 2)`` m, ``velocities (N, 2)`` m/s, ``radii (N,)`` m. Figures are
``matplotlib.figure.Figure`` objects, not pyplot ones, so nothing is shown twice in a notebook.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from mibe_lab.sim import orca
from mibe_lab.viz.trajectories import human_color

AGENT_COLOR = "black"  # the deciding agent and its velocities; neighbours get tab10 colours
NEW_COLOR = "gold"
_HALO = [patheffects.withStroke(linewidth=2.5, foreground="white")]


def clip_polygon(vertices: np.ndarray, point: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The part of a convex polygon left of a directed line (one Sutherland-Hodgman pass).

    Args:
        vertices: ``(M, 2)`` polygon corners in order.
        point: ``(2,)`` a point of the line.
        direction: ``(2,)`` its direction; kept is where ``det(direction, x - point) >= 0``.

    Returns:
        ``(M', 2)`` corners of the clipped polygon (``M' = 0`` when nothing is left).
    """
    vertices = np.asarray(vertices, float)
    offset = vertices - point
    side = direction[0] * offset[:, 1] - direction[1] * offset[:, 0]
    kept = []
    for k in range(len(vertices)):
        nxt = (k + 1) % len(vertices)
        a, b, sa, sb = vertices[k], vertices[nxt], side[k], side[nxt]
        if sa >= 0:
            kept.append(a)
        if (sa >= 0) != (sb >= 0):
            kept.append(a + sa / (sa - sb) * (b - a))
    return np.array(kept, float).reshape(-1, 2)


def check_scene(
    positions: Any, velocities: Any, radii: Any, agent: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``positions``, ``velocities``, ``radii`` as float arrays, checked against each other and ``agent``."""
    pos, vel, rad = (np.asarray(a, float) for a in (positions, velocities, radii))
    if pos.ndim != 2 or pos.shape[1] != 2 or vel.shape != pos.shape or rad.shape != pos.shape[:1]:
        raise ValueError(
            f"expected positions (N, 2), velocities (N, 2), radii (N,); got "
            f"{pos.shape}, {vel.shape}, {rad.shape}"
        )
    if not 0 <= int(agent) < len(pos):
        raise ValueError(f"agent must be an index in [0, {len(pos)}); got {agent!r}")
    return pos, vel, rad


def orca_decision(
    positions: Any,
    velocities: Any,
    radii: Any,
    agent: int,
    pref_velocity: Any = None,
    max_speed: float = 1.0,
    **orca_kwargs: Any,
) -> dict[str, Any]:
    """Everything ORCA decides for one agent of one scene, as numbers.

    Args:
        positions: ``(N, 2)`` agent centres, m.
        velocities: ``(N, 2)`` current velocities, m/s.
        radii: ``(N,)`` agent radii, m.
        agent: the deciding agent's index.
        pref_velocity: ``(2,)`` its preferred velocity, m/s (default: its current one).
        max_speed: its speed limit, m/s.
        **orca_kwargs: ``neighbor_dist``, ``max_neighbors``, ``time_horizon``, ``dt``.

    Returns:
        ``orca_half_planes``' ``neighbors (K,)``, ``points (K, 2)``, ``directions (K, 2)``, plus
        ``velocity (2,)``, ``pref_velocity (2,)``, ``new_velocity (2,)`` (m/s), ``max_speed`` and
        ``feasible`` (False when no velocity satisfies every line and linearProgram3 decided).
    """
    pos, vel, rad = check_scene(positions, velocities, radii, agent)
    pref = vel[agent] if pref_velocity is None else np.asarray(pref_velocity, float)
    lines = orca.orca_half_planes(pos, vel, rad, agent, **orca_kwargs)
    prefs = vel.copy()  # only the agent's own preference enters its decision
    prefs[agent] = pref
    speeds = np.full(len(pos), float(max_speed))
    # The kernel's own flag tells a feasible LP from the linearProgram3 fallback.
    new, used_lp3 = orca._orca_with_flags(
        pos[None], vel[None], prefs[None], rad[None], speeds[None], **orca_kwargs
    )
    return {
        **lines,
        "velocity": vel[agent].copy(),
        "pref_velocity": np.array(pref, float),
        "new_velocity": new[0, agent],
        "max_speed": float(max_speed),
        "feasible": not bool(used_lp3[0, agent]),
    }


def _colors(n: int, agent: int, colors: Sequence | None) -> list:
    if colors is not None:
        if len(colors) != n:
            raise ValueError(f"colors has {len(colors)} entries; need one per agent ({n})")
        return list(colors)
    return [AGENT_COLOR if k == agent else human_color(k) for k in range(n)]


def _arrow(
    ax: Axes,
    tip: np.ndarray,
    color: Any,
    label: str,
    *,
    lw: float = 2.0,
    ls: str = "-",
    marker: str = "o",
    ms: float = 5,
    mfc: Any = None,
) -> None:
    """An arrow from the origin of velocity space to ``tip``, with a marker for the legend."""
    ax.annotate(
        "",
        xy=tuple(tip),
        xytext=(0, 0),
        zorder=6,
        arrowprops={"arrowstyle": "-", "color": color, "lw": lw, "ls": ls, "shrinkA": 0, "shrinkB": 0},
    )
    ax.plot(
        *tip, ls="", marker=marker, ms=ms, color=color, mfc=mfc or color, mec=color, label=label, zorder=7
    )


def draw_half_planes(
    ax: Axes, decision: dict[str, Any], colors: Sequence, labels: Sequence[str], extent: float
) -> np.ndarray:
    """Draw ``orca_decision``'s result in velocity space on ``ax``; returns the permitted polygon.

    The max-speed disc (dashed), each neighbour's line with its forbidden side shaded in the
    neighbour's colour (its label at ``v + u / 2``), the permitted region (white, outlined; none
    when infeasible) and the current, preferred and new velocities as lines from the origin.
    """
    box = extent * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    angles = np.linspace(0, 2 * np.pi, 180, endpoint=False)
    permitted = decision["max_speed"] * np.stack([np.cos(angles), np.sin(angles)], 1)
    ax.add_patch(
        Circle(
            (0, 0),
            decision["max_speed"],
            fill=False,
            ec="0.4",
            ls="--",
            lw=1,
            zorder=2,
            label="max-speed disc",
        )
    )
    for j, p, d in zip(decision["neighbors"], decision["points"], decision["directions"], strict=True):
        forbidden = clip_polygon(box, p, -d)
        if len(forbidden):
            ax.add_patch(Polygon(forbidden, fc=colors[j], ec="none", alpha=0.13, zorder=1))
        ends = p + 3 * extent * np.array([-1.0, 1.0])[:, None] * d
        ax.plot(ends[:, 0], ends[:, 1], color=colors[j], lw=1.6, zorder=3, label=f"half-plane of {labels[j]}")
        ax.plot(*p, ls="", marker="x", ms=6, mew=1.5, color=colors[j], zorder=4)
        ax.annotate(
            labels[j],
            tuple(p),
            xytext=(4, 4),
            textcoords="offset points",
            fontsize=8,
            color=colors[j],
            weight="bold",
            path_effects=_HALO,
            zorder=8,
            annotation_clip=True,
        )
        permitted = clip_polygon(permitted, p, d) if len(permitted) else permitted
    if len(permitted):
        ax.add_patch(
            Polygon(permitted, fc="white", ec=AGENT_COLOR, lw=1.8, zorder=2, label="permitted velocities")
        )
    else:
        ax.text(
            0.02,
            0.02,
            "infeasible: no velocity is permitted,\nLP3 minimises the worst violation",
            transform=ax.transAxes,
            fontsize=8,
            va="bottom",
            bbox={"fc": "white", "ec": "0.5", "alpha": 0.9},
        )
    _arrow(ax, decision["velocity"], "0.55", r"$v$ now", lw=1.2)
    _arrow(
        ax, decision["pref_velocity"], AGENT_COLOR, r"$v^{pref}$", lw=1.2, ls="--", marker="o", mfc="white"
    )
    _arrow(
        ax,
        decision["new_velocity"],
        AGENT_COLOR,
        r"$v^{new}$ (ORCA)",
        lw=2.2,
        marker="*",
        ms=13,
        mfc=NEW_COLOR,
    )
    ax.set(
        xlim=(-extent, extent),
        ylim=(-extent, extent),
        aspect="equal",
        xlabel=r"$v_x$ (m/s)",
        ylabel=r"$v_y$ (m/s)",
    )
    ax.axhline(0, color="0.8", lw=0.5, zorder=0)
    ax.axvline(0, color="0.8", lw=0.5, zorder=0)
    return permitted


def draw_agents(
    ax: Axes,
    positions: np.ndarray,
    velocities: np.ndarray,
    radii: np.ndarray,
    agent: int,
    colors: Sequence,
    labels: Sequence[str],
    *,
    pref_velocity: np.ndarray | None = None,
    extent: float | None = None,
) -> None:
    """The scene in position space: agents as circles, velocities as arrows (length = 1 s)."""
    for k, (p, v, r) in enumerate(zip(positions, velocities, radii, strict=True)):
        ax.add_patch(
            Circle(
                tuple(p),
                r,
                fc=(*to_rgb(colors[k]), 0.3),
                ec=colors[k],
                lw=2.0 if k == agent else 1.0,
                zorder=3,
            )
        )
        ax.annotate(labels[k], tuple(p), ha="center", va="center", fontsize=8, zorder=6)
        if np.any(v):
            ax.annotate(
                "",
                xy=tuple(p + v),
                xytext=tuple(p),
                zorder=5,
                arrowprops={"arrowstyle": "-|>", "color": colors[k], "lw": 1.3},
            )
    if pref_velocity is not None:
        p = positions[agent]
        ax.annotate(
            "",
            xy=tuple(p + pref_velocity),
            xytext=tuple(p),
            zorder=5,
            arrowprops={"arrowstyle": "-|>", "color": colors[agent], "lw": 1.0, "ls": "--"},
        )
    if extent is None:
        extent = float(np.abs(positions).max() + radii.max() + 1.0)
    ax.set(xlim=(-extent, extent), ylim=(-extent, extent), aspect="equal", xlabel="x (m)", ylabel="y (m)")


def plot_half_planes(
    positions: Any,
    velocities: Any,
    radii: Any,
    agent: int,
    pref_velocity: Any = None,
    max_speed: float = 1.0,
    ax: Axes | None = None,
    *,
    scene_ax: Axes | None = None,
    show_scene: bool = False,
    colors: Sequence | None = None,
    labels: Sequence[str] | None = None,
    extent: float | None = None,
    scene_extent: float | None = None,
    **orca_kwargs: Any,
) -> dict[str, Any]:
    """Draw one agent's ORCA decision in its velocity space (and optionally the scene).

    Args:
        positions: ``(N, 2)`` agent centres, m.
        velocities: ``(N, 2)`` current velocities, m/s.
        radii: ``(N,)`` agent radii, m (as ORCA sees them, padding included).
        agent: the deciding agent's index.
        pref_velocity: ``(2,)`` its preferred velocity, m/s (default: its current one).
        max_speed: its speed limit, m/s.
        ax: axes for the velocity space (default: a new figure).
        scene_ax: axes for the scene in position space (default: a second panel of the new figure
            when ``show_scene``, else none).
        show_scene: add the position-space panel when creating the figure.
        colors: one matplotlib colour per agent (default: black for ``agent``, tab10 by index).
        labels: one short label per agent (default: its index).
        extent: half-width of the velocity panel, m/s (default: 1.6 x the largest speed shown).
        scene_extent: half-width of the scene panel, m (default: fits every agent).
        **orca_kwargs: ``neighbor_dist``, ``max_neighbors``, ``time_horizon``, ``dt``.

    Returns:
        ``orca_decision``'s dict plus ``figure``, ``ax``, ``scene_ax`` and ``permitted`` ``(M, 2)``,
        the drawn polygon of permitted velocities (empty when infeasible).
    """
    pos, vel, rad = check_scene(positions, velocities, radii, agent)
    decision = orca_decision(pos, vel, rad, agent, pref_velocity, max_speed, **orca_kwargs)
    colors = _colors(len(pos), agent, colors)
    labels = [str(k) for k in range(len(pos))] if labels is None else list(labels)
    if len(labels) != len(pos):
        raise ValueError(f"labels has {len(labels)} entries; need one per agent ({len(pos)})")
    if ax is None:
        fig = Figure(figsize=(10.5, 4.8) if show_scene else (6.5, 4.8), layout="constrained")
        if show_scene:
            grid = fig.add_gridspec(1, 2, width_ratios=(1, 1.45))
            ax = fig.add_subplot(grid[0, 1])
            scene_ax = fig.add_subplot(grid[0, 0]) if scene_ax is None else scene_ax
        else:
            ax = fig.add_subplot(1, 1, 1)
    if extent is None:
        speeds = [
            max_speed,
            *(np.linalg.norm(decision[k]) for k in ("velocity", "pref_velocity", "new_velocity")),
        ]
        extent = 1.6 * max(speeds)
    permitted = draw_half_planes(ax, decision, colors, labels, extent)
    ax.set_title(
        f"velocity space of agent {labels[agent]}: {len(decision['neighbors'])} ORCA half-planes", fontsize=10
    )
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), framealpha=0.9)
    if scene_ax is not None:
        draw_agents(
            scene_ax,
            pos,
            vel,
            rad,
            agent,
            colors,
            labels,
            pref_velocity=decision["pref_velocity"],
            extent=scene_extent,
        )
        scene_ax.set_title("the scene (arrows: velocity x 1 s)", fontsize=10)
    return {**decision, "figure": ax.figure, "ax": ax, "scene_ax": scene_ax, "permitted": permitted}
