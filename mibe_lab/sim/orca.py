"""ORCA velocities for many crowds at once: a float32 numba port of RVO2's agent step.

Each human takes the velocity closest to its preferred one inside its max-speed disc and on the
permitted side of one ORCA half-plane per neighbour (van den Berg et al., 2011). We reproduce
``KdTree::buildAgentTree`` + ``Agent::computeNeighbors`` + ``Agent::computeNewVelocity`` of the
C++ RVO2 library 2.0.3 (agent-agent lines only, no obstacles) for a batch of scenes instead of
driving one ``RVOSimulator`` per scene. ``orca_half_planes`` shows one agent's lines, built by the
kernel's own helpers.

Exactness: every operation is repeated in float32 and in RVO2's order (its ``Vector2 / s``
multiplies by ``1.0f / s``, ``normalize(v)`` is ``v / abs(v)``), so the result is RVO2's bit for
bit, also on crowded, overlapping scenes (``tests/sim/test_orca.py`` checks against ``pyrvo``).
That matters most in the infeasible branch (linearProgram3): it projects nearly parallel lines onto
each other, which is ill-conditioned, so any other rounding drifts by up to metres per second. For
the same reason RVO2, and therefore this port, can return a speed above ``max_speed`` there (seen:
8.9 times the max speed in a scene of four overlapping agents); a feasible program stays in the
max-speed disc up to float32 round-off. We reproduce that rather than clip it.

Neighbours: RVO2 keeps the ``max_neighbors`` closest agents with ``distSq < neighborDist**2``,
sorted by ``distSq``; equal distances stay in the order its kd-tree query meets the agents. The
kernel builds RVO2's tree (leaves of at most 10 agents, its split rule and in-place partition) over
each scene's present agents in index order, as a fresh simulator fed by ``addAgent`` in that order
has it, and queries it as RVO2 does. (A long-lived ``RVOSimulator`` rebuilds its tree from the
previous step's agent order, so it can order exact ties differently; up to 10 agents there is one
leaf and the order is the index order either way.)

Overlapping agents whose cutoff vector ``w`` is exactly zero (e.g. coincident, equal velocities):
RVO2's line is ``0 * inf`` = NaN, which none of its comparisons act on, so the pair ignore each
other; we drop that line, which is the same. Deviation, only where RVO2 misbehaves: a line that
would hold infinities, where RVO2 returns NaN, is dropped too (a nonzero ``w`` whose square
underflows, e.g. agents 1e-32 m apart; subnormal distances between zero-radius agents).
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numba import njit

from mibe_lab.config import EnvConfig

_ENV = EnvConfig()
"""Defaults of the keyword arguments: the scenes' ORCA settings (``EnvConfig.orca_*``)."""

_F = np.float32
_ZERO = _F(0.0)
_HALF = _F(0.5)
_ONE = _F(1.0)
_EPS = _F(1e-5)  # RVO_EPSILON: below this |det| two lines count as parallel.
_LEAF = 10  # RVO_MAX_LEAF_SIZE: kd-tree nodes with at most this many agents are leaves.


@njit(cache=True)
def _det(ax, ay, bx, by):
    return ax * by - ay * bx


@njit(cache=True)
def _lp1(dx, dy, px, py, no, radius, optx, opty, dir_opt):
    """Optimise on line ``no`` subject to lines ``< no`` and the disc; (ok, x, y)."""
    dot = px[no] * dx[no] + py[no] * dy[no]
    disc = dot * dot + radius * radius - (px[no] * px[no] + py[no] * py[no])
    if disc < _ZERO:  # the max-speed disc misses the line entirely
        return False, _ZERO, _ZERO
    sq = math.sqrt(disc)
    t_left = -dot - sq
    t_right = -dot + sq
    for i in range(no):
        den = _det(dx[no], dy[no], dx[i], dy[i])
        num = _det(dx[i], dy[i], px[no] - px[i], py[no] - py[i])
        if abs(den) <= _EPS:  # (almost) parallel: either line i is slack or it kills line no
            if num < _ZERO:
                return False, _ZERO, _ZERO
            continue
        t = num / den
        # Written as std::min / std::max are, so ties (+-0) resolve as in C++.
        if den >= _ZERO:
            t_right = t if t < t_right else t_right
        else:
            t_left = t if t_left < t else t_left
        if t_left > t_right:
            return False, _ZERO, _ZERO
    if dir_opt:
        t = t_right if optx * dx[no] + opty * dy[no] > _ZERO else t_left
    else:
        t = dx[no] * (optx - px[no]) + dy[no] * (opty - py[no])
        if t < t_left:
            t = t_left
        elif t > t_right:
            t = t_right
    return True, px[no] + t * dx[no], py[no] + t * dy[no]


