"""ORCA velocities for many crowds at once: a float32 numba port of RVO2's agent step.

Each human takes the velocity closest to its preferred one inside its max-speed disc and on the
permitted side of one ORCA half-plane per neighbour (van den Berg et al., 2011). We reproduce
``Agent::computeNeighbors`` + ``Agent::computeNewVelocity`` of the C++ RVO2 library (agent-agent
lines only, no obstacles) for a batch of scenes instead of driving one ``RVOSimulator`` per scene.
``orca_half_planes`` shows one agent's lines, built by the kernel's own helpers.

Why float32 and odd-looking arithmetic: RVO2 computes in ``float``, and its ``Vector2 / s``
multiplies by ``1.0f / s``. The infeasible branch (linearProgram3) is ill-conditioned, so a float64
port drifts from the C++ by up to metres per second there; repeating every operation in float32,
in RVO2's order, matches it bit for bit (``tests/sim/test_orca.py`` checks against ``pyrvo``).

Neighbour ties: RVO2 keeps the ``max_neighbors`` closest agents with ``distSq < neighborDist**2``,
sorted by ``distSq``, equal distances in the order its kd-tree visits agents. We visit agents in
index order, which *is* RVO2's order for up to 10 agents (its kd-tree is then a single leaf); in
larger crowds exactly equal float32 distances may be ordered (or cut) differently.

Deviations, only where RVO2 misbehaves: (1) float32 round-off in linearProgram3 can return a speed
above ``max_speed`` (in dense random crowds ~1 % of agents by > 1e-5 relative, a few by several
times); we rescale such results onto the max-speed circle. (2) For overlapping agents whose cutoff
vector ``w`` is exactly zero (e.g. coincident, equal velocities) RVO2 divides 0 by 0 and returns
NaN; we push the pair apart along x (lower index to +x). Any other line that would hold non-finite
numbers (subnormal distances between zero-radius agents) is dropped.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numba import njit

_F = np.float32
_ZERO = _F(0.0)
_HALF = _F(0.5)
_ONE = _F(1.0)
_EPS = _F(1e-5)  # RVO_EPSILON: below this |det| two lines count as parallel.
_CLIP = _F(1.00001)  # speed**2 beyond max_speed**2 * _CLIP is round-off, not a decision: clip it.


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


@njit(cache=True, inline="always")
def _neighbors(pos, mask, b, i, range_sq, cap, nb_d, nb_j):
    """RVO2's ``computeNeighbors`` for agent ``i`` of scene ``b``: the count kept in ``nb_j``.

    ``insertAgentNeighbor``'s sorted insertion (squared distances in ``nb_d``); once ``cap``
    agents are kept, the range shrinks to the farthest of them.
    """
    cnt = 0
    pix, piy = pos[b, i, 0], pos[b, i, 1]
    for j in range(pos.shape[1] if cap > 0 else 0):
        if j == i or not mask[b, j]:
            continue
        ddx, ddy = pix - pos[b, j, 0], piy - pos[b, j, 1]
        d2 = ddx * ddx + ddy * ddy
        if d2 < range_sq:
            if cnt < cap:
                cnt += 1
            k = cnt - 1
            while k != 0 and d2 < nb_d[k - 1]:
                nb_d[k], nb_j[k] = nb_d[k - 1], nb_j[k - 1]
                k -= 1
            nb_d[k], nb_j[k] = d2, j
            if cnt == cap:
                range_sq = nb_d[cnt - 1]
    return cnt


@njit(cache=True, inline="always")
def _orca_line(pix, piy, vix, viy, ri, pjx, pjy, vjx, vjy, rj, i_first, inv_th, inv_dt):
    """Agent i's ORCA half-plane for neighbour j: ``(ok, direction x, y, point x, y)``.

    ``u`` is the smallest change of the relative velocity ``v_i - v_j`` that leaves the velocity
    obstacle (truncated at the time horizon, or at one step if the two overlap); the line passes
    through ``v_i + u / 2``, permitted side left of its unit direction. ``i_first`` (i has the lower
    index) breaks the tie of coincident agents; callers drop lines with ``ok`` False (non-finite,
    see module docstring). Scalars in: inlined helpers taking the arrays slowed the kernel ~25 %.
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
        if w_len > _ZERO:
            inv = _ONE / w_len
            ux, uy = wx * inv, wy * inv
        else:  # RVO2 would divide 0 by 0 here; see module docstring.
            ux, uy = (_ONE if i_first else -_ONE), _ZERO
        ldx, ldy = uy, -ux
        s = cr * inv_dt - w_len
        ux, uy = s * ux, s * uy
    lpx, lpy = vix + _HALF * ux, viy + _HALF * uy  # each agent takes half the effort
    return np.isfinite(ldx + ldy + lpx + lpy), ldx, ldy, lpx, lpy


