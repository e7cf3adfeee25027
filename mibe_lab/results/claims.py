"""Do the paper's claims hold in our reproduction? Each claim checked against the result tables.

``claims(folder)`` reads the tables and per-episode outcomes that ``make reproduce`` writes and
returns one ``Claim`` per published statement (``mibe_lab.results.published``): what was published, what we
measured with a 95% interval, and a verdict:

* for a published value: ``consistent`` when our interval contains it, else ``differs (ours
  higher / lower)``;
* for an ordering or a gain: ``holds`` when our interval shows it (excludes 0, and contains the
  published size where one is given), ``not resolved`` when the interval contains 0, ``does not
  hold`` when it is significant the other way (or excludes the published size).

The ranking claims (MIBE-DRL first in success, faster than every other method) and the ablation's
gain claims are *paired*: method A's training seed k meets method B's seed k on the same test crowd
(``episodes_<scene>.csv``'s ``seed`` column names the crowd), for every seed both have shipped, and
``paired_bootstrap`` resamples the seeds, then the crowds within each drawn seed (hierarchical).
Navigation times pair only the crowds where both runs succeeded; each claim says how many seeds
and pairs it used. ORCA, not trained, meets every seed of the other method with its one run.
With two or more seeds the interval is widened, where needed, to cover the t interval over the
seeds' mean differences (``paired_interval``, ``seed_interval``): a percentile bootstrap over
three seeds covers a true difference far less often than 95% of the time (about three times in
four when the seeds' true differences spread like the crowds'), since three seeds resample into
only 10 distinct sets.
A paired verdict that rests on one training seed is marked ``(1 seed)``: with one run per method
the bootstrap can resample only the test crowds, so the interval says how those trained networks
compare and leaves out the spread between training runs, which the verdict may not survive.
Rates of single rows use the tables' Wilson intervals; the time std a bootstrap over the successful
test episodes. Every bootstrap has a fixed seed, so the text is reproducible.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mibe_lab.config import METHODS
from mibe_lab.results.files import (
    ABLATION_TABLES,
    CUMULATIVE,
    FIGURE_CASE,
    TABLE_NAMES,
    read_episodes,
    read_table,
    results_dir,
)
from mibe_lab.results.pairing import Paired, paired, pooled, seed_count, seed_runs
from mibe_lab.results.published import (
    ABLATION_TIME_GAINS_S,
    CASE_TIMES_S,
    FASTER_THAN_BEST_BASELINE_S,
    MIBE_GENERAL_DENSE,
    SARL_TABLE_CROWDNAV,
)
from mibe_lab.stats import bootstrap


@dataclass(frozen=True)
class Claim:
    """One published statement and what our tables say about it."""

    claim: str
    published: str
    ours: str
    verdict: str


def _times(episodes: dict, label: str) -> np.ndarray:
    return np.array([e["time"] for e in episodes[label] if e["outcome"] == "success"])


def _order_verdict(low: float, high: float) -> str:
    """Verdict for "the difference is positive" given its interval."""
    if low > 0:
        return "holds"
    if high < 0:
        return "does not hold"
    return "not resolved"


def _contains(interval: tuple[float, float], value: float) -> str:
    if interval[0] <= value <= interval[1]:
        return "consistent"
    return f"differs (ours {'higher' if interval[0] > value else 'lower'})"


def _provisional(verdict: str, seeds: int) -> str:
    """``verdict``, marked ``(1 seed)`` when it is decided (not ``not resolved``) on one seed."""
    return f"{verdict} (1 seed)" if seeds < 2 and verdict != "not resolved" else verdict


def _fmt(value: float, interval: tuple[float, float], digits: int = 3) -> str:
    return f"{value:.{digits}f} [{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]"


def _against_all(results: dict[str, Paired], shift: float = 0.0) -> str:
    """Verdict for "A beats every B by more than ``shift``" from the intervals of A - B per B.

    Intersection-union: it holds only when every interval clears ``shift``; one interval wholly
    below it refutes it (each interval at 95%, not corrected for the number of Bs).
    """
    verdicts = [_order_verdict(p.interval[0] - shift, p.interval[1] - shift) for p in results.values()]
    if verdicts and all(v == "holds" for v in verdicts):
        return "holds"
    if "does not hold" in verdicts:
        return "does not hold"
    return "not resolved"


def _ranking(table: dict, episodes: dict, scene: str) -> list[Claim]:
    """MIBE-DRL first in success: paired against every other method of ``table``, and the order."""
    out = []
    others = [m for m in table if m != "mibe"]
    mine = seed_runs(episodes, scene, "mibe")
    if "mibe" not in table or not others or not mine:
        return out
    missing = [m for m in METHODS if m not in table]
    partial = (
        f" (only {len(table)} of {len(METHODS)} methods in the table: {', '.join(missing)} missing)"
        if missing
        else ""
    )
    versus = {m: paired(episodes, mine, seed_runs(episodes, scene, m), "success") for m in others}
    verdict = _against_all(versus)
    if partial and verdict == "holds":  # first among some methods is not first among all
        verdict = "not resolved"
    seeds = min(p.seeds for p in versus.values())
    success, _ = pooled(episodes, mine)
    out.append(
        Claim(
            f"{scene}: MIBE-DRL has the highest success rate (paired on the same crowds and seeds)",
            "MIBE-DRL first",
            f"MIBE {success:.3f} over {seed_count(len(mine))}; MIBE minus "
            + "; ".join(f"{m} {p.text(signed=True)}" for m, p in versus.items())
            + partial,
            _provisional(verdict, seeds),
        )
    )
    rates = {m: pooled(episodes, seed_runs(episodes, scene, m)) for m in table}
    order = sorted(table, key=lambda m: (-rates[m][0], rates[m][1]))
    if order[0] == "mibe":
        first = verdict
    else:
        first = "does not hold" if verdict == "does not hold" else "not resolved"
    out.append(
        Claim(
            f"{scene}: ranking by success over every seed (ties by time)",
            "MIBE-DRL first",
            " > ".join(f"{m} ({len(set(seed_runs(episodes, scene, m).values()))})" for m in order)
            + " (seeds per method; verdict from the paired test)"
            + partial,
            _provisional(first, seeds),
        )
    )
    return out


def claims(folder: str | Path | None = None) -> list[Claim]:
    """Every checkable claim, from the tables in ``folder`` (default ``data/results``)."""
    folder = Path(folder or results_dir())
    out: list[Claim] = []
    gd = read_table(TABLE_NAMES["general_dense"], folder)
    gd_ep = read_episodes("general_dense", folder)
    out += _ranking(gd, gd_ep, "general_dense")
    if "mibe" in gd:
        m = gd["mibe"]
        out.append(
            Claim(
                "general_dense: MIBE-DRL safety rate",
                f"{MIBE_GENERAL_DENSE['safe_rate']}",
                _fmt(m["safe_rate"], m["safe_rate_ci"]),
                _contains(m["safe_rate_ci"], MIBE_GENERAL_DENSE["safe_rate"]),
            )
        )
        times = _times(gd_ep, "mibe")
        std_ci = bootstrap(np.std, times)
        out.append(
            Claim(
                "general_dense: MIBE-DRL navigation-time std (s)",
                f"{MIBE_GENERAL_DENSE['nav_time_std']}",
                _fmt(m["nav_time_std"], std_ci),
                _contains(std_ci, MIBE_GENERAL_DENSE["nav_time_std"]),
            )
        )
        out += _faster(gd, gd_ep, "general_dense")
    for scene in ("general_dense", "dense"):
        try:
            episodes = gd_ep if scene == "general_dense" else read_episodes(scene, folder)
        except FileNotFoundError:
            continue
        if "mibe" in episodes:
            case = episodes["mibe"][FIGURE_CASE]
            times = _times(episodes, "mibe")
            out.append(
                Claim(
                    f"{scene}: qualitative case navigation time (s)",
                    f"{CASE_TIMES_S[scene]}",
                    f"test case {FIGURE_CASE}: {case['outcome']} in {case['time']:.2f} s; "
                    f"median of successes {np.median(times):.2f} s",
                    "holds"
                    if case["outcome"] == "success" and case["time"] <= CASE_TIMES_S[scene] + 0.25
                    else "does not hold",
                )
            )
    try:
        dense = read_table(TABLE_NAMES["dense"], folder)
        out += _ranking(dense, read_episodes("dense", folder), "dense")
    except FileNotFoundError:
        pass
    out += _ablation_claims(folder)
    out += _sarl_claims(folder)
    return out


def _faster(table: dict, episodes: dict, scene: str) -> list[Claim]:
    """MIBE-DRL faster than every other method by the published margin, paired per crowd and seed."""
    mine = seed_runs(episodes, scene, "mibe")
    others = [m for m in table if m != "mibe"]
    if not mine or not others:
        return []
    versus = {m: paired(episodes, seed_runs(episodes, scene, m), mine, "time") for m in others}
    verdict = _against_all(versus, FASTER_THAN_BEST_BASELINE_S)
    missing = [m for m in METHODS if m not in table]
    if missing and verdict == "holds":
        verdict = "not resolved"
    partial = f" ({', '.join(missing)} missing)" if missing else ""
    return [
        Claim(
            f"{scene}: MIBE-DRL faster than every other method by >= {FASTER_THAN_BEST_BASELINE_S} s "
            "(paired, crowds where both succeeded)",
            f">= {FASTER_THAN_BEST_BASELINE_S} s",
            "other minus MIBE (s): "
            + "; ".join(f"{m} {p.text(2, signed=True)}" for m, p in versus.items())
            + partial,
            _provisional(verdict, min(p.seeds for p in versus.values())),
        )
    ]


def _ablation_claims(folder: Path) -> list[Claim]:
    """The cumulative ablation steps' navigation-time gains, paired per crowd and seed."""
    out = []
    for scene, gains in ABLATION_TIME_GAINS_S.items():
        try:
            episodes = read_episodes(scene, folder)
            read_table(ABLATION_TABLES[scene], folder)
        except FileNotFoundError:
            continue
        rows = {v: seed_runs(episodes, scene, name, planning) for (name, planning), v in CUMULATIVE.items()}
        steps = list(rows)
        for before, after in zip(steps, steps[1:], strict=False):
            if after not in gains or not rows[before] or not rows[after]:
                continue
            gain = paired(episodes, rows[before], rows[after], "time")
            sign = _order_verdict(*gain.interval)
            if sign == "holds" and not gain.interval[0] <= gains[after] <= gain.interval[1]:
                sign = f"holds in sign, size {_contains(gain.interval, gains[after])}"
            out.append(
                Claim(
                    f"{scene}: {after} shortens navigation time (s), {before} minus {after} paired on "
                    f"the crowds where both succeeded ({seed_count(gain.seeds)}, {gain.pairs} pairs)",
                    f"{gains[after]}",
                    _fmt(gain.estimate, gain.interval, 2),
                    _provisional(sign, gain.seeds),
                )
            )
    return out


