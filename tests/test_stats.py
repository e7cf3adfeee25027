"""``mibe_lab.stats``: the normal interval of a mean, by hand (the others: test_comparison, test_evaluate)."""

import math

import numpy as np
import pytest

from mibe_lab.stats import Z_975, normal_interval


def test_normal_interval_by_hand():
    # mean 11, sample sd 1 (values 10, 11, 12), half-width 1.959964 / sqrt(3) = 1.13159
    mean, (lo, hi) = normal_interval([10.0, 11.0, 12.0])
    assert mean == 11.0
    assert hi - mean == pytest.approx(1.959964 / math.sqrt(3)) == mean - lo
    assert Z_975 == 1.959964


def test_normal_interval_with_too_few_values():
    assert normal_interval([4.0])[0] == 4.0 and all(math.isnan(x) for x in normal_interval([4.0])[1])
    mean, interval = normal_interval(np.array([]))
    assert math.isnan(mean) and all(math.isnan(x) for x in interval)
