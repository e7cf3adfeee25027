"""Paired claims among real crowds, judged by the rules of the paper's claims (``results.verdicts``).

For each human mode and each simulated scene whose checkpoints act (``real_crowds.SOURCES``), on
the stored episodes of the real-crowd study (``real_crowds``), every run of a method against the
same training seed of the other, on the same episodes (matched by scene and episode seed):

* **Does the simulator's ranking survive?** The learned methods in their order by success on the
  simulated test crowds (Table 1 or 2); each adjacent pair, A above B, is an ordering judged on
  the paired success difference A - B among real people (``verdicts.order_verdict``).
* **Does MIBE-DRL's safety advantage survive?** "Safest" as the simulator's claim is judged: the
  per-episode safety rate and minimum separation of MIBE-DRL minus each other method's (ORCA
  included), each a family of the other methods (``verdicts.family_verdict``, Bonferroni).
* **Does the shield keep its collision rate?** Each learned method's seed-0 run with and without
  the shield: the ordering "fewer collisions with it", on the paired collision difference
  (without minus with), and the shielded collision rate beside the simulator's.

``claims_markdown(mode)`` writes the three; ``write_figure(mode)`` draws one replayed crowd with
every method's path; ``python -m mibe_lab.results.real_claims`` rewrites ``claims_real_<mode>.md``
and ``fig_real_<mode>.png`` for both modes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mibe_lab.config import HUMAN_MODES, LEARNED_METHODS, METHODS
from mibe_lab.evaluate import run_case
from mibe_lab.naming import SEEDS, run_name
from mibe_lab.policies import make_policy
from mibe_lab.results.files import SHIELD_TABLES, TABLE_NAMES, read_table, results_dir
from mibe_lab.results.pairing import Paired, paired
from mibe_lab.results.real_crowds import (
    BATCH,
    EPISODES,
    NOTE,
    SHIELD_MARK,
    SOURCES,
    RealJob,
    episode_rows,
    evaluate_real,
    is_stored,
    read_rows,
    real_table,
    stored_share,
    study_jobs,
    write_rows,
    write_tables,
)
from mibe_lab.results.tables import save_figure
from mibe_lab.results.verdicts import family_level, family_verdict, order_verdict, provisional
from mibe_lab.viz.real_crowd_plot import plot_real_comparison

SAFETY_METRICS = ("safety", "separation")
"""The paired metrics of the safety claim (``pairing.METRICS``)."""


def real_episodes(mode: str, source: str, folder: Path | None = None) -> dict[str, list[dict[str, Any]]]:
    """``{run label: episodes}`` of ``source``'s runs and ORCA, each episode keyed by (scene, seed).

    The episodes carry what ``pairing.paired_differences`` reads (seed, outcome, time, the steps
    within ``d_safe``, minimum separation), over all five scenes together.
    """
    out: dict[str, list[dict[str, Any]]] = {}
    for (src, run, scene), rows in read_rows(mode, folder).items():
        if src != source and run != "orca":
            continue
        out.setdefault(run, []).extend(
            {
                "seed": (scene, int(r["seed"])),
                "outcome": r["outcome"],
                "time": float(r["time"]),
                "unsafe_steps": int(r["unsafe_steps"]),
                "min_separation": float(r["min_separation"]),
            }
            for r in rows
        )
    return out


def runs_of(episodes: dict, method: str) -> dict[int, str]:
    """Training seed -> run label in ``episodes`` (ORCA's one run stands for every seed)."""
    if method == "orca":
        return dict.fromkeys(SEEDS, "orca") if "orca" in episodes else {}
    return {k: run_name(method, k) for k in SEEDS if run_name(method, k) in episodes}


def ranking(mode: str, source: str = "general_dense", folder: Path | None = None) -> dict[str, Any]:
    """The methods trained in ``source`` (and ORCA), ranked by pooled success over the real scenes.

    Returns ``rows`` (method -> its ``summary`` over all five scenes, best first), ``simulated``
    (the same methods ranked by success on ``source``'s own test crowds, Table 1 or 2) and
    ``same_order`` (whether the learned methods keep their simulated order).
    """
    table = real_table(read_rows(mode, folder)).get("all", {})
    labels = {m: m if m == "orca" else f"{m} ({source})" for m in METHODS}
    rows = {m: table[label] for m, label in labels.items() if label in table}
    best = dict(sorted(rows.items(), key=lambda kv: -kv[1]["pooled_success"]))
    simulated_table = read_table(TABLE_NAMES[source])
    learned = [m for m in best if m != "orca" and m in simulated_table]
    simulated = sorted(learned, key=lambda m: -simulated_table[m]["success_rate"])
    return {"rows": best, "simulated": simulated, "same_order": learned == simulated}


def ranking_claim(mode: str, source: str, folder: Path | None = None) -> list[dict[str, Any]]:
    """Each adjacent pair of the simulated success ranking, judged on real crowds (module docstring)."""
    episodes = real_episodes(mode, source, folder)
    simulated = read_table(TABLE_NAMES[source])
    order = sorted(
        (m for m in LEARNED_METHODS if m in simulated and runs_of(episodes, m)),
        key=lambda m: -simulated[m]["success_rate"],
    )
    rows = []
    for above, below in zip(order, order[1:], strict=False):
        comparison = paired(episodes, runs_of(episodes, above), runs_of(episodes, below), "success")
        verdict = provisional(order_verdict(*comparison.interval), comparison.seeds)
        rows.append({"above": above, "below": below, "paired": comparison, "verdict": verdict})
    return rows


def safety_claim(mode: str, source: str, folder: Path | None = None) -> dict[str, Any]:
    """MIBE-DRL minus every other method on each ``SAFETY_METRICS``, a Bonferroni family each."""
    episodes = real_episodes(mode, source, folder)
    mibe = runs_of(episodes, "mibe")
    others = [m for m in ("orca", *LEARNED_METHODS) if m != "mibe" and runs_of(episodes, m)]
    level = family_level(max(len(others), 1))
    out: dict[str, Any] = {"others": others, "level": level}
    for metric in SAFETY_METRICS:
        pairs: dict[str, tuple[Paired, Paired]] = {}
        for other in others:
            plain = paired(episodes, mibe, runs_of(episodes, other), metric)
            adjusted = paired(episodes, mibe, runs_of(episodes, other), metric, level=level)
            pairs[other] = (plain, adjusted)
        seeds = min((p.seeds for p, _ in pairs.values()), default=0)
        verdict = family_verdict([a.interval for _, a in pairs.values()]) if mibe else "not resolved"
        out[metric] = {"pairs": pairs, "verdict": provisional(verdict, seeds)}
    return out


def shield_claim(mode: str, source: str, folder: Path | None = None) -> list[dict[str, Any]]:
    """Per learned method with both rows: collisions without minus with the shield (seed 0)."""
    episodes = real_episodes(mode, source, folder)
    simulated = read_table(SHIELD_TABLES[source]) if source in SHIELD_TABLES else {}
    rows = []
    for method in LEARNED_METHODS:
        shielded = method + SHIELD_MARK
        if method not in episodes or shielded not in episodes:
            continue
        comparison = paired(episodes, {0: method}, {0: shielded}, "collision")
        rate = sum(e["outcome"] == "collision" for e in episodes[shielded]) / len(episodes[shielded])
        sim = simulated.get(method, {}).get("collision_rate", float("nan"))  # its rows: the shielded
        verdict = provisional(order_verdict(*comparison.interval), comparison.seeds)
        rows.append(dict(method=method, paired=comparison, rate=rate, simulated=sim, verdict=verdict))
    return rows


def claims_markdown(mode: str, folder: Path | None = None) -> str:
    """``claims_real_<mode>.md``: both claims for both sources' checkpoints."""
    stored, planned = stored_share(mode, folder)
    lines = [
        f"# Real crowds ({mode}): do the simulator's claims survive?",
        "",
        f"Humans: {NOTE[mode]}. Every comparison pairs training seed k of one method with seed k of the "
        "other on the same episodes of the five scenes (ORCA's one run meets every seed); intervals as in "
        "`comparison.md` (the bootstrap over episodes widened to the t interval over seed means).",
    ]
    if stored < planned:
        lines += ["", f"**Incomplete: {stored} of the {planned} evaluations are stored so far.**"]
    for source in SOURCES:
        lines += ["", f"## {source} checkpoints", "", "### Does the simulator's ranking survive?", ""]
        ranking = ranking_claim(mode, source, folder)
        if not ranking:
            lines.append("No pair of learned methods has stored episodes yet.")
        else:
            lines += [
                f"Order by success on the simulated test crowds ({TABLE_NAMES[source]}); each adjacent "
                "pair A > B judged on the paired success difference A - B among real people.",
                "",
                "| A > B (simulator) | success A - B, real crowds | verdict |",
                "|---|---|---|",
            ]
            lines += [
                f"| {r['above']} > {r['below']} | {r['paired'].text(signed=True)} | {r['verdict']} |"
                for r in ranking
            ]
        lines += ["", "### Does the shield keep its collision rate?", ""]
        shield = shield_claim(mode, source, folder)
        if not shield:
            lines.append("No method has stored episodes with and without the shield yet.")
        else:
            lines += [
                "Seed-0 runs; collisions without minus with the shield (positive: it removes some).",
                "",
                "| method | collisions removed | shielded, real | shielded, simulated | verdict |",
                "|---|---|---|---|---|",
            ]
            lines += [
                f"| {r['method']} | {r['paired'].text(signed=True)} | {r['rate']:.3f} | {r['simulated']:.3f} "
                f"| {r['verdict']} |"
                for r in shield
            ]
        safety = safety_claim(mode, source, folder)
        lines += ["", "### Does MIBE-DRL's safety advantage survive?", ""]
        if not safety["others"] or "mibe" not in {r for r in real_episodes(mode, source, folder)}:
            lines.append("MIBE-DRL or its comparisons have no stored episodes yet.")
            continue
        lines += [
            f"MIBE-DRL minus each other method; a family of {len(safety['others'])} per metric "
            f"(adjusted intervals at {100 * safety['level']:.2f}%).",
            "",
            "| metric | other | MIBE-DRL - other (95%) | adjusted | family verdict |",
            "|---|---|---|---|---|",
        ]
        for metric in SAFETY_METRICS:
            for i, (other, (plain, adjusted)) in enumerate(safety[metric]["pairs"].items()):
                lo, hi = adjusted.interval
                verdict = safety[metric]["verdict"] if i == 0 else ""
                lines.append(
                    f"| {metric if i == 0 else ''} | {other} | {plain.text(signed=True)} | "
                    f"[{lo:+.3f}, {hi:+.3f}] | {verdict} |"
                )
    return "\n".join(lines) + "\n"


FIGURE_SCENE, FIGURE_CASE = "univ", 0
"""The study figure's episode: test episode 0 of univ, the densest scene (40 people on average)."""


def write_figure(mode: str, folder: Path | None = None) -> Path:
    """``fig_real_<mode>.png``: ``FIGURE_CASE`` of ``FIGURE_SCENE`` for ORCA and every method.

    Each learned method acts with its seed-0 ``general_dense`` checkpoint.
    """
    jobs = [RealJob("general_dense", m, FIGURE_SCENE, mode) for m in ("orca", *LEARNED_METHODS)]
    episodes = {}
    for job in jobs:
        if job.run == "orca" or job.checkpoint.exists():
            config = job.config()
            kwargs = {} if job.checkpoint is None else {"checkpoint": job.checkpoint}
            episodes[job.run] = run_case(make_policy(job.run, config, **kwargs), config, FIGURE_CASE)
    path = Path(folder or results_dir()) / f"fig_real_{mode}.png"
    save_figure(plot_real_comparison(episodes, FIGURE_SCENE, mode), path)
    return path


def write_claims(mode: str, folder: Path | None = None) -> Path:
    """Write ``claims_real_<mode>.md`` into ``folder`` (default ``data/results``); its path."""
    path = Path(folder or results_dir()) / f"claims_real_{mode}.md"
    path.write_text(claims_markdown(mode, folder))
    return path


CHECKED = ("orca", *LEARNED_METHODS)
"""The rows ``reproduce_real`` re-runs a first batch of (seed 0, ``general_dense``, one scene)."""


def reproduce_real(
    out: Path, stored: Path | None = None, mode: str = "replay", episodes: int = EPISODES
) -> tuple[int, list[str]]:
    """The real-crowd tables, claims and figure of ``mode`` in ``out``, from ``stored``'s episodes.

    The study takes hours, so ``make reproduce`` takes its rows from ``stored`` (default
    ``data/results``) where they were written with the weights shipped now, and re-runs the first
    batch (``real_crowds.BATCH`` episodes on ``FIGURE_SCENE``) of ORCA and each method's seed-0
    ``general_dense`` run. Returns how many evaluations are missing, and the rows whose re-run
    batch did not repeat the stored episodes: a policy or the simulator changed since (run
    ``python -m mibe_lab.results.real_crowds`` again), or a near-tie between two actions that this
    CPU breaks the other way (``results.portability``), so it is reported, not raised.
    """
    rows = read_rows(mode, Path(stored or results_dir()))
    jobs = study_jobs(mode)
    kept = {j.key: rows[j.key] for j in jobs if is_stored(j, rows, episodes)}
    differ = []
    for method in CHECKED:
        job = RealJob("general_dense", method, FIGURE_SCENE, mode)
        if job.key not in kept:
            continue
        _, records, sha = evaluate_real(job, BATCH)
        fresh = [(r["seed"], r["outcome"], r["time"]) for r in episode_rows(job, records, sha)]
        old = [(r["seed"], r["outcome"], r["time"]) for r in kept[job.key][:BATCH]]
        if fresh != old:
            differ.append(job.label)
    out.mkdir(parents=True, exist_ok=True)
    write_rows(mode, kept, out)
    write_tables(mode, out)
    write_claims(mode, out)
    write_figure(mode, out)
    return len(jobs) - len(kept), differ


def main() -> int:
    """``python -m mibe_lab.results.real_claims``: both modes' claims from the stored episodes."""
    for mode in HUMAN_MODES:
        print(f"wrote {write_claims(mode)} and {write_figure(mode)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
