"""Do the paper's claims hold in our reproduction? Each claim checked against the result tables.

``claims(folder)`` reads the tables and per-episode outcomes that ``make reproduce`` writes and
returns one ``Claim`` per published statement (``mibe_lab.published``): what was published, what we
measured with a 95% interval, and a verdict:

* for a published value: ``consistent`` when our interval contains it, else ``differs (ours
  higher / lower)``;
* for an ordering or a gain: ``holds`` when our interval shows it (excludes 0, and contains the
  published size where one is given), ``not resolved`` when the interval contains 0, ``does not
  hold`` when it is significant the other way (or excludes the published size).

Rates use the tables' Wilson intervals; navigation-time differences and the time std use a
bootstrap over the successful test episodes (fixed seed, so the text is reproducible).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mibe_lab.config import METHODS
from mibe_lab.published import (
    ABLATION_TIME_GAINS_S,
    CASE_TIMES_S,
    FASTER_THAN_BEST_BASELINE_S,
    MIBE_GENERAL_DENSE,
    SARL_TABLE_CROWDNAV,
)
from mibe_lab.results import (
    ABLATION_TABLES,
    CUMULATIVE,
    FIGURE_CASE,
    TABLE_NAMES,
    Job,
    read_episodes,
    read_table,
    results_dir,
)

BOOTSTRAP = 2000
"""Bootstrap resamples."""


@dataclass(frozen=True)
class Claim:
    """One published statement and what our tables say about it."""

    claim: str
    published: str
    ours: str
    verdict: str


def _times(episodes: dict, label: str) -> np.ndarray:
    return np.array([e["time"] for e in episodes[label] if e["outcome"] == "success"])


def bootstrap(stat, *samples: np.ndarray, seed: int = 0) -> tuple[float, float]:
    """95% percentile interval of ``stat(*samples)`` resampling each sample independently."""
    if any(len(s) == 0 for s in samples):
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    draws = [stat(*(s[rng.integers(0, len(s), len(s))] for s in samples)) for _ in range(BOOTSTRAP)]
    lo, hi = np.percentile(draws, [2.5, 97.5])
    return float(lo), float(hi)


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


def _fmt(value: float, interval: tuple[float, float], digits: int = 3) -> str:
    return f"{value:.{digits}f} [{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]"


def _ranking(table: dict, scene: str) -> list[Claim]:
    out = []
    others = [m for m in table if m != "mibe"]
    if "mibe" not in table or not others:
        return out
    missing = [m for m in METHODS if m not in table]
    partial = f" (only {len(table)} of {len(METHODS)} methods in the table: {', '.join(missing)} " \
              "missing)" if missing else ""
    mibe = table["mibe"]
    best = max(others, key=lambda m: table[m]["success_rate"])
    b = table[best]
    if mibe["success_rate_ci"][0] > b["success_rate_ci"][1]:
        verdict = "holds"
    elif b["success_rate_ci"][0] > mibe["success_rate_ci"][1]:
        verdict = "does not hold"
    else:
        verdict = "not resolved" if mibe["success_rate"] >= b["success_rate"] else (
            "does not hold (point estimate lower, intervals overlap)")
    if partial and verdict == "holds":  # first among some methods is not first among all
        verdict = "not resolved"
    out.append(Claim(f"{scene}: MIBE-DRL has the highest success rate", "MIBE-DRL first",
                     f"MIBE {_fmt(mibe['success_rate'], mibe['success_rate_ci'])}; best other "
                     f"{best} {_fmt(b['success_rate'], b['success_rate_ci'])}{partial}", verdict))
    order = sorted(table, key=lambda m: (-table[m]["success_rate"], table[m]["nav_time"]))
    first = "not resolved" if partial else "holds"
    out.append(Claim(f"{scene}: ranking by success (ties by time)", "MIBE-DRL first",
                     " > ".join(order) + partial, first if order[0] == "mibe" else "does not hold"))
    return out


def claims(folder: str | Path | None = None) -> list[Claim]:
    """Every checkable claim, from the tables in ``folder`` (default ``data/results``)."""
    folder = Path(folder or results_dir())
    out: list[Claim] = []
    gd = read_table(TABLE_NAMES["general_dense"], folder)
    gd_ep = read_episodes("general_dense", folder)
    out += _ranking(gd, "general_dense")
    if "mibe" in gd:
        m = gd["mibe"]
        out.append(Claim("general_dense: MIBE-DRL safety rate", f"{MIBE_GENERAL_DENSE['safe_rate']}",
                         _fmt(m["safe_rate"], m["safe_rate_ci"]),
                         _contains(m["safe_rate_ci"], MIBE_GENERAL_DENSE["safe_rate"])))
        times = _times(gd_ep, "mibe")
        std_ci = bootstrap(np.std, times)
        out.append(Claim("general_dense: MIBE-DRL navigation-time std (s)",
                         f"{MIBE_GENERAL_DENSE['nav_time_std']}", _fmt(m["nav_time_std"], std_ci),
                         _contains(std_ci, MIBE_GENERAL_DENSE["nav_time_std"])))
        others = [k for k in gd if k != "mibe"]
        fastest = min(others, key=lambda k: gd[k]["nav_time"])
        gap = gd[fastest]["nav_time"] - m["nav_time"]
        gap_ci = bootstrap(lambda a, b: a.mean() - b.mean(), _times(gd_ep, fastest), times)
        out.append(Claim("general_dense: MIBE-DRL faster than every other method by >= 0.235 s",
                         f">= {FASTER_THAN_BEST_BASELINE_S} s",
                         f"fastest other: {fastest} {gd[fastest]['nav_time']:.2f} s; gap "
                         f"{_fmt(gap, gap_ci, 2)} s",
                         _order_verdict(gap_ci[0] - FASTER_THAN_BEST_BASELINE_S,
                                        gap_ci[1] - FASTER_THAN_BEST_BASELINE_S)))
    for scene in ("general_dense", "dense"):
        try:
            episodes = gd_ep if scene == "general_dense" else read_episodes(scene, folder)
        except FileNotFoundError:
            continue
        if "mibe" in episodes:
            case = episodes["mibe"][FIGURE_CASE]
            times = _times(episodes, "mibe")
            out.append(Claim(f"{scene}: qualitative case navigation time (s)",
                             f"{CASE_TIMES_S[scene]}",
                             f"test case {FIGURE_CASE}: {case['outcome']} in {case['time']:.2f} s; "
                             f"median of successes {np.median(times):.2f} s",
                             "holds" if case["outcome"] == "success"
                             and case["time"] <= CASE_TIMES_S[scene] + 0.25 else "does not hold"))
    try:
        dense = read_table(TABLE_NAMES["dense"], folder)
        out += _ranking(dense, "dense")
    except FileNotFoundError:
        pass
    out += _ablation_claims(folder)
    out += _sarl_claims(folder)
    return out


def _ablation_claims(folder: Path) -> list[Claim]:
    out = []
    for scene, gains in ABLATION_TIME_GAINS_S.items():
        try:
            episodes = read_episodes(scene, folder)
            read_table(ABLATION_TABLES[scene], folder)
        except FileNotFoundError:
            continue
        rows = {v: Job(scene, name, planning).label for (name, planning), v in CUMULATIVE.items()}
        steps = list(rows)
        for before, after in zip(steps, steps[1:], strict=False):
            if after not in gains or rows[before] not in episodes or rows[after] not in episodes:
                continue
            a, b = _times(episodes, rows[before]), _times(episodes, rows[after])
            gain = a.mean() - b.mean()
            ci = bootstrap(lambda x, y: x.mean() - y.mean(), a, b)
            sign = _order_verdict(*ci)
            if sign == "holds" and not ci[0] <= gains[after] <= ci[1]:
                sign = f"holds in sign, size {_contains(ci, gains[after])}"
            out.append(Claim(f"{scene}: {after} shortens navigation time (s)",
                             f"{gains[after]}", _fmt(gain, ci, 2), sign))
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
        out.append(Claim(f"crowdnav_classic: {method} success{note}", f"{pub['success_rate']:.2f}",
                         _fmt(row["success_rate"], row["success_rate_ci"]),
                         _contains(row["success_rate_ci"], pub["success_rate"])))
        out.append(Claim(f"crowdnav_classic: {method} navigation time (s)", f"{pub['nav_time']:.2f}",
                         _fmt(row["nav_time"], row["nav_time_ci"], 2),
                         _contains(row["nav_time_ci"], pub["nav_time"])))
    return out


def claims_markdown(folder: str | Path | None = None) -> str:
    """The claims as a Markdown table."""
    lines = ["| claim | published | ours (95% interval) | verdict |", "|---|---|---|---|"]
    lines += [f"| {c.claim} | {c.published} | {c.ours} | {c.verdict} |" for c in claims(folder)]
    return "\n".join(lines)
