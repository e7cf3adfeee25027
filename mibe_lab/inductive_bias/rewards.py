"""The reward system (eq. 18-24) and the baselines' rewards, behind one pure function.

``reward(config, robot, humans, next_robot, next_humans, events, dt)`` is the only reward the
simulator and the planners call; ``config.kind`` selects

* ``mibe``: eq. 24, ``r = r_dire + r_loca`` (direction reward of ``apf`` plus position reward);
* ``mibe_position``: eq. 23 alone (the ablation without the direction term);
* ``crowdnav``: CrowdNav/SARL/RGL: success 1, collision -0.25, else ``(d_min - 0.2) * 0.5 * dt``
  when ``d_min < 0.2``, else 0 (an if/elif chain: one case per step; timeout steps get 0);
* ``sg_dqn``: SG-D3QN, whose terms add up on every step: success 0.25, collision -0.25, progress
  ``0.2 * (d_prev - d_next)`` and ``1.0 * sum_i (d_i - 0.2)`` over humans closer than 0.2 m (no
  dt).

The action is represented by the robot's motion from ``robot`` to ``next_robot``. ``reward_terms``
returns the same numbers split into named ``(B,)`` terms, with ``total = direction + position`` and
``position = goal + collision + safety`` for every kind (unused terms are 0), for plotting;
``episode_reward_terms`` does it for every step of a recorded episode and ``discounted_terms``
gives their discounted sums.

How eq. 18-23 are read (each choice is tested in ``tests/inductive_bias/test_rewards.py``):

* **d_i is ``events.separation``**: the closest surface-to-surface distance during the step, the
  quantity the simulator judges collisions by, so reward and collision detection always agree;
  padded humans (``step_events(..., mask=)``) have infinite separation and contribute nothing.
  Collision (eq. 20, ``d_i <= 0``) is ``events.collision`` and arrival (eq. 18, ``d_g <= 0``) is
  ``events.success`` (within the robot radius of the goal): the simulator decides events once and
  the reward reads them.
* **Progress** (eq. 18): ``d_g^{t-1}`` is the robot-goal centre distance before the step and
  ``d_g^t`` is ``events.goal_distance`` after it. On success ``varsigma`` replaces the progress
  term.
* **Collision steps** (``RewardConfig.collision_terms``). ``tau_only``: the position reward is
  exactly ``tau`` there, the goal (progress) and safety terms are 0. On a collision step ``d_i <= 0``
  is a penetration depth of the straight-line interpolation, not a social distance, and the
  CrowdNav family whose settings the paper follows penalises a collision with the constant alone,
  so the paper's "penalty when a collision occurs" stays the reported -0.25. ``literal``: eq. 19-23
  as written, ``r_goal + tau + r_safe`` on every step, the safety sum reading the penetration depth
  (e.g. ``0.05 - 0.25 + (-0.3 - 0.2) = -0.70`` instead of -0.25 for a 0.3 m penetration after 0.5 m
  of progress). The direction term (eq. 17)
  applies either way: it judges the chosen direction, which every step has.
* **Safety** (eq. 21-22) sums ``d_i - d_safe`` over all humans with ``d_i <= d_safe`` (it applies
  on success steps too); the threshold is ``RewardConfig.d_safe`` for every kind.
* **Timeout** has no reward of its own in any kind.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from mibe_lab.config import REWARD_KINDS, RewardConfig
from mibe_lab.inductive_bias import fused_reward
from mibe_lab.inductive_bias.apf import compiled, direction_reward, direction_term, validate_state
from mibe_lab.sim.events import StepEvents, step_events
from mibe_lab.state import array_module

TERMS = ("direction", "goal", "collision", "safety", "position", "total")
"""Keys of ``reward_terms``, in plotting order."""


def goal_reward(config: RewardConfig, robot: Any, events: StepEvents) -> Any:
    """Eq. 18: ``varsigma`` on arrival, else ``vartheta * (d_g^{t-1} - d_g^t)``.

    On a collision step it is 0 (``collision_terms="tau_only"``) or the same progress/arrival term
    (``"literal"``).

    Args:
        config: reward constants.
        robot: ``(B, 9)`` robot state before the step.
        events: the step's events.

    Returns:
        ``(B,)`` goal-guidance term.
    """
    xp = array_module(robot)
    progress = config.vartheta * (_goal_distance(robot) - events.goal_distance)
    value = xp.where(events.success, config.varsigma, progress)
    if config.collision_terms == "literal":
        return value
    return xp.where(events.collision, 0.0, value)


def collision_reward(config: RewardConfig, events: StepEvents) -> Any:
    """Eq. 20: ``tau`` on collision, else 0, ``(B,)``."""
    xp = array_module(events.goal_distance)
    return xp.where(events.collision, config.tau, xp.zeros_like(events.goal_distance))


def safety_reward(config: RewardConfig, events: StepEvents) -> Any:
    """Eq. 21-22: ``sum_i (d_i - d_safe)`` over humans with ``d_i <= d_safe``.

    Returns ``(B,)``; ``d_i`` is ``events.separation``. On a collision step it is 0
    (``collision_terms="tau_only"``) or the same sum over the penetration depths (``"literal"``).
    """
    xp = array_module(events.goal_distance)
    total = _close_sum(events.separation, config.d_safe, inclusive=True)
    if config.collision_terms == "literal":
        return total
    return xp.where(events.collision, 0.0, total)


def position_reward(config: RewardConfig, robot: Any, events: StepEvents) -> Any:
    """Eq. 23 with eq. 19: ``r_loca = r_goal + r_coll + r_safe``, ``(B,)``."""
    return (
        goal_reward(config, robot, events) + collision_reward(config, events) + safety_reward(config, events)
    )


def reward_terms(
    config: RewardConfig,
    robot: Any,
    humans: Any,
    next_robot: Any,
    next_humans: Any,
    events: StepEvents,
    dt: float,
    *,
    mask: Any = None,
    validate: bool = True,
) -> dict[str, Any]:
    """Every term of the selected reward, ``(B,)`` each, keyed by ``TERMS``.

    Args:
        config: reward constants; ``config.kind`` selects the reward.
        robot: ``(B, 9)`` robot state before the step.
        humans: ``(B, N, 5)`` human states before the step.
        next_robot: ``(B, 9)`` robot state after it (its velocity is the action).
        next_humans: ``(B, N, 5)`` human states after it.
        events: ``step_events`` of this step (same batch and humans).
        dt: step length, s (only CrowdNav's discomfort term uses it).
        mask: optional ``(B, N)`` bool, True for present humans (direction term only); by default
            those with finite ``events.separation`` (``step_events`` marks padded ones ``inf``).
        validate: check shapes and radii first (the public boundary). The simulator and the
            planners pass ``False`` for states they built themselves, which saves the checks and
            their host syncs on every step.

    Returns:
        ``{"direction", "goal", "collision", "safety", "position", "total"}``; terms a kind does not
        use are 0, and ``total = direction + position``, ``position = goal + collision + safety``.
    """
    if validate:
        _validate(config, robot, humans, next_robot, next_humans, events, dt, mask)
    xp = array_module(robot)
    zero = xp.zeros_like(events.goal_distance)
    if (
        compiled(robot, events.separation, events.goal_distance)
        and events.separation.shape[-1] <= fused_reward.PAIRWISE_BLOCK
    ):  # the same numbers in one call
        goal, collision, safety = _compiled_position_terms(config, robot, events, dt)
    elif config.kind in ("mibe", "mibe_position"):
        goal = goal_reward(config, robot, events)
        collision = collision_reward(config, events)
        safety = safety_reward(config, events)
    elif config.kind == "crowdnav":
        goal = xp.where(events.success, config.crowdnav_success, zero)
        collision = xp.where(events.collision, config.crowdnav_collision, zero)
        # elif chain: discomfort only on steps that are not collision, success or timeout
        plain = ~(events.collision | events.success | events.timeout)
        close = plain & (events.min_separation < config.d_safe)
        factor = config.crowdnav_discomfort_factor * dt
        discomfort = (events.min_separation - config.d_safe) * factor
        safety = xp.where(close, discomfort, zero)
    else:  # sg_dqn (kind validated in _validate)
        progress = config.sg_progress * (_goal_distance(robot) - events.goal_distance)
        goal = xp.where(events.success, config.sg_success, zero) + progress
        collision = xp.where(events.collision, config.sg_collision, zero)
        safety = config.sg_discomfort_factor * _close_sum(events.separation, config.d_safe, inclusive=False)
    if config.kind == "mibe":
        if mask is None:
            mask = xp.isfinite(events.separation)
        direction = (
            direction_reward(config, robot, humans, next_robot, mask=mask)
            if validate
            else direction_term(config, robot, humans, next_robot, mask)
        )
    else:
        direction = zero
    position = goal + collision + safety
    return {
        "direction": direction,
        "goal": goal,
        "collision": collision,
        "safety": safety,
        "position": position,
        "total": direction + position,
    }


def episode_reward_terms(
    config: RewardConfig,
    robot_path: np.ndarray,
    human_path: np.ndarray,
    dt: float,
    *,
    timed_out: bool = False,
) -> dict[str, np.ndarray]:
    """``reward_terms`` of every step of a recorded episode (its T steps as one batch).

    Args:
        config: reward constants and kind.
        robot_path: ``(T + 1, 9)`` robot states.
        human_path: ``(T + 1, N, 5)`` human states.
        dt: time step, s.
        timed_out: the episode ended by timeout (its last step is then a timeout step).

    Returns:
        ``{term: (T,)}`` keyed by ``rewards.TERMS``; entry ``k`` rewards the step from state ``k``.
    """
    robots, humans = np.asarray(robot_path, float), np.asarray(human_path, float)
    if robots.ndim != 2 or len(robots) < 2:
        raise ValueError(f"robot_path has shape {robots.shape}; expected (T + 1, 9) with T >= 1 steps")
    timeout = np.zeros(len(robots) - 1, dtype=bool)
    timeout[-1:] = timed_out
    events = step_events(
        robots[:-1], humans[:-1], robots[1:], humans[1:], d_safe=config.d_safe, timed_out=timeout
    )
    return reward_terms(config, robots[:-1], humans[:-1], robots[1:], humans[1:], events, dt)


def discounted_terms(
    config: RewardConfig,
    robot_path: np.ndarray,
    human_path: np.ndarray,
    dt: float,
    gamma_bar: float,
    *,
    timed_out: bool = False,
) -> dict[str, float]:
    """Each term's discounted sum over one recorded episode, ``sum_k gamma_bar**k r_k`` (eq. 4).

    What the learner maximises, split by term: it shows which term dominates the return.
    """
    if not 0 < gamma_bar <= 1:
        raise ValueError(f"gamma_bar={gamma_bar!r}; allowed: 0 < gamma_bar <= 1")
    terms = episode_reward_terms(config, robot_path, human_path, dt, timed_out=timed_out)
    weights = gamma_bar ** np.arange(len(terms["total"]))
    return {k: float((weights * v).sum()) for k, v in terms.items()}


def reward(
    config: RewardConfig,
    robot: Any,
    humans: Any,
    next_robot: Any,
    next_humans: Any,
    events: StepEvents,
    dt: float,
    *,
    mask: Any = None,
    validate: bool = True,
) -> Any:
    """The reward of one step, ``(B,)``: ``reward_terms(...)["total"]`` (arguments as there)."""
    terms = reward_terms(
        config, robot, humans, next_robot, next_humans, events, dt, mask=mask, validate=validate
    )
    return terms["total"]


@lru_cache(maxsize=64)
def _position_constants(config: RewardConfig, dt: float) -> np.ndarray:
    """``fused_reward.position_terms``' constants of one reward kind, read-only (built once)."""
    c = config
    if c.kind == "crowdnav":
        constants = (c.crowdnav_success, c.crowdnav_collision, c.d_safe, c.crowdnav_discomfort_factor * dt)
    elif c.kind == "sg_dqn":
        constants = (c.sg_progress, c.sg_success, c.sg_collision, c.d_safe, c.sg_discomfort_factor)
    else:
        constants = (c.vartheta, c.varsigma, c.tau, c.d_safe, float(c.collision_terms == "literal"))
    out = np.array(constants, dtype=np.float64)
    out.flags.writeable = False
    return out


def _compiled_position_terms(config: RewardConfig, robot: Any, events: StepEvents, dt: float) -> tuple:
    """``(goal, collision, safety)`` from ``fused_reward.position_terms``, float64 NumPy states."""
    return fused_reward.position_terms(
        fused_reward.KIND_CODES[config.kind],
        robot,
        events.separation,
        np.asarray(events.min_separation, dtype=np.float64),
        events.goal_distance,
        np.asarray(events.collision, dtype=bool),
        np.asarray(events.success, dtype=bool),
        np.asarray(events.timeout, dtype=bool),
        _position_constants(config, float(dt)),
    )


def _goal_distance(robot: Any) -> Any:
    """Robot-goal centre distance, ``(B,)`` m."""
    xp = array_module(robot)
    return xp.sqrt(((robot[:, 5:7] - robot[:, 0:2]) ** 2).sum(-1))


def _close_sum(separation: Any, threshold: float, *, inclusive: bool) -> Any:
    """``sum_i (d_i - threshold)`` over humans closer than ``threshold``, ``(B,)``."""
    xp = array_module(separation)
    close = separation <= threshold if inclusive else separation < threshold
    # where, not multiply: padded humans have separation inf and inf * 0 would be nan
    return xp.where(close, separation - threshold, 0.0).sum(-1)


def _validate(
    config: RewardConfig,
    robot: Any,
    humans: Any,
    next_robot: Any,
    next_humans: Any,
    events: StepEvents,
    dt: float,
    mask: Any,
) -> None:
    if config.kind not in REWARD_KINDS:
        raise ValueError(f"reward kind={config.kind!r}; allowed: {REWARD_KINDS}")
    if not dt > 0:
        raise ValueError(f"dt={dt!r}; must be > 0")
    validate_state(robot, humans, mask)
    validate_state(next_robot, next_humans)
    if tuple(next_humans.shape) != tuple(humans.shape):
        raise ValueError(
            f"next_humans has shape {tuple(next_humans.shape)}; expected {tuple(humans.shape)} like humans"
        )
    if tuple(events.separation.shape) != tuple(humans.shape[:2]):
        raise ValueError(
            f"events.separation has shape {tuple(events.separation.shape)}; "
            f"expected {tuple(humans.shape[:2])}"
        )
