"""Beyond the paper: the direction reward (eq. 17 or an extension) MIBE-DRL trains best with.

Decided on validation crowds only. With the paper's constants the APF's attraction dwarfs the
repulsion, so the field points almost at the goal, and eq. 17 charges only the heading, so creeping
along the field is free: the robot learns to wait rather than go around. Each variant changes one of
the direction reward's switches (``RewardConfig.attraction``, ``direction_form``, ``zeta``) on the
campaign's recipe, everything else the package default that every shipped MIBE-DRL run trained with:

* ``paper``: eq. 17 as written (the reference);
* ``unit``: a unit-size attraction, so that repulsion bends the field;
* ``progress``: the velocity's progress along the field, so that stopping costs ``zeta`` per step;
* ``zeta0.05``, ``zeta0.025``: the paper's term, weaker;
* ``unit+progress``: both halves of the diagnosis at once. With the paper's attraction the field
  direction is nearly the goal direction, so ``progress`` alone nearly repeats eq. 18's progress
  reward; only a field that bends makes "progress along the field" mean "go around".

The protocol is the recipe study's (``mibe_lab.train.recipe_study``): each run trains ``EPISODES``
episodes, picks ``best.pt`` on its own validation crowds (offset = its seed) with tree search, and
is scored on the ``recipe_study.HELD_OUT`` held-out validation crowds (offset
``recipe_study.HELD_OUT_OFFSET``), which no run chose on. The ranking rule, fixed before any run:
pooled held-out success, then shorter mean navigation time (``recipe_study.rank``).

* Stage 1 (``STAGE_ONE``): every variant, seeds 0 and 1, general_dense.
* Stage 2 (``stage_two``): the two best-ranked variants of stage 1 on dense, seeds 0 and 1, with
  ``paper`` beside them as the reference where it is not one of the two.
* The choice (``chosen``): the best-ranked variant other than ``paper`` on the two scenes' pooled
  held-out crowds, among those of stage 2. It trains with the campaign's protocol under its own
  method name (``extension_name``), never replacing ``mibe``.

Test crowds are never touched. ``python -m mibe_lab.train.direction_study [--jobs 2]`` trains what is
missing (resumable; stage 2 starts once stage 1 is shipped), ships each run's logs and score into
``data/direction_study/<run>/`` and rewrites ``data/results/direction_study.md``; ``--report`` only
rewrites the report; ``--extension`` trains the chosen variant with the campaign's protocol
(``extension_plan``, resumable) and ships its checkpoints.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from mibe_lab import settings
from mibe_lab.naming import SEEDS as CAMPAIGN_SEEDS
from mibe_lab.naming import run_name, shipped_base
from mibe_lab.stats import normal_interval
from mibe_lab.train.plan import PROTOCOL_EPISODES, RunSpec, retrain
from mibe_lab.train.recipe_study import (
    HELD_OUT,
    HELD_OUT_OFFSET,
    rank,
    score_run,
    ship_score,
    summarize,
    write_study_report,
)

VARIANTS: dict[str, dict[str, Any]] = {
    "paper": {},
    "unit": {"reward.attraction": "unit"},
    "progress": {"reward.direction_form": "progress"},
    "zeta0.05": {"reward.zeta": 0.05},
    "zeta0.025": {"reward.zeta": 0.025},
    "unit+progress": {"reward.attraction": "unit", "reward.direction_form": "progress"},
}
"""Each variant's change to the campaign's MIBE-DRL recipe (reward switches only)."""
REFERENCE = "paper"
SEEDS = (0, 1)
EPISODES = 4000
"""Training episodes of a study run, as in the recipe study: the whole epsilon schedule."""
STAGE_TWO_SIZE = 2
RUNS = Path("runs/direction")
FOLDER = "direction_study"
"""Where the scores ship, under the data root."""


def variant_spec(variant: str, scene: str = "general_dense", seed: int = 0) -> RunSpec:
    """The study run of ``variant`` on ``scene`` with training seed ``seed``."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown direction variant {variant!r}; allowed: {list(VARIANTS)}")
    name = run_name(f"mibe_dir_{variant}", seed)
    overrides = tuple(f"{k}={json.dumps(v)}" for k, v in VARIANTS[variant].items())
    return RunSpec(scene, name, EPISODES, seed, overrides, learner="mibe")


def variant_of(spec_name: str) -> str:
    """``mibe_dir_unit+progress_seed1`` -> ``unit+progress``."""
    return shipped_base(spec_name).removeprefix("mibe_dir_")


