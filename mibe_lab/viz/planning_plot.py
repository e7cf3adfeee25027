"""One eq. 25 planning decision drawn whole, for notebook 08.

``planning_view`` draws the tree, the tree over the scene and the Q map of one decision at width w
and depth d, timed; ``planning_explorer`` puts the width / depth sliders around it
(``mibe_lab.viz.explorer``).
"""

from __future__ import annotations

import time
from typing import Any

import ipywidgets as widgets
import numpy as np
import torch
from matplotlib.figure import Figure

from mibe_lab.config import PlanConfig, RewardConfig, TrainConfig, scenario_config
from mibe_lab.inductive_bias.tree_search import PlanResult, plan
from mibe_lab.policies.learned import QPlanningPolicy
from mibe_lab.viz.explorer import slider_explorer
from mibe_lab.viz.q_plot import plot_q_polar
from mibe_lab.viz.tree_plot import (
    action_label,
    action_speed_heading,
    plot_tree,
    plot_tree_in_space,
    tree_size,
)

VIEW_FIGSIZE = (9.8, 8.6)
"""``planning_view``'s figure, inches: the tree across the top, the scene and the Q map below.
At 100 dpi it is 980 px wide, so JupyterLab shows it at full size (a notebook beside the file
browser on a 1536 px wide screen has about 1,100 px); a wider one is scaled down until its labels
are unreadable."""


def _as_policy(policy_or_parts: Any) -> QPlanningPolicy:
    """A ``QPlanningPolicy``, or ``(net, predictor)`` wrapped in one for the general_dense scene."""
    if isinstance(policy_or_parts, QPlanningPolicy):
        return policy_or_parts
    if isinstance(policy_or_parts, tuple) and len(policy_or_parts) == 2:
        net, predictor = policy_or_parts
        return QPlanningPolicy(
            net,
            predictor,
            scenario_config("general_dense"),
            RewardConfig(),
            PlanConfig(),
            gamma=TrainConfig.gamma,
        )
    raise TypeError(
        "planning_view takes a QPlanningPolicy or a (q_network, predictor) tuple, "
        f"not {type(policy_or_parts).__name__}"
    )


def plan_decision(
    policy_or_parts: Any,
    robot: Any,
    humans: Any,
    width: int,
    depth: int,
    *,
    hidden: torch.Tensor | None = None,
    keep_tree: bool = True,
) -> PlanResult:
    """``tree_search.plan`` for one scene with the policy's Q network, predictor, reward and discount.

    The policy itself is not changed (its plan config, hidden state and ``last_plan`` stay).

    Args:
        policy_or_parts: a ``QPlanningPolicy`` or ``(q_network, predictor)`` (general_dense scene).
        robot: ``(9,)`` or ``(1, 9)`` world robot state.
        humans: ``(N, 5)`` or ``(1, N, 5)`` world human states.
        width: w.
        depth: d.
        hidden: recurrent memory before the scene, ``(1, N + 1, H)``; None = an episode start.
        keep_tree: keep the levels for drawing.
    """
    policy = _as_policy(policy_or_parts)
    r = torch.as_tensor(np.asarray(robot, dtype=np.float32).reshape(1, -1), device=policy.device)
    humans = np.asarray(humans, dtype=np.float32)
    h = torch.as_tensor(humans.reshape(1, *humans.shape[-2:]), device=policy.device)
    return plan(
        policy.q_fn,
        policy.predictor,
        policy.reward_fn,
        r,
        h,
        width=width,
        depth=depth,
        gamma_bar=policy.gamma_bar,
        hidden=hidden,
        dt=policy.env_config.time_step,
        blend=policy.blend,
        keep_tree=keep_tree,
    )


