"""Self-check for notebook 12: the effect of one switch, paired over the same test crowds."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mibe_lab.exercises.checks import Case, close, run_cases


def reference_paired_gain(with_switch, without_switch) -> tuple[float, int, int]:
    """``(gain, only_with, only_without)`` of two runs' per-crowd successes (True/False, same crowds).

    ``gain`` is the mean over crowds of (success with) - (success without): the paired difference
    the ablation tables' claims rest on; the two counts are the crowds only one of the runs solved
    (the discordant pairs; the crowds both or neither solved say nothing about the switch).
    """
    a, b = np.asarray(with_switch, bool), np.asarray(without_switch, bool)
    if a.shape != b.shape or a.ndim != 1 or not len(a):
        raise ValueError(f"need two equal, non-empty 1-D arrays; got shapes {a.shape} and {b.shape}")
    return float(a.mean() - b.mean()), int((a & ~b).sum()), int((~a & b).sum())


def check_paired_gain(fn: Callable) -> bool:
    """Check ``fn(with_switch (E,), without_switch (E,)) -> (gain, only_with, only_without)``."""
    ref = reference_paired_gain
    hand = [
        (([1, 1, 0, 1], [1, 0, 0, 1]), "one crowd only the switch solves: gain 1/4, counts (1, 0)"),
        (([1, 0, 1, 0], [0, 1, 0, 1]), "each solves two the other does not: gain 0, counts (2, 2)"),
        (([0, 0, 0], [1, 1, 0]), "the switch loses two crowds: a negative gain, -2/3"),
        (([1, 1], [1, 1]), "both solve everything: gain 0, no discordant crowd"),
    ]
    cases = [Case(tuple(np.array(x, bool) for x in args), ref(*args), hint) for args, hint in hand]
    rng = np.random.default_rng(12)
    for _ in range(15):
        n = int(rng.integers(1, 500))
        args = (rng.random(n) < rng.uniform(0.5, 1), rng.random(n) < rng.uniform(0.5, 1))
        cases.append(Case(args, ref(*args), "a random pair of runs"))

    def compare(got, want):
        return close(tuple(got) if isinstance(got, (tuple, list)) else got, want)

    return run_cases(fn, cases, compare)