STAGE_ONE: tuple[RunSpec, ...] = tuple(variant_spec(v, "general_dense", s) for s in SEEDS for v in VARIANTS)


def stage_two(data_dir: Path | None = None) -> tuple[str, ...]:
    """The variants of stage 2 (best first, the reference last), or () while stage 1 is unfinished."""
    groups = load_scores(data_dir)
    done = {(s["variant"], s["seed"]) for g in groups.values() for s in g if s["scene"] == "general_dense"}
    if any((variant_of(s.name), s.seed) not in done for s in STAGE_ONE):
        return ()
    summary = {v: summarize(g) for (scene, v), g in groups.items() if scene == "general_dense"}
    best = rank(summary)[:STAGE_TWO_SIZE]
    return tuple(best) if REFERENCE in best else (*best, REFERENCE)


def plan(data_dir: Path | None = None) -> tuple[RunSpec, ...]:
    """Stage 1, then stage 2 once stage 1 is shipped."""
    return STAGE_ONE + tuple(variant_spec(v, "dense", s) for s in SEEDS for v in stage_two(data_dir))


def chosen(data_dir: Path | None = None) -> str | None:
    """The variant to train with the campaign's protocol, or None while stage 2 is unfinished.

    The reference is never chosen, so only the candidates' runs decide: the choice does not wait
    for the reference's (they cannot change the candidates' order).
    """
    candidates = [v for v in stage_two(data_dir) if v != REFERENCE]
    groups = load_scores(data_dir)
    scenes = ("general_dense", "dense")
    if not candidates or any(len(groups.get((sc, v), [])) < len(SEEDS) for v in candidates for sc in scenes):
        return None
    pooled = {v: summarize(groups[("general_dense", v)] + groups[("dense", v)]) for v in candidates}
    return rank(pooled)[0]


def extension_name(variant: str) -> str:
    """The method name the chosen variant ships under: ``mibe_`` + the variant, spelled as a name."""
    return "mibe_" + variant.replace("+", "_").replace(".", "")


EXTENSION_RUNS = Path("runs/extension")
"""Where the chosen variant's campaign runs train."""


def extension_plan(data_dir: Path | None = None) -> tuple[RunSpec, ...]:
    """The chosen variant with the campaign's protocol: 3 seeds x 2 scenes, ``PROTOCOL_EPISODES`` each.

    Empty while stage 2 is unfinished. The runs ship as checkpoints under ``extension_name`` (its
    seed copies ``<name>_seed<k>``), beside MIBE-DRL's, never replacing them.
    """
    variant = chosen(data_dir)
    if variant is None:
        return ()
    overrides = tuple(f"{k}={json.dumps(v)}" for k, v in VARIANTS[variant].items())
    name = extension_name(variant)
    return tuple(
        RunSpec(scene, run_name(name, seed), PROTOCOL_EPISODES, seed, overrides, learner="mibe")
        for seed in CAMPAIGN_SEEDS
        for scene in ("general_dense", "dense")
    )


def finish_run(spec: RunSpec, folder: Path, data_dir: Path | None = None) -> Path:
    """Score a finished study run (with its behaviour) and ship it into ``data/direction_study``."""
    data = Path(data_dir or settings.DATA_DIR)
    score = score_run(folder, spec.scene, moves=True)
    target = ship_score(spec, folder, data / FOLDER / folder.name, variant_of(spec.name), score)
    write_report(data)
    return target


def shipped_score(spec: RunSpec, data_dir: Path | None = None) -> Path | None:
    """The shipped score folder of a study run (so a new checkout does not train it again)."""
    target = Path(data_dir or settings.DATA_DIR) / FOLDER / spec.folder(RUNS).name
    return target if (target / "score.json").exists() else None


def load_scores(data_dir: Path | None = None) -> dict[tuple[str, str], list[dict[str, Any]]]:
    """Shipped scores grouped by ``(scene, variant)``, seeds in order."""
    root = Path(data_dir or settings.DATA_DIR) / FOLDER
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for path in sorted(root.glob("*/score.json")):
        score = json.loads(path.read_text())
        groups.setdefault((score["scene"], score["variant"]), []).append(score)
    return {k: sorted(v, key=lambda s: s["seed"]) for k, v in groups.items()}


