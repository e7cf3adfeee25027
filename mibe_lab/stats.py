"""Every interval the package reports, in one place: rates, means, bootstraps and seeds.

* ``wilson_interval``: a rate over independent trials (success over test crowds);
* ``normal_interval``: the normal-approximation interval of a mean over many independent values
  (navigation time over test crowds);
* ``cluster_ratio_interval``: a rate over steps that are correlated within episodes (the safety
  rate), its interval clustered by episode;
* ``mean_interval``, ``t_975``: the t interval of a mean over a few independent values (training
  seeds' means);
* ``bootstrap``: a percentile interval of any statistic of independent samples;
* ``paired_bootstrap``, ``seed_interval``, ``paired_interval``: paired differences of two methods,
  training seed k of one against seed k of the other on each test crowd (``results.claims``);
* ``seeds_to_resolve``: how many training seeds would resolve a difference of a given size.

All take plain NumPy arrays and sequences; every bootstrap has a fixed seed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

BOOTSTRAP = 2000
"""Bootstrap resamples."""


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion."""
    if trials <= 0:
        return (float("nan"), float("nan"))
    p = successes / trials
    denom = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


Z_975 = 1.959964
"""The standard normal 97.5% quantile."""


def normal_interval(values: Sequence[float] | np.ndarray) -> tuple[float, tuple[float, float]]:
    """Mean of independent ``values`` and its 95% normal interval, ``mean -+ Z_975 s / sqrt(n)``.

    nan (and a nan interval) with no values; a nan interval with one.
    """
    x = np.asarray(values, dtype=float)
    if len(x) < 2:
        return (float(x.mean()) if len(x) else float("nan")), (float("nan"), float("nan"))
    mean = float(x.mean())
    half = Z_975 * x.std(ddof=1) / math.sqrt(len(x))
    return mean, (mean - half, mean + half)


def cluster_ratio_interval(
    hits: Sequence[float] | np.ndarray, totals: Sequence[float] | np.ndarray
) -> tuple[float, tuple[float, float]]:
    """The pooled rate ``sum(hits) / sum(totals)`` over clusters and its 95% interval clustered by cluster.

    Steps of one episode are not independent (a robot near a human stays near for several steps),
    so a Wilson interval over all steps is far too narrow. This is the ratio estimator's
    normal interval with the cluster-robust (linearised) standard error,
    ``sqrt(sum_i (h_i - r n_i)^2 / (E (E - 1))) / mean(n)`` over ``E`` clusters, clipped to [0, 1];
    with equal cluster sizes it is ``normal_interval`` of the clusters' own rates. nan with no
    steps; a nan interval with fewer than two clusters.

    Raises:
        ValueError: the two disagree in length, or some ``hits`` exceed their ``totals`` or are negative.
    """
    h, n = np.asarray(hits, dtype=float), np.asarray(totals, dtype=float)
    if h.shape != n.shape or h.ndim != 1:
        raise ValueError(f"hits and totals have shapes {h.shape} and {n.shape}; need equal 1-d shapes")
    if (h < 0).any() or (h > n).any():
        raise ValueError("every cluster needs 0 <= hits <= totals")
    if n.sum() <= 0:
        return float("nan"), (float("nan"), float("nan"))
    rate = float(h.sum() / n.sum())
    if len(n) < 2:
        return rate, (float("nan"), float("nan"))
    se = math.sqrt(float(((h - rate * n) ** 2).sum()) / (len(n) * (len(n) - 1))) / float(n.mean())
    return rate, (max(rate - Z_975 * se, 0.0), min(rate + Z_975 * se, 1.0))


def bootstrap(stat, *samples: np.ndarray, seed: int = 0) -> tuple[float, float]:
    """95% percentile interval of ``stat(*samples)`` resampling each sample independently."""
    if any(len(s) == 0 for s in samples):
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    draws = [stat(*(s[rng.integers(0, len(s), len(s))] for s in samples)) for _ in range(BOOTSTRAP)]
    lo, hi = np.percentile(draws, [2.5, 97.5])
    return float(lo), float(hi)


def paired_bootstrap(
    diffs: Sequence[np.ndarray], seed: int = 0, draws: int = BOOTSTRAP, level: float = 0.95
) -> tuple[float, tuple[float, float]]:
    """Mean paired difference over all pairs and its hierarchical bootstrap interval at ``level``.

    ``diffs[k]`` holds the differences A - B of training seed k, one per test crowd (seed k of A
    against seed k of B on that crowd). Each draw picks as many seeds as there are, with
    replacement, then within every drawn seed as many of its pairs as it has, with replacement; the
    statistic is the mean over all drawn pairs. The interval so carries the spread between training
    seeds as well as between crowds; with one seed it is a bootstrap over crowds. Seeds without a
    pair are left out; with none, nan.
    """
    groups = [np.asarray(d, dtype=float) for d in diffs if len(d)]
    if not groups:
        return float("nan"), (float("nan"), float("nan"))
    sizes = np.array([len(g) for g in groups])
    padded = np.zeros((len(groups), sizes.max()))
    for i, g in enumerate(groups):
        padded[i, : len(g)] = g
    rng = np.random.default_rng(seed)
    picked = rng.integers(0, len(groups), (draws, len(groups)))
    n = sizes[picked]
    crowd = (rng.random((draws, len(groups), sizes.max())) * n[..., None]).astype(np.int64)
    used = np.arange(sizes.max()) < n[..., None]
    stat = (padded[picked[..., None], crowd] * used).sum(axis=(1, 2)) / n.sum(axis=1)
    tail = 100 * (1 - level) / 2
    lo, hi = np.percentile(stat, [tail, 100 - tail])
    return float(np.concatenate(groups).mean()), (float(lo), float(hi))


