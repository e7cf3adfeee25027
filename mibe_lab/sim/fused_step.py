"""The simulator's hot path in one compiled call: ORCA, integration and separations.

``CrowdSim.step`` could chain NumPy calls (``preferred_velocity`` -> ``orca_velocities`` ->
``step_events``), but at small batches the ~60 small array operations cost far more than the
arithmetic (measured: ~3,000 steps/s at batch 1 with 5 humans). This kernel does the same
computation in one numba call. It mirrors, operation for operation:

* ``mibe_lab.sim.crowd.preferred_velocity`` (float64), then the float32 ORCA kernel of
  ``mibe_lab.sim.orca`` exactly as ``orca_velocities`` calls it;
* ``mibe_lab.sim.events.closest_approach`` for the robot-human separations, and the events
  (collision, success, timeout, discomfort) and the humans at their goals that ``CrowdSim.step``
  derives from them.

``tests/sim/test_fused_step.py`` checks it against those reference functions on random states, so
the readable NumPy versions stay the definition and this file is only the fast route.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
from numba import config as numba_config
from numba import njit

from mibe_lab.sim import orca
from mibe_lab.sim.orca import orca_kernel


def _drop_stale_cache(folders: set[Path] | None = None) -> None:
    """Delete this module's numba cache when ``orca.py`` changed since it was written.

    numba keys a cached function on its own file only, but ``advance`` compiles ORCA's kernel into
    itself: after an edit of ``orca.py`` (or an update of the package) the cache would silently
    keep running the old ORCA. A stamp of ``orca.py`` next to the cache detects that.
    """
    stamp = hashlib.sha256(Path(orca.__file__).read_bytes()).hexdigest()
    if folders is None:
        folders = _cache_folders()
    for folder in folders:
        marker = folder / "fused_step.orca-stamp"
        if marker.exists() and marker.read_text() == stamp:
            continue
        try:  # a cache of unknown or older ORCA: let numba compile afresh
            for path in folder.glob("fused_step.advance-*.nb[ic]"):
                path.unlink(missing_ok=True)
            folder.mkdir(parents=True, exist_ok=True)
            marker.write_text(stamp)
        except OSError:  # a read-only tree, where numba cannot cache either
            pass


def _cache_folders() -> set[Path]:
    folders = {Path(__file__).resolve().parent / "__pycache__"}
    if numba_config.CACHE_DIR:  # NUMBA_CACHE_DIR mirrors the source tree below it
        folders |= {p.parent for p in Path(numba_config.CACHE_DIR).rglob("fused_step.advance-*.nbi")}
    return folders


_drop_stale_cache()


@njit(cache=True)
def advance(
    robot,
    humans,
    goals,
    velocity,
    live,
    orca_radius,
    v_pref,
    range_sq,
    cap,
    inv_th,
    inv_dt,
    dt,
    steps,
    max_steps,
    d_safe,
    next_robot,
    next_humans,
    separation,
    min_separation,
    goal_distance,
    human_goal_distance,
    flags,
    reached,
):
    """Advance every live episode one step (robot heading is left to the caller).

    Args:
        robot: ``(B, 9)`` robot states.
        humans: ``(B, N, 5)`` human states.
        goals: ``(B, N, 2)`` human goals.
        velocity: ``(B, 2)`` robot velocity for the step, m/s.
        live: ``(B,)`` bool, episodes to advance (others are copied unchanged).
        orca_radius: ORCA radius of the humans (padded), m.
        v_pref: max speed of the humans, m/s.
        range_sq: float32 squared neighbour distance (as ``orca_velocities`` computes it).
        cap: neighbours kept, ``min(max_neighbors, N - 1)``.
        inv_th: float32 ``1 / time_horizon``.
        inv_dt: float32 ``1 / dt``.
        dt: time step, s.
        steps: ``(B,)`` steps taken before this one.
        max_steps: the episode's step limit.
        d_safe: surface distance below which a step counts as discomfort, m.
        next_robot: output ``(B, 9)``.
        next_humans: output ``(B, N, 5)``.
        separation: output ``(B, N)`` closest surface distance during the step, m.
        min_separation: output ``(B,)`` minimum of ``separation``.
        goal_distance: output ``(B,)`` robot-goal distance after the step, m.
        human_goal_distance: output ``(B, N)`` human-goal distances after the step, m.
        flags: output ``(4, B)`` bool: collision, success, timeout and discomfort, as
            ``CrowdSim.step`` defines them (all False for finished episodes).
        reached: output ``(B, N)`` bool, humans of live episodes within their radius of their goal.

    Returns:
        How many humans reached their goal (``reached.sum()``), or -1 without computing anything
        when ``velocity`` holds a non-finite value (the caller raises).
    """
    n_b, n_h = humans.shape[0], humans.shape[1]
    for b in range(n_b):
        if not (math.isfinite(velocity[b, 0]) and math.isfinite(velocity[b, 1])):
            return -1
    n_reached = 0
    f32 = np.float32
    pos = np.empty((n_b, n_h, 2), f32)
    vel = np.empty((n_b, n_h, 2), f32)
    pref = np.empty((n_b, n_h, 2), f32)
    rad = np.full((n_b, n_h), f32(orca_radius))
    vmax = np.full((n_b, n_h), f32(v_pref))
    mask = np.empty((n_b, n_h), np.bool_)
    for b in range(n_b):
        for i in range(n_h):
            mask[b, i] = live[b]
            dx, dy = goals[b, i, 0] - humans[b, i, 0], goals[b, i, 1] - humans[b, i, 1]
            dist = math.sqrt(dx * dx + dy * dy)
            scale = v_pref / max(dist, 1e-12) if dist > v_pref else 1.0
            pos[b, i, 0], pos[b, i, 1] = f32(humans[b, i, 0]), f32(humans[b, i, 1])
            vel[b, i, 0], vel[b, i, 1] = f32(humans[b, i, 2]), f32(humans[b, i, 3])
            pref[b, i, 0], pref[b, i, 1] = f32(dx * scale), f32(dy * scale)
    out = np.empty((n_b, n_h, 2), f32)
    used = np.empty((n_b, n_h), np.bool_)
    orca_kernel(pos, vel, pref, rad, vmax, mask, range_sq, cap, inv_th, inv_dt, out, used, mask.shape[1])
    for b in range(n_b):
        next_robot[b, :] = robot[b, :]
        next_humans[b, :, :] = humans[b, :, :]
        flags[:, b] = False
        reached[b, :] = False
        if not live[b]:
            min_separation[b] = np.inf
            continue
        rx0, ry0 = robot[b, 0], robot[b, 1]
        rx1, ry1 = rx0 + velocity[b, 0] * dt, ry0 + velocity[b, 1] * dt
        next_robot[b, 0], next_robot[b, 1] = rx1, ry1
        next_robot[b, 2], next_robot[b, 3] = velocity[b, 0], velocity[b, 1]
        gdx, gdy = robot[b, 5] - rx1, robot[b, 6] - ry1
        goal_distance[b] = math.sqrt(gdx * gdx + gdy * gdy)
        smallest = np.inf
        for i in range(n_h):
            hvx, hvy = float(out[b, i, 0]), float(out[b, i, 1])
            hx0, hy0 = humans[b, i, 0], humans[b, i, 1]
            hx1, hy1 = hx0 + hvx * dt, hy0 + hvy * dt
            next_humans[b, i, 0], next_humans[b, i, 1] = hx1, hy1
            next_humans[b, i, 2], next_humans[b, i, 3] = hvx, hvy
            # closest approach of the relative motion p(s) = p0 + s (p1 - p0), s in [0, 1]
            p0x, p0y = hx0 - rx0, hy0 - ry0
            ex, ey = (hx1 - rx1) - p0x, (hy1 - ry1) - p0y
            ee = ex * ex + ey * ey
            s = min(max(-(p0x * ex + p0y * ey) / ee, 0.0), 1.0) if ee > 0.0 else 0.0
            cx, cy = p0x + s * ex, p0y + s * ey
            sep = math.sqrt(cx * cx + cy * cy) - humans[b, i, 4] - robot[b, 4]
            separation[b, i] = sep
            smallest = min(smallest, sep)
            qx, qy = hx1 - goals[b, i, 0], hy1 - goals[b, i, 1]
            human_goal_distance[b, i] = math.sqrt(qx * qx + qy * qy)
            reached[b, i] = human_goal_distance[b, i] < humans[b, i, 4]
            n_reached += reached[b, i]
        min_separation[b] = smallest
        collision = smallest < 0
        success = goal_distance[b] < robot[b, 4] and not collision
        flags[0, b], flags[1, b] = collision, success
        flags[2, b] = steps[b] + 1 >= max_steps and not collision and not success
        flags[3, b] = smallest < d_safe and not collision
    return n_reached
