"""Do the paper's claims hold in our reproduction? Each claim checked against the result tables.

``claims(folder)`` reads the tables and per-episode outcomes that ``make reproduce`` writes and
returns one ``Claim`` per published statement (``mibe_lab.results.published``): what was published,
what we measured with its interval, and a verdict by the rules of ``mibe_lab.results.verdicts``
(one written rule per kind of claim; ``verdicts.RULES`` is the text the documents print).

The ranking, speed, safety and gain claims are *paired*: method A's training seed k meets method
B's seed k on the same test crowd (``episodes_<scene>.csv``'s ``seed`` column names the crowd), for
every seed both have shipped. ``stats.paired_interval`` gives the interval: a hierarchical
bootstrap (the seeds, then the crowds within each drawn seed), widened where needed to cover the t
interval over the seeds' mean differences, which with three seeds is almost always the wider part.
Navigation times pair only the crowds where both runs succeeded; each claim says how many seeds
and pairs it used. ORCA, not trained, meets every seed of the other method with its one run.
A claim over a family (MIBE-DRL first, faster than every other, safest) judges each of its m
comparisons at level ``1 - 0.05 / m`` (Bonferroni) and shows both intervals. Each paired claim
carries ``seeds_needed``: from that claim's own spread of the seeds' mean differences,
``stats.seeds_to_resolve`` of the gap it is about. Rates of single rows use the tables' Wilson
intervals, the safety rate an interval clustered by episode, the time std a bootstrap over the
successful test episodes. Every bootstrap has a fixed seed, so the text is reproducible.
"""

from __future__ import annotations

import functools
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
from mibe_lab.results.verdicts import (
    contains,
    family_level,
    family_verdict,
    gain_verdict,
    provisional,
    rules_markdown,
)
from mibe_lab.stats import bootstrap, seeds_to_resolve


@dataclass(frozen=True)
class Claim:
    """One published statement and what our tables say about it."""

    claim: str
    published: str
    ours: str
    verdict: str
    comparisons: tuple[tuple[str, Paired, Paired], ...] = ()
    """For a paired claim: (other side, interval at 95%, interval at the family's level) each."""
    seeds_needed: tuple[tuple[str, float, int | None], ...] = ()
    """For a paired claim: (other side, the gap it is about: the published size, or else our
    estimate; training seeds that would resolve that gap at this comparison's own seed spread, None
    beyond 1,000)."""


def _times(episodes: dict, label: str) -> np.ndarray:
    return np.array([e["time"] for e in episodes[label] if e["outcome"] == "success"])


def _fmt(value: float, interval: tuple[float, float], digits: int = 3) -> str:
    return f"{value:.{digits}f} [{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]"


def _family(
    episodes: dict, mine: dict[int, str], theirs: dict[str, dict[int, str]], metric: str, mine_first: bool
) -> tuple[tuple[str, Paired, Paired], ...]:
    """Each member of a family paired at 95% and at the family's Bonferroni level.

    ``mine_first``: the differences are MIBE minus the other (else the other minus MIBE).
    """
    level = family_level(len(theirs))
    out = []
    for name, runs in theirs.items():
        a, b = (mine, runs) if mine_first else (runs, mine)
        out.append((name, paired(episodes, a, b, metric), paired(episodes, a, b, metric, level)))
    return tuple(out)


def _family_text(members: tuple[tuple[str, Paired, Paired], ...], digits: int) -> str:
    """``name +x [lo, hi]; adjusted [lo, hi] (k seeds, n pairs)`` for each member."""
    parts = []
    for name, raw, adj in members:
        lo, hi = adj.interval
        parts.append(
            f"{name} {raw.text(digits, signed=True).rsplit(' (', 1)[0]}, family-adjusted "
            f"[{lo:.{digits}f}, {hi:.{digits}f}] ({seed_count(raw.seeds)}, {raw.pairs} pairs)"
        )
    return "; ".join(parts)


def _needed(members: tuple[tuple[str, Paired, Paired], ...], gap: float | None = None) -> tuple:
    """(name, gap, seeds) per member of a family.

    The seeds that would resolve ``gap`` (else the member's own estimate) at the member's own spread
    of seed means; None beyond 1,000, or without a spread.
    """
    out = []
    for name, raw, _ in members:
        sd = raw.seed_sd
        size = raw.estimate if gap is None else gap
        k = seeds_to_resolve(size, sd) if np.isfinite(sd) and np.isfinite(size) else None
        out.append((name, float(size), k))
    return tuple(out)