@njit(cache=True)
def _lp2(dx, dy, px, py, n, radius, optx, opty, dir_opt):
    """Incremental 2-D LP over ``n`` lines; (index of first infeasible line or n, x, y)."""
    if dir_opt:  # opt is a unit direction here: go as far as the disc allows
        rx, ry = optx * radius, opty * radius
    elif optx * optx + opty * opty > radius * radius:
        inv = _ONE / math.sqrt(optx * optx + opty * opty)  # normalize() = v * (1 / |v|)
        rx, ry = optx * inv * radius, opty * inv * radius
    else:
        rx, ry = optx, opty
    for i in range(n):
        if _det(dx[i], dy[i], px[i] - rx, py[i] - ry) > _ZERO:  # current result violates line i
            ok, nx, ny = _lp1(dx, dy, px, py, i, radius, optx, opty, dir_opt)
            if not ok:
                return i, rx, ry
            rx, ry = nx, ny
    return n, rx, ry


@njit(cache=True)
def _lp3(dx, dy, px, py, n, begin, radius, rx, ry, qdx, qdy, qpx, qpy):
    """Infeasible case: minimise the largest violation of lines ``begin..n`` (no obstacle lines)."""
    distance = _ZERO
    for i in range(begin, n):
        if _det(dx[i], dy[i], px[i] - rx, py[i] - ry) > distance:
            # Project lines j < i onto line i: each becomes the bisector of the two half-planes.
            m = 0
            for j in range(i):
                d = _det(dx[i], dy[i], dx[j], dy[j])
                if abs(d) <= _EPS:
                    if dx[i] * dx[j] + dy[i] * dy[j] > _ZERO:
                        continue  # same direction: line j adds nothing
                    qpx[m] = _HALF * (px[i] + px[j])
                    qpy[m] = _HALF * (py[i] + py[j])
                else:
                    t = _det(dx[j], dy[j], px[i] - px[j], py[i] - py[j]) / d
                    qpx[m] = px[i] + t * dx[i]
                    qpy[m] = py[i] + t * dy[i]
                ex, ey = dx[j] - dx[i], dy[j] - dy[i]
                inv = _ONE / math.sqrt(ex * ex + ey * ey)
                qdx[m], qdy[m] = ex * inv, ey * inv
                m += 1
            fail, nx, ny = _lp2(qdx, qdy, qpx, qpy, m, radius, -dy[i], dx[i], True)
            if fail >= m:  # on failure (float round-off only) RVO2 keeps the previous result
                rx, ry = nx, ny
            distance = _det(dx[i], dy[i], px[i] - rx, py[i] - ry)
    return rx, ry


@njit(cache=True)
def _build_tree(pos, mask, b, perm, node, box, stack):
    """RVO2's ``KdTree::buildAgentTree`` over scene ``b``'s present agents; their count.

    ``perm`` gets the agents (indices into ``pos``) in the tree's order; row ``k`` of ``node`` holds
    node ``k``'s ``begin, end, left, right`` and row ``k`` of ``box`` its ``minX, maxX, minY, maxY``
    (float32, as RVO2 computes them). Agents join in index order, as ``addAgent`` calls would add
    them to a fresh simulator. Up to ``_LEAF`` agents the root is a leaf: nothing to build.
    """
    n = 0
    for j in range(mask.shape[1]):
        if mask[b, j]:
            perm[n] = j
            n += 1
    node[0, 0], node[0, 1] = 0, n
    if n <= _LEAF:  # the root is the only leaf
        return n
    top = 0
    stack[0, 0], stack[0, 1], stack[0, 2] = 0, n, 0
    while top >= 0:
        begin, end, k = stack[top, 0], stack[top, 1], stack[top, 2]
        top -= 1
        node[k, 0], node[k, 1] = begin, end
        a = perm[begin]
        min_x = max_x = pos[b, a, 0]
        min_y = max_y = pos[b, a, 1]
        for q in range(begin + 1, end):  # std::max / std::min, operand order as in RVO2
            x, y = pos[b, perm[q], 0], pos[b, perm[q], 1]
            max_x = x if max_x < x else max_x
            min_x = x if x < min_x else min_x
            max_y = y if max_y < y else max_y
            min_y = y if y < min_y else min_y
        box[k, 0], box[k, 1], box[k, 2], box[k, 3] = min_x, max_x, min_y, max_y
        if end - begin <= _LEAF:
            continue
        vertical = max_x - min_x > max_y - min_y
        axis = 0 if vertical else 1
        split = _HALF * ((max_x + min_x) if vertical else (max_y + min_y))
        left, right = begin, end
        while left < right:  # RVO2's in-place partition: the agents' order depends on it
            while left < right and pos[b, perm[left], axis] < split:
                left += 1
            while right > left and pos[b, perm[right - 1], axis] >= split:
                right -= 1
            if left < right:
                perm[left], perm[right - 1] = perm[right - 1], perm[left]
                left += 1
                right -= 1
        if left == begin:
            left += 1
        node[k, 2], node[k, 3] = k + 1, k + 2 * (left - begin)
        stack[top + 1, 0], stack[top + 1, 1], stack[top + 1, 2] = left, end, node[k, 3]
        stack[top + 2, 0], stack[top + 2, 1], stack[top + 2, 2] = begin, left, node[k, 2]
        top += 2
    return n


