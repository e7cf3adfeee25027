"""Drawings of one eq. 25 planning decision: the search tree as a graph, over the scene, and Q.

Input is a ``tree_search.PlanResult`` made with ``keep_tree=True``: ``depth`` levels, level ``l``
holding ``w^l`` nodes per environment, node ``i`` of level ``l`` the parent of nodes
``i * w .. i * w + w - 1`` of level ``l + 1``. Every node carries the robot's planned state, every
level the predicted humans; every edge the robot-centric action that leads into its child, the
step's reward and the blended value ``Q^d(parent, action)`` of eq. 25.

* ``chosen_path``: the principal variation, from the root through the best child at every level;
  its first edge is the planner's chosen action.
* ``plot_tree``: the tree as a layered graph (root on the left, one column per level), edges
  labelled with speed, heading and ``Q^d``, nodes coloured by their backed-up value, the chosen
  path in red.
* ``plot_tree_in_space``: the robot's planned positions of every branch over the scene, with the
  predicted humans of each level as fading circles.

Q over the action set is drawn by ``mibe_lab.viz.q_plot``; the whole decision, with its sliders, by
``mibe_lab.viz.planning_plot``.
"""

from __future__ import annotations

import numpy as np
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from mibe_lab.inductive_bias.tree_search import PlanResult
from mibe_lab.sim.actions import NUM_HEADINGS, speeds
from mibe_lab.viz.explorer import draw_scene
from mibe_lab.viz.trajectories import GOAL_COLOR, ROBOT_COLOR, human_color

PATH_COLOR = GOAL_COLOR  # the chosen path, and the chosen action in the Q map
VALUE_CMAP = "viridis"
TEXT_HALO = [patheffects.withStroke(linewidth=2.0, foreground="white")]
MAX_EDGE_LABELS = 16
"""Levels with more edges than this label only the chosen path's edge (the rest would overlap)."""


# --- reading a plan -----------------------------------------------------------------------------


def _levels(result: PlanResult, env_index: int) -> list[dict[str, np.ndarray]]:
    """The tree of environment ``env_index`` as NumPy arrays, one dict of ``PlanLevel`` fields per level."""
    if not result.tree:
        raise ValueError(
            "the plan has no tree; call plan(..., keep_tree=True) (QPlanningPolicy(..., keep_tree=True))"
        )
    batch = result.action.shape[0]
    if not 0 <= env_index < batch:
        raise IndexError(f"env_index={env_index!r}; the plan holds {batch} environments")
    return [
        {name: value[env_index].detach().cpu().numpy() for name, value in level._asdict().items()}
        for level in result.tree
    ]


def tree_size(width: int, depth: int) -> int:
    """Nodes of a width-w, depth-d search tree, ``sum_{l < d} w^l`` (the root included)."""
    return sum(width**level for level in range(depth))


def chosen_path(result: PlanResult, env_index: int = 0) -> np.ndarray:
    """Node index at each level of the principal variation, ``(depth,)`` (0 at the root).

    From the root, the child whose edge value ``Q^d`` is largest, and so on down: the branch along
    which the backed-up values of eq. 25 were taken. Its first edge is ``result.action``.
    """
    levels = _levels(result, env_index)
    width = len(levels[1]["q"]) if len(levels) > 1 else 1
    path = [0]
    for level in levels[1:]:
        children = np.arange(path[-1] * width, (path[-1] + 1) * width)
        path.append(int(children[np.argmax(level["q"][children])]))
    return np.asarray(path)


def action_speed_heading(action: int, v_pref: float = 1.0) -> tuple[float, float]:
    """Speed (m/s) and robot-frame heading (deg in [-180, 180), + = left of the goal) of an action."""
    if action == 0:
        return 0.0, 0.0
    k, j = divmod(int(action) - 1, NUM_HEADINGS)
    return float(speeds(v_pref)[k]), (360.0 * j / NUM_HEADINGS + 180.0) % 360.0 - 180.0