def _sarl_claims(folder: Path) -> list[Claim]:
    try:
        table = read_table(TABLE_NAMES["crowdnav_classic"], folder)
    except FileNotFoundError:
        return []
    out = []
    for method, pub in SARL_TABLE_CROWDNAV.items():
        if method not in table:
            continue
        row = table[method]
        note = "" if method == "orca" else " (our model trained on general_dense)"
        out.append(
            Claim(
                f"crowdnav_classic: {method} success{note}",
                f"{pub['success_rate']:.2f}",
                _fmt(row["success_rate"], row["success_rate_ci"]),
                _contains(row["success_rate_ci"], pub["success_rate"]),
            )
        )
        out.append(
            Claim(
                f"crowdnav_classic: {method} navigation time (s)",
                f"{pub['nav_time']:.2f}",
                _fmt(row["nav_time"], row["nav_time_ci"], 2),
                _contains(row["nav_time_ci"], pub["nav_time"]),
            )
        )
    return out


def claims_markdown(folder: str | Path | None = None) -> str:
    """The claims as a Markdown table."""
    lines = ["| claim | published | ours (95% interval) | verdict |", "|---|---|---|---|"]
    lines += [f"| {c.claim} | {c.published} | {c.ours} | {c.verdict} |" for c in claims(folder)]
    return "\n".join(lines)


