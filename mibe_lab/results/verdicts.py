"""The verdict rules: one written rule per kind of claim, applied by the functions below.

``RULES`` is the text that ``claims.md``, ``comparison.md`` and the README print; each rule is the
docstring of the function that applies it, so the three cannot drift apart. The vocabulary:

* ``holds``; ``holds in sign, smaller than published``; ``does not hold``; ``not resolved``;
  ``not testable`` (for orderings and gains);
* ``consistent``; ``differs (ours higher / lower)`` (for a published value).

A verdict decided on one training seed carries ``(1 seed)``: its interval leaves out the spread
between training runs, which the verdict may not survive.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

FAMILY_LEVEL = 0.95
"""The level at which a claim over a family of comparisons is judged as a whole."""

RULES = (
    (
        "A published value",
        "*consistent* when our 95% interval contains it, else *differs* (ours higher or lower).",
    ),
    (
        "An ordering of two (A better than B)",
        "*holds* when the 95% interval of A minus B excludes 0 on A's side, *does not hold* when it "
        "excludes 0 on B's side, *not resolved* when it contains 0.",
    ),
    (
        "A claim over a family of m comparisons (MIBE-DRL first, faster than every other, safest)",
        "each comparison's interval is at level 1 - 0.05 / m (Bonferroni), so that all m hold together "
        "with 95% confidence. *holds* when every adjusted interval clears the claimed margin, *does "
        "not hold* when some adjusted interval lies wholly on the other side of it, *not resolved* "
        "otherwise. Both the unadjusted and the adjusted intervals are shown.",
    ),
    (
        "A gain of published size g (an ablation step)",
        "*holds* when the 95% interval excludes 0 and reaches g; *holds in sign, smaller than "
        "published* when it excludes 0 but lies below g; *does not hold* when it lies below g and "
        "does not exclude 0 on the gain's side (the published size is ruled out and no gain is "
        "shown), or lies below 0; *not resolved* when it contains both 0 and g.",
    ),
    (
        "A single published episode (the qualitative cases)",
        "*not testable*: one of our test crowds against an unidentified published crowd tests nothing; "
        "the case and the median of the successes are shown for orientation.",
    ),
)
"""(kind of claim, rule), in the order the documents print them."""


def family_level(m: int) -> float:
    """The per-comparison level of a family of ``m`` comparisons judged together at ``FAMILY_LEVEL``.

    Raises:
        ValueError: ``m`` < 1.
    """
    if m < 1:
        raise ValueError(f"m={m!r}; a family has at least one comparison")
    return 1 - (1 - FAMILY_LEVEL) / m


def contains(interval: tuple[float, float], value: float) -> str:
    """A published value: ``consistent`` when ``interval`` contains ``value``, else ``differs (...)``."""
    if interval[0] <= value <= interval[1]:
        return "consistent"
    return f"differs (ours {'higher' if interval[0] > value else 'lower'})"


def order_verdict(low: float, high: float) -> str:
    """An ordering: the interval ``[low, high]`` of A minus B, A better when positive."""
    if low > 0:
        return "holds"
    if high < 0:
        return "does not hold"
    return "not resolved"


def family_verdict(intervals: Sequence[tuple[float, float]], margin: float = 0.0) -> str:
    """A family: every adjusted interval (A minus each B) must clear ``margin``.

    ``holds`` when every one lies above ``margin``; ``does not hold`` when some one lies wholly
    below it; ``not resolved`` otherwise (and for an empty family).
    """
    verdicts = [order_verdict(lo - margin, hi - margin) for lo, hi in intervals]
    if verdicts and all(v == "holds" for v in verdicts):
        return "holds"
    if "does not hold" in verdicts:
        return "does not hold"
    return "not resolved"


def gain_verdict(low: float, high: float, published: float) -> str:
    """A gain of published size ``published`` > 0 with interval ``[low, high]`` (positive = gain)."""
    if not published > 0:
        raise ValueError(f"published={published!r}; a gain claim needs a positive published size")
    if high < published:
        return "holds in sign, smaller than published" if low > 0 else "does not hold"
    return "holds" if low > 0 else "not resolved"


def provisional(verdict: str, seeds: int) -> str:
    """``verdict``, marked ``(1 seed)`` when it is decided (resolved) on one training seed."""
    undecided = verdict in ("not resolved", "not testable")
    return f"{verdict} (1 seed)" if seeds < 2 and not undecided else verdict


VERDICT_GROUPS: tuple[tuple[str, str], ...] = (
    ("holds in sign", "Holds in sign, smaller than published"),
    ("holds", "Holds"),
    ("does not hold", "Does not hold"),
    ("not resolved", "Not resolved"),
    ("not testable", "Not testable"),
    ("consistent", "Consistent with the published value"),
    ("differs", "Differs from the published value"),
)
"""How verdicts are grouped: (leading words of the verdict, heading), first match wins."""


def verdict_group(verdict: str) -> str:
    """The ``VERDICT_GROUPS`` heading of ``verdict``.

    Raises:
        ValueError: a verdict outside the vocabulary.
    """
    for prefix, heading in VERDICT_GROUPS:
        if verdict == prefix or verdict.startswith(prefix + " ") or verdict.startswith(prefix + ","):
            return heading
    allowed = ", ".join(repr(p) for p, _ in VERDICT_GROUPS)
    raise ValueError(f"verdict {verdict!r} starts with none of {allowed}")


def rules_markdown() -> str:
    """``RULES`` as a Markdown list."""
    return "\n".join(f"* **{kind}:** {rule}" for kind, rule in RULES)


def verdict_summary(found: Sequence[Any]) -> str:
    """``found`` (``results.claims.claims()``) sorted by verdict, as Markdown.

    One heading per verdict, one bullet per claim with our estimate; a verdict decided on one
    training seed keeps its ``(1 seed)``.
    """
    groups: dict[str, list[Any]] = {heading: [] for _, heading in VERDICT_GROUPS}
    for c in found:
        groups[verdict_group(c.verdict)].append(c)
    lines = []
    for heading, members in groups.items():
        if not members:
            continue
        lines.append(f"**{heading}** ({len(members)})")
        lines.append("")
        for c in members:
            mark = " *(1 seed)*" if c.verdict.endswith("(1 seed)") else ""
            lines.append(f"* {c.claim}: {c.ours} (published {c.published}){mark}")
        lines.append("")
    return "\n".join(lines).rstrip("\n")