def planning_view(
    policy_or_parts: Any,
    robot: Any,
    humans: Any,
    width: int = 2,
    depth: int = 5,
    *,
    hidden: torch.Tensor | None = None,
    repeats: int = 5,
    window: float | None = 2.0,
) -> tuple[Figure, dict[str, Any]]:
    """One planning decision at width w and depth d: the tree, its branches in space, the root's Q.

    Args:
        policy_or_parts: a ``QPlanningPolicy`` or ``(q_network, predictor)`` (general_dense scene).
        robot: ``(9,)`` world robot state.
        humans: ``(N, 5)`` world human states.
        width: w, actions expanded per node.
        depth: d, planning depth (1 = argmax Q).
        hidden: recurrent memory before the scene; None = an episode start.
        repeats: timed calls (after one warm-up); the latency is their median.
        window: half-width of the scene panel around the robot, m (None: whole scene).

    Returns:
        The figure and ``{"action", "greedy_action" (argmax of the plain Q), "speed" m/s,
        "heading" deg (robot frame), "value", "latency_ms", "q" (81,) expanded, "root_q" (81,),
        "nodes"}``. The latency is one ``plan`` call without the tree (as ``QPlanningPolicy.act``
        runs it), on whatever threads torch has.
    """
    if repeats < 1:
        raise ValueError(f"repeats={repeats!r}; must be >= 1")
    policy = _as_policy(policy_or_parts)
    timings = []
    for k in range(repeats + 1):
        start = time.perf_counter()
        plan_decision(policy, robot, humans, width, depth, hidden=hidden, keep_tree=False)
        if k:  # the first call warms caches up
            timings.append((time.perf_counter() - start) * 1e3)
    result = plan_decision(policy, robot, humans, width, depth, hidden=hidden)
    action = int(result.action[0])
    q, root_q = result.q[0].cpu().numpy(), result.root_q[0].cpu().numpy()
    v_pref = float(np.asarray(robot).reshape(-1)[7])
    top = np.unique(result.tree[1].action[0].cpu().numpy()) if depth > 1 else np.array([], int)
    fig = Figure(figsize=VIEW_FIGSIZE, layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=[1.15, 1.0])
    plot_tree(result, ax=fig.add_subplot(grid[0, :]))
    plot_tree_in_space(result, ax=fig.add_subplot(grid[1, 0]), window=window)
    plot_q_polar(
        root_q,
        ax=fig.add_subplot(grid[1, 1], projection="polar"),
        chosen=action,
        expanded=top,
        v_pref=v_pref,
        title="network Q at the root (robot frame)\n☆ argmax Q, red ring: chosen, dots: expanded",
    )
    latency = float(np.median(timings))
    fig.suptitle(
        f"w = {width}, d = {depth}: {action_label(action, v_pref)} "
        f"(argmax Q: {action_label(int(root_q.argmax()), v_pref)}), {latency:.1f} ms",
        fontsize=11,
    )
    speed, heading = action_speed_heading(action, v_pref)
    return fig, {
        "action": action,
        "greedy_action": int(root_q.argmax()),
        "speed": speed,
        "heading": heading,
        "value": float(result.value[0]),
        "latency_ms": latency,
        "q": q,
        "root_q": root_q,
        "nodes": tree_size(width, depth),
    }


def planning_explorer(
    policy_or_parts: Any,
    robot: Any,
    humans: Any,
    *,
    hidden: torch.Tensor | None = None,
    max_width: int = 4,
    max_depth: int = 6,
    window: float | None = 2.0,
) -> widgets.VBox:
    """Sliders over w and d for ``planning_view`` (the policy's defaults as starting values)."""
    policy = _as_policy(policy_or_parts)
    start = policy.plan_config
    controls = {
        "width": widgets.IntSlider(
            min(start.width, max_width), 1, max_width, description="w", continuous_update=False
        ),
        "depth": widgets.IntSlider(
            min(start.depth, max_depth), 1, max_depth, description="d", continuous_update=False
        ),
    }
    return slider_explorer(
        planning_view,
        controls,
        policy_or_parts=policy,
        robot=robot,
        humans=humans,
        hidden=hidden,
        window=window,
    )