@njit(cache=True, inline="always")
def _box_dist_sq(box, k, px, py):
    """Squared distance from ``(px, py)`` to node ``k``'s bounding box, in RVO2's float32 order."""
    a = box[k, 0] - px
    a = a if _ZERO < a else _ZERO
    c = px - box[k, 1]
    c = c if _ZERO < c else _ZERO
    e = box[k, 2] - py
    e = e if _ZERO < e else _ZERO
    f = py - box[k, 3]
    f = f if _ZERO < f else _ZERO
    return a * a + c * c + e * e + f * f


@njit(cache=True, inline="always")
def _insert_neighbor(nb_d, nb_j, cnt, cap, d2, j):
    """RVO2's ``insertAgentNeighbor``: agent ``j`` at squared distance ``d2`` into the sorted list.

    The farthest is dropped when the list holds ``cap``. Returns the new count and ``j``'s slot.
    """
    if cnt < cap:
        cnt += 1
    k = cnt - 1
    while k != 0 and d2 < nb_d[k - 1]:
        nb_d[k], nb_j[k] = nb_d[k - 1], nb_j[k - 1]
        k -= 1
    nb_d[k], nb_j[k] = d2, j
    return cnt, k


@njit(cache=True, inline="always")
def _neighbors_by_index(pos, mask, b, i, range_sq, cap, nb_d, nb_j):
    """RVO2's ``computeNeighbors`` for agent ``i`` of scene ``b``, meeting the agents in index order.

    ``Agent::insertAgentNeighbor``'s sorted insertion: the ``cap`` closest agents with
    ``distSq < range_sq`` (squared distances in ``nb_d``, agents in ``nb_j``), closest first; once
    ``cap`` are kept the range shrinks to the farthest of them. Returns the count kept, negated
    and minus one (``-count - 1``) if an exact distance tie among the kept agents, or with the
    one cut at the end of a full list, makes the order of meeting matter. RVO2's kd-tree meets
    agents in index order when it is a single leaf (up to ``_LEAF`` agents); else ``_neighbors``
    redoes the search in its order. Without such a tie every order gives the same list.
    """
    cnt = 0
    tie = False
    pix, piy = pos[b, i, 0], pos[b, i, 1]
    for j in range(pos.shape[1] if cap > 0 else 0):
        if j == i or not mask[b, j]:
            continue
        ddx, ddy = pix - pos[b, j, 0], piy - pos[b, j, 1]
        d2 = ddx * ddx + ddy * ddy
        if d2 < range_sq:
            cnt, k = _insert_neighbor(nb_d, nb_j, cnt, cap, d2, j)
            if k != 0 and nb_d[k - 1] == d2:  # equal distances are contiguous: only k - 1 can be
                tie = True
            if cnt == cap:
                range_sq = nb_d[cnt - 1]
        elif cnt == cap and d2 == range_sq:  # cut only for coming after an equal distance
            tie = True
    return -cnt - 1 if tie else cnt


@njit(cache=True)
def _neighbors(pos, b, i, range_sq, cap, nb_d, nb_j, perm, node, box, stack):
    """:func:`_neighbors_by_index`, meeting the agents in the order RVO2's kd-tree query does.

    ``queryAgentTreeRecursive``: ``perm``'s order inside a leaf, the child whose box is nearer
    first (the right one on equal box distances), subtrees whose box is out of range skipped.
    ``perm``, ``node`` and ``box`` come from ``_build_tree``. Returns the count kept.
    """
    cnt = 0
    if cap <= 0:
        return 0
    pix, piy = pos[b, i, 0], pos[b, i, 1]
    # Depth first with an explicit stack. A child is tested against the range when it is popped:
    # the recursion, too, tests the second child only after the first one's subtree (the range
    # may have shrunk meanwhile). The root (node 0) is always visited.
    top = 0
    stack[0, 0] = 0
    while top >= 0:
        k = stack[top, 0]
        top -= 1
        if k != 0 and _box_dist_sq(box, k, pix, piy) >= range_sq:
            continue
        if node[k, 1] - node[k, 0] <= _LEAF:
            for q in range(node[k, 0], node[k, 1]):
                j = perm[q]
                if j == i:
                    continue
                ddx, ddy = pix - pos[b, j, 0], piy - pos[b, j, 1]
                d2 = ddx * ddx + ddy * ddy
                if d2 < range_sq:  # as in _neighbors_by_index
                    cnt, _ = _insert_neighbor(nb_d, nb_j, cnt, cap, d2, j)
                    if cnt == cap:
                        range_sq = nb_d[cnt - 1]
            continue
        left, right = node[k, 2], node[k, 3]
        if _box_dist_sq(box, left, pix, piy) < _box_dist_sq(box, right, pix, piy):
            near, far = left, right
        else:
            near, far = right, left
        stack[top + 1, 0], stack[top + 2, 0] = far, near
        top += 2
    return cnt