def _missing(table: dict) -> str:
    missing = [m for m in METHODS if m not in table]
    if not missing:
        return ""
    return f" (only {len(table)} of {len(METHODS)} methods in the table: {', '.join(missing)} missing)"


def _ranking(table: dict, episodes: dict, scene: str) -> list[Claim]:
    """MIBE-DRL first in success: a family, paired against every other method of ``table``; the order."""
    others = [m for m in table if m != "mibe"]
    mine = seed_runs(episodes, scene, "mibe")
    if "mibe" not in table or not others or not mine:
        return []
    partial = _missing(table)
    members = _family(episodes, mine, {m: seed_runs(episodes, scene, m) for m in others}, "success", True)
    verdict = family_verdict([adj.interval for _, _, adj in members])
    if partial and verdict == "holds":  # first among some methods is not first among all
        verdict = "not resolved"
    seeds = min(raw.seeds for _, raw, _ in members)
    success, _ = pooled(episodes, mine)
    out = [
        Claim(
            f"{scene}: MIBE-DRL has the highest success rate (paired on the same crowds and seeds; "
            f"a family of {len(members)})",
            "MIBE-DRL first",
            f"MIBE {success:.3f} over {seed_count(len(set(mine.values())))}; MIBE minus "
            + _family_text(members, 3)
            + partial,
            provisional(verdict, seeds),
            members,
            _needed(members),
        )
    ]
    rates = {m: pooled(episodes, seed_runs(episodes, scene, m)) for m in table}
    order = sorted(table, key=lambda m: (-rates[m][0], rates[m][1]))
    first = (
        verdict if order[0] == "mibe" else ("does not hold" if verdict == "does not hold" else "not resolved")
    )
    out.append(
        Claim(
            f"{scene}: ranking by success over every seed (ties by time)",
            "MIBE-DRL first",
            " > ".join(f"{m} ({len(set(seed_runs(episodes, scene, m).values()))})" for m in order)
            + " (seeds per method; verdict from the paired test)"
            + partial,
            provisional(first, seeds),
        )
    )
    return out


def _safest(table: dict, episodes: dict, scene: str) -> list[Claim]:
    """MIBE-DRL the safest: a family on the episodes' safety rate, another on minimum separation."""
    others = [m for m in table if m != "mibe"]
    mine = seed_runs(episodes, scene, "mibe")
    if "mibe" not in table or not others or not mine or episodes["mibe"][0].get("unsafe_steps") is None:
        return []
    theirs = {m: seed_runs(episodes, scene, m) for m in others}
    out = []
    for metric, what, published, digits in (
        ("safety", "the highest safety rate (per episode)", "MIBE-DRL first (safety rate)", 4),
        ("separation", "the largest minimum distance to humans (m)", "a safe social distance", 3),
    ):
        members = _family(episodes, mine, theirs, metric, True)
        verdict = family_verdict([adj.interval for _, _, adj in members])
        if _missing(table) and verdict == "holds":
            verdict = "not resolved"
        out.append(
            Claim(
                f"{scene}: MIBE-DRL has {what}, paired on the same crowds and seeds (a family of "
                f"{len(members)})",
                published,
                "MIBE minus " + _family_text(members, digits) + _missing(table),
                provisional(verdict, min(raw.seeds for _, raw, _ in members)),
                members,
                _needed(members),
            )
        )
    return out