VERDICT_GROUPS: tuple[tuple[str, str], ...] = (
    ("holds in sign", "Holds in sign, not in size"),
    ("holds", "Holds"),
    ("does not hold", "Does not hold"),
    ("not resolved", "Not resolved"),
    ("consistent", "Consistent with the published value"),
    ("differs", "Differs from the published value"),
)
"""How ``verdict_summary`` sorts verdicts: (leading words of the verdict, heading), first match wins."""


def verdict_group(verdict: str) -> str:
    """The ``VERDICT_GROUPS`` heading of ``verdict`` (a ``Claim.verdict``)."""
    for prefix, heading in VERDICT_GROUPS:
        if verdict == prefix or verdict.startswith(prefix + " ") or verdict.startswith(prefix + ","):
            return heading
    allowed = ", ".join(repr(p) for p, _ in VERDICT_GROUPS)
    raise ValueError(f"verdict {verdict!r} starts with none of {allowed}")


def verdict_summary(found: Sequence[Claim]) -> str:
    """``found`` (``claims()``) sorted by verdict, as Markdown.

    One heading per verdict, one bullet per claim with our estimate; a verdict decided on one
    training seed keeps its ``(1 seed)``.
    """
    groups: dict[str, list[Claim]] = {heading: [] for _, heading in VERDICT_GROUPS}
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