def report(data_dir: Path | None = None) -> str:
    """The Markdown report of every shipped score, best variant first per scene."""
    groups = load_scores(data_dir)
    lines = [
        "# The direction reward beyond the paper (validation crowds only)",
        "",
        f"MIBE-DRL (tree search w = 2, d = 5) trained {EPISODES} episodes per run with each variant "
        "of the direction reward; `best.pt` chosen on the run's own 100 validation crowds (offset = "
        f"its seed), then scored on {HELD_OUT} held-out validation crowds (offset {HELD_OUT_OFFSET}). "
        "Ranked by pooled success, then navigation time (rule fixed before the runs). Success: "
        "Wilson 95% interval over the pooled crowds; time: mean over successes with a 95% interval; "
        "min. distance: mean over episodes of the closest surface distance, with a 95% interval. "
        "The intervals count crowds only; the per-seed columns show the spread between training "
        "seeds. Test crowds were not used.",
        "",
        "| variant | change |",
        "|---|---|",
        *(
            f"| {v} | {', '.join(f'`{k}={x}`' for k, x in c.items()) or 'none (eq. 17 as written)'} |"
            for v, c in VARIANTS.items()
        ),
        "",
    ]
    for scene in ("general_dense", "dense"):
        summary = {v: summarize(s) for (sc, v), s in groups.items() if sc == scene}
        if not summary:
            continue
        lines += [
            f"## {scene}",
            "",
            "| rank | variant | runs | success | nav. time (s) | collision | min. distance (m) | "
            "mean speed (m/s) | slow steps | path ratio | per-seed success | per-seed time (s) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for i, v in enumerate(rank(summary), 1):
            m, runs = summary[v], groups[(scene, v)]
            lo, hi = m["success_ci"]
            tlo, thi = m["nav_time_ci"]
            dmean, (dlo, dhi) = normal_interval(np.concatenate([r["min_separations"] for r in runs]))
            lines.append(
                f"| {i} | {v} | {m['runs']} | {m['success']:.3f} [{lo:.3f}, {hi:.3f}] | "
                f"{m['nav_time']:.2f} [{tlo:.2f}, {thi:.2f}] | {m['collision']:.3f} | "
                f"{dmean:.3f} [{dlo:.3f}, {dhi:.3f}] | "
                f"{np.mean([r['mean_speed'] for r in runs]):.3f} | "
                f"{np.mean([r['slow_fraction'] for r in runs]):.3f} | "
                f"{np.mean([r['path_ratio'] for r in runs]):.3f} | "
                f"{', '.join(f'{x:.3f}' for x in m['per_seed_success'])} | "
                f"{', '.join(f'{x:.2f}' for x in m['per_seed_time'])} |"
            )
        lines.append("")
    second, pick = stage_two(data_dir), chosen(data_dir)
    if second:
        lines += [f"Stage 2 (dense): {', '.join(f'`{v}`' for v in second)}.", ""]
    if pick:
        lines += [
            f"Chosen for the campaign's protocol: `{pick}` (method name `{extension_name(pick)}`).",
            "",
        ]
    done = {(s["scene"], s["variant"], s["seed"]) for g in groups.values() for s in g}
    pending = [
        s.folder(RUNS).name for s in plan(data_dir) if (s.scene, variant_of(s.name), s.seed) not in done
    ]
    if pending:
        lines += ["## Not finished yet", "", ", ".join(f"`{p}`" for p in pending), ""]
    return "\n".join(lines)


def write_report(data_dir: Path | None = None) -> Path:
    """Rewrite ``data/results/direction_study.md`` atomically."""
    return write_study_report("direction_study.md", report(data_dir), data_dir)


def main(argv: list[str] | None = None) -> int:
    """``python -m mibe_lab.train.direction_study [--jobs N] [--report]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=RUNS)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--report", action="store_true", help="only rewrite the report")
    parser.add_argument(
        "--extension", action="store_true", help="train the chosen variant with the campaign's protocol"
    )
    args = parser.parse_args(argv)
    if args.extension:
        todo = extension_plan()
        if not todo:
            raise SystemExit("the direction study has not chosen a variant yet: finish stage 2 first")
        retrain(EXTENSION_RUNS if args.runs == RUNS else args.runs, args.jobs, plan=todo)
        return 0
    try:
        if not args.report:
            ran: tuple[RunSpec, ...] = ()
            while (todo := plan()) != ran:  # stage 2 joins the plan once stage 1 has shipped
                retrain(args.runs, args.jobs, plan=todo, finish=finish_run, find_shipped=shipped_score)
                ran = todo
    finally:
        print(f"wrote {write_report()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