def claims(folder: str | Path | None = None) -> list[Claim]:
    """Every checkable claim, from the tables in ``folder`` (default ``data/results``).

    Computed once per state of the folder's files (their paths, sizes and modification times).
    """
    folder = Path(folder or results_dir()).resolve()
    files = sorted(folder.glob("*.csv")) + sorted(folder.glob("*.json"))
    state = tuple((p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in files)
    return list(_claims(folder, state))


@functools.lru_cache(maxsize=4)
def _claims(folder: Path, state: tuple) -> tuple[Claim, ...]:
    out: list[Claim] = []
    gd = read_table(TABLE_NAMES["general_dense"], folder)
    gd_ep = read_episodes("general_dense", folder)
    out += _ranking(gd, gd_ep, "general_dense")
    out += _safest(gd, gd_ep, "general_dense")
    if "mibe" in gd:
        m = gd["mibe"]
        out.append(
            Claim(
                "general_dense: MIBE-DRL safety rate",
                f"{MIBE_GENERAL_DENSE['safe_rate']}",
                _fmt(m["safe_rate"], m["safe_rate_ci"]),
                contains(m["safe_rate_ci"], MIBE_GENERAL_DENSE["safe_rate"]),
            )
        )
        times = _times(gd_ep, "mibe")
        std_ci = bootstrap(np.std, times)
        out.append(
            Claim(
                "general_dense: MIBE-DRL navigation-time std (s)",
                f"{MIBE_GENERAL_DENSE['nav_time_std']}",
                _fmt(m["nav_time_std"], std_ci),
                contains(std_ci, MIBE_GENERAL_DENSE["nav_time_std"]),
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
                    "not testable",
                )
            )
    try:
        dense = read_table(TABLE_NAMES["dense"], folder)
        dense_ep = read_episodes("dense", folder)
        out += _ranking(dense, dense_ep, "dense")
        out += _safest(dense, dense_ep, "dense")
    except FileNotFoundError:
        pass
    out += _ablation_claims(folder)
    out += _sarl_claims(folder)
    return tuple(out)


def _faster(table: dict, episodes: dict, scene: str) -> list[Claim]:
    """MIBE-DRL faster than every other method by the published margin: a family, paired per crowd."""
    mine = seed_runs(episodes, scene, "mibe")
    others = [m for m in table if m != "mibe"]
    if not mine or not others:
        return []
    members = _family(episodes, mine, {m: seed_runs(episodes, scene, m) for m in others}, "time", False)
    verdict = family_verdict([adj.interval for _, _, adj in members], FASTER_THAN_BEST_BASELINE_S)
    partial = _missing(table)
    if partial and verdict == "holds":
        verdict = "not resolved"
    return [
        Claim(
            f"{scene}: MIBE-DRL faster than every other method by >= {FASTER_THAN_BEST_BASELINE_S} s "
            f"(paired, crowds where both succeeded; a family of {len(members)})",
            f">= {FASTER_THAN_BEST_BASELINE_S} s",
            "other minus MIBE (s): " + _family_text(members, 2) + partial,
            provisional(verdict, min(raw.seeds for _, raw, _ in members)),
            members,
            _needed(members, FASTER_THAN_BEST_BASELINE_S),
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
            members = ((before, gain, gain),)
            out.append(
                Claim(
                    f"{scene}: {after} shortens navigation time (s), {before} minus {after} paired on "
                    f"the crowds where both succeeded ({seed_count(gain.seeds)}, {gain.pairs} pairs)",
                    f"{gains[after]}",
                    _fmt(gain.estimate, gain.interval, 2),
                    provisional(gain_verdict(*gain.interval, gains[after]), gain.seeds),
                    members,
                    _needed(members, gains[after]),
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
                contains(row["success_rate_ci"], pub["success_rate"]),
            )
        )
        out.append(
            Claim(
                f"crowdnav_classic: {method} navigation time (s)",
                f"{pub['nav_time']:.2f}",
                _fmt(row["nav_time"], row["nav_time_ci"], 2),
                contains(row["nav_time_ci"], pub["nav_time"]),
            )
        )
    return out


def needed_text(claim: Claim) -> str:
    """``name k; name k`` from ``claim.seeds_needed`` (``> 1000`` where none up to 1,000 does)."""
    return "; ".join(f"{name} {'> 1000' if k is None else k}" for name, _, k in claim.seeds_needed)


def claims_markdown(folder: str | Path | None = None) -> str:
    """The verdict rules, then the claims as a Markdown table."""
    lines = ["Verdict rules (`mibe_lab.results.verdicts`):", "", rules_markdown(), ""]
    lines += [
        "| claim | published | ours (95% interval) | verdict | seeds that would resolve it, "
        "at its own seed spread |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {c.claim} | {c.published} | {c.ours} | {c.verdict} | {needed_text(c) or '-'} |"
        for c in claims(folder)
    ]
    return "\n".join(lines)
