"""``mibe_lab.stats``: the normal interval of a mean, by hand (the others: test_comparison, test_evaluate)."""

import math

import numpy as np
import pytest

from mibe_lab.stats import Z_975, normal_interval, wilson_interval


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


def test_cluster_ratio_interval_by_hand():
    from mibe_lab.stats import cluster_ratio_interval

    # equal clusters of 10 steps with 6, 7, 5 and 8 hits: the clusters' own rates' normal interval
    rate, (lo, hi) = cluster_ratio_interval([6, 7, 5, 8], [10, 10, 10, 10])
    mean, (n_lo, n_hi) = normal_interval([0.6, 0.7, 0.5, 0.8])
    assert rate == pytest.approx(0.65) and (lo, hi) == pytest.approx((n_lo, n_hi))
    assert cluster_ratio_interval([9, 10, 8, 10], [10] * 4)[1][1] == 1.0  # clipped
    # unequal sizes: r = 14 / 20 = 0.7; residuals 4 - 0.7 * 10 = -3 and 10 - 0.7 * 10 = 3;
    # se = sqrt(18 / 2) / 10 = 0.3
    rate, (lo, hi) = cluster_ratio_interval([4, 10], [10, 10])
    assert rate == pytest.approx(0.7) and hi == pytest.approx(min(0.7 + Z_975 * 0.3, 1.0))
    assert lo == pytest.approx(0.7 - Z_975 * 0.3)
    # correlated steps: two episodes all safe, two all unsafe, against Wilson over all 400 steps
    rate, (lo, hi) = cluster_ratio_interval([100, 100, 0, 0], [100, 100, 100, 100])
    w_lo, w_hi = wilson_interval(200, 400)
    assert rate == 0.5 and hi - lo > 5 * (w_hi - w_lo)
    assert cluster_ratio_interval([5], [10])[1] != cluster_ratio_interval([5], [10])[1]  # nan
    with pytest.raises(ValueError, match="0 <= hits <= totals"):
        cluster_ratio_interval([11], [10])
    with pytest.raises(ValueError, match="shapes"):
        cluster_ratio_interval([1, 2], [3])


def test_t_quantile_against_the_tables():
    from mibe_lab.stats import T_975, t_quantile

    for df, table in enumerate(T_975, start=1):  # the 97.5% table, three decimals
        assert t_quantile(0.975, df) == pytest.approx(table, abs=5e-4)
    # 99.5% quantiles of printed tables; df = 1 and 2 in closed form
    assert t_quantile(0.995, 1) == pytest.approx(63.657, abs=1e-3)
    assert t_quantile(0.995, 2) == pytest.approx(9.925, abs=1e-3)
    assert t_quantile(0.995, 10) == pytest.approx(3.169, abs=1e-3)
    assert t_quantile(0.995, 30) == pytest.approx(2.750, abs=1e-3)
    assert t_quantile(0.025, 5) == pytest.approx(-t_quantile(0.975, 5))
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(ValueError, match=f"p={bad}"):
            t_quantile(bad, 3)
    with pytest.raises(ValueError, match="df=0"):
        t_quantile(0.9, 0)


def test_family_level_intervals_are_wider():
    from mibe_lab.stats import mean_interval, paired_interval

    rng = np.random.default_rng(3)
    diffs = [rng.normal(0.3, 1.0, 200) + s for s in (0.0, 0.2, -0.1)]
    _, (lo, hi) = paired_interval(diffs)
    _, (flo, fhi) = paired_interval(diffs, level=1 - 0.05 / 6)
    assert flo < lo and fhi > hi
    # three seed means: the t half-width at 1 - 0.05 / 6 uses t(1 - 0.05 / 12, 2) = 10.886
    m, (a, b) = mean_interval([1.0, 2.0, 3.0], level=1 - 0.05 / 6)
    assert (b - a) / 2 == pytest.approx(10.886 * 1.0 / math.sqrt(3), abs=1e-3)
