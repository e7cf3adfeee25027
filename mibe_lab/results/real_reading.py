"""The real-crowd study's reading, written from its stored episodes: the README's block and lesson 14's.

One paragraph per human mode (``real_reading``), every number and verdict taken from the study's
rows (``real_crowds``) and claims (``real_claims``) the way ``claims_real_<mode>.md`` and
``table_real_<mode>.md`` show them:

* the collision and timeout rates of the six learned methods among real people (pooled over their
  seeds and the five scenes, ``general_dense`` and ``dense`` checkpoints alike) beside ORCA's and
  the simulator's own test crowds (Tables 1 and 2);
* the share of steps slower than 0.3 m/s (``behaviour.slow_fraction``): freezing;
* how many adjacent pairs of the simulated success order hold, do not hold, are not resolved;
* the verdicts of MIBE-DRL's "safest" families;
* the shield: for how many methods it removes collisions, and the rate it leaves.

A mode whose study is incomplete says how much is stored, and nothing else.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

from mibe_lab.config import HUMAN_MODES, LEARNED_METHODS, REAL_SCENES
from mibe_lab.results.files import TABLE_NAMES, read_table
from mibe_lab.results.real_claims import SAFETY_METRICS, ranking_claim, safety_claim, shield_claim
from mibe_lab.results.real_crowds import EPISODES, NOTE, SOURCES, read_rows, real_table, stored_share
from mibe_lab.results.verdicts import verdict_group

METRIC_WORDS = {"safety": "safety rate", "separation": "minimum separation"}


def _span(values: list[float], digits: int = 3) -> str:
    """``lo-hi`` of ``values`` (one value alone), ``digits`` decimals."""
    lo, hi = min(values), max(values)
    return (
        f"{lo:.{digits}f}" if f"{lo:.{digits}f}" == f"{hi:.{digits}f}" else f"{lo:.{digits}f}-{hi:.{digits}f}"
    )


def learned_rows(mode: str, folder: Path | None = None) -> dict[str, dict[str, Any]]:
    """``{"<method> (<source>)": summary}`` over all five scenes, the six methods unshielded."""
    table = real_table(read_rows(mode, folder)).get("all", {})
    labels = [f"{m} ({s})" for s in SOURCES for m in LEARNED_METHODS]
    return {label: table[label] for label in labels if label in table}


PLURAL = {"Holds": "hold", "Does not hold": "do not hold", "Not resolved": "not resolved"}
"""A verdict group (``verdicts.VERDICT_GROUPS``) as the words after a count of pairs."""


def _verdict_counts(verdicts: list[str]) -> str:
    """``"1 hold, 1 do not hold, 3 not resolved"`` of ``verdicts``."""
    counts = Counter(verdict_group(v) for v in verdicts)
    return ", ".join(f"{n} {PLURAL.get(group, group.lower())}" for group, n in counts.items())


def mode_reading(mode: str, folder: Path | None = None) -> str:
    """One paragraph on ``mode``'s study (module docstring)."""
    stored, planned = stored_share(mode, folder)
    head = f"**{mode}**: {NOTE[mode]}"
    if not stored:
        return f"{head}. No evaluation is stored yet."
    if stored < planned:
        return (
            f"{head}. Incomplete: {stored} of {planned} evaluations stored; its reading waits for the rest."
        )
    parts = []
    rows = learned_rows(mode, folder)
    orca = real_table(read_rows(mode, folder)).get("all", {}).get("orca")
    if rows:
        simulated = [
            read_table(TABLE_NAMES[s])[m]["collision_rate"] for s in SOURCES for m in LEARNED_METHODS
        ]
        text = (
            f"The six learned methods collide in {_span([r['pooled_collision'] for r in rows.values()])} "
            f"of the episodes (pooled over seeds and scenes, both scenes' checkpoints)"
        )
        if orca:
            text += f", ORCA in {orca['pooled_collision']:.3f}"
        text += (
            f", against {_span(simulated)} on the simulator's test crowds; they time out in "
            f"{_span([r['pooled_timeout'] for r in rows.values()])} and spend "
            f"{_span([r['slow_fraction'] for r in rows.values()], 2)} of their steps slower than 0.3 m/s"
        )
        parts.append(text)
    order = "; ".join(
        f"{source}: {_verdict_counts([r['verdict'] for r in ranking])}"
        for source in SOURCES
        if (ranking := ranking_claim(mode, source, folder))
    )
    if order:
        parts.append(f"the adjacent pairs of the simulated success order, judged among real people: {order}")
    safest = []
    for source in SOURCES:
        claim = safety_claim(mode, source, folder)
        if claim["others"] and rows.get(f"mibe ({source})"):
            words = ", ".join(f"{METRIC_WORDS[m]} {claim[m]['verdict']}" for m in SAFETY_METRICS)
            safest.append(f"{source}: {words}")
    if safest:
        parts.append(f"MIBE-DRL as the safest, a family against every other method ({'; '.join(safest)})")
    shield = [r for source in SOURCES for r in shield_claim(mode, source, folder)]
    if shield:
        holds = sum(verdict_group(r["verdict"]) == "Holds" for r in shield)
        parts.append(
            f"the shield removes collisions in {holds} of its {len(shield)} seed-0 runs and leaves "
            f"{_span([r['rate'] for r in shield])} of the episodes colliding, against at most "
            f"{max(r['simulated'] for r in shield):.3f} in the simulator"
        )
    return f"{head}. " + "; ".join(parts) + "."


def real_reading(folder: Path | None = None) -> str:
    """Both modes' paragraphs as bullets, after a line on the episodes (the README's ``real_crowds``)."""
    lead = (
        f"What the real-crowd study finds, from its stored episodes ({EPISODES} test episodes per scene "
        f"and run on the {len(REAL_SCENES)} scenes {', '.join(REAL_SCENES)}):"
    )
    return "\n".join([lead, "", *(f"* {mode_reading(mode, folder)}" for mode in HUMAN_MODES)])
