"""The reward's arithmetic in compiled calls, for the simulator's float64 NumPy states.

``rewards.reward_terms`` chains about 30 small array operations per step. At batch 1 their call
overhead is most of a gymnasium ``env.step``, while the arithmetic is a few dozen flops. These two
numba kernels do the same arithmetic in one call each. They mirror, operation for operation and in
NumPy's summation order (``sum`` over the humans of a ``(B, N)`` array is NumPy's pairwise sum,
over the humans of a ``(B, N, 2)`` array a running sum), so the results are bit-identical:

* ``resultant_force``: eq. 16, ``apf.attractive_force + sum_i apf._repulsive_force``;
* ``position_terms``: the goal, collision and safety terms of every reward kind
  (``rewards.goal_reward``, ``collision_reward``, ``safety_reward`` and the baselines' branches).

* ``heading_penalty``: eq. 17 from that force, ``apf.direction_term``'s heading form.

``heading_penalty``'s trigonometry (``atan2``, ``sin``, ``cos``) is the C library's. NumPy's float64
``sin`` and ``cos`` are too, and so is its ``arctan2`` on CPUs without AVX-512; there the kernel is
bit-identical to the NumPy functions. With AVX-512 NumPy's ``arctan2`` is a SIMD routine that
differs in the last bit on some arguments, and the kernel's penalty differs from NumPy's by at most
a few units in its last place: the env's reward is then the same on every CPU, which NumPy's was
not. ``tests/inductive_bias/test_fused_reward.py`` checks the kernels against the readable
functions on random states, so those stay the definition and this file is only the fast route.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

KIND_CODES = {"mibe": 0, "mibe_position": 0, "crowdnav": 1, "sg_dqn": 2}
"""Reward kind -> the branch of ``position_terms`` (eq. 23, CrowdNav, SG-D3QN)."""


PAIRWISE_BLOCK = 128
"""NumPy sums a contiguous run of at most this many values in one block (8 accumulators) and splits
longer runs in halves; ``position_terms`` mirrors the one-block case, so ``rewards`` uses it for at
most this many humans and the NumPy functions beyond."""


@njit(cache=True, inline="always")
def _pairwise_sum(values):
    """``values.sum()`` of a contiguous 1-D float64 array of at most ``PAIRWISE_BLOCK`` values.

    Bit for bit: NumPy adds its pairwise sum (8 accumulators from 8 values on) to a starting 0.0.
    """
    n = values.shape[0]
    if n < 8:
        total = -0.0
        for i in range(n):
            total += values[i]
        return 0.0 + total
    r0, r1, r2, r3 = values[0], values[1], values[2], values[3]
    r4, r5, r6, r7 = values[4], values[5], values[6], values[7]
    i = 8
    while i < n - n % 8:
        r0 += values[i]
        r1 += values[i + 1]
        r2 += values[i + 2]
        r3 += values[i + 3]
        r4 += values[i + 4]
        r5 += values[i + 5]
        r6 += values[i + 6]
        r7 += values[i + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        total += values[i]
        i += 1
    return 0.0 + total


@njit(cache=True)
def resultant_force(robot, humans, mask, phi, d_huma, delta, centre, tiny, contact_eps, unit=False):
    """Eq. 16 at each robot, ``(B, 2)``: ``delta (g - p_0) + sum_i F_rep,i`` (``apf`` reading).

    Args:
        robot: ``(B, 9)`` float64 robot states.
        humans: ``(B, N, 5)`` float64 human states.
        mask: ``(B, N)`` bool, humans that may exert a force.
        phi: repulsive constant of eq. 13.
        d_huma: influence radius of a human, m.
        delta: attractive constant of eq. 12.
        centre: read ``d_i`` centre to centre (else surface to surface).
        tiny: ``apf._TINY``, below which centres coincide.
        contact_eps: ``apf.CONTACT_EPS``, the clamp of ``d_i``.
        unit: the attraction is ``delta`` times the unit vector to the goal
            (``RewardConfig.attraction="unit"``; 0 on the goal), else eq. 14's ``delta (g - p_0)``.
    """
    n_b, n_h = humans.shape[0], humans.shape[1]
    force = np.empty((n_b, 2))
    inv_range = 1.0 / d_huma
    for b in range(n_b):
        sx, sy = 0.0, 0.0
        for i in range(n_h):
            ox, oy = robot[b, 0] - humans[b, i, 0], robot[b, 1] - humans[b, i, 1]
            dist = math.sqrt(ox * ox + oy * oy)
            if dist > tiny:
                ux, uy = ox / dist, oy / dist
            else:
                ux, uy = 0.0, 0.0
            if not centre:
                dist = dist - robot[b, 4] - humans[b, i, 4]
            clamped = max(dist, contact_eps)
            magnitude = phi * (1.0 / clamped - inv_range) / (clamped * clamped)
            if not (dist <= d_huma and mask[b, i]):
                magnitude = 0.0
            sx += magnitude * ux  # a running sum from 0.0, as NumPy's sum over axis -2
            sy += magnitude * uy
        gx, gy = robot[b, 5] - robot[b, 0], robot[b, 6] - robot[b, 1]
        if unit:
            goal = math.sqrt(gx * gx + gy * gy)
            if goal > tiny:
                gx, gy = gx / goal, gy / goal
            else:
                gx, gy = 0.0, 0.0
        force[b, 0] = delta * gx + sx
        force[b, 1] = delta * gy + sy
    return force


@njit(cache=True)
def position_terms(
    kind, robot, separation, min_separation, goal_distance, collision, success, timeout, constants
):
    """Goal, collision and safety terms of one reward kind, three ``(B,)`` arrays.

    Args:
        kind: ``KIND_CODES[config.kind]``.
        robot: ``(B, 9)`` robot states before the step.
        separation: ``(B, N)`` the step's ``events.separation``, m.
        min_separation: ``(B,)`` its minimum over the humans, m.
        goal_distance: ``(B,)`` robot-goal distance after the step, m.
        collision: ``(B,)`` bool event.
        success: ``(B,)`` bool event.
        timeout: ``(B,)`` bool event.
        constants: float64: for eq. 23 ``(vartheta, varsigma, tau, d_safe, literal)``;
            CrowdNav ``(success, collision, d_safe, discomfort factor * dt)``; SG-D3QN
            ``(progress, success, collision, d_safe, discomfort factor)``.
    """
    n_b, n_h = separation.shape[0], separation.shape[1]
    goal, hit, safety = np.empty(n_b), np.empty(n_b), np.empty(n_b)
    close = np.empty(n_h)
    for b in range(n_b):
        gx, gy = robot[b, 5] - robot[b, 0], robot[b, 6] - robot[b, 1]
        before = math.sqrt(gx * gx + gy * gy)
        if kind == 0:
            vartheta, varsigma, tau, d_safe, literal = (
                constants[0],
                constants[1],
                constants[2],
                constants[3],
                constants[4] != 0.0,
            )
            value = varsigma if success[b] else vartheta * (before - goal_distance[b])
            goal[b] = 0.0 if (collision[b] and not literal) else value
            hit[b] = tau if collision[b] else 0.0
            for i in range(n_h):
                close[i] = separation[b, i] - d_safe if separation[b, i] <= d_safe else 0.0
            total = _pairwise_sum(close)
            safety[b] = 0.0 if (collision[b] and not literal) else total
        elif kind == 1:
            win, loss, d_safe, factor = constants[0], constants[1], constants[2], constants[3]
            goal[b] = win if success[b] else 0.0
            hit[b] = loss if collision[b] else 0.0
            plain = not (collision[b] or success[b] or timeout[b])
            close_step = plain and min_separation[b] < d_safe
            safety[b] = (min_separation[b] - d_safe) * factor if close_step else 0.0
        else:
            progress_factor, win, loss, d_safe, factor = (
                constants[0],
                constants[1],
                constants[2],
                constants[3],
                constants[4],
            )
            progress = progress_factor * (before - goal_distance[b])
            goal[b] = (win if success[b] else 0.0) + progress
            hit[b] = loss if collision[b] else 0.0
            for i in range(n_h):
                close[i] = separation[b, i] - d_safe if separation[b, i] < d_safe else 0.0
            safety[b] = factor * _pairwise_sum(close)
    return goal, hit, safety


@njit(cache=True)
def heading_penalty(force, next_robot, zeta, min_speed_sq, force_eps_sq):
    """Eq. 17 from the resultant force ``(B, 2)``: ``-zeta |theta_resu - theta_0| / pi``, ``(B,)``.

    The operations of ``apf.direction_term`` (heading form) in their order: ``theta_0`` is the
    velocity's direction, or the heading ``next_robot[:, 8]`` when the squared speed is at most
    ``min_speed_sq``; the gap is wrapped as ``|atan2(sin, cos)|``, clipped at pi; 0 where the squared
    force is at most ``force_eps_sq``.
    """
    n_b = force.shape[0]
    out = np.empty(n_b)
    for b in range(n_b):
        fx, fy = force[b, 0], force[b, 1]
        if not fx * fx + fy * fy > force_eps_sq:
            out[b] = 0.0
            continue
        vx, vy = next_robot[b, 2], next_robot[b, 3]
        theta_0 = math.atan2(vy, vx) if vx * vx + vy * vy > min_speed_sq else next_robot[b, 8]
        gap = math.atan2(fy, fx) - theta_0
        wrapped = abs(math.atan2(math.sin(gap), math.cos(gap)))
        out[b] = 0.0 - zeta * min(max(wrapped / math.pi, 0.0), 1.0)
    return out
