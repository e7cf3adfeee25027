"""What every checker shares: call the student's function safely, compare, say what is wrong.

A checker builds ``Case``s (arguments, the library's answer, a hint of what a wrong answer usually
means) and hands them to ``run_cases``, which prints the first failure with its hint, or that all
passed, and returns True only when all pass. A stub that still raises ``NotImplementedError`` is
reported as "not implemented yet", never as a crash, so a notebook runs top to bottom before the
exercise is done.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np

NOT_IMPLEMENTED = "not implemented yet: replace the `raise NotImplementedError` with your code"


class Case(NamedTuple):
    """One check: ``fn(*args)`` should give ``expected``; ``hint`` says what failing it usually means."""

    args: tuple
    expected: Any
    hint: str


def call(fn: Callable, *args: Any) -> tuple[Any, str | None]:
    """``(fn(*args), None)``, or ``(None, what went wrong)`` when it raised."""
    try:
        return fn(*args), None
    except NotImplementedError:
        return None, NOT_IMPLEMENTED
    except Exception as error:  # report, do not crash the notebook
        return None, f"raised {type(error).__name__}: {error}"


def close(got: Any, expected: Any, atol: float = 1e-6) -> str | None:
    """None when ``got`` equals ``expected`` (arrays, to ``atol``); else why not."""
    try:
        value = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return f"returned {got!r}; expected numbers like {np.round(expected, 4)}"
    want = np.asarray(expected, dtype=float)
    if value.shape != want.shape:
        return f"returned shape {value.shape}; expected {want.shape}"
    if not np.allclose(value, want, atol=atol, rtol=0, equal_nan=True):
        return f"returned {np.round(value, 4)}; expected {np.round(want, 4)}"
    return None


def _short(args: tuple) -> str:
    parts = []
    for a in args:
        text = np.array2string(a, precision=3, threshold=12) if isinstance(a, np.ndarray) else repr(a)
        parts.append(text if len(text) <= 160 else text[:157] + "...")
    return ", ".join(parts)


def run_cases(fn: Callable, cases: Sequence[Case], compare: Callable[[Any, Any], str | None] = close) -> bool:
    """Run every case; print the first failure (arguments, answer, hint) or a pass line."""
    for case in cases:
        got, error = call(fn, *case.args)
        if error is None:
            error = compare(got, case.expected)
            if error is not None:
                print(f"fn({_short(case.args)}) {error}\nhint: {case.hint}")
                return False
        else:
            print(error)
            return False
    print(f"all {len(cases)} checks passed")
    return True
