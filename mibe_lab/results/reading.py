"""The reading's pieces, written from ``data/results``: the README's headline and Results section.

Every result number of the README comes from here: the seed tables, the behaviour diagnosis, the
direction reward's paired effect, the claims by verdict, the seeds each claim would need, the
late-training trend and the targets. ``mibe_lab.results.report`` writes ``comparison.md`` from the
same pieces and ``mibe_lab.results.generated`` puts both in place. Nothing here chooses: a sentence
that depends on a result takes its words from the verdicts (``mibe_lab.results.verdicts``) and the
numbers it prints.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

from mibe_lab.naming import EXTENSION_MARK, SEEDS, campaign_names, run_name
from mibe_lab.results.behaviour import behaviour_markdown, behaviour_rows, direction_effect
from mibe_lab.results.claims import Claim, claims, needed_text
from mibe_lab.results.files import read_episodes, seed_names
from mibe_lab.results.training_logs import late_trend, training_log, training_summary
from mibe_lab.results.verdicts import verdict_group, verdict_summary
from mibe_lab.stats import mean_interval

SCENE_NAMES = ("general_dense", "dense")
TARGETS = {
    "general_dense": {"success_rate": 0.99, "safe_rate": 0.97, "nav_time": 10.0},
    "dense": {"success_rate": 0.97},
}
"""The reproduction's targets for MIBE-DRL (``>=`` for rates, ``<=`` for time)."""
DIAGNOSIS_ROWS = (
    "mibe",
    "mibe_position (tree search)",
    "mibe_plain (tree search)",
    "mibe_plain_position (tree search)",
    "sg_dqn",
    "sarl",
)
"""The behaviour rows the README shows (``behaviour_<scene>.md`` has them all)."""
DIAGNOSIS_KEYS = (
    "mean_speed",
    "slow_fraction",
    "path_ratio",
    "heading_change",
    "apf_angle",
    "first_third_time",
    "min_separation",
)


def _load(folder: Path, name: str) -> dict[str, Any]:
    return json.loads((folder / name).read_text())


def _pm(row: dict[str, Any], key: str, digits: int) -> str:
    mean, sd = row[f"{key}_mean"], row.get(f"{key}_sd", math.nan)
    return f"{mean:.{digits}f}" + (
        f" ± {sd:.{digits}f}" if isinstance(sd, float) and math.isfinite(sd) else ""
    )


def seeds_table(folder: Path) -> str:
    """Tables 1-2 over the training seeds, side by side: success, time, safety (mean ± sd).

    The paper's methods only: the extensions beyond it (``naming.EXTENSION_MARK``) have their own
    reading (``mibe_lab.results.extension``).
    """
    gd, dense = _load(folder, "seeds_general_dense.json"), _load(folder, "seeds_dense.json")
    head = "| method |" + "".join(f" {s} seeds | success | nav. time (s) | safety |" for s in SCENE_NAMES)
    lines = [head, "|---|" + "---|---|---|---|" * 2]
    for method in [m for m in gd if not m.endswith(EXTENSION_MARK)]:
        cells = []
        for rows in (gd, dense):
            r = rows[method]
            seeds = "-" if method == "orca" else str(r["seeds"])
            cells.append(
                f" {seeds} | {_pm(r, 'success_rate', 3)} | {_pm(r, 'nav_time', 2)} | "
                f"{_pm(r, 'safe_rate', 3)} |"
            )
        lines.append(f"| {method} |" + "".join(cells))
    return "\n".join(lines)


def cumulative_table(folder: Path) -> str:
    """The paper's cumulative ablation rows (Tables 3-4) over the training seeds."""
    gd, dense = _load(folder, "seeds_ablation_general_dense.json"), _load(folder, "seeds_ablation_dense.json")
    lines = [
        "| row | network | general_dense success | nav. time (s) | dense success | nav. time (s) |",
        "|---|---|---|---|---|---|",
    ]
    for label in (k for k in gd if " = " in k):
        network, row = label.split(" = ")
        g, d = gd[label], dense[label]
        lines.append(
            f"| {row} | {network} | {_pm(g, 'success_rate', 3)} | {_pm(g, 'nav_time', 2)} | "
            f"{_pm(d, 'success_rate', 3)} | {_pm(d, 'nav_time', 2)} |"
        )
    return "\n".join(lines)


def _interval(p: Any, digits: int = 2) -> str:
    lo, hi = p.interval
    return f"{p.estimate:+.{digits}f} [{lo:+.{digits}f}, {hi:+.{digits}f}]"


def direction_table(folder: Path) -> str:
    """The direction reward's paired effect on time and success, per network, acting, and seed."""
    lines = [
        "| scene | network | acting | time, with minus without (s), per seed | over the seeds | "
        "success difference |",
        "|---|---|---|---|---|---|",
    ]
    for scene in SCENE_NAMES:
        for (network, planning), e in direction_effect(scene, folder).items():
            seeds = ", ".join(f"{v:+.2f}" for _, v in sorted(e["time_per_seed"].items()))
            acting = "tree search" if planning else "greedy"
            lines.append(
                f"| {scene} | {network} | {acting} | {seeds} | {_interval(e['time'])} | "
                f"{_interval(e['success'], 3)} |"
            )
    return "\n".join(lines)