@njit(cache=True, inline="always")
def _orca_line(pix, piy, vix, viy, ri, pjx, pjy, vjx, vjy, rj, inv_th, inv_dt):
    """Agent i's ORCA half-plane for neighbour j: ``(ok, direction x, y, point x, y)``.

    ``u`` is the smallest change of the relative velocity ``v_i - v_j`` that leaves the velocity
    obstacle (truncated at the time horizon, or at one step if the two overlap); the line passes
    through ``v_i + u / 2``, permitted side left of its unit direction. Callers drop lines with
    ``ok`` False: those RVO2 would fill with NaN or inf (see module docstring). Scalars in: inlined
    helpers taking the arrays slowed the kernel ~25 %.
    """
    rpx, rpy = pjx - pix, pjy - piy
    rvx, rvy = vix - vjx, viy - vjy
    dist_sq = rpx * rpx + rpy * rpy
    cr = ri + rj
    cr_sq = cr * cr
    if dist_sq > cr_sq:  # apart: velocity obstacle truncated at time_horizon
        wx, wy = rvx - inv_th * rpx, rvy - inv_th * rpy
        w_len_sq = wx * wx + wy * wy
        dot = wx * rpx + wy * rpy
        if dot < _ZERO and dot * dot > cr_sq * w_len_sq:
            # Closest boundary point is on the cutoff circle.
            w_len = math.sqrt(w_len_sq)
            inv = _ONE / w_len
            ux, uy = wx * inv, wy * inv
            ldx, ldy = uy, -ux
            s = cr * inv_th - w_len
            ux, uy = s * ux, s * uy
        else:  # closest boundary point is on a leg of the cone
            leg = math.sqrt(dist_sq - cr_sq)
            inv = _ONE / dist_sq
            if _det(rpx, rpy, wx, wy) > _ZERO:
                ldx = (rpx * leg - rpy * cr) * inv
                ldy = (rpx * cr + rpy * leg) * inv
            else:
                ldx = -(rpx * leg + rpy * cr) * inv
                ldy = -(-rpx * cr + rpy * leg) * inv
            dv = rvx * ldx + rvy * ldy
            ux, uy = dv * ldx - rvx, dv * ldy - rvy
    else:  # already overlapping: resolve within one time step
        wx, wy = rvx - inv_dt * rpx, rvy - inv_dt * rpy
        w_len = math.sqrt(wx * wx + wy * wy)
        if w_len == _ZERO:  # RVO2's line is 0 * inf = NaN here, which its LPs never act on
            return False, _ZERO, _ZERO, _ZERO, _ZERO
        inv = _ONE / w_len
        ux, uy = wx * inv, wy * inv
        ldx, ldy = uy, -ux
        s = cr * inv_dt - w_len
        ux, uy = s * ux, s * uy
    lpx, lpy = vix + _HALF * ux, viy + _HALF * uy  # each agent takes half the effort
    return np.isfinite(ldx + ldy + lpx + lpy), ldx, ldy, lpx, lpy


@njit(cache=True)
def orca_kernel(pos, vel, pref, rad, vmax, mask, range_sq0, cap, inv_th, inv_dt, out, used_lp3, n_compute):
    """New velocities of the present agents ``0..n_compute-1`` into ``out`` (zeros elsewhere).

    No input checks. Every agent decides from the old states alone, so computing a prefix of the
    agents (the ORCA robot is agent 0 of its scene) gives those agents exactly what computing all
    of them would.

    Float32 C-contiguous ``pos, vel, pref`` ``(B, N, 2)``, ``rad, vmax`` ``(B, N)``, bool ``mask``
    ``(B, N)``; the float32 constants ``range_sq0 = neighbor_dist**2``, ``inv_th = 1 / time_horizon``,
    ``inv_dt = 1 / dt`` and ``cap = min(max_neighbors, N - 1)`` as ``kernel_constants`` makes them.
    ``used_lp3`` marks the agents whose linear program was infeasible (linearProgram3 decided).
    """
    n_b, n_a = mask.shape
    n_compute = min(n_compute, n_a)
    nb_d, nb_j = np.empty(cap, np.float32), np.empty(cap, np.int64)
    dx, dy = np.empty(cap, np.float32), np.empty(cap, np.float32)
    px, py = np.empty(cap, np.float32), np.empty(cap, np.float32)
    qdx, qdy = np.empty(cap, np.float32), np.empty(cap, np.float32)
    qpx, qpy = np.empty(cap, np.float32), np.empty(cap, np.float32)
    perm = np.empty(n_a, np.int64)
    node = np.empty((max(2 * n_a - 1, 1), 4), np.int64)
    box = np.empty((max(2 * n_a - 1, 1), 4), np.float32)
    stack = np.empty((2 * n_a + 2, 3), np.int64)
    for b in range(n_b):
        n_tree = -1  # scene b's kd-tree: built when a tie first needs it, then its agent count
        for i in range(n_a):
            out[b, i, 0] = _ZERO
            out[b, i, 1] = _ZERO
            used_lp3[b, i] = False
            if not mask[b, i] or i >= n_compute:
                continue
            pix, piy, vix, viy = pos[b, i, 0], pos[b, i, 1], vel[b, i, 0], vel[b, i, 1]
            # One ORCA half-plane (point p, direction d; allowed side is left of d) per neighbour.
            n_lines = 0
            n_nb = _neighbors_by_index(pos, mask, b, i, range_sq0, cap, nb_d, nb_j)
            if n_nb < 0:  # an exact tie: RVO2's kd-tree order decides
                n_nb = -n_nb - 1
                if n_tree < 0:
                    n_tree = _build_tree(pos, mask, b, perm, node, box, stack)
                if n_tree > _LEAF:
                    n_nb = _neighbors(pos, b, i, range_sq0, cap, nb_d, nb_j, perm, node, box, stack)
            for k in range(n_nb):
                j = nb_j[k]
                ok, ldx, ldy, lpx, lpy = _orca_line(
                    pix,
                    piy,
                    vix,
                    viy,
                    rad[b, i],
                    pos[b, j, 0],
                    pos[b, j, 1],
                    vel[b, j, 0],
                    vel[b, j, 1],
                    rad[b, j],
                    inv_th,
                    inv_dt,
                )
                if ok:
                    dx[n_lines], dy[n_lines], px[n_lines], py[n_lines] = ldx, ldy, lpx, lpy
                    n_lines += 1
            ms = vmax[b, i]
            fail, rx, ry = _lp2(dx, dy, px, py, n_lines, ms, pref[b, i, 0], pref[b, i, 1], False)
            if fail < n_lines:
                used_lp3[b, i] = True
                rx, ry = _lp3(dx, dy, px, py, n_lines, fail, ms, rx, ry, qdx, qdy, qpx, qpy)
            out[b, i, 0] = rx
            out[b, i, 1] = ry