def action_label(action: int, v_pref: float = 1.0) -> str:
    """``"0.71 m/s +45°"`` (``action_speed_heading``), or ``"stop"``."""
    if action == 0:
        return "stop"
    speed, degrees = action_speed_heading(action, v_pref)
    return f"{speed:.2f} m/s {degrees:+g}°"


def _node_positions(sizes: list[int]) -> list[np.ndarray]:
    """``(K_l, 2)`` graph positions: x = level, y = the centre of the node's share of the leaves."""
    return [
        np.stack([np.full(k, float(level)), 1.0 - (np.arange(k) + 0.5) / k], -1)
        for level, k in enumerate(sizes)
    ]


def check_ax(ax: Axes | None, figsize: tuple[float, float], polar: bool = False) -> Axes:
    """``ax``, or a new one of ``figsize`` (polar if asked), for the plotting functions."""
    if ax is None:
        fig = Figure(figsize=figsize, layout="constrained")
        return fig.add_subplot(projection="polar" if polar else None)
    if polar and ax.name != "polar":
        raise ValueError("plot_q_polar needs polar axes: fig.add_subplot(projection='polar')")
    return ax


# --- the tree as a graph ------------------------------------------------------------------------


def plot_tree(
    plan_result: PlanResult, env_index: int = 0, ax: Axes | None = None, *, colorbar: bool = True
) -> Axes:
    """The search tree of one decision as a layered graph.

    Args:
        plan_result: ``plan(..., keep_tree=True)`` output.
        env_index: which environment of the batch.
        ax: axes to draw on; a new figure when None.
        colorbar: add a colour bar of the node values.

    Returns:
        The axes. Nodes are one scatter with gid ``"tree_nodes"`` (level by level, root first),
        the chosen path a line with gid ``"chosen_path"``, terminal nodes (the step ended the
        episode: no bootstrap) a scatter with gid ``"terminal_nodes"``.
    """
    levels = _levels(plan_result, env_index)
    ax = check_ax(ax, (8, 5))
    positions = _node_positions([len(level["q"]) for level in levels])
    path = chosen_path(plan_result, env_index)
    v_pref = float(levels[0]["robot"][0, 7])
    values = np.concatenate([level["value"] for level in levels])
    segments = [
        np.stack([positions[lv - 1][levels[lv]["parent"]], positions[lv]], 1) for lv in range(1, len(levels))
    ]
    ax.add_collection(
        LineCollection(np.concatenate([np.zeros((0, 2, 2)), *segments]), colors="0.6", lw=0.8, zorder=1)
    )
    ax.plot(
        *np.stack([positions[lv][i] for lv, i in enumerate(path)]).T,
        color=PATH_COLOR,
        lw=2.5,
        zorder=2,
        gid="chosen_path",
    )
    nodes = ax.scatter(
        *np.concatenate(positions).T,
        c=values,
        cmap=VALUE_CMAP,
        s=60,
        ec="black",
        lw=0.5,
        zorder=3,
        gid="tree_nodes",
    )
    terminal = np.concatenate([level["terminal"] for level in levels])
    ax.scatter(
        *np.concatenate(positions)[terminal].T,
        marker="x",
        s=30,
        color="black",
        lw=1.2,
        zorder=4,
        gid="terminal_nodes",
    )
    for lv in range(1, len(levels)):
        level, count = levels[lv], len(levels[lv]["q"])
        for i in range(count):
            on_path = path[lv] == i
            if count > MAX_EDGE_LABELS and not on_path:
                continue
            # just left of the child: siblings' labels are a full node spacing apart there
            sep = "\n" if count <= 4 else "  "  # one line where the column is crowded
            ax.annotate(
                f"{action_label(level['action'][i], v_pref)}{sep}$Q^{{{len(levels) - lv + 1}}}$"
                f" = {level['q'][i]:.3f}",
                positions[lv][i],
                xytext=(-7, 0),
                textcoords="offset points",
                ha="right",
                va="center",
                fontsize=7 if count <= 4 else 6,
                zorder=5,
                color=PATH_COLOR if on_path else "0.15",
                bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8},
            )
    ax.annotate(
        f"root\nV = {levels[0]['value'][0]:.3f}",
        positions[0][0],
        xytext=(0, 12),
        textcoords="offset points",
        ha="center",
        va="bottom",
        fontsize=8,
    )
    ax.set_xticks(
        range(len(levels)),
        [f"{lv} step{'s' if lv != 1 else ''}\n(d = {len(levels) - lv})" for lv in range(len(levels))],
        fontsize=8,
    )
    ax.set_xlim(-0.35, len(levels) - 0.65)
    ax.set_ylim(-0.02, 1.08)
    ax.set_yticks([])
    ax.spines[["left", "right", "top"]].set_visible(False)
    ax.set_xlabel("steps ahead of the decision (remaining depth d of eq. 25)")
    if colorbar:
        ax.figure.colorbar(nodes, ax=ax, shrink=0.8, label="backed-up node value")
    return ax


