"""Eq. 25: width-w, depth-d expansion of Q over a learned environment model (the "Action" prior).

The network's Q is the first planning step. From each node the top-``w`` actions by Q are expanded:
the robot moves by the action, the humans by the state predictor, the environment's reward scores
the step, and the child is valued recursively. At depth ``d`` (levels still to plan, counted at the
node) eq. 25 blends

    Q^d(s, a) = Q(s, a) / d + (d - 1) / d * (r + gamma_bar * max_{a'} Q^{d-1}(s', a')),  Q^1 = Q,

with ``gamma_bar = gamma ** (dt * v_pref)``. How we read it:

* ``d`` is the depth *remaining* at the node: the root of a depth-5 search uses 1/5 and 4/5, its
  children 1/4 and 3/4, ... (the paper writes 1/d, (d-1)/d at depth d with ``Q_{d-1}`` below, as RGL
  does). Unrolled along a branch, ``Q^d`` is the uniform average of the d estimates that bootstrap
  after k = 0, ..., d-1 steps, ``r_0 + ... + gamma_bar^{k-1} r_{k-1} + gamma_bar^k Q(s_k, a_k)``
  (each node taking the max over its blended children): deeper plans are trusted as much as the
  network. ``blend="half"`` is SG-D3QN's code instead: ``(Q + r + gamma_bar * max Q^{d-1}) / 2`` at
  every level, i.e. weights 1/2, 1/4, ..., 1/2^{d-1}, 1/2^{d-1}; the two agree at d = 2.
* ``max_{a'}`` runs over the ``w`` expanded children only (RGL, SG-D3QN); at the leaves Q^1 = Q and
  the best of the top-w is the best of all 81.
* A child whose step ends the episode (collision or success) contributes ``r`` alone: no bootstrap.
* The chosen action is the best *expanded* root action; ``PlanResult.q`` holds the expanded values
  for those and the plain Q for the rest.

Batching: node ``i`` of level ``l`` (``B * w^l`` nodes, environment-major) has children
``i * w + k``. Every level goes through ``q_fn`` in one call. Humans cannot see the robot, so their
future does not depend on the branch: one predictor call per level serves the whole level. The
rewards of every edge of the tree are computed in one call at the end. Recurrent networks carry
their hidden state down the tree: a child starts from its parent's hidden after the parent's state.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import torch

from mibe_lab.config import EnvConfig
from mibe_lab.sim.actions import NUM_ACTIONS, next_robot
from mibe_lab.state import check_state, heading_wrap_margin

Tensor = torch.Tensor
QFn = Callable[[Tensor, Tensor, Tensor | None, Tensor | None], tuple[Tensor, Tensor | None]]
"""``q_fn(robot (M, 9), humans (M, N, 5), mask (M, N) | None, hidden) -> (q (M, 81), new_hidden)``."""
Predictor = Callable[[Tensor, Tensor | None], Tensor]
"""``predictor(humans (B, N, 5), mask) -> next humans (B, N, 5)``, world frame."""
RewardFn = Callable[[Tensor, Tensor, Tensor, Tensor, Tensor | None], tuple[Tensor, Tensor]]
"""``reward_fn(robot, humans, next_robot, next_humans, mask) -> (reward (M,), terminal (M,) bool)``."""
BLENDS = ("paper", "half")


class PlanLevel(NamedTuple):
    """One level of the search tree (``K = w^l`` nodes per environment), for drawing and tests."""

    robot: Tensor
    """``(B, K, 9)`` world robot state at each node."""
    humans: Tensor
    """``(B, N, 5)`` predicted humans, shared by every node of the level."""
    action: Tensor
    """``(B, K)`` robot-centric action index from the parent into the node; -1 at the root."""
    parent: Tensor
    """``(B, K)`` index of the parent in the previous level; -1 at the root."""
    reward: Tensor
    """``(B, K)`` reward of the step into the node; 0 at the root."""
    terminal: Tensor
    """``(B, K)`` bool, that step ended the episode (collision or success)."""
    q: Tensor
    """``(B, K)`` expanded value ``Q^d(parent, action)`` of the edge; the root's ``value`` at the root."""
    value: Tensor
    """``(B, K)`` backed-up node value ``max_{a in top-w} Q^d(s, a)`` (plain max Q at the leaves)."""