BAD_NONE, BAD_ROBOT, BAD_HUMAN, BAD_RADIUS = 0, 1, 2, 3
"""``robot_orca``'s return codes: all valid; a non-finite robot or human value; a radius <= 0."""


@njit(cache=True)
def robot_orca(robot, humans, present, pad, v_pref, range_sq, cap, inv_th, inv_dt, out):
    """The ORCA robot's velocities into ``out`` ``(B, 2)``; returns a ``BAD_*`` code (0: all valid).

    ``policies.orca.OrcaPolicy``'s decision in one compiled call (here, beside ``orca_kernel``, so
    that numba's cache of it is renewed whenever this file changes). It checks the state
    (finite, radii > 0), packs robot-first float32 scenes (robot preferred velocity towards its goal
    capped at ``v_pref``, as ``sim.crowd.preferred_velocity``; humans' 0, since the robot cannot know
    their goals), and runs ``orca_kernel`` for agent 0 only. Humans where ``present`` ``(B, N)`` is
    False are neither checked nor seen. ``robot`` is ``(B, 9)`` and ``humans``
    ``(B, N, 5)`` in ``mibe_lab.state``'s layout; the float64 arithmetic before each float32 cast is
    ``preferred_velocity``'s and the padding's, in their order, so the velocities are bit-identical
    to ``orca_velocities`` on the same scene (``tests/policies/test_orca_policy.py``).
    """
    n_b, n_h = humans.shape[0], humans.shape[1]
    for b in range(n_b):
        for k in range(robot.shape[1]):
            if not np.isfinite(robot[b, k]):
                return BAD_ROBOT
        for j in range(n_h):
            if not present[b, j]:
                continue
            for k in range(humans.shape[2]):
                if not np.isfinite(humans[b, j, k]):
                    return BAD_HUMAN
    for b in range(n_b):
        if robot[b, 4] <= 0:
            return BAD_RADIUS
        for j in range(n_h):
            if present[b, j] and humans[b, j, 4] <= 0:
                return BAD_RADIUS
    n_a = n_h + 1
    pos = np.empty((n_b, n_a, 2), np.float32)
    vel = np.empty((n_b, n_a, 2), np.float32)
    pref = np.zeros((n_b, n_a, 2), np.float32)
    rad = np.empty((n_b, n_a), np.float32)
    vmax = np.empty((n_b, n_a), np.float32)
    mask = np.ones((n_b, n_a), np.bool_)
    v_pref32 = np.float32(v_pref)
    for b in range(n_b):
        pos[b, 0, 0], pos[b, 0, 1] = robot[b, 0], robot[b, 1]
        vel[b, 0, 0], vel[b, 0, 1] = robot[b, 2], robot[b, 3]
        dx, dy = robot[b, 5] - robot[b, 0], robot[b, 6] - robot[b, 1]
        dist = np.sqrt(dx * dx + dy * dy)
        scale = robot[b, 7] / max(dist, 1e-12) if dist > robot[b, 7] else 1.0
        pref[b, 0, 0], pref[b, 0, 1] = dx * scale, dy * scale
        rad[b, 0] = robot[b, 4] + pad
        vmax[b, 0] = robot[b, 7]
        for j in range(n_h):
            mask[b, j + 1] = present[b, j]
            pos[b, j + 1, 0], pos[b, j + 1, 1] = humans[b, j, 0], humans[b, j, 1]
            vel[b, j + 1, 0], vel[b, j + 1, 1] = humans[b, j, 2], humans[b, j, 3]
            rad[b, j + 1] = humans[b, j, 4] + pad
            vmax[b, j + 1] = v_pref32
    new = np.empty((n_b, n_a, 2), np.float32)
    used = np.empty((n_b, n_a), np.bool_)
    orca_kernel(pos, vel, pref, rad, vmax, mask, range_sq, cap, inv_th, inv_dt, new, used, 1)
    for b in range(n_b):
        out[b, 0], out[b, 1] = new[b, 0, 0], new[b, 0, 1]
    return BAD_NONE