# --- the tree over the scene --------------------------------------------------------------------


def plot_tree_in_space(
    plan_result: PlanResult, env_index: int = 0, ax: Axes | None = None, *, window: float | None = 2.0
) -> Axes:
    """The robot's planned positions of every branch over the scene at the decision.

    Args:
        plan_result: ``plan(..., keep_tree=True)`` output.
        env_index: which environment of the batch.
        ax: axes to draw on; a new figure when None.
        window: half-width of the view around the robot, m (None: the whole 10 x 10 m scene).

    Returns:
        The axes. Planned positions are one scatter with gid ``"tree_nodes"`` (root first, level by
        level), the chosen path a line with gid ``"chosen_path"``, predicted humans circles with
        gid ``"predicted l"`` for level ``l >= 1``.
    """
    levels = _levels(plan_result, env_index)
    ax = check_ax(ax, (5, 5))
    robot, humans = levels[0]["robot"][0], levels[0]["humans"]
    draw_scene(ax, robot, humans)
    ax.patches[-1].set_facecolor((0.25, 0.25, 0.25, 0.3))  # the robot's disc: keep the nodes visible
    depth = len(levels)
    for lv in range(1, depth):
        fade = 0.55 * (1 - (lv - 1) / depth)
        for i, (px, py, _, _, radius) in enumerate(levels[lv]["humans"]):
            rgb = to_rgb(human_color(i))
            ax.add_patch(
                Circle(
                    (px, py),
                    radius,
                    fc=(*rgb, 0.25 * fade),
                    ec=(*rgb, fade),
                    lw=0.8,
                    ls="--",
                    zorder=2,
                    gid=f"predicted {lv}",
                )
            )
    xy = [level["robot"][:, :2] for level in levels]
    segments = [np.stack([xy[lv - 1][levels[lv]["parent"]], xy[lv]], 1) for lv in range(1, depth)]
    ax.add_collection(
        LineCollection(np.concatenate([np.zeros((0, 2, 2)), *segments]), colors="0.35", lw=0.8, zorder=5)
    )
    path = chosen_path(plan_result, env_index)
    line = np.stack([xy[lv][i] for lv, i in enumerate(path)])
    ax.plot(*line.T, color=PATH_COLOR, lw=2.2, zorder=6, gid="chosen_path")
    ax.add_patch(Circle(tuple(line[-1]), robot[4], fill=False, ec=ROBOT_COLOR, ls=":", lw=1.0, zorder=6))
    all_xy = np.concatenate(xy)
    ax.scatter(*all_xy.T, s=9, color="0.1", zorder=7, gid="tree_nodes")
    terminal = np.concatenate([level["terminal"] for level in levels])
    ax.scatter(
        *all_xy[terminal].T, marker="x", s=30, color=PATH_COLOR, lw=1.2, zorder=8, gid="terminal_nodes"
    )
    ax.plot(*np.stack([robot[:2], robot[5:7]]).T, ls=":", color=GOAL_COLOR, lw=0.8, zorder=1)
    if window is not None:
        ax.set(xlim=(robot[0] - window, robot[0] + window), ylim=(robot[1] - window, robot[1] + window))
    ax.set_title(f"{len(all_xy)} planned robot positions, humans predicted {depth - 1} steps", fontsize=9)
    return ax