def diagnosis_table(folder: Path, scene: str) -> str:
    """The behaviour of the ``DIAGNOSIS_ROWS`` in ``DIAGNOSIS_KEYS`` (mean ± sd over seeds)."""
    rows = behaviour_rows(scene, folder)
    return behaviour_markdown({n: rows[n] for n in DIAGNOSIS_ROWS if n in rows}, DIAGNOSIS_KEYS)


def late_trends(scene: str, data_dir: Path | None = None, k: int = 5) -> dict[str, Any]:
    """``late_trend`` pooled over every shipped run of ``scene`` with ``2 k`` validations.

    The runs are the independent units: the mean change over them with its t interval, and the
    validation windows most runs compared (episode ranges from the logs themselves; a run that
    validated at other episodes compares its own).
    """
    names = [n for n in campaign_names(scene, data_dir) if len(training_log(scene, n)) >= 2 * k]
    trends = [late_trend(scene, n, k) for n in names]
    out: dict[str, Any] = {"runs": len(trends)}
    for key in ("success_change", "time_change"):
        values = [t[key] for t in trends if math.isfinite(t[key])]
        out[key] = mean_interval(values)
    windows = Counter((t["before"], t["last"]) for t in trends)
    (out["before"], out["last"]), out["runs_with_these_windows"] = windows.most_common(1)[0]
    return out


def _find(found: list[Claim], start: str) -> Claim | None:
    return next((c for c in found if c.claim.startswith(start)), None)


def _significant(claim: Claim, side: int) -> list[str]:
    """Members of a family whose family-adjusted interval excludes 0 with the sign ``side``."""
    return [
        n for n, _, adj in claim.comparisons if (adj.interval[0] > 0 if side > 0 else adj.interval[1] < 0)
    ]


VERBS = {
    "Holds": ("holds", "hold"),
    "Holds in sign, smaller than published": (
        "holds in sign but is smaller than published",
        "hold in sign but are smaller than published",
    ),
    "Does not hold": ("does not hold", "do not hold"),
    "Not resolved": ("is not resolved", "are not resolved"),
}
"""How the headline says each verdict group of the paired claims, for one claim and for several."""


def protocol_text(folder: Path) -> str:
    """The protocol in words (training seeds per method, test crowds per scene), counted from the results."""
    seeds = sorted({len(runs) for m, runs in seed_names("general_dense").items() if m != "orca"})
    per_scene = sorted(
        {len({e["seed"] for e in read_episodes(s, folder)["orca"]}) for s in ("general_dense", "dense")}
    )
    seed_text = f"{seeds[0]}" if len(seeds) == 1 else f"{seeds[0]}-{seeds[-1]}"
    crowd_text = f"{per_scene[0]:,}" if len(per_scene) == 1 else f"{per_scene[0]:,}-{per_scene[-1]:,}"
    return f"{seed_text} training seeds per method, {crowd_text} test crowds per scene"


def headline(folder: Path) -> str:
    """Two or three sentences: the verdicts and the mechanism, with the README's figure."""
    paired_claims = [c for c in claims(folder) if c.comparisons]
    groups = Counter(verdict_group(c.verdict) for c in paired_claims)
    effect = direction_effect("general_dense", folder).get(("MIBE-DRL network", True))
    rows = behaviour_rows("general_dense", folder)
    mibe, position = rows["mibe"], rows["mibe_position (tree search)"]
    order = dict.fromkeys(verdict_group(c.verdict) for c in paired_claims)
    parts = [f"{groups[h]} {VERBS[h][groups[h] != 1]}" for h in order]
    verdicts = " and ".join([", ".join(parts[:-1]), parts[-1]] if len(parts) > 1 else parts)
    text = (
        f"**The result.** Given the same experience ({protocol_text(folder)}), "
        f"of the paper's {len(paired_claims)} paired claims {verdicts}. "
        "One term explains most of why: the direction reward (eq. 17) teaches MIBE-DRL to wait "
        f"instead of going around, at {mibe['mean_speed_mean']:.2f} m/s against "
        f"{position['mean_speed_mean']:.2f} m/s for the "
        "same network trained with the position reward alone"
    )
    if effect:
        lo, hi = effect["time"].interval
        text += f" ({effect['time'].estimate:+.2f} s [{lo:+.2f}, {hi:+.2f}] per route on general_dense)"
    return text + ".\n\n![speed along the route](data/results/fig_speed_along_route.png)"


def _claim_lines(found: list[Claim]) -> str:
    lines = ["| claim | verdict | seeds that would resolve it, at its own seed spread |", "|---|---|---|"]
    lines += [f"| {c.claim} | {c.verdict} | {needed_text(c)} |" for c in found if c.seeds_needed]
    return "\n".join(lines)


