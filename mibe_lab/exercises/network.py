"""Self-check for notebook 07: the dueling Q head (``nets.base.DuelingHead``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from mibe_lab.exercises.checks import Case, close, run_cases
from mibe_lab.nets.base import DuelingHead


def check_dueling_q(fn: Callable) -> bool:
    """Check ``fn(value (B,), advantage (B, A)) -> Q (B, A)``: ``Q = V + A - mean_a A`` per sample.

    The random cases are the two streams of a ``DuelingHead`` and its own output.
    """
    cases = [
        Case(
            (np.array([1.0]), np.array([[1.0, 2.0, 3.0]])),
            np.array([[0.0, 1.0, 2.0]]),
            "V = 1, A = (1, 2, 3): the mean advantage 2 is subtracted, so Q = (0, 1, 2)",
        ),
        Case(
            (np.array([0.0, 5.0]), np.array([[1.0, -1.0], [4.0, 6.0]])),
            np.array([[1.0, -1.0], [4.0, 6.0]]),
            "the mean is taken per sample (over the actions), not over the batch",
        ),
    ]
    torch.manual_seed(7)
    for batch, actions in ((3, 81), (1, 5), (4, 9)):
        head = DuelingHead(6, (8,), actions)
        with torch.no_grad():
            x = torch.randn(batch, 6)
            value, advantage, q = head.value(x)[:, 0], head.advantage(x), head(x)
        cases.append(
            Case((value.numpy(), advantage.numpy()), q.numpy(), "a DuelingHead's streams and output")
        )
    return run_cases(fn, cases, lambda got, want: close(got, want, 1e-5))