class PlanResult(NamedTuple):
    """What ``plan`` returns."""

    action: Tensor
    """``(B,)`` long, chosen robot-centric action index."""
    q: Tensor
    """``(B, 81)`` expanded values for the root's top-w actions, plain Q elsewhere."""
    root_q: Tensor
    """``(B, 81)`` the network's plain Q at the root."""
    value: Tensor
    """``(B,)`` ``q`` of the chosen action."""
    hidden_after_root: Tensor | None
    """Recurrent memory after processing the root state (None for non-recurrent networks)."""
    tree: tuple[PlanLevel, ...]
    """``depth`` levels, root first (empty when ``plan(..., keep_tree=False)``)."""
    margin: Tensor
    """``(B,)`` how near the search came to another choice (``decision_margin``): the smallest gap
    between two values where a comparison picked one, the root's best expanded action over the
    runner-up and, at every expanded node, its w-th best Q over the (w + 1)-th that was left out;
    and the nearest any node's heading feature came to its wrap (``state.heading_wrap_margin``)."""


def decision_margin(scores: Tensor) -> Tensor:
    """``(M,)`` best of ``scores`` ``(M, K)`` minus the best value below it (inf if there is none).

    Float arithmetic differs in the last bits between CPUs (torch's kernels for AVX2 and AVX-512),
    so two values this close may compare the other way there: a near-tie, and where it picks the
    action, a place where an episode can take another path on another CPU
    (``mibe_lab.results.portability.NEAR_TIE``). Values exactly equal to the best are an exact tie, which
    ``argmax`` gives to the lowest index on every CPU: the actions that end an episode score its
    terminal reward, the same constant everywhere, and several often reach the goal at once.
    """
    best = scores.max(-1, keepdim=True).values
    below = torch.where(scores < best, scores, float("-inf")).max(-1).values
    return torch.where(torch.isinf(below), float("inf"), best.squeeze(-1) - below)


def _per_node(x: Tensor | None, nodes_per_env: int) -> Tensor | None:
    """Repeat a per-environment tensor ``(B, ...)`` for each of its nodes: ``(B * K, ...)``."""
    if x is None or nodes_per_env == 1:
        return x
    return x.unsqueeze(1).expand(x.shape[0], nodes_per_env, *x.shape[1:]).reshape(-1, *x.shape[1:])


def _blend(q: Tensor, target: Tensor, d: int, blend: str) -> Tensor:
    """Eq. 25 at remaining depth ``d`` (``paper``) or SG-D3QN's fixed halves (``half``)."""
    if blend == "paper":
        return q / d + (d - 1) / d * target
    return 0.5 * (q + target)