def results_section(folder: Path, data_dir: Path | None = None) -> str:
    """The README's Results section, from ``folder``'s tables and per-episode outcomes."""
    found = claims(folder)
    gd_runs = len(campaign_names("general_dense", data_dir))
    dense_runs = len(campaign_names("dense", data_dir))
    faster = _find(found, "general_dense: MIBE-DRL faster")
    first_dense = _find(found, "dense: MIBE-DRL has the highest success")
    out = [
        f"The campaign's checkpoints ({gd_runs} on general_dense, {dense_runs} on dense) are each a run of "
        "the equal-experience plan (`docs/protocol.md`), as are the extension's beyond the paper "
        "(below); every method and seed meets the same test "
        f"crowds ({protocol_text(folder)}). Tables: `data/results/`; per-claim detail: "
        "`data/results/comparison.md`.",
        "",
        "**Tables 1-2 over the training seeds** (mean ± sd; `table1_seeds_general_dense.md`, "
        "`table2_seeds_dense.md`):",
        "",
        seeds_table(folder),
        "",
        "**Why MIBE-DRL is slow: the direction reward.** Eq. 17 charges the heading whatever the speed, "
        "and with "
        "the paper's constants the APF force points almost straight at the goal, so creeping along it costs "
        "nothing. Behaviour on the general_dense test crowds (mean ± sd over seeds; every row and column: "
        "`behaviour_general_dense.md`, `behaviour_dense.md`):",
        "",
        diagnosis_table(folder, "general_dense"),
        "",
        "The direction reward's paired effect (the same network with and without it, seed k against "
        "seed k on "
        "the crowds both solved; the interval is the claims' paired interval):",
        "",
        direction_table(folder),
        "",
        "**The paper's claims**, by the rules of `mibe_lab.results.verdicts` (families judged at 95% with "
        "Bonferroni; both intervals shown):",
        "",
        verdict_summary(found),
        "",
    ]
    if faster and first_dense:
        quicker = _significant(faster, -1)
        ahead = _significant(first_dense, -1)
        out += [
            f"At the family level, {', '.join(quicker) or 'no method'} "
            f"{'is' if len(quicker) == 1 else 'are'} significantly faster than MIBE-DRL on general_dense, "
            f"and {', '.join(ahead) or 'no method'} significantly more successful on dense.",
            "",
        ]
    out += [
        "**Tables 3-4**, the paper's cumulative rows over the training seeds "
        "(`table3_seeds_ablation_general_dense.md`, `table4_seeds_ablation_dense.md`):",
        "",
        cumulative_table(folder),
        "",
        "**What would still separate them.** Seeds that would resolve each paired claim's gap (the published "
        "size, or else our estimate) at that claim's own seed-to-seed spread (`stats.seeds_to_resolve`):",
        "",
        _claim_lines(found),
        "",
    ]
    for scene in SCENE_NAMES:
        t = late_trends(scene, data_dir)
        (s, (s_lo, s_hi)), (m, (m_lo, m_hi)) = t["success_change"], t["time_change"]
        out.append(
            f"* Longer training, {scene}: over its {t['runs']} runs, the last 5 validations "
            f"({t['runs_with_these_windows']} "
            "runs: episodes "
            f"{t['last'][0]:,}-{t['last'][1]:,}) against the 5 before "
            f"({t['before'][0]:,}-{t['before'][1]:,}) "
            f"moved success by {s:+.3f} [{s_lo:+.3f}, {s_hi:+.3f}] and time by {m:+.2f} "
            f"[{m_lo:+.2f}, {m_hi:+.2f}] s "
            "(validation crowds; `results.reading.late_trends`)."
        )
    out += ["", targets(folder, data_dir)]
    return "\n".join(out)


def targets(folder: Path, data_dir: Path | None = None) -> str:
    """MIBE-DRL's seeds against the reproduction's targets, and their validation scores."""
    lines = [
        "**Targets** (MIBE-DRL, each seed on the test crowds; validation: its shipped checkpoint's score):",
        "",
    ]
    for scene, goals in TARGETS.items():
        metrics = _load(folder, f"metrics_{scene}.json")
        names = [run_name("mibe", k) for k in SEEDS if run_name("mibe", k) in metrics]
        for key, goal in goals.items():
            values = [metrics[n][key] for n in names]
            met = [v <= goal if key == "nav_time" else v >= goal for v in values]
            sign = "<=" if key == "nav_time" else ">="
            digits = 2 if key == "nav_time" else 3
            mean = sum(values) / len(values)
            lines.append(
                f"* {scene} {key.replace('_', ' ')} (goal {sign} {goal}): "
                + ", ".join(f"{v:.{digits}f}" for v in values)
                + f", mean {mean:.{digits}f}; met by {sum(met)} of {len(values)} seeds."
            )
        val = [training_summary(scene, n)["best_val_success"] for n in names]
        lines.append(
            f"* {scene} validation success of the shipped checkpoints: {', '.join(f'{v:.2f}' for v in val)} "
            "(each the best of its run's validations, a selection that flatters it)."
        )
    return "\n".join(lines)