@njit(cache=True)
def _orca_kernel(pos, vel, pref, rad, vmax, mask, range_sq0, cap, inv_th, inv_dt, out, used_lp3):
    n_b, n_a = mask.shape
    nb_d, nb_j = np.empty(cap, np.float32), np.empty(cap, np.int64)
    dx, dy = np.empty(cap, np.float32), np.empty(cap, np.float32)
    px, py = np.empty(cap, np.float32), np.empty(cap, np.float32)
    qdx, qdy = np.empty(cap, np.float32), np.empty(cap, np.float32)
    qpx, qpy = np.empty(cap, np.float32), np.empty(cap, np.float32)
    for b in range(n_b):
        for i in range(n_a):
            out[b, i, 0] = _ZERO
            out[b, i, 1] = _ZERO
            used_lp3[b, i] = False
            if not mask[b, i]:
                continue
            pix, piy, vix, viy = pos[b, i, 0], pos[b, i, 1], vel[b, i, 0], vel[b, i, 1]
            # One ORCA half-plane (point p, direction d; allowed side is left of d) per neighbour.
            n_lines = 0
            for k in range(_neighbors(pos, mask, b, i, range_sq0, cap, nb_d, nb_j)):
                j = nb_j[k]
                ok, ldx, ldy, lpx, lpy = _orca_line(
                    pix, piy, vix, viy, rad[b, i], pos[b, j, 0], pos[b, j, 1], vel[b, j, 0],
                    vel[b, j, 1], rad[b, j], i < j, inv_th, inv_dt)
                if ok:
                    dx[n_lines], dy[n_lines], px[n_lines], py[n_lines] = ldx, ldy, lpx, lpy
                    n_lines += 1
            ms = vmax[b, i]
            fail, rx, ry = _lp2(dx, dy, px, py, n_lines, ms, pref[b, i, 0], pref[b, i, 1], False)
            if fail < n_lines:
                used_lp3[b, i] = True
                rx, ry = _lp3(dx, dy, px, py, n_lines, fail, ms, rx, ry, qdx, qdy, qpx, qpy)
            sp_sq = rx * rx + ry * ry
            if sp_sq > ms * ms * _CLIP:  # see module docstring: RVO2 can overshoot here
                inv = _ONE / math.sqrt(sp_sq)
                rx, ry = rx * inv * ms, ry * inv * ms
            out[b, i, 0] = rx
            out[b, i, 1] = ry


def _as_scalar(name, value, allow_zero):
    with np.errstate(over="ignore"):  # float32 overflow becomes inf, reported below
        x = _F(value)
    if not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        allowed = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {allowed} (in float32); got {value!r}")
    return x


def _constants(neighbor_dist, max_neighbors, time_horizon, dt, num_agents):
    """The kernel's float32 constants ``(range_sq, cap, inv_th, inv_dt)``, checked."""
    nd = _as_scalar("neighbor_dist", neighbor_dist, allow_zero=True)
    th = _as_scalar("time_horizon", time_horizon, allow_zero=False)
    step = _as_scalar("dt", dt, allow_zero=False)
    if isinstance(max_neighbors, bool) or not isinstance(max_neighbors, numbers.Integral) \
            or max_neighbors < 0:
        raise ValueError(f"max_neighbors must be an integer >= 0; got {max_neighbors!r}")
    # Keeping min(max_neighbors, N - 1) is the same as RVO2's list: it can never hold more.
    cap = int(min(int(max_neighbors), max(num_agents - 1, 0)))
    return nd * nd, cap, _ONE / th, _ONE / step


def _validate(positions, velocities, pref_velocities, radii, max_speeds, mask):
    """Float32 C-contiguous copies; only present agents' entries are checked (padding is free)."""
    pos = np.asarray(positions)
    if pos.ndim != 3 or pos.shape[2] != 2:
        raise ValueError(f"positions must have shape (B, N, 2); got {pos.shape}")
    bn = pos.shape[:2]
    m = np.ones(bn, np.bool_) if mask is None else np.ascontiguousarray(mask)
    if m.shape != bn or m.dtype != np.bool_:
        raise ValueError(f"mask must be a bool array of shape {bn}; got {m.dtype} {m.shape}")
    arrays = []
    for name, val, shape in (("positions", pos, bn + (2,)), ("velocities", velocities, bn + (2,)),
                             ("pref_velocities", pref_velocities, bn + (2,)),
                             ("radii", radii, bn), ("max_speeds", max_speeds, bn)):
        val = np.asarray(val)
        if val.shape != shape:
            raise ValueError(f"{name} must have shape {shape}; got {val.shape}")
        with np.errstate(over="ignore"):
            arr = np.ascontiguousarray(val, dtype=np.float32)
        sel = arr[m]
        if not np.all(np.isfinite(sel)):
            raise ValueError(f"{name} must be finite and within float32 range for present "
                             f"agents; got {val[m][~np.isfinite(sel)][0]}")
        if len(shape) == 2 and np.any(sel < 0):
            raise ValueError(f"{name} must be >= 0 for present agents; got {sel[sel < 0][0]}")
        arrays.append(arr)
    return (*arrays, m)