@torch.inference_mode()
def plan(
    q_fn: QFn,
    predictor: Predictor,
    reward_fn: RewardFn,
    robot: Tensor,
    humans: Tensor,
    *,
    width: int,
    depth: int,
    gamma_bar: float,
    mask: Tensor | None = None,
    hidden: Tensor | None = None,
    dt: float = EnvConfig.time_step,
    blend: str = "paper",
    keep_tree: bool = True,
) -> PlanResult:
    """Choose actions by the eq. 25 tree search, batched over environments and tree nodes.

    Args:
        q_fn: world states -> ``(q (M, 81), new_hidden)`` (``mibe_lab.policies.adapters.network_q_fn`` wraps a
            network).
        predictor: the environment model for the humans, called once per level with ``(B, N, 5)``.
        reward_fn: the environment's reward and terminal flag
            (``mibe_lab.policies.adapters.environment_reward_fn``).
        robot: ``(B, 9)`` world robot states.
        humans: ``(B, N, 5)`` world human states.
        width: w, actions expanded per node (>= 1; at most 81).
        depth: d, planning depth (>= 1; 1 = argmax of the plain Q).
        gamma_bar: per-step discount ``gamma ** (dt * v_pref)``.
        mask: ``(B, N)`` bool, True for present humans (None = all).
        hidden: recurrent memory before the root state, ``(B, N + 1, H)`` or None (zeros).
        dt: step length for moving the robot, s (EnvConfig default 0.25).
        blend: ``paper`` (1/d and (d-1)/d, eq. 25) or ``half`` (SG-D3QN's code).
        keep_tree: return the tree's levels (for drawing); False saves their assembly (~0.2 ms).

    Returns:
        ``PlanResult`` with the chosen actions, expanded Q and the tree.
    """
    check_state(robot, humans)
    if width < 1 or depth < 1:
        raise ValueError(f"width={width!r}, depth={depth!r}; both must be >= 1")
    if blend not in BLENDS:
        raise ValueError(f"blend={blend!r}; allowed: {BLENDS}")
    if not 0 < gamma_bar <= 1:
        raise ValueError(f"gamma_bar={gamma_bar!r}; allowed: 0 < gamma_bar <= 1")
    b, w = robot.shape[0], min(width, NUM_ACTIONS)
    q, node_hidden = q_fn(robot, humans, mask, hidden)
    hidden_after_root = node_hidden
    # forward: expand level by level; node tensors are flat (B * w^l, ...), environment-major
    robots, crowds, qs, tops = [robot], [humans], [q], []
    margin = heading_wrap_margin(robot).to(q.dtype)
    for level in range(1, depth):
        top_q, top_a = q.topk(w, dim=-1)
        tops.append((top_q, top_a))
        if w < NUM_ACTIONS:  # which w actions were expanded: the w-th best against the next
            left_out = q.topk(w + 1, dim=-1).values[:, -1]
            margin = torch.minimum(margin, (top_q[:, -1] - left_out).view(b, -1).min(1).values)
        node_robot = next_robot(robots[-1].repeat_interleave(w, 0), top_a.reshape(-1), dt, frame="robot")
        crowds.append(predictor(crowds[-1], mask))
        if node_hidden is not None:
            node_hidden = node_hidden.repeat_interleave(w, 0)
        k = w**level
        q, node_hidden = q_fn(node_robot, _per_node(crowds[-1], k), _per_node(mask, k), node_hidden)
        margin = torch.minimum(margin, heading_wrap_margin(node_robot).to(q.dtype).view(b, -1).min(1).values)
        robots.append(node_robot)
        qs.append(q)
    # every edge's reward in one call: edges of level l join level l - 1 to level l
    rewards: list[Tensor] = []
    terminals: list[Tensor] = []
    if depth > 1:
        levels = range(1, depth)
        r_all, t_all = reward_fn(
            torch.cat([robots[lv - 1].repeat_interleave(w, 0) for lv in levels]),
            torch.cat([_per_node(crowds[lv - 1], w**lv) for lv in levels]),
            torch.cat([robots[lv] for lv in levels]),
            torch.cat([_per_node(crowds[lv], w**lv) for lv in levels]),
            None if mask is None else torch.cat([_per_node(mask, w**lv) for lv in levels]),
        )
        sizes = [b * w**lv for lv in levels]
        rewards, terminals = list(r_all.split(sizes)), list(t_all.split(sizes))
    # backward: Q^1 = Q at the leaves, then eq. 25 up to the root
    value = q.max(-1).values
    values, edge_q = [value], []
    for level in range(depth - 1, 0, -1):
        top_q, _ = tops[level - 1]
        # where, not a product: below a terminal node the states may be nonsense (inf * 0 = nan)
        future = torch.where(terminals[level - 1].view(-1, w), 0.0, gamma_bar * value.view(-1, w))
        target = rewards[level - 1].view(-1, w) + future
        expanded = _blend(top_q, target, depth - level + 1, blend)
        value = expanded.max(-1).values
        values.insert(0, value)
        edge_q.insert(0, expanded)
    if depth == 1:
        action, q_out = qs[0].argmax(-1), qs[0]
        margin = torch.minimum(margin, decision_margin(qs[0]))
    else:
        top_a = tops[0][1]
        action = top_a.gather(1, edge_q[0].argmax(-1, keepdim=True)).squeeze(1)
        q_out = qs[0].scatter(1, top_a, edge_q[0])
        margin = torch.minimum(margin, decision_margin(edge_q[0]))
    tree = _tree(robots, crowds, tops, rewards, terminals, edge_q, values, b, w) if keep_tree else ()
    return PlanResult(
        action, q_out, qs[0], q_out.gather(1, action[:, None]).squeeze(1), hidden_after_root, tree, margin
    )


def _tree(robots, crowds, tops, rewards, terminals, edge_q, values, b, w) -> tuple[PlanLevel, ...]:
    """Reshape the flat per-level node tensors into ``PlanLevel``s ``(B, K, ...)``."""
    device = robots[0].device
    none = torch.full((b, 1), -1, dtype=torch.long, device=device)
    root = PlanLevel(
        robots[0].view(b, 1, -1),
        crowds[0],
        none,
        none,
        torch.zeros_like(values[0]).view(b, 1),
        torch.zeros((b, 1), dtype=torch.bool, device=device),
        values[0].view(b, 1),
        values[0].view(b, 1),
    )
    levels = [root]
    for lv in range(1, len(robots)):
        k = w**lv
        parent = (torch.arange(k, device=device) // w).expand(b, k)
        levels.append(
            PlanLevel(
                robots[lv].view(b, k, -1),
                crowds[lv],
                tops[lv - 1][1].reshape(b, k),
                parent,
                rewards[lv - 1].view(b, k),
                terminals[lv - 1].view(b, k),
                edge_q[lv - 1].reshape(b, k),
                values[lv].view(b, k),
            )
        )
    return tuple(levels)
