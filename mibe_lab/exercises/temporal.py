"""Self-check for notebook 05: one GRU step, the ``G`` of eq. 7-8 (``torch.nn.GRUCell``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from mibe_lab.exercises.checks import Case, run_cases


def reference_gru_cell(x, h, w_ih, w_hh, b_ih, b_hh) -> np.ndarray:
    """``torch.nn.GRUCell`` (the cell of ``TemporalModule``'s GRU) with these weights, ``(H,)``."""
    hidden = len(h)
    cell = torch.nn.GRUCell(len(x), hidden).double()
    with torch.no_grad():
        for param, value in zip(
            (cell.weight_ih, cell.weight_hh, cell.bias_ih, cell.bias_hh),
            (w_ih, w_hh, b_ih, b_hh),
            strict=True,
        ):
            param.copy_(torch.as_tensor(np.asarray(value, float)))
        return cell(torch.as_tensor(np.asarray(x, float))[None], torch.as_tensor(np.asarray(h, float))[None])[
            0
        ].numpy()


def check_gru_cell(fn: Callable) -> bool:
    """Check ``fn(x (I,), h (H,), w_ih (3H, I), w_hh (3H, H), b_ih (3H,), b_hh (3H,)) -> (H,)``.

    PyTorch's layout: the rows of ``w_ih`` / ``w_hh`` are the reset gate ``r``, the update gate
    ``z`` and the candidate ``n``, in that order; ``n = tanh(W_in x + b_in + r * (W_hn h + b_hn))`` and
    ``h' = (1 - z) * n + z * h``.
    """
    ref = reference_gru_cell
    zero = (np.ones(2), np.array([1.0, -2.0]), np.zeros((6, 2)), np.zeros((6, 2)), np.zeros(6), np.zeros(6))
    cases = [Case(zero, ref(*zero), "all weights 0: r = z = 1/2 and n = 0, so h' = h / 2")]
    rng = np.random.default_rng(5)
    for _ in range(15):
        i, hidden = int(rng.integers(1, 6)), int(rng.integers(1, 6))
        args = (
            rng.normal(size=i),
            rng.normal(size=hidden),
            rng.normal(size=(3 * hidden, i)),
            rng.normal(size=(3 * hidden, hidden)),
            rng.normal(size=3 * hidden),
            rng.normal(size=3 * hidden),
        )
        cases.append(
            Case(
                args,
                ref(*args),
                "a random case: gate order r, z, n; r multiplies (W_hn h + b_hn), bias included",
            )
        )
    return run_cases(fn, cases)
