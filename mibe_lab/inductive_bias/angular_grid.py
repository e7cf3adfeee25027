"""Angular pedestrian grid, APG (eq. 5-6): how crowded each direction around every human is.

Around human ``i`` a disc of radius ``d_huma`` = 3 m is cut into ``U`` = 12 equal sectors; sector
``u`` holds the distance to the nearest other human in it, capped at ``d_huma``:

    I_{i,u} = min(d_huma, min{alpha_ij : j != i, beta_ij in sector u})            (eq. 5-6)

with ``(alpha_ij, beta_ij)`` the polar coordinates of human ``j`` around human ``i``.

Choices (tested in ``tests/inductive_bias/test_angular_grid.py``):

* **Centre-to-centre distance.** ``alpha_ij`` is the polar radius of ``j``'s position around
  ``i``'s, as eq. 5-6 define it, and the paper notes the APG "is solely dependent on the
  positions"; radii are not an input. Values lie in ``[0, d_huma]``, 0 only for two humans on the
  same spot (then ``beta`` is undefined and ``atan2(0, 0) = 0`` puts the neighbour in sector 0).
* **Sectors** are half-open, ``[2 pi u / U, 2 pi (u + 1) / U)`` with angles in ``[0, 2 pi)`` (``u``
  from 0; eq. 6 counts from 1 with closed intervals that overlap on the boundaries).
* **Frame.** Angles are measured in the robot-centric frame of ``mibe_lab.state`` (x-axis towards
  the robot's goal), so sector 0 starts along the goal direction and the grid is invariant to
  rotating or translating the whole world scene. Feed ``robot_centric(robot, humans)[1][..., :2]``.
* **Padding.** Absent humans (``mask`` False) appear in no one's grid and their own grid is
  ``d_huma`` everywhere, the value of an isolated human: zeros would instead claim someone touching
  them from every side, the most alarming reading a network could take from a padded slot.

Vectorised over the batch and all ``N x N`` pairs (a ``(B, N, N, U)`` intermediate, 1,200 values
per scene for 10 humans), so there is no scatter and the same code runs in NumPy and torch.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mibe_lab.config import NetConfig
from mibe_lab.state import array_module

_DEFAULT = NetConfig()


def sector_index(dx: Any, dy: Any, sectors: int = _DEFAULT.apg_sectors) -> Any:
    """Sector of the direction ``(dx, dy)``: ``floor(angle / (2 pi / U))``, angle in ``[0, 2 pi)``.

    Args:
        dx: x components of the offset vectors (any shape).
        dy: y components, same shape as ``dx``.
        sectors: number of sectors ``U``.

    Returns:
        Sector numbers as floats in ``{0, ..., U - 1}``, same shape as ``dx``.
    """
    xp = array_module(dx)
    angle = xp.arctan2(dy, dx) % (2 * math.pi)
    # clip: a tiny negative angle wraps to 2 pi - 1e-17, which rounds to 2 pi (sector U)
    return xp.floor(angle * (sectors / (2 * math.pi))).clip(0, sectors - 1)


def angular_grid(
    positions: Any,
    mask: Any = None,
    *,
    sectors: int = _DEFAULT.apg_sectors,
    radius: float = _DEFAULT.d_huma,
) -> Any:
    """Eq. 5-6: the APG of every human.

    Args:
        positions: ``(B, N, 2)`` human positions in the robot-centric frame, m.
        mask: optional ``(B, N)`` bool, True for present humans.
        sectors: number of sectors ``U`` (paper: 12).
        radius: influence radius ``d_huma``, m (paper: 3).

    Returns:
        ``(B, N, U)`` nearest-neighbour distance per sector, in ``[0, radius]``; ``radius`` for
        empty sectors and for absent humans.
    """
    _validate(positions, mask, sectors, radius)
    xp = array_module(positions)
    batch, n = positions.shape[:2]
    if n == 0:  # no humans: nothing to reduce over below
        shape = (batch, 0, sectors)
        return np.zeros(shape, positions.dtype) if xp is np else positions.new_zeros(shape)
    # offset[b, i, j] = position of j seen from i
    offset = positions[:, None, :, :] - positions[:, :, None, :]
    distance = xp.hypot(offset[..., 0], offset[..., 1])  # hypot: no underflow to 0 for tiny gaps
    sector = sector_index(offset[..., 0], offset[..., 1], sectors)
    if xp is np:
        not_self = ~np.eye(n, dtype=bool)
        sector_ids = np.arange(sectors, dtype=positions.dtype)
    else:
        not_self = ~xp.eye(n, dtype=xp.bool, device=positions.device)
        sector_ids = xp.arange(sectors, dtype=positions.dtype, device=positions.device)
    valid = not_self[None] if mask is None else not_self[None] & mask[:, :, None] & mask[:, None, :]
    in_sector = (sector[..., None] == sector_ids) & valid[..., None]
    # min over neighbours j; pairs outside the sector offer the cap, and the final clip caps
    # sectors whose only occupants lie beyond the disc (the outer min of eq. 5)
    candidates = xp.where(in_sector, distance[..., None], radius)
    return xp.amin(candidates, -2).clip(None, radius)


def append_angular_grid(
    human_features: Any,
    mask: Any = None,
    *,
    sectors: int = _DEFAULT.apg_sectors,
    radius: float = _DEFAULT.d_huma,
) -> Any:
    """The extended human state ``s~_i = [s_i, I_i]`` of the paper.

    Args:
        human_features: ``(B, N, 7)`` robot-centric human features of ``state.robot_centric``
            (positions in the first two columns), or any ``(B, N, D)`` that starts with them.
        mask: optional ``(B, N)`` bool, True for present humans.
        sectors: number of sectors ``U``.
        radius: influence radius ``d_huma``, m.

    Returns:
        ``(B, N, D + U)``: the features followed by their APG.
    """
    xp = array_module(human_features)
    grid = angular_grid(human_features[..., :2], mask, sectors=sectors, radius=radius)
    if xp is np:
        return np.concatenate([human_features, grid], -1)
    return xp.cat([human_features, grid], -1)


def _validate(positions: Any, mask: Any, sectors: int, radius: float) -> None:
    if positions.ndim != 3 or positions.shape[-1] != 2:
        raise ValueError(f"positions have shape {tuple(positions.shape)}; expected (B, N, 2)")
    if mask is not None and tuple(mask.shape) != tuple(positions.shape[:2]):
        raise ValueError(f"mask has shape {tuple(mask.shape)}; expected {tuple(positions.shape[:2])}")
    if not (isinstance(sectors, int) and sectors >= 1):
        raise ValueError(f"sectors={sectors!r}; must be an int >= 1")
    if not radius > 0:
        raise ValueError(f"radius={radius!r}; must be > 0")