_F32_ROUNDS_TO_INF = 2.0**128 - 2.0**103  # float32(x) is inf from here on (FLT_MAX + half an ulp)


def _as_scalar(name, value, allow_zero):
    """``value`` as a float32 after checking it is finite and > 0 (>= 0 with ``allow_zero``)."""
    try:  # plain Python arithmetic: numpy's errstate and scalar ufuncs cost microseconds a call
        v = float(value) if isinstance(value, (float, int)) or np.ndim(value) == 0 else math.nan
    except (TypeError, ValueError):  # not a number at all
        v = math.nan
    x = _F(v) if abs(v) < _F32_ROUNDS_TO_INF else _F(math.inf)  # NaN lands here too
    if not (x > 0 or (allow_zero and x == 0)) or x == math.inf:
        allowed = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {allowed} (in float32); got {value!r}")
    return x


def kernel_constants(neighbor_dist, max_neighbors, time_horizon, dt, num_agents):
    """The kernel's float32 constants ``(range_sq, cap, inv_th, inv_dt)``, unchecked.

    ``range_sq`` and the inverses are RVO2's ``neighborDist_ * neighborDist_``,
    ``1.0f / timeHorizon_`` and ``1.0f / timeStep``. Keeping ``cap = min(max_neighbors, N - 1)``
    neighbours is the same as RVO2's list of ``max_neighbors``: it can never hold more.
    """
    nd = _F(neighbor_dist)
    cap = min(int(max_neighbors), max(int(num_agents) - 1, 0))
    return nd * nd, cap, _ONE / _F(time_horizon), _ONE / _F(dt)


def _constants(neighbor_dist, max_neighbors, time_horizon, dt, num_agents):
    """:func:`kernel_constants` after checking the parameters (ValueError naming the bad one)."""
    _as_scalar("neighbor_dist", neighbor_dist, allow_zero=True)
    _as_scalar("time_horizon", time_horizon, allow_zero=False)
    _as_scalar("dt", dt, allow_zero=False)
    if (
        isinstance(max_neighbors, bool)
        or not isinstance(max_neighbors, numbers.Integral)
        or max_neighbors < 0
    ):
        raise ValueError(f"max_neighbors must be an integer >= 0; got {max_neighbors!r}")
    return kernel_constants(neighbor_dist, max_neighbors, time_horizon, dt, num_agents)


def _validate(positions, velocities, pref_velocities, radii, max_speeds, mask):
    """Float32 C-contiguous copies and the bool mask, checked.

    Only present agents' entries are checked (padding is free). A bad entry raises a ValueError
    naming the array, what is allowed, the offending value and its index.
    """
    pos = np.asarray(positions)
    if pos.ndim != 3 or pos.shape[2] != 2:
        raise ValueError(f"positions must have shape (B, N, 2); got {pos.shape}")
    bn = pos.shape[:2]
    if mask is None:
        m = None
    else:
        m = np.asarray(mask)
        if m.shape != bn or m.dtype != np.bool_:
            raise ValueError(f"mask must be a bool array of shape {bn}; got {m.dtype} {m.shape}")
        m = np.ascontiguousarray(m)
    arrays = []
    with np.errstate(over="ignore"):  # float32 overflow becomes inf, reported below
        for name, val, shape in (
            ("positions", pos, bn + (2,)),
            ("velocities", velocities, bn + (2,)),
            ("pref_velocities", pref_velocities, bn + (2,)),
            ("radii", radii, bn),
            ("max_speeds", max_speeds, bn),
        ):
            val = np.asarray(val)
            if val.shape != shape:
                raise ValueError(f"{name} must have shape {shape}; got {val.shape}")
            arr = np.ascontiguousarray(val, dtype=np.float32)
            sel = arr if m is None else arr[m]
            if not np.isfinite(sel).all():
                _raise_bad(name, "finite and within float32 range", val, ~np.isfinite(arr), m)
            if len(shape) == 2 and (sel < 0).any():
                _raise_bad(name, ">= 0", val, arr < 0, m)
            arrays.append(arr)
    return (*arrays, np.ones(bn, np.bool_) if m is None else m)


