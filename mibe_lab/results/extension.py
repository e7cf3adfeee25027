"""Beyond the paper, on the test crowds: the chosen direction reward against MIBE-DRL and SG-D3QN.

The extension is MIBE-DRL trained with the variant of eq. 17 that the direction study chose on
validation crowds (``mibe_lab.train.direction_study``), with the campaign's protocol (3 seeds x 2
scenes, 10,000 episodes, the same update ratio and checkpoint rule), shipped under its own name
(``naming.extension_bases``: ``mibe_zeta0025``). ``mibe-lab reproduce`` meets it with the same 500
test crowds of Tables 1-2 and writes its rows into their seed tables, marked ``(extension)``. This
module only reads those stored episodes; nothing here chooses anything.

* ``PAIRED``: the extension against each ``REFERENCES`` method, seed k against seed k on the same
  crowds (``results.pairing.paired``, the campaign's seed-level interval), one ordering per metric
  judged by ``verdicts.order_verdict`` at 95%, each on its own (not a family).
* ``GOALS``: the targets the extension was set, reported against, never tuned on: on general_dense
  not slower than SG-D3QN with success and safety at least 0.99; on dense success at least 0.99
  (means over the shipped seeds, as the README's targets count them).
* ``BEHAVIOUR_KEYS``: how it moves (``results.behaviour``), beside MIBE-DRL and the same network
  trained with the position reward alone.

``python -m mibe_lab.results.extension`` writes ``extension.md``; ``extension_reading`` is the
README's ``extension`` block (``mibe_lab.results.generated``).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from mibe_lab.naming import SEEDS, extension_bases, extension_row
from mibe_lab.results.behaviour import behaviour_markdown, behaviour_rows
from mibe_lab.results.files import SEED_TABLES, read_episodes, results_dir
from mibe_lab.results.pairing import Paired, paired, seed_count, seed_runs
from mibe_lab.results.verdicts import order_verdict, provisional
from mibe_lab.train.direction_study import chosen, extension_name

SCENES = tuple(SEED_TABLES)
REFERENCES = {"mibe": "MIBE-DRL (eq. 17 as written)", "sg_dqn": "SG-D3QN"}
"""The methods the extension is paired against, with their names in the text."""
PAIRED = {
    "success": ("success", True),
    "time": ("navigation time (s), crowds both solved", False),
    "safety": ("safety rate, per episode", True),
    "separation": ("minimum distance to a human (m)", True),
}
"""``pairing`` metric -> (what the text calls it, whether higher is better)."""
GOALS: dict[str, tuple[tuple[str, str, float | str], ...]] = {
    "general_dense": (("nav_time", "<=", "sg_dqn"), ("success_rate", ">=", 0.99), ("safe_rate", ">=", 0.99)),
    "dense": (("success_rate", ">=", 0.99),),
}
"""Scene -> (metric, comparison, bound): a number, or a method whose seed mean is the bound."""
GOAL_NAMES = {"nav_time": "navigation time (s)", "success_rate": "success", "safe_rate": "safety"}
BEHAVIOUR_KEYS = ("mean_speed", "slow_fraction", "path_ratio", "first_third_time", "min_separation")
BEHAVIOUR_ROWS = ("mibe", "mibe_position (tree search)", "sg_dqn")
"""The rows the extension's behaviour is shown beside."""


def seed_rows(scene: str, folder: Path | None = None) -> dict[str, dict[str, Any]]:
    """``scene``'s seed-table rows (``seeds_<scene>.json``): mean and sd over the seeds, per row."""
    path = Path(folder or results_dir()) / f"seeds_{scene}.json"
    return json.loads(path.read_text()) if path.exists() else {}


def goal_checks(scene: str, base: str, folder: Path | None = None) -> list[dict[str, Any]]:
    """Each of ``GOALS[scene]`` for extension ``base``: its value, the bound, whether it is met.

    Raises:
        KeyError: the seed table has no row of the extension (or of a bound's method): run
            ``mibe-lab reproduce`` first.
    """
    rows = seed_rows(scene, folder)
    row = rows[extension_row(base)]
    out = []
    for key, op, bound in GOALS[scene]:
        limit = float(rows[bound][f"{key}_mean"]) if isinstance(bound, str) else bound
        value = float(row[f"{key}_mean"])
        met = value <= limit if op == "<=" else value >= limit
        out.append(dict(key=key, op=op, bound=bound, limit=limit, value=value, met=met))
    return out


def paired_claims(scene: str, base: str, folder: Path | None = None) -> dict[tuple[str, str], Paired]:
    """``(reference, metric)`` -> the extension minus the reference, paired by seed and crowd."""
    episodes = read_episodes(scene, folder)
    mine = seed_runs(episodes, scene, base)
    return {
        (ref, metric): paired(episodes, mine, seed_runs(episodes, scene, ref), metric)
        for ref in REFERENCES
        for metric in PAIRED
    }


def verdict(claim: Paired, metric: str) -> str:
    """``better`` / ``worse`` / ``not resolved`` for the extension, ``(1 seed)`` when so decided."""
    lo, hi = claim.interval
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "not resolved"
    higher = PAIRED[metric][1]
    found = order_verdict(lo, hi) if higher else order_verdict(-hi, -lo)
    words = {"holds": "better", "does not hold": "worse"}.get(found, found)
    return provisional(words, claim.seeds)


def _goal_text(g: dict[str, Any]) -> str:
    bound = f"{g['bound']}'s {g['limit']:.2f}" if isinstance(g["bound"], str) else f"{g['limit']:.2f}"
    digits = 2 if g["key"] == "nav_time" else 3
    while digits < 6 and g["value"] != g["limit"] and round(g["value"], digits) == round(g["limit"], digits):
        digits += 1  # a value that misses its bound never prints as the bound
    return (
        f"{GOAL_NAMES[g['key']]} {g['value']:.{digits}f} (goal {g['op']} {bound}): "
        f"{'met' if g['met'] else 'missed'}"
    )


