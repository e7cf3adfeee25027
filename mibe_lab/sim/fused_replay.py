"""A real-crowd step's array work in compiled loops, checked against the NumPy functions it mirrors.

``RealCrowdSim`` (``mibe_lab.sim.real_crowd``) calls these instead of composing NumPy calls, so that
a replayed step costs about what the simulator's does:

* ``recorded_states``: the recorded states of an episode's pedestrians at a step, the velocity over
  the step before (``RealCrowdSim``'s reading of the recording);
* ``crowd_events``: ``events.step_events`` against the pedestrians present before and after the
  step and out of their grace time, operation for operation (``events.closest_approach``);
* ``observe``: ``replay.sense`` (the nearest ``k`` in range, nearest first, ties by index) followed by
  ``real_crowd.keep_slots``, and the slot states;
* ``replay_advance``: a whole replayed step (the robot's move as ``CrowdSim`` makes it, then the three
  above) in one call;
* ``first_route``: the scan of ``replay.sample_episode`` over one block of drawn start steps and
  routes (scalar ``cos`` and ``sin`` of the C library, no fused operation).

``tests/sim/test_real_crowd.py`` checks each against those functions, ``tests/sim/test_replay.py``
the episode draw against a NumPy transcription of it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from mibe_lab.sim.angles import atan2_scalar


@njit(cache=True)
def recorded_states(positions, velocities, ids, step, radius, out):  # pragma: no cover - compiled
    """``out[r, j]`` = pedestrian ``ids[r, j]`` at ``step[r]``: ``x, y, vx, vy, radius``.

    NaN where the pedestrian is absent, or the step lies outside the recording.
    """
    rows, width = ids.shape
    for r in range(rows):
        t = step[r]
        for j in range(width):
            pid = ids[r, j]
            if pid < 0 or t < 0 or t >= positions.shape[0] or not math.isfinite(positions[t, pid, 0]):
                for f in range(5):
                    out[r, j, f] = np.nan
                continue
            out[r, j, 0] = positions[t, pid, 0]
            out[r, j, 1] = positions[t, pid, 1]
            vx = velocities[t - 1, pid, 0] if t > 0 else np.nan
            vy = velocities[t - 1, pid, 1] if t > 0 else np.nan
            known = math.isfinite(vx) and math.isfinite(vy)
            out[r, j, 2] = vx if known else 0.0
            out[r, j, 3] = vy if known else 0.0
            out[r, j, 4] = radius


@njit(cache=True)
def crowd_events(
    robot, next_robot, before, after, ids, starts, now, grace, live, timed_out, d_safe, separation, out
):  # pragma: no cover - compiled
    """Events of one step into ``separation`` ``(B, W)`` and ``out`` ``(6, B)``.

    ``out`` rows: collision, success, timeout, discomfort (as 0/1), the minimum separation and the
    goal distance after the step; rows not ``live`` get no events and infinite separations.
    """
    rows, width = ids.shape
    for b in range(rows):
        lowest = np.inf
        for j in range(width):
            pid = ids[b, j]
            present = math.isfinite(before[b, j, 0]) and math.isfinite(after[b, j, 0])
            counted = live[b] and pid >= 0 and present
            if counted and starts[pid] <= now[b] and now[b] < starts[pid] + grace:
                counted = False
            if not counted:
                separation[b, j] = np.inf
                continue
            p0x = before[b, j, 0] - robot[b, 0]
            p0y = before[b, j, 1] - robot[b, 1]
            ex = (after[b, j, 0] - next_robot[b, 0]) - p0x
            ey = (after[b, j, 1] - next_robot[b, 1]) - p0y
            ee = ex * ex + ey * ey
            pe = p0x * ex + p0y * ey
            s = -pe / ee if ee > 0 else 0.0
            s = min(max(s, 0.0), 1.0)
            cx = p0x + s * ex
            cy = p0y + s * ey
            sep = math.sqrt(cx * cx + cy * cy) - before[b, j, 4] - robot[b, 4]
            separation[b, j] = sep
            lowest = min(lowest, sep)
        gx = next_robot[b, 5] - next_robot[b, 0]
        gy = next_robot[b, 6] - next_robot[b, 1]
        goal = math.sqrt(gx * gx + gy * gy)
        collision = lowest < 0
        success = goal < next_robot[b, 4] and not collision
        out[0, b] = 1.0 if live[b] and collision else 0.0
        out[1, b] = 1.0 if live[b] and success else 0.0
        out[2, b] = 1.0 if live[b] and timed_out[b] and not (collision or success) else 0.0
        out[3, b] = 1.0 if live[b] and lowest < d_safe and not collision else 0.0
        out[4, b] = lowest
        out[5, b] = goal


@njit(cache=True)
def observe(
    robot, crowd, ids, rows, sensing_range, radius, slots, humans, mask, crowded
):  # pragma: no cover - compiled
    """For each row ``rows[r]``: the nearest ``k`` present pedestrians in range into slots kept by id.

    Updates ``slots``, ``humans``, ``mask`` ``(B, k[, 5])`` and adds the crowded states to ``crowded``.
    """
    width, k = ids.shape[1], slots.shape[1]
    distance = np.empty(width)
    chosen = np.empty(k, dtype=np.int64)
    rank = np.empty(k, dtype=np.int64)
    taken = np.zeros(width, dtype=np.bool_)
    for r in range(len(rows)):
        b = rows[r]
        in_range = 0
        for j in range(width):
            d = np.inf
            if math.isfinite(crowd[b, j, 0]):
                d = math.hypot(crowd[b, j, 0] - robot[b, 0], crowd[b, j, 1] - robot[b, 1])
                if not (math.isfinite(d) and d <= sensing_range):
                    d = np.inf
            distance[j] = d
            taken[j] = False
            if d < np.inf:
                in_range += 1
        for i in range(k):  # the i-th nearest, ties to the lower index (a stable sort)
            best, where = np.inf, -1
            for j in range(width):
                if not taken[j] and distance[j] < best:
                    best, where = distance[j], j
            chosen[i] = where
            if where >= 0:
                taken[where] = True
        if in_range > k:
            crowded[b] += 1
        new = np.full(k, -1, dtype=np.int64)
        placed = np.zeros(k, dtype=np.bool_)
        for slot in range(k):  # a pedestrian seen before keeps its slot
            pid = slots[b, slot]
            if pid < 0:
                continue
            for i in range(k):
                if chosen[i] >= 0 and not placed[i] and ids[b, chosen[i]] == pid:
                    new[slot], rank[slot], placed[i] = pid, chosen[i], True
                    break
        free = 0
        for i in range(k):  # the others fill the free slots, nearest first
            if chosen[i] < 0 or placed[i]:
                continue
            while new[free] >= 0:
                free += 1
            new[free], rank[free] = ids[b, chosen[i]], chosen[i]
        for slot in range(k):
            slots[b, slot] = new[slot]
            mask[b, slot] = new[slot] >= 0
            for f in range(5):
                humans[b, slot, f] = 0.0
            if new[slot] >= 0:
                for f in range(4):
                    humans[b, slot, f] = crowd[b, rank[slot], f]
                humans[b, slot, 4] = radius


@njit(cache=True)
def replay_advance(
    robot,
    velocity,
    live,
    ids,
    crowd,
    positions,
    velocities,
    starts,
    now,
    steps,
    grace,
    max_steps,
    dt,
    radius,
    d_safe,
    sensing_range,
    next_robot,
    next_crowd,
    separation,
    out,
    slots,
    humans,
    mask,
    crowded,
):  # pragma: no cover - compiled
    """One replayed step of every live row: ``next_robot``, ``next_crowd``, the events and what is seen.

    The robot moves ``velocity * dt`` and faces its direction (kept when standing), as ``CrowdSim``
    moves it; rows not live keep their states. ``slots``, ``humans``, ``mask`` and ``crowded`` are
    updated in place for the live rows (pass copies to keep the old ones).
    """
    rows = robot.shape[0]
    timed_out = np.empty(rows, dtype=np.bool_)
    after_step = np.empty(rows, dtype=np.int64)
    for b in range(rows):
        for f in range(robot.shape[1]):
            next_robot[b, f] = robot[b, f]
        if live[b]:
            vx, vy = velocity[b, 0], velocity[b, 1]
            next_robot[b, 0] = robot[b, 0] + vx * dt
            next_robot[b, 1] = robot[b, 1] + vy * dt
            next_robot[b, 2], next_robot[b, 3] = vx, vy
            if vx * vx + vy * vy > 0:
                next_robot[b, 8] = atan2_scalar(vy, vx)
        timed_out[b] = steps[b] + 1 >= max_steps
        after_step[b] = now[b] + 1 if live[b] else -1  # a finished row reads nothing (past the end)
    recorded_states(positions, velocities, ids, after_step, radius, next_crowd)
    events = (ids, starts, now, grace, live, timed_out, d_safe, separation, out)
    crowd_events(robot, next_robot, crowd, next_crowd, *events)
    n_live = 0
    for b in range(rows):
        if live[b]:
            n_live += 1
        else:
            for j in range(crowd.shape[1]):
                for f in range(crowd.shape[2]):
                    next_crowd[b, j, f] = crowd[b, j, f]
    which = np.empty(n_live, dtype=np.int64)
    n_live = 0
    for b in range(rows):
        if live[b]:
            which[n_live] = b
            n_live += 1
    observe(next_robot, next_crowd, ids, which, sensing_range, radius, slots, humans, mask, crowded)


@njit(cache=True)
def first_route(positions, steps, u, focus, route, clearance):  # pragma: no cover - compiled
    """The first ``i`` of a drawn block whose route fits the focus region and starts clear, else -1.

    Draw ``i`` starts at step ``steps[i]`` at ``(x0 + (x1 - x0) u[i], y0 + (y1 - y0) u[n + i])`` with
    heading ``-pi + 2 pi u[2n + i]`` (``n = len(steps)``; ``rng.uniform``'s arithmetic), its goal
    ``route`` m ahead inside ``focus = (x0, x1, y0, y1)``, and nobody present within ``clearance``
    (centre to centre) of its start.
    """
    x0, x1, y0, y1 = focus[0], focus[1], focus[2], focus[3]
    n = steps.shape[0]
    for i in range(n):
        px = x0 + (x1 - x0) * u[i]
        py = y0 + (y1 - y0) * u[n + i]
        angle = -math.pi + 2 * math.pi * u[2 * n + i]
        gx = px + route * math.cos(angle)
        gy = py + route * math.sin(angle)
        if not (x0 <= gx <= x1 and y0 <= gy <= y1):
            continue
        clear = True
        for p in range(positions.shape[1]):
            qx, qy = positions[steps[i], p, 0], positions[steps[i], p, 1]
            if math.isfinite(qx) and math.hypot(qx - px, qy - py) < clearance:
                clear = False
                break
        if clear:
            return i
    return -1
