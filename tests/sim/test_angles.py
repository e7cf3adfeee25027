"""``sim.angles.atan2``: fdlibm's arctangent, the same bits on every CPU, within 1 ulp of libm's."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mibe_lab.sim.actions import NUM_SPEEDS, robot_frame_velocities, speeds
from mibe_lab.sim.angles import atan2
from mibe_lab.state import heading_wrap_margin

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


def ulps(a: float, b: float) -> float:
    return abs(a - b) / math.ulp(max(abs(b), 5e-324))


@given(finite, finite)
def test_within_one_ulp_of_the_c_library(y, x):
    assert ulps(float(atan2(y, x)), math.atan2(y, x)) <= 1.0


@pytest.mark.parametrize(
    ("y", "x", "expected"),
    [
        (1.0, 1.0, math.pi / 4),  # hand-computed: the diagonal
        (1.0, 0.0, math.pi / 2),
        (0.0, -1.0, math.pi),
        (-0.0, -1.0, -math.pi),
        (-1.0, -1.0, -3 * math.pi / 4),
        (0.0, 1.0, 0.0),
        (math.sqrt(3.0), 1.0, math.pi / 3),
        (1.0, math.sqrt(3.0), math.pi / 6),
    ],
)
def test_hand_computed_angles(y, x, expected):
    assert ulps(float(atan2(y, x)), expected) <= 1.0


def test_special_values_as_ieee_754_atan2():
    values = [0.0, -0.0, 1.0, -1.0, math.inf, -math.inf, 1e-320, -1e300, 1e300]
    for y in values:
        for x in values:
            got, want = float(atan2(y, x)), math.atan2(y, x)
            assert got == want and math.copysign(1, got) == math.copysign(1, want), (y, x)
    assert math.isnan(atan2(math.nan, 1.0)) and math.isnan(atan2(1.0, math.nan))


def test_broadcasts_like_numpy():
    y, x = np.arange(6.0).reshape(2, 3) - 2, np.array([1.0, -2.0, 0.5])
    assert atan2(y, x).shape == (2, 3)
    np.testing.assert_allclose(atan2(y, x), np.arctan2(y, x), rtol=0, atol=1e-15)


def test_the_same_bits_whatever_cpu_numba_compiles_for(tmp_path):
    """numba without fast-math fuses nothing: code for a CPU without FMA or AVX gives the same bits."""
    code = (
        "import numpy as np, sys; from mibe_lab.sim.angles import atan2; "
        "r = np.random.default_rng(0); "
        "y, x = r.normal(size=(2, 20000)) * np.exp(r.normal(size=(2, 20000)) * 4); "
        "np.save(sys.argv[1], atan2(y, x))"
    )
    out = {}
    for cpu in ("", "generic"):
        env = {**os.environ, "NUMBA_CPU_NAME": cpu, "NUMBA_CACHE_DIR": str(tmp_path / f"cache{cpu}")}
        if not cpu:
            env.pop("NUMBA_CPU_NAME")
        path = tmp_path / f"{cpu or 'host'}.npy"
        subprocess.run([sys.executable, "-c", code, str(path)], check=True, env=env, timeout=120)
        out[cpu] = np.load(path)
    assert np.array_equal(out[""], out["generic"])


def test_speeds_are_the_crowdnav_formula():
    want = [(math.exp(k / NUM_SPEEDS) - 1) / (math.e - 1) for k in range(1, NUM_SPEEDS + 1)]
    assert speeds().tolist() == want


def test_robot_frame_velocities_take_the_exact_goal_angle():
    """Regression: the world velocity of a robot-frame action used NumPy's CPU-dependent arctan2."""
    robot = np.array([[0.3, -1.7, 0, 0, 0.3, 0.2, 4.0, 1.0, 0.0]])
    angle = float(atan2(4.0 - -1.7, 0.2 - 0.3))
    v = robot_frame_velocities(np.array([80]), robot)  # full speed, heading 15: 15 * 22.5 deg from the goal
    heading = 15 * 2 * math.pi / 16 + angle
    assert v[0].tolist() == [math.cos(heading) * 1.0, math.sin(heading) * 1.0]


@pytest.mark.parametrize(
    ("theta", "expected"), [(math.pi / 2, math.pi), (-math.pi / 2, 0.0), (0.0, math.pi / 2)]
)
def test_heading_wrap_margin(theta, expected):
    """Goal straight up (+y): facing down is on the wrap (0), facing up is pi from it."""
    robot = np.array([0.0, 0.0, 0, 0, 0.3, 0.0, 4.0, 1.0, theta])
    assert heading_wrap_margin(robot) == pytest.approx(expected, abs=1e-12)