def scene_markdown(scene: str, base: str, folder: Path | None = None) -> list[str]:
    """The section of ``extension.md`` for one scene."""
    rows = seed_rows(scene, folder)
    row = extension_row(base)
    if row not in rows:
        return [f"## {scene}", "", f"`{base}` is shipped but not evaluated yet: `mibe-lab reproduce`.", ""]
    shown = {name: rows[name] for name in (row, *REFERENCES) if name in rows}
    lines = [
        f"## {scene}",
        "",
        "| row | seeds | success | nav. time (s) | safety rate | collision |",
        "|---|---|---|---|---|---|",
    ]
    for name, r in shown.items():
        cells = [
            f"{r[f'{k}_mean']:.{d}f} ± {r[f'{k}_sd']:.{d}f}" if r["seeds"] > 1 else f"{r[f'{k}_mean']:.{d}f}"
            for k, d in (("success_rate", 3), ("nav_time", 2), ("safe_rate", 3), ("collision_rate", 3))
        ]
        lines.append(f"| {name} | {r['seeds']} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Paired: `{base}` minus the reference, seed k against seed k on the same crowds.",
        "",
        "| reference | metric | difference [95% interval] | for the extension |",
        "|---|---|---|---|",
    ]
    for (ref, metric), claim in paired_claims(scene, base, folder).items():
        lines.append(
            f"| {REFERENCES[ref]} | {PAIRED[metric][0]} | {claim.text(3, signed=True)} | "
            f"{verdict(claim, metric)} |"
        )
    behaviour = behaviour_rows(scene, folder)
    lines += [
        "",
        "How it moves (mean ± sd over seeds, `behaviour_" + scene + ".md`):",
        "",
        behaviour_markdown(
            {n: behaviour[n] for n in (row, *BEHAVIOUR_ROWS) if n in behaviour}, BEHAVIOUR_KEYS
        ),
        "",
        "Goals: " + "; ".join(_goal_text(g) for g in goal_checks(scene, base, folder)) + ".",
        "",
    ]
    return lines


def _not_shipped(scene: str, variant: str) -> str:
    return (
        f"`{extension_name(variant)}` not shipped on {scene} yet (0 of {len(SEEDS)} seeds; "
        "`python -m mibe_lab.train.direction_study --extension` trains it)."
    )


def extension_markdown(folder: Path | None = None) -> str:
    """``extension.md``: every shipped extension on each scene with seed tables."""
    lines = [
        "# Beyond the paper: the chosen direction reward on the test crowds",
        "",
        "MIBE-DRL trained with the direction reward the direction study chose on validation crowds "
        "(`direction_study.md`), with the campaign's protocol, on the 500 test crowds of Tables 1-2. "
        "Rows: mean ± sd over the shipped seeds. Paired: the campaign's seed-level interval over "
        "the seeds' mean differences, each comparison an ordering at 95% on its own. The goals were "
        "set before the runs and are reported, not tuned on.",
        "",
    ]
    variant = chosen()
    for scene in SCENES:
        if variant and not extension_bases(scene):
            lines += [f"## {scene}", "", _not_shipped(scene, variant), ""]
        for base in extension_bases(scene):
            lines += scene_markdown(scene, base, folder)
    return "\n".join(lines).rstrip("\n")


def _against(scene: str, base: str, ref: str, folder: Path | None) -> str:
    claims = paired_claims(scene, base, folder)
    parts = []
    for metric, name in (("time", "time (s)"), ("success", "success"), ("separation", "min. distance (m)")):
        claim = claims[(ref, metric)]
        parts.append(f"{name} {claim.estimate:+.3f} [{claim.interval[0]:+.3f}, {claim.interval[1]:+.3f}]")
    return f"against {REFERENCES[ref]} " + ", ".join(parts)


def extension_reading(folder: Path | None = None) -> str:
    """The README's ``extension`` block: the study's choice, then per scene its claims and goals."""
    variant = chosen()
    lines = []
    if variant:
        lines += [
            f"The study chose `{variant}` (variants ranked on validation crowds only), shipped as "
            f"`{extension_name(variant)}`:",
            "",
        ]
    for scene in SCENES:
        if variant and not extension_bases(scene):
            lines.append(f"* **{scene}**: {_not_shipped(scene, variant)}")
        for base in extension_bases(scene):
            rows = seed_rows(scene, folder)
            if extension_row(base) not in rows:
                lines.append(f"* **{scene}**: `{base}` shipped, not evaluated yet.")
                continue
            seeds = int(rows[extension_row(base)]["seeds"])
            goals = goal_checks(scene, base, folder)
            lines.append(
                f"* **{scene}**, `{base}` ({seed_count(seeds)} of {len(SEEDS)} shipped; paired on the "
                "same test crowds, extension minus reference): "
                + "; ".join(_against(scene, base, ref, folder) for ref in REFERENCES)
                + f". Goals met: {sum(g['met'] for g in goals)} of {len(goals)} ("
                + "; ".join(_goal_text(g) for g in goals)
                + ")."
            )
    if not any(line.startswith("*") for line in lines):
        lines.append("No extension beyond the paper is shipped yet.")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m mibe_lab.results.extension [--results DIR]``: write ``extension.md``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=None, help="results folder (default data/results)")
    args = parser.parse_args(argv)
    folder = Path(args.results or results_dir())
    path = folder / "extension.md"
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(extension_markdown(folder) + "\n")
    tmp.replace(path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