T_975 = (
    *(12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228),
    *(2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086),
    *(2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042),
)
"""Student's t 97.5% quantiles for 1-30 degrees of freedom (three decimals)."""


def t_975(df: int) -> float:
    """Student's t 97.5% quantile for ``df`` >= 1 degrees of freedom.

    The table ``T_975`` up to 30; beyond it the Cornish-Fisher expansion around the normal quantile
    (within 0.001 of the exact value from 30 degrees of freedom on).
    """
    if df < 1:
        raise ValueError(f"df={df}; allowed: an integer >= 1")
    if df <= len(T_975):
        return T_975[df - 1]
    z = 1.959964
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)


def t_quantile(p: float, df: int) -> float:
    """Student's t quantile: the ``t`` with ``P(T <= t) = p`` for ``df`` >= 1 degrees of freedom.

    Exact for 1 and 2 degrees of freedom; otherwise the distribution function, integrated by
    Simpson's rule on a fine grid, is inverted by bisection (within 1e-6 of the tables). What the
    family-level intervals need (``results.claims``: Bonferroni's ``1 - 0.05 / (2 m)`` quantiles).

    Raises:
        ValueError: ``p`` outside (0, 1) or ``df`` < 1.
    """
    if not 0 < p < 1:
        raise ValueError(f"p={p!r}; allowed: 0 < p < 1")
    if df < 1:
        raise ValueError(f"df={df!r}; allowed: an integer >= 1")
    if p < 0.5:
        return -t_quantile(1 - p, df)
    if df == 1:
        return math.tan(math.pi * (p - 0.5))
    if df == 2:
        return (2 * p - 1) / math.sqrt(2 * p * (1 - p))
    log_c = math.lgamma((df + 1) / 2) - math.lgamma(df / 2) - 0.5 * math.log(df * math.pi)

    def cdf(t: float) -> float:
        x = np.linspace(0.0, t, 4001)
        f = np.exp(log_c - (df + 1) / 2 * np.log1p(x * x / df))
        return 0.5 + (t / 12000) * float(f[0] + f[-1] + 4 * f[1:-1:2].sum() + 2 * f[2:-1:2].sum())

    lo, hi = 0.0, 1.0
    while cdf(hi) < p:
        lo, hi = hi, 2 * hi
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if cdf(mid) < p else (lo, mid)
    return (lo + hi) / 2


def seed_interval(diffs: Sequence[np.ndarray], level: float = 0.95) -> tuple[float, float]:
    """``level`` t interval of the mean over training seeds of each seed's mean paired difference.

    The training seeds are the independent units of a comparison between methods: each seed's mean
    over its crowds is one observation, and the interval has k - 1 degrees of freedom for k seeds
    with pairs. nan with fewer than two.
    """
    return mean_interval([float(np.mean(d)) for d in diffs if len(d)], level)[1]


def mean_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, tuple[float, float]]:
    """Mean of independent ``values`` and its t interval at ``level`` (k - 1 degrees of freedom).

    The interval is nan with fewer than two values; nan values are refused.
    """
    x = np.asarray(values, dtype=float)
    if np.isnan(x).any():
        raise ValueError(f"values {list(values)} hold nan; allowed: finite numbers")
    if len(x) < 2:
        return (float(x.mean()) if len(x) else float("nan")), (float("nan"), float("nan"))
    t = t_975(len(x) - 1) if level == 0.95 else t_quantile(1 - (1 - level) / 2, len(x) - 1)
    half = t * x.std(ddof=1) / np.sqrt(len(x))
    return float(x.mean()), (float(x.mean() - half), float(x.mean() + half))


def seeds_to_resolve(gap: float, sd: float, limit: int = 1000) -> int | None:
    """Training seeds that resolve a true difference ``gap`` when seeds' mean differences spread by ``sd``.

    The smallest k >= 2 whose ``seed_interval`` half-width, t(k - 1) * sd / sqrt(k), is below
    ``|gap|``: with that many seeds an interval centred on the true gap excludes 0 (a planning
    figure, not a power calculation). None when no k up to ``limit`` does (``gap`` 0 among them).

    Raises:
        ValueError: ``gap`` not finite, ``sd`` negative or not finite, or ``limit`` < 2.
    """
    if not np.isfinite(gap):
        raise ValueError(f"gap={gap!r}; must be a finite number")
    if not (np.isfinite(sd) and sd >= 0):
        raise ValueError(f"sd={sd!r}; must be a finite number >= 0")
    if limit < 2:
        raise ValueError(f"limit={limit!r}; must be >= 2")
    for k in range(2, limit + 1):
        if t_975(k - 1) * sd / np.sqrt(k) < abs(gap):
            return k
    return None


def paired_interval(
    diffs: Sequence[np.ndarray], draws: int = BOOTSTRAP, level: float = 0.95
) -> tuple[float, tuple[float, float]]:
    """``paired_bootstrap``'s estimate and interval, widened to cover ``seed_interval`` as well.

    Both at ``level``: 0.95, or ``1 - 0.05 / m`` for one of a family of ``m`` comparisons.

    With one seed that is the bootstrap over crowds; with two or more the t interval over the
    seeds' means keeps a comparison of few seeds from claiming more than they show.
    """
    estimate, (lo, hi) = paired_bootstrap(diffs, draws=draws, level=level)
    t_lo, t_hi = seed_interval(diffs, level)
    if not np.isnan(t_lo):
        lo, hi = min(lo, t_lo), max(hi, t_hi)
    return estimate, (lo, hi)
