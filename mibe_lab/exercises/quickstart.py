"""Self-check for notebook 00: the 95% Wilson interval of a rate (``stats.wilson_interval``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.exercises.checks import Case, run_cases
from mibe_lab.stats import wilson_interval


def check_wilson_interval(fn: Callable) -> bool:
    """Check ``fn(successes, trials) -> (low, high)``, the 95% Wilson score interval (z = 1.96)."""
    cases = [
        Case((5, 10), wilson_interval(5, 10), "half of 10: about [0.237, 0.763], centred on 0.5"),
        Case(
            (0, 10),
            wilson_interval(0, 10),
            "0 of 10: the low end is 0 but the high end is not (about 0.278); a Wald interval "
            "p +- z sqrt(p(1-p)/n) would give [0, 0]",
        ),
        Case((10, 10), wilson_interval(10, 10), "all 10: high end 1, low end about 0.722"),
        Case((215, 500), wilson_interval(215, 500), "ORCA's 0.43 over 500 episodes"),
    ]
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = int(rng.integers(1, 1000))
        k = int(rng.integers(0, n + 1))
        cases.append(Case((k, n), wilson_interval(k, n), "a random case"))
    return run_cases(fn, cases)
