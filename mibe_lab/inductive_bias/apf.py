"""Artificial potential field (APF) and the direction reward (eq. 12-17).

The goal attracts the robot and every pedestrian within ``d_huma`` repels it; the direction of the
resultant force is the direction the APF "expects" the robot to move in, and eq. 17 penalises the
angle between it and the direction the robot actually moved:

    r_dire = -zeta * |theta_resu - theta_0| / pi,   |.| wrapped to [0, pi], so r_dire in [-zeta, 0].

How the paper's equations are read here (each choice is tested in
``tests/inductive_bias/test_apf.py``):

* **Two readings of d_i** (``RewardConfig.apf_distance``, the ``distance`` argument below).
  ``surface``: the surface-to-surface distance ``|p_0 - p_i| - r_0 - r_i`` (m). The paper uses the
  same symbol ``d_i^t`` in eq. 20 (collision when ``d_i <= 0``) and eq. 22 (``d_i <= d_safe``),
  which only make sense for surface distances; the cut-off ``d_huma`` = 3 m is then a surface
  distance too (3.6 m between centres for two 0.3 m agents). ``centre``: the centre-to-centre
  distance ``|p_0 - p_i|``, as the angular pedestrian grid (eq. 5-6) reads the same ``d_huma``.
  The surface reading makes every force stronger (``1 / d_i^2`` with a smaller ``d_i``) and reach
  further, so the resultant turns away from the goal far more often. The gradient ``nabla d_i``
  with respect to the robot position is the unit vector from the human's centre to the robot's
  under either reading, so the force points straight away from the human.
* **Contact.** ``d_i`` is clamped at ``CONTACT_EPS`` = 1 cm inside the potential and force, so
  overlap (``d_i <= 0``) gives the 1 cm value (a huge but finite push, about 1e6) instead of a
  division by zero or a sign flip. Contact is a collision anyway, penalised by eq. 20; the APF only
  has to stay finite. Coincident centres have no direction away from each other: that human
  contributes no force.
* **Notation slips.** Eq. 14 writes the attractive force as the magnitude ``-delta d_g``; the
  gradient of eq. 12 is the vector ``-delta (p_0 - g) = delta (g - p_0)``, which is what
  ``attractive_force`` returns. Eq. 13/15 write ``d_huma^t``; the influence radius is the constant
  ``d_huma``.
* **Which state.** The force is evaluated at the state *before* the step: the robot picks a
  direction given where the crowd is. ``theta_0`` is the heading of the executed velocity,
  ``next_robot[:, 2:4]`` (for a holonomic robot this is also the direction of the position change
  over the step).
* **Standing still.** With zero velocity there is no motion direction; ``theta_0`` falls back on
  the robot's heading ``theta`` (``next_robot[:, 8]``), which is the state's "motion direction" of
  eq. 1. A zero reward for stopping was rejected: it would make "stop" the only action that never
  pays the direction penalty, a bias towards freezing in crowds.
* **No preferred direction.** When the resultant force vanishes (robot on its goal with no human in
  range, or exactly balanced forces) ``theta_resu`` is undefined and the reward is 0.

Two switches go beyond the paper (``RewardConfig``; the defaults are eq. 14 and eq. 17 as written).
With the paper's constants the attraction ``delta d_g`` (about 8 at the start of a route) dwarfs a
human's repulsion (about 0.67 at 1 m), so the field barely bends, and eq. 17 charges the heading
whatever the speed, so creeping along the field costs nothing:

* ``attraction="unit"``: the attraction has size ``delta`` everywhere (the conic potential
  ``delta d_g``), so that repulsion can bend the field far from the goal too;
* ``direction_form="progress"``: ``zeta (v . F_hat) / v_pref - zeta`` rewards the velocity's
  progress along the field, in ``[-2 zeta, 0]``: standing still costs ``zeta``.

All functions take NumPy arrays or torch tensors (float32 or float64) and return the same kind;
state layouts are those of ``mibe_lab.state``. Padded humans (``mask`` False) exert no force.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mibe_lab.config import APF_DISTANCES, ATTRACTIONS, RewardConfig
from mibe_lab.inductive_bias import fused_reward
from mibe_lab.state import array_module, check_state

CONTACT_EPS = 1e-2
"""Smallest surface distance (m) used inside the repulsive field; overlap is clamped to it."""
MIN_SPEED = 1e-6
"""Speeds (m/s) at or below this count as standing still (``theta_0`` is then ``theta``)."""
FORCE_EPS = 1e-9
"""Resultant forces at or below this norm have no direction: the direction reward is then 0."""
_TINY = 1e-12
_DEFAULT = RewardConfig()


def validate_state(robot: Any, humans: Any, mask: Any = None) -> None:
    """Raise ``ValueError`` for wrong shapes, negative radii or a mask of the wrong shape.

    Args:
        robot: ``(B, 9)`` robot state.
        humans: ``(B, N, 5)`` human states.
        mask: optional ``(B, N)`` bool, True for present humans.
    """
    check_state(robot, humans)
    for name, radii in (("robot", robot[:, 4]), ("human", humans[..., 4])):
        smallest = _smallest(radii)
        if smallest < 0:
            raise ValueError(f"{name} radius {smallest!r} < 0; radii must be >= 0")
    if mask is not None and tuple(mask.shape) != tuple(humans.shape[:2]):
        raise ValueError(f"mask has shape {tuple(mask.shape)}; expected {tuple(humans.shape[:2])}")


def surface_distance(robot: Any, humans: Any) -> Any:
    """Robot-to-human surface distance ``d_i = |p_0 - p_i| - r_0 - r_i``, ``(B, N)`` in m."""
    validate_state(robot, humans)
    return _geometry(robot, humans)[1]


def attractive_potential(robot: Any, *, delta: float = _DEFAULT.delta) -> Any:
    """Eq. 12: ``U_attr = delta * d_g^2 / 2`` with ``d_g`` the robot-goal centre distance.

    Args:
        robot: ``(B, 9)`` robot state.
        delta: attractive constant.

    Returns:
        ``(B,)`` potential.
    """
    goal_vector = robot[:, 5:7] - robot[:, 0:2]
    return 0.5 * delta * (goal_vector**2).sum(-1)


def attractive_force(
    robot: Any, *, delta: float = _DEFAULT.delta, attraction: str = _DEFAULT.attraction
) -> Any:
    """Eq. 14 read as a vector: ``F_attr = -grad U_attr = delta * (g - p_0)``, ``(B, 2)``.

    ``attraction="unit"`` (an extension, ``RewardConfig.attraction``) is the gradient of the conic
    potential ``delta d_g`` instead: ``delta (g - p_0) / d_g``, of size ``delta`` wherever the robot
    is, and 0 on the goal.
    """
    if attraction not in ATTRACTIONS:
        raise ValueError(f"attraction={attraction!r}; allowed: {ATTRACTIONS}")
    goal = robot[:, 5:7] - robot[:, 0:2]
    if attraction == "linear":
        return delta * goal
    xp = array_module(robot)
    norm = xp.sqrt((goal**2).sum(-1))
    safe = xp.where(norm > _TINY, norm, 1.0)
    return delta * xp.where((norm > _TINY)[:, None], goal / safe[:, None], 0.0)


def repulsive_potential(
    robot: Any,
    humans: Any,
    *,
    phi: float = _DEFAULT.phi,
    d_huma: float = _DEFAULT.d_huma,
    mask: Any = None,
    distance: str = _DEFAULT.apf_distance,
) -> Any:
    """Eq. 13: ``U_rep,i = phi/2 * (1/d_i - 1/d_huma)^2`` for ``d_i <= d_huma``, else 0.

    Args:
        robot: ``(B, 9)`` robot state.
        humans: ``(B, N, 5)`` human states.
        phi: repulsive constant.
        d_huma: influence radius of a human, m (read like ``d_i``).
        mask: optional ``(B, N)`` bool, True for present humans.
        distance: ``surface`` or ``centre``, the reading of ``d_i`` (module docstring).

    Returns:
        ``(B, N)`` potential of each human; ``d_i`` is clamped at ``CONTACT_EPS``.
    """
    validate_state(robot, humans, mask)
    _check_reading(distance)
    xp = array_module(robot)
    distance = _geometry(robot, humans, distance)[1]
    clamped = distance.clip(CONTACT_EPS, None)
    potential = 0.5 * phi * (1.0 / clamped - 1.0 / d_huma) ** 2
    return xp.where(_in_range(distance, d_huma, mask), potential, 0.0)


def repulsive_force(
    robot: Any,
    humans: Any,
    *,
    phi: float = _DEFAULT.phi,
    d_huma: float = _DEFAULT.d_huma,
    mask: Any = None,
    distance: str = _DEFAULT.apf_distance,
) -> Any:
    """Eq. 15: ``F_rep,i = phi (1/d_i - 1/d_huma) / d_i^2 * grad d_i`` if ``d_i <= d_huma``, else 0.

    ``grad d_i`` is the unit vector from human ``i`` to the robot: the force pushes the robot away.

    Args:
        robot: ``(B, 9)`` robot state.
        humans: ``(B, N, 5)`` human states.
        phi: repulsive constant.
        d_huma: influence radius of a human, m (read like ``d_i``).
        mask: optional ``(B, N)`` bool, True for present humans.
        distance: ``surface`` or ``centre``, the reading of ``d_i`` (module docstring).

    Returns:
        ``(B, N, 2)`` force of each human on the robot (world axes).
    """
    validate_state(robot, humans, mask)
    _check_reading(distance)
    return _repulsive_force(robot, humans, phi, d_huma, mask, distance)


def resultant_force(
    robot: Any,
    humans: Any,
    *,
    delta: float = _DEFAULT.delta,
    phi: float = _DEFAULT.phi,
    d_huma: float = _DEFAULT.d_huma,
    mask: Any = None,
    distance: str = _DEFAULT.apf_distance,
    attraction: str = _DEFAULT.attraction,
) -> Any:
    """Eq. 16: ``F_resu = F_attr + sum_i F_rep,i``, ``(B, 2)`` in world axes.

    ``distance`` reads ``d_i`` as in eq. 15; ``attraction`` as in ``attractive_force``.
    """
    validate_state(robot, humans, mask)
    _check_reading(distance)
    repulsion = _repulsive_force(robot, humans, phi, d_huma, mask, distance).sum(-2)
    return attractive_force(robot, delta=delta, attraction=attraction) + repulsion


def motion_direction(next_robot: Any) -> Any:
    """Direction ``theta_0`` the robot moved in, ``(B,)`` rad.

    Args:
        next_robot: ``(B, 9)`` robot state after the step; its velocity is the executed action.

    Returns:
        ``atan2(vy, vx)`` of the velocity, or the heading ``theta`` when the speed is at most
        ``MIN_SPEED`` (standing still; see the module docstring).
    """
    xp = array_module(next_robot)
    vx, vy = next_robot[:, 2], next_robot[:, 3]
    moving = vx**2 + vy**2 > MIN_SPEED**2
    return xp.where(moving, xp.arctan2(vy, vx), next_robot[:, 8])


def angle_difference(a: Any, b: Any) -> Any:
    """Absolute difference of two angles wrapped to ``[0, pi]`` rad (same shape as the inputs)."""
    xp = array_module(a)
    gap = a - b
    return xp.abs(xp.arctan2(xp.sin(gap), xp.cos(gap)))


def direction_reward(
    config: RewardConfig, robot: Any, humans: Any, next_robot: Any, *, mask: Any = None
) -> Any:
    """Eq. 17: ``r_dire = -zeta * |theta_resu - theta_0| / pi``, in ``[-zeta, 0]``.

    ``config.attraction`` and ``config.direction_form`` select the extensions of the module
    docstring (``progress``: ``zeta (v . F_hat) / v_pref - zeta``, in ``[-2 zeta, 0]``).

    Args:
        config: reward constants (``delta``, ``phi``, ``d_huma``, ``zeta``, ``apf_distance``).
        robot: ``(B, 9)`` robot state before the step (where the force is evaluated).
        humans: ``(B, N, 5)`` human states before the step.
        next_robot: ``(B, 9)`` robot state after the step (its velocity gives ``theta_0``).
        mask: optional ``(B, N)`` bool, True for present humans.

    Returns:
        ``(B,)`` direction reward; 0 where the resultant force vanishes.
    """
    validate_state(robot, humans, mask)
    if tuple(next_robot.shape) != tuple(robot.shape):
        raise ValueError(
            f"next_robot has shape {tuple(next_robot.shape)}; expected {tuple(robot.shape)} like robot"
        )
    return direction_term(config, robot, humans, next_robot, mask)


def direction_term(config: RewardConfig, robot: Any, humans: Any, next_robot: Any, mask: Any = None) -> Any:
    """``direction_reward`` without its input checks, for states the caller has checked."""
    xp = array_module(robot)
    force = field(config, robot, humans, mask)
    if config.direction_form == "heading" and compiled(force, next_robot):  # fused_reward's docstring
        return fused_reward.heading_penalty(force, next_robot, config.zeta, MIN_SPEED**2, FORCE_EPS**2)
    defined = (force**2).sum(-1) > FORCE_EPS**2
    if config.direction_form == "progress":
        return xp.where(defined, progress_term(config, force, next_robot, defined), 0.0)
    theta_resu = xp.arctan2(force[:, 1], force[:, 0])
    gap = angle_difference(theta_resu, motion_direction(next_robot))
    # clip: a float32 atan2 can return float32(pi), a hair above math.pi
    penalty = 0.0 - config.zeta * (gap / math.pi).clip(0.0, 1.0)  # 0.0 - x: no -0.0 for x = 0
    return xp.where(defined, penalty, 0.0)


def field(config: RewardConfig, robot: Any, humans: Any, mask: Any = None) -> Any:
    """The resultant force of eq. 16 under ``config``'s readings, ``(B, 2)`` (no input checks)."""
    if compiled(robot, humans):  # the same numbers in one call (mibe_lab.inductive_bias.fused_reward)
        present = np.ones(humans.shape[:2], dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        centre = config.apf_distance == "centre"
        unit = config.attraction == "unit"
        return fused_reward.resultant_force(
            robot, humans, present, config.phi, config.d_huma, config.delta, centre, _TINY, CONTACT_EPS, unit
        )
    repulsion = _repulsive_force(robot, humans, config.phi, config.d_huma, mask, config.apf_distance).sum(-2)
    return attractive_force(robot, delta=config.delta, attraction=config.attraction) + repulsion  # eq. 16


def progress_term(config: RewardConfig, force: Any, next_robot: Any, defined: Any) -> Any:
    """``direction_form="progress"``: ``zeta (v . F_hat) / v_pref - zeta``, ``(B,)``.

    ``v`` is the executed velocity ``next_robot[:, 2:4]`` and ``F_hat`` the unit resultant force:
    full speed along the field earns 0, standing still ``-zeta``, full speed against it ``-2 zeta``.
    Entries where ``defined`` is False (no field direction) are meaningless; the caller masks them.
    """
    xp = array_module(force)
    norm = xp.sqrt((force**2).sum(-1))
    along = (next_robot[:, 2:4] * force).sum(-1) / xp.where(defined, norm, 1.0)
    v_pref = next_robot[:, 7]
    return config.zeta * (along / xp.where(v_pref > 0, v_pref, 1.0)) - config.zeta


def goal_alignment(config: RewardConfig, robot: Any, humans: Any, *, mask: Any = None) -> Any:
    """Cosine of the angle between the resultant force (eq. 16) and the direction to the goal, ``(B,)``.

    Negative where the APF points away from the goal: there eq. 17 pays the robot for moving away
    from its goal. How often that happens is what separates the two readings of ``d_i``
    (``config.apf_distance``). 1 where the force vanishes (no preferred direction, nothing penalised).
    """
    validate_state(robot, humans, mask)
    xp = array_module(robot)
    repulsion = _repulsive_force(robot, humans, config.phi, config.d_huma, mask, config.apf_distance).sum(-2)
    goal = attractive_force(robot, delta=1.0)
    force = attractive_force(robot, delta=config.delta, attraction=config.attraction) + repulsion
    norms = xp.sqrt((force**2).sum(-1) * (goal**2).sum(-1))
    defined = norms > FORCE_EPS
    cosine = (force * goal).sum(-1) / xp.where(defined, norms, 1.0)
    return xp.where(defined, cosine, 1.0)


def compiled(*arrays: Any) -> bool:
    """Whether ``fused_reward``'s kernels serve these arrays: float64 NumPy arrays, as the simulator's."""
    for a in arrays:
        if not isinstance(a, np.ndarray) or a.dtype != np.float64:
            return False
    return True


def _smallest(values: Any) -> float:
    """Smallest entry as a Python float (``inf`` when empty), detached from any autograd graph."""
    if array_module(values) is np:
        return float(values.min()) if values.size else math.inf
    return float(values.min().detach()) if values.numel() else math.inf


def _check_reading(distance: str) -> None:
    if distance not in APF_DISTANCES:
        raise ValueError(f"distance={distance!r}; allowed: {APF_DISTANCES}")


def _geometry(robot: Any, humans: Any, distance: str = "surface") -> tuple[Any, Any]:
    """Unit vectors human -> robot ``(B, N, 2)`` and distances ``(B, N)`` in m (``distance`` reading)."""
    xp = array_module(robot)
    offset = robot[:, None, 0:2] - humans[..., 0:2]
    centre = xp.sqrt((offset**2).sum(-1))
    # coincident centres have no direction: a zero "unit" vector makes that human exert no force
    safe = xp.where(centre > _TINY, centre, 1.0)
    unit = xp.where((centre > _TINY)[..., None], offset / safe[..., None], 0.0)
    if distance == "centre":
        return unit, centre
    return unit, centre - robot[:, None, 4] - humans[..., 4]


def _in_range(distance: Any, d_huma: float, mask: Any) -> Any:
    """Humans that exert a force: within ``d_huma`` and present, ``(B, N)`` bool."""
    active = distance <= d_huma
    return active if mask is None else active & mask


def _repulsive_force(
    robot: Any, humans: Any, phi: float, d_huma: float, mask: Any, distance: str = "surface"
) -> Any:
    xp = array_module(robot)
    unit, distance = _geometry(robot, humans, distance)
    clamped = distance.clip(CONTACT_EPS, None)
    magnitude = phi * (1.0 / clamped - 1.0 / d_huma) / clamped**2
    magnitude = xp.where(_in_range(distance, d_huma, mask), magnitude, 0.0)
    return magnitude[..., None] * unit