def _raise_bad(name, allowed, val, bad, mask):
    if mask is not None:
        bad &= mask if bad.ndim == 2 else mask[..., None]
    index = tuple(int(k) for k in np.argwhere(bad)[0])
    raise ValueError(f"{name} must be {allowed} for present agents; got {val[index]} at index {index}")


def _run(pos, vel, pref, rad, vmax, mask, constants, agents=None):
    """The kernel on prepared float32 arrays: float32 ``(B, N, 2)`` velocities, LP3 flags."""
    n_b, n_a = mask.shape
    out = np.empty((n_b, n_a, 2), np.float32)
    used = np.empty((n_b, n_a), np.bool_)
    orca_kernel(pos, vel, pref, rad, vmax, mask, *constants, out, used, n_a if agents is None else agents)
    return out, used


def _orca_with_flags(
    positions,
    velocities,
    pref_velocities,
    radii,
    max_speeds,
    *,
    neighbor_dist=_ENV.orca_neighbor_dist,
    max_neighbors=_ENV.orca_max_neighbors,
    time_horizon=_ENV.orca_time_horizon,
    dt=_ENV.time_step,
    mask=None,
):
    """:func:`orca_velocities` plus a ``(B, N)`` bool array: who hit the infeasible LP3 branch."""
    *arrays, m = _validate(positions, velocities, pref_velocities, radii, max_speeds, mask)
    constants = _constants(neighbor_dist, max_neighbors, time_horizon, dt, m.shape[1])
    out, used = _run(*arrays, m, constants)
    return out.astype(np.float64), used


def orca_velocities_unchecked(
    positions,
    velocities,
    pref_velocities,
    radii,
    max_speeds,
    *,
    neighbor_dist=_ENV.orca_neighbor_dist,
    max_neighbors=_ENV.orca_max_neighbors,
    time_horizon=_ENV.orca_time_horizon,
    dt=_ENV.time_step,
    mask=None,
    agents=None,
):
    """:func:`orca_velocities` without any input checks, for callers that checked already.

    Same arguments and, for valid inputs, bit-identical results. ``agents=k`` computes only the
    first ``k`` agents of every scene (the others get 0): their velocities are exactly those of
    the full call, since every agent decides from the old states (the ORCA robot is agent 0).
    Invalid inputs (wrong shapes,
    NaN, negative radii, ``dt <= 0``, ...) are not detected and give undefined results or errors
    from deep inside. For package code whose inputs are valid by construction (the simulator, the
    ORCA policy); everything else should call :func:`orca_velocities`.
    """
    f32 = np.float32
    pos = np.ascontiguousarray(positions, f32)
    m = np.ones(pos.shape[:2], np.bool_) if mask is None else np.ascontiguousarray(mask, np.bool_)
    constants = kernel_constants(neighbor_dist, max_neighbors, time_horizon, dt, m.shape[1])
    out, _ = _run(
        pos,
        np.ascontiguousarray(velocities, f32),
        np.ascontiguousarray(pref_velocities, f32),
        np.ascontiguousarray(radii, f32),
        np.ascontiguousarray(max_speeds, f32),
        m,
        constants,
        agents,
    )
    return out.astype(np.float64)


def orca_velocities(
    positions,
    velocities,
    pref_velocities,
    radii,
    max_speeds,
    *,
    neighbor_dist=_ENV.orca_neighbor_dist,
    max_neighbors=_ENV.orca_max_neighbors,
    time_horizon=_ENV.orca_time_horizon,
    dt=_ENV.time_step,
    mask=None,
):
    """New ORCA velocities for every agent of a batch of scenes (RVO2 semantics, no obstacles).

    All agents decide from the *old* velocities, as in ``RVOSimulator::doStep``; positions are not
    advanced (do ``positions += new_velocities * dt`` yourself). Arithmetic is float32 and the
    results are those of RVO2 2.0.3 (see the module docstring). Every call checks its inputs;
    package code whose inputs are valid by construction can skip that with
    ``orca_velocities_unchecked`` (same arguments, same results).

    Args:
        positions: ``(B, N, 2)`` agent centres, m.
        velocities: ``(B, N, 2)`` current velocities, m/s.
        pref_velocities: ``(B, N, 2)`` preferred velocities, m/s.
        radii: ``(B, N)`` agent radii (>= 0), m.
        max_speeds: ``(B, N)`` speed limits (>= 0), m/s.
        neighbor_dist: only agents closer than this (centre to centre) are considered, m.
        max_neighbors: at most this many closest neighbours are considered (>= 0).
        time_horizon: how far ahead collisions are avoided (> 0), s.
        dt: simulation time step (> 0), s; sets how fast overlaps are resolved.
        mask: ``(B, N)`` bool, True where an agent is present; None means all present. Absent
            agents are ignored as neighbours, get velocity 0, and their entries may hold anything.

    Returns:
        ``(B, N, 2)`` float64 array of new velocities, m/s (values are float32-exact). Where an
        agent's linear program is infeasible, RVO2's linearProgram3 (and so this function) can
        return more than its max speed.

    Raises:
        ValueError: naming the offending value (and, for arrays, its index): on wrong shapes,
            non-finite (or float32-overflowing) inputs, negative radii or
            max speeds, ``dt`` or ``time_horizon`` <= 0, ``neighbor_dist`` < 0 or
            ``max_neighbors`` not an integer >= 0.
    """
    return _orca_with_flags(
        positions,
        velocities,
        pref_velocities,
        radii,
        max_speeds,
        neighbor_dist=neighbor_dist,
        max_neighbors=max_neighbors,
        time_horizon=time_horizon,
        dt=dt,
        mask=mask,
    )[0]