def _orca_with_flags(positions, velocities, pref_velocities, radii, max_speeds, *,
                     neighbor_dist=10.0, max_neighbors=10, time_horizon=5.0, dt=0.25, mask=None):
    """:func:`orca_velocities` plus a ``(B, N)`` bool array: who hit the infeasible LP3 branch."""
    pos, vel, pref, rad, vmax, m = _validate(positions, velocities, pref_velocities, radii,
                                             max_speeds, mask)
    n_b, n_a = m.shape
    constants = _constants(neighbor_dist, max_neighbors, time_horizon, dt, n_a)
    out = np.empty((n_b, n_a, 2), np.float32)
    used = np.empty((n_b, n_a), np.bool_)
    _orca_kernel(pos, vel, pref, rad, vmax, m, *constants, out, used)
    return out.astype(np.float64), used


def orca_velocities(positions, velocities, pref_velocities, radii, max_speeds, *,
                    neighbor_dist=10.0, max_neighbors=10, time_horizon=5.0, dt=0.25, mask=None):
    """New ORCA velocities for every agent of a batch of scenes (RVO2 semantics, no obstacles).

    All agents decide from the *old* velocities, as in ``RVOSimulator::doStep``; positions are not
    advanced (do ``positions += new_velocities * dt`` yourself). Arithmetic is float32 like RVO2.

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
        ``(B, N, 2)`` float64 array of new velocities, m/s (values are float32-exact).

    Raises:
        ValueError: on wrong shapes, non-finite (or float32-overflowing) inputs, negative radii or
            max speeds, ``dt`` or ``time_horizon`` <= 0, ``neighbor_dist`` < 0 or
            ``max_neighbors`` not an integer >= 0.
    """
    return _orca_with_flags(positions, velocities, pref_velocities, radii, max_speeds,
                            neighbor_dist=neighbor_dist, max_neighbors=max_neighbors,
                            time_horizon=time_horizon, dt=dt, mask=mask)[0]


def orca_half_planes(positions, velocities, radii, agent, *, neighbor_dist=10.0, max_neighbors=10,
                     time_horizon=5.0, dt=0.25):
    """The ORCA half-planes one agent of one scene must respect, as :func:`orca_velocities` builds.

    Built by the kernel's own helpers (``_neighbors``, ``_orca_line``): exactly the constraints of
    the agent's linear program. Line ``k`` permits ``v`` with ``det(directions[k], v - points[k])
    >= 0`` (left of the direction, as in RVO2); ``points[k] = v_agent + u / 2``, ``u`` the smallest
    change of the relative velocity that clears neighbour ``neighbors[k]``'s velocity obstacle.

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
    pos, vel, _, rad, _, mask = _validate(pos[None], vel[None], np.zeros((1, n_a, 2)), rad[None],
                                          np.ones((1, n_a)), None)
    range_sq, cap, inv_th, inv_dt = _constants(neighbor_dist, max_neighbors, time_horizon, dt, n_a)
    nb_j = np.empty(cap, np.int64)
    count = _neighbors(pos, mask, 0, agent, range_sq, cap, np.empty(cap, np.float32), nb_j)
    (pix, piy), (vix, viy), ri = pos[0, agent], vel[0, agent], rad[0, agent]
    neighbors, lines = [], []
    for j in nb_j[:count]:
        ok, *line = _orca_line(pix, piy, vix, viy, ri, pos[0, j, 0], pos[0, j, 1], vel[0, j, 0],
                               vel[0, j, 1], rad[0, j], bool(agent < j), inv_th, inv_dt)
        if ok:
            neighbors.append(int(j))
            lines.append(line)
    lines = np.array(lines, np.float64).reshape(-1, 4)
    return {"neighbors": np.array(neighbors, np.int64), "points": lines[:, 2:].copy(),
            "directions": lines[:, :2].copy()}
