"""Worked answers to the notebooks' exercises, one function per exercise (notebooks 00-16).

Each notebook gives the student a stub that raises ``NotImplementedError`` and a checker from
``mibe_lab.exercises``; the cell after it runs the same checker on the answer here, so the notebook
runs top to bottom. They are written from the equations, not by calling the library they are
checked against. Try the exercise before reading on.
"""

from __future__ import annotations

import math

import numpy as np
import torch


# --- 00 quickstart -------------------------------------------------------------------------------
def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval: the rates ``p`` whose ``z``-test does not reject ``successes / trials``."""
    p = successes / trials
    centre = (p + z**2 / (2 * trials)) / (1 + z**2 / trials)
    half = z / (1 + z**2 / trials) * math.sqrt(p * (1 - p) / trials + z**2 / (4 * trials**2))
    return max(0.0, centre - half), min(1.0, centre + half)


# --- 01 ORCA -------------------------------------------------------------------------------------
def permitted(directions: np.ndarray, points: np.ndarray, velocity: np.ndarray) -> bool:
    """Left of (or on, to 1e-6) every line: ``det(d_j, v - point_j) >= 0`` for all ``j``."""
    off = np.asarray(velocity) - np.asarray(points)
    det = directions[:, 0] * off[:, 1] - directions[:, 1] * off[:, 0]
    return bool((det >= -1e-6).all())  # ORCA works in float32


# --- 02 APF --------------------------------------------------------------------------------------
def repulsive_force(p_robot, p_human, radius_sum: float, phi: float, d_huma: float) -> np.ndarray:
    """Eq. 15 with the surface distance ``d = |p_robot - p_human| - radius_sum``."""
    offset = np.subtract(p_robot, p_human)
    centre = np.linalg.norm(offset)
    d = centre - radius_sum
    if d > d_huma:
        return np.zeros(2)
    return phi * (1 / d - 1 / d_huma) / d**2 * offset / centre


# --- 03 rewards ----------------------------------------------------------------------------------
def safety_reward(separation: np.ndarray, d_safe: float) -> float:
    """Eq. 21-22: ``sum over d_i <= d_safe of (d_i - d_safe)``."""
    close = separation[separation <= d_safe]
    return float((close - d_safe).sum())


# --- 04 angular pedestrian grid ------------------------------------------------------------------
def angular_grid(offsets: np.ndarray, sectors: int, radius: float) -> np.ndarray:
    """Eq. 5-6 for one human: the nearest neighbour per sector, capped at ``radius``."""
    grid = np.full(sectors, float(radius))
    for dx, dy in np.asarray(offsets, float).reshape(-1, 2):
        angle = math.atan2(dy, dx) % (2 * math.pi)
        u = min(int(angle // (2 * math.pi / sectors)), sectors - 1)
        grid[u] = min(grid[u], math.hypot(dx, dy))
    return grid


# --- 05 GRU --------------------------------------------------------------------------------------
def gru_cell(x, h, w_ih, w_hh, b_ih, b_hh) -> np.ndarray:
    """One GRU step in PyTorch's gate order (r, z, n)."""

    def sigmoid(v):
        return 1 / (1 + np.exp(-v))

    gi, gh = w_ih @ x + b_ih, w_hh @ h + b_hh
    i_r, i_z, i_n = np.split(gi, 3)
    h_r, h_z, h_n = np.split(gh, 3)
    r, z = sigmoid(i_r + h_r), sigmoid(i_z + h_z)
    n = np.tanh(i_n + r * h_n)
    return (1 - z) * n + z * h


