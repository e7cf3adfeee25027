"""``atan2`` with the same last bit on every CPU: the one transcendental the trajectories depend on.

NumPy picks its float64 ``arctan2`` loop by the CPU at run time: with AVX-512 it runs a vectorised
(SVML) kernel, on AVX2 and older CPUs the C library's. The two differ in the last bit on about 7%
of arguments. The robot's world velocity is built from the goal direction (``actions.velocities``
in the robot frame), so that last bit moved every trajectory a little, and the episodes that pass
close to a near-tie took another action on another CPU.

``atan2`` here is fdlibm's algorithm (Sun Microsystems' freely distributable ``e_atan2.c`` and
``s_atan.c``, the reference the C libraries descend from), written with IEEE-754 ``+ - * /`` only
and compiled by numba without fast-math, so no operation is fused or reordered: its result is a
function of its arguments alone, the same on AVX-512, AVX2, SSE or any other IEEE-754 machine. It
is within one unit in the last place of the correctly rounded angle (``tests/sim/test_angles.py``
checks it against ``math.atan2``). The other functions the simulator uses (``sqrt``, ``+ - * /``,
``sin`` and ``cos`` of float64, the ORCA kernel) already give the same bits on every x86-64 CPU
(``mibe-lab reproduce --check``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

_ATAN_HI = (
    4.63647609000806093515e-01,
    7.85398163397448278999e-01,
    9.82793723247329054082e-01,
    1.57079632679489655800e00,
)
_ATAN_LO = (
    2.26987774529616870924e-17,
    3.06161699786838301793e-17,
    1.39033110312309984516e-17,
    6.12323399573676603587e-17,
)
_PI = 3.1415926535897931160e00
_PI_LO = 1.2246467991473531772e-16
_HALF_PI = 1.5707963267948965580e00
_QUARTER_PI = 7.8539816339744827900e-01


@numba.njit(cache=True)
def _atan(x: float) -> float:
    """Arctangent by fdlibm (argument reduction to ``|x| < 7/16`` and an 11-term odd polynomial)."""
    if x != x:
        return x
    ax = abs(x)
    if ax >= 7.378697629483821e19:  # 2 ** 66: atan is pi / 2 to the last bit
        z = _ATAN_HI[3] + _ATAN_LO[3]
        return -z if x < 0 else z
    if ax < 0.4375:
        if ax < 7.450580596923828e-09:  # 2 ** -27: atan(x) rounds to x
            return x
        region = -1
        t = x
    elif ax < 1.1875:
        if ax < 0.6875:
            region, t = 0, (2.0 * ax - 1.0) / (2.0 + ax)
        else:
            region, t = 1, (ax - 1.0) / (ax + 1.0)
    elif ax < 2.4375:
        region, t = 2, (ax - 1.5) / (1.0 + 1.5 * ax)
    else:
        region, t = 3, -1.0 / ax
    z = t * t
    w = z * z
    s1 = z * (
        3.33333333333329318027e-01
        + w
        * (
            1.42857142725034663711e-01
            + w
            * (
                9.09088713343650656196e-02
                + w
                * (
                    6.66107313738753120669e-02
                    + w * (4.97687799461593236017e-02 + w * 1.62858201153657823623e-02)
                )
            )
        )
    )
    s2 = w * (
        -1.99999999998764832476e-01
        + w
        * (
            -1.11111104054623557880e-01
            + w
            * (
                -7.69187620504482999495e-02
                + w * (-5.83357013379057348645e-02 + w * -3.65315727442169155270e-02)
            )
        )
    )
    if region < 0:
        return t - t * (s1 + s2)
    z = _ATAN_HI[region] - ((t * (s1 + s2) - _ATAN_LO[region]) - t)
    return -z if x < 0 else z


@numba.njit(cache=True)
def _atan2(y: float, x: float) -> float:
    """Arctangent of y / x by fdlibm: the quadrant from the signs, the angle from ``_atan(|y / x|)``."""
    if x != x or y != y:
        return x + y
    if x == 1.0:
        return _atan(y)
    below = math.copysign(1.0, y) < 0.0
    left = math.copysign(1.0, x) < 0.0
    if y == 0.0:
        if not left:
            return y  # +-0
        return -_PI if below else _PI
    if x == 0.0:
        return -_HALF_PI if below else _HALF_PI
    if math.isinf(x):
        if math.isinf(y):
            z = 3.0 * _QUARTER_PI if left else _QUARTER_PI
        else:
            z = _PI if left else 0.0
        return -z if below else z
    if math.isinf(y):
        return -_HALF_PI if below else _HALF_PI
    k = math.frexp(y)[1] - math.frexp(x)[1]
    if k > 60:  # |y / x| > 2 ** 60: the angle is +-pi / 2 to the last bit, whatever the side
        z = _HALF_PI + 0.5 * _PI_LO
        left = False
    elif left and k < -60:  # |y / x| < 2 ** -60 on the left: the angle is +-pi exactly
        z = 0.0
    else:
        z = _atan(abs(y / x))
    if not left:
        return -z if below else z
    if below:
        return (z - _PI_LO) - _PI
    return _PI - (z - _PI_LO)


atan2_scalar = _atan2
"""The compiled scalar ``atan2(y, x)``, for other compiled kernels to call (``fused_replay``)."""


@numba.vectorize(["float64(float64, float64)"], cache=True)
def _atan2_ufunc(y: float, x: float) -> float:
    return _atan2(y, x)


_ATAN2 = _atan2_ufunc.ufunc
"""The compiled NumPy ufunc itself (no dispatch of numba's own on each call)."""


def atan2(y: np.ndarray | float, x: np.ndarray | float) -> np.ndarray:
    """``arctan2(y, x)`` in rad, ``[-pi, pi]``, broadcast as ``numpy.arctan2``; float64, any CPU's bits."""
    return _ATAN2(y, x, dtype=np.float64)