def orca_half_planes(
    positions,
    velocities,
    radii,
    agent,
    *,
    neighbor_dist=_ENV.orca_neighbor_dist,
    max_neighbors=_ENV.orca_max_neighbors,
    time_horizon=_ENV.orca_time_horizon,
    dt=_ENV.time_step,
):
    """The ORCA half-planes one agent of one scene must respect, as :func:`orca_velocities` builds.

    Built by the kernel's own helpers (``_neighbors_by_index`` / ``_neighbors``, ``_orca_line``):
    exactly the constraints of the agent's linear program (a neighbour whose line RVO2 fills with
    NaN, e.g. a coincident one with the same velocity, constrains nothing and is left out). Line
    ``k`` permits ``v`` with ``det(directions[k], v - points[k]) >= 0`` (left of the direction, as
    in RVO2); ``points[k] = v_agent + u / 2``, ``u`` the smallest change of the relative velocity
    that clears neighbour ``neighbors[k]``'s velocity obstacle.

    Args:
        positions: ``(N, 2)`` agent centres, m.
        velocities: ``(N, 2)`` current velocities, m/s.
        radii: ``(N,)`` agent radii (>= 0), m.
        agent: index of the agent whose half-planes are wanted, ``0 <= agent < N``.
        neighbor_dist: only agents closer than this (centre to centre) are considered, m.
        max_neighbors: at most this many closest neighbours are considered (>= 0).
        time_horizon: how far ahead collisions are avoided (> 0), s.
        dt: simulation time step (> 0), s; sets how fast overlaps are resolved.

    Returns:
        Dict of ``neighbors`` ``(K,)`` (closest first, RVO2's line order), ``points`` and unit
        ``directions`` ``(K, 2)`` (m/s; float64 holding float32 values), K <= max_neighbors.

    Raises:
        ValueError: on wrong shapes, ``agent`` out of range, or what ``orca_velocities`` rejects.
    """
    pos, vel, rad = np.asarray(positions), np.asarray(velocities), np.asarray(radii)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ValueError(f"positions must have shape (N, 2); got {pos.shape}")
    n_a = pos.shape[0]
    if vel.shape != pos.shape:
        raise ValueError(f"velocities must have shape {pos.shape}; got {vel.shape}")
    if rad.shape != (n_a,):
        raise ValueError(f"radii must have shape ({n_a},); got {rad.shape}")
    if isinstance(agent, bool) or not isinstance(agent, numbers.Integral) or not 0 <= agent < n_a:
        raise ValueError(f"agent must be an integer index in [0, {n_a}); got {agent!r}")
    agent = int(agent)
    pos, vel, _, rad, _, mask = _validate(
        pos[None], vel[None], np.zeros((1, n_a, 2)), rad[None], np.ones((1, n_a)), None
    )
    range_sq, cap, inv_th, inv_dt = _constants(neighbor_dist, max_neighbors, time_horizon, dt, n_a)
    perm = np.empty(n_a, np.int64)
    node = np.empty((max(2 * n_a - 1, 1), 4), np.int64)
    box = np.empty((max(2 * n_a - 1, 1), 4), np.float32)
    stack = np.empty((2 * n_a + 2, 3), np.int64)
    nb_d, nb_j = np.empty(cap, np.float32), np.empty(cap, np.int64)
    count = _neighbors_by_index(pos, mask, 0, agent, range_sq, cap, nb_d, nb_j)
    if count < 0:  # as the kernel does
        count = -count - 1
        if _build_tree(pos, mask, 0, perm, node, box, stack) > _LEAF:
            count = _neighbors(pos, 0, agent, range_sq, cap, nb_d, nb_j, perm, node, box, stack)
    (pix, piy), (vix, viy), ri = pos[0, agent], vel[0, agent], rad[0, agent]
    neighbors, lines = [], []
    for j in nb_j[:count]:
        ok, *line = _orca_line(
            pix,
            piy,
            vix,
            viy,
            ri,
            pos[0, j, 0],
            pos[0, j, 1],
            vel[0, j, 0],
            vel[0, j, 1],
            rad[0, j],
            inv_th,
            inv_dt,
        )
        if ok:
            neighbors.append(int(j))
            lines.append(line)
    lines = np.array(lines, np.float64).reshape(-1, 4)
    return {
        "neighbors": np.array(neighbors, np.int64),
        "points": lines[:, 2:].copy(),
        "directions": lines[:, :2].copy(),
    }