# --- 06 graph attention --------------------------------------------------------------------------
def attention_weights(layer, nodes: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Eq. 9-10 with the literal concatenation ``q_m || k_n`` and a softmax over present nodes."""
    with torch.no_grad():
        q, k = layer.f_q(nodes), layer.f_k(nodes)  # (K, H)
        pairs = torch.cat([q[:, None].expand(-1, len(k), -1), k[None].expand(len(q), -1, -1)], -1)
        scores = torch.nn.functional.leaky_relu(layer.f_att(pairs)[..., 0], 0.2)  # (K, K)
        scores = scores.masked_fill(~mask[None, :], float("-inf"))
        weights = torch.softmax(scores, -1)
        return weights * mask[:, None]  # absent nodes' own rows are 0


# --- 07 the network's dueling head ---------------------------------------------------------------
def dueling_q(value: np.ndarray, advantage: np.ndarray) -> np.ndarray:
    """``Q = V + A - mean_a A``, the mean per sample."""
    return value[:, None] + advantage - advantage.mean(-1, keepdims=True)


# --- 08 tree search ------------------------------------------------------------------------------
def eq25_blend(
    q: float, reward: float, child_value: float, depth: int, gamma_bar: float, terminal: bool
) -> float:
    """Eq. 25 at remaining depth ``d``: ``Q / d + (d - 1) / d * (r + gamma_bar * V)``."""
    target = reward if terminal else reward + gamma_bar * child_value
    return q / depth + (depth - 1) / depth * target


# --- 09 training ---------------------------------------------------------------------------------
def double_dqn_target(reward, q_online_next, q_target_next, terminal, gamma_bar: float) -> np.ndarray:
    """The online network picks ``a'``, the target network values it."""
    pick = q_online_next.argmax(-1)
    q_next = q_target_next[np.arange(len(pick)), pick]
    return reward + gamma_bar * np.where(terminal, 0.0, q_next)


# --- 10 baselines --------------------------------------------------------------------------------
def lookahead_action(reward, next_value, terminal, gamma_bar: float) -> int:
    """CrowdNav's one-step lookahead: ``argmax_a r + gamma_bar V(s')``, no future after an ending step."""
    return int(np.argmax(reward + gamma_bar * next_value * ~np.asarray(terminal)))


# --- 11 evaluation -------------------------------------------------------------------------------
def episode_safety(min_separation, d_safe: float) -> tuple[float, float, float]:
    """The fraction of episodes that never come within ``d_safe``, and its Wilson interval."""
    safe = int((np.asarray(min_separation) > d_safe).sum())
    return (safe / len(min_separation), *wilson_interval(safe, len(min_separation)))


# --- 12 ablation ---------------------------------------------------------------------------------
def paired_gain(with_switch, without_switch) -> tuple[float, int, int]:
    """Mean paired success difference over the same crowds, and the crowds only one run solved."""
    a = np.asarray(with_switch, dtype=bool)
    b = np.asarray(without_switch, dtype=bool)
    gain = float(np.mean(a.astype(float) - b.astype(float)))
    return gain, int(np.sum(a & ~b)), int(np.sum(b & ~a))


# --- 13 safety shield ----------------------------------------------------------------------------
def swept_clearance(p_robot, v_robot, p_human, v_human, radius_sum: float, horizon: float) -> float:
    """Minimum surface distance over ``[0, horizon]`` of two discs at constant velocity (closed form)."""
    d = np.subtract(p_human, p_robot)  # relative position now
    w = np.subtract(v_human, v_robot)  # relative velocity
    t = 0.0 if w @ w == 0 else float(np.clip(-(d @ w) / (w @ w), 0.0, horizon))
    return float(np.linalg.norm(d + w * t)) - radius_sum


def shield_choice(clearance, current, ranking, distances) -> int:
    """The candidate the shield takes: the best ranked of the first test any passes, else the widest."""
    for distance in distances:
        passes = (clearance >= np.minimum(distance, current) - 1e-9).all(-1)
        if passes.any():
            return int(np.where(passes, ranking, -np.inf).argmax())
    widest = clearance.min(-1)
    return int(np.where(widest >= widest.max() - 1e-9, ranking, -np.inf).argmax())


# --- 15 what the policies learned --------------------------------------------------------------
def slow_share(robot_path) -> float:
    """The share of an episode's steps whose executed speed is below 0.3 m/s."""
    velocity = np.asarray(robot_path, float)[1:, 2:4]
    speed = np.sqrt((velocity**2).sum(-1))
    return float(np.mean(speed < 0.3))


# --- 14 real crowds ------------------------------------------------------------------------------
def nearest_in_range(robot_xy, positions, k: int, sensing_range: float) -> np.ndarray:
    """The ``k`` nearest present pedestrians within ``sensing_range`` of the robot, nearest first."""
    positions = np.asarray(positions, float)
    distance = np.hypot(positions[:, 0] - robot_xy[0], positions[:, 1] - robot_xy[1])
    visible = np.flatnonzero(np.isfinite(distance) & (distance <= sensing_range))
    nearest = visible[np.argsort(distance[visible], kind="stable")]  # ties: the lower index first
    return nearest[:k]


# --- 16 train your own ---------------------------------------------------------------------------
def kept_episode(episodes, successes, nav_times) -> int:
    """The validation ``best.pt`` holds: the highest success, then the shorter time, earliest on ties."""
    kept, best = -1, None
    for episode, success, nav_time in zip(episodes, successes, nav_times, strict=True):
        key = (success, -nav_time)
        if best is None or key > best:
            kept, best = int(episode), key
    return kept
