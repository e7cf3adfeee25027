"""MIBE-DRL's training recipe, decided on validation crowds: one factor at a time from the old default.

Each variant changes one switch of ``BASE`` (the recipe every run before this study used) and trains
MIBE-DRL for the same number of episodes on the same training crowds (seeds 0 and 1). Each run picks
``best.pt`` on its own validation crowds (``val`` phase, offset = its seed) *with the tree search and
memory it is tested with*, and is then scored on ``HELD_OUT`` validation crowds that no run chose on
(``val`` phase, offset ``HELD_OUT_OFFSET``). Test crowds are never touched.

``python -m mibe_lab.train.recipe_study [--jobs 2] [--only RUN ...]`` trains what is missing (resumable,
like ``mibe_lab.train.plan``), scores each finished run, ships its logs and score into
``data/recipe_study/<run>/`` and rewrites ``data/results/recipe_study.md``;
``--report`` only rewrites the report from what is shipped.
"""

from __future__ import annotations

import argparse
import csv
import json
import threading
from pathlib import Path
from typing import Any

import numpy as np

from mibe_lab import settings
from mibe_lab.config import scenario_config
from mibe_lab.evaluate import behaviour, compute_metrics, run_episodes
from mibe_lab.naming import run_name, shipped_base
from mibe_lab.policies import make_policy
from mibe_lab.stats import normal_interval, wilson_interval
from mibe_lab.train.plan import RunSpec, retrain
from mibe_lab.train.run_folder import last_complete_row
from mibe_lab.train.ship import copy_log

BASE: dict[str, Any] = {
    "reward.apf_distance": "surface",
    "reward.collision_terms": "tau_only",
    "train.memory": "episode",
    "train.loss": "mse",
    "train.lr": 1e-3,
    "train.updates_per_step": 1.0,
    "train.history": 4,
    "train.checkpoint_select": "success",
}
"""The recipe of every run before the study, spelled out so that the study does not depend on the
package defaults it decides (validation with planning is part of the protocol, not a variant)."""
VARIANTS: dict[str, dict[str, Any]] = {
    "base": {},
    "centre": {"reward.apf_distance": "centre"},
    "literal": {"reward.collision_terms": "literal"},
    "window": {"train.memory": "window"},
    "huber": {"train.loss": "huber"},
    "lr3e-4": {"train.lr": 3e-4},
    "updates2": {"train.updates_per_step": 2.0},
    "window+lr3e-4": {"train.memory": "window", "train.lr": 3e-4},
    "window8": {"train.memory": "window", "train.history": 8},
    "window+updates2": {"train.memory": "window", "train.updates_per_step": 2.0},
}
"""One factor at a time: each variant's change to ``BASE``; then the combination the single factors
point to (``COMBINED``)."""
SINGLE = ("base", "centre", "literal", "window", "huber", "lr3e-4", "updates2")
"""The one-factor variants, the first stage on general_dense."""
COMBINED = ("window+lr3e-4",)
"""Second stage: the memory the train/act consistency requires (``window``, which also beat the
episode memory of ``base``) with the best-ranked other factor of the first stage (``lr3e-4``)."""
STUDY_SEEDS = (0, 1)
STUDY_EPISODES = 4000
"""Episodes per run: the whole epsilon schedule (``TrainConfig.epsilon_decay_episodes``)."""
HELD_OUT = 200
"""Held-out validation crowds every finished run is scored on."""
HELD_OUT_OFFSET = 9
"""Their ``val`` seed offset: no study run (seeds 0, 1) selects its checkpoint on it."""
RUNS = Path("runs/recipe")


def recipe_overrides(changes: dict[str, Any]) -> tuple[str, ...]:
    """``--set`` items of ``BASE`` with ``changes`` applied."""
    unknown = set(changes) - set(BASE)
    if unknown:
        raise ValueError(f"unknown recipe factors {sorted(unknown)}; allowed: {sorted(BASE)}")
    return tuple(f"{k}={json.dumps(v)}" for k, v in {**BASE, **changes}.items())


def variant_spec(
    variant: str, scene: str = "general_dense", seed: int = 0, episodes: int = STUDY_EPISODES
) -> RunSpec:
    """The run of ``variant`` on ``scene`` with training seed ``seed``."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; allowed: {list(VARIANTS)}")
    return RunSpec(
        scene,
        run_name(f"mibe_{variant}", seed),
        episodes,
        seed,
        recipe_overrides(VARIANTS[variant]),
        learner="mibe",
    )


DENSE_VARIANTS: tuple[str, ...] = ("base", "window", "lr3e-4", "updates2")
"""On dense: the old recipe, the package default (``window``: the best recipe whose network acts with
the memory it trains on; the combination with ``lr3e-4`` did worse on general_dense) and the two
best-ranked one-factor variants of general_dense."""
DENSE_SECOND_SEED: tuple[str, ...] = ("base", "window")
"""A second dense seed of the two that disagree most between the scenes: on dense seed 0 the window
memory scored 0.59 and the old recipe 0.805, against 0.970 and 0.915 on general_dense."""
SECOND_COMBINED: tuple[str, ...] = ("window+updates2",)
"""The window memory with two updates per batched step: ``updates2`` (on the old recipe's episode
memory) is the only factor that ranks near the top in both scenes (0.983 on general_dense, 0.930 on
dense seed 0, against 0.915 and 0.805 for the old recipe)."""
LONGER_WINDOW: tuple[str, ...] = ("window8",)
"""Third stage: the window memory over 8 states instead of 4, on both scenes. It acts on what it
trains on, as ``window`` does, and remembers twice as long: the episode memory's advantage on dense
may be the longer memory rather than the inconsistency."""
PLAN: tuple[RunSpec, ...] = (
    *(variant_spec(v, "general_dense", s) for s in STUDY_SEEDS for v in SINGLE),
    *(variant_spec(v, "general_dense", s) for s in STUDY_SEEDS for v in COMBINED),
    *(variant_spec(v, "dense", 0) for v in DENSE_VARIANTS),
    *(variant_spec(v, "dense", 1) for v in DENSE_SECOND_SEED),
    *(variant_spec(v, scene, 0) for scene in ("dense", "general_dense") for v in SECOND_COMBINED),
    *(
        variant_spec(v, scene, s)
        for scene in ("dense", "general_dense")
        for s in STUDY_SEEDS
        for v in LONGER_WINDOW
    ),
)


def variant_of(spec_name: str) -> str:
    """``mibe_centre_seed1`` -> ``centre``."""
    return shipped_base(spec_name).removeprefix("mibe_")


def score_run(folder: Path, scene: str, episodes: int = HELD_OUT, *, moves: bool = False) -> dict[str, Any]:
    """``best.pt`` of a finished run on the held-out validation crowds, as it is tested.

    ``moves=True`` records the paths and adds ``evaluate.behaviour`` (speed, slow steps, path ratio)
    and each episode's minimum separation.
    """
    policy = make_policy("mibe", scenario_config(scene), checkpoint=folder / "best.pt")
    records = run_episodes(
        policy, scenario_config(scene), episodes, phase="val", seed=HELD_OUT_OFFSET, record=moves
    )
    metrics = compute_metrics(records)
    metrics["outcomes"] = records.outcome.tolist()
    metrics["times"] = records.time.tolist()
    if moves:
        metrics.update(behaviour(records))
        metrics["min_separations"] = records.min_separation.tolist()
    return metrics


def finish_run(spec: RunSpec, folder: Path, data_dir: Path | None = None) -> Path:
    """Score a trained study run and ship its config, logs and score into ``data/recipe_study``."""
    data = Path(data_dir or settings.DATA_DIR)
    target = ship_score(spec, folder, data / "recipe_study" / folder.name, variant_of(spec.name))
    write_report(data)
    return target


def ship_score(
    spec: RunSpec, folder: Path, target: Path, variant: str, score: dict[str, Any] | None = None
) -> Path:
    """Write a finished study run's ``score.json`` (``score_run`` unless given), config and logs."""
    target.mkdir(parents=True, exist_ok=True)
    score = dict(score_run(folder, spec.scene) if score is None else score)
    last = last_complete_row(folder / "train_log.csv")
    if last is None:
        raise ValueError(f"{folder / 'train_log.csv'} has no complete row: the run has not trained")
    score.update(
        scene=spec.scene,
        variant=variant,
        seed=spec.seed,
        train_episodes=int(last["episode"]),
        env_steps=int(last["env_steps"]),
        updates=int(last["updates"]),
        wall_s=float(last["wall_s"]),
        best_val_success=best_val_success(folder / "val_log.csv"),
    )
    tmp = target / "score.json.tmp"
    tmp.write_text(json.dumps(score, indent=1, default=float))
    tmp.replace(target / "score.json")
    (target / "config.json").write_text((folder / "config.json").read_text())
    (target / "val_log.csv").write_text((folder / "val_log.csv").read_text())
    copy_log(folder / "train_log.csv", target / "train_log.csv", every=10)
    return target


def shipped_score(spec: RunSpec, data_dir: Path | None = None) -> Path | None:
    """The shipped score folder of a study run (so a new checkout does not train it again)."""
    target = Path(data_dir or settings.DATA_DIR) / "recipe_study" / spec.folder(RUNS).name
    return target if (target / "score.json").exists() else None


def best_val_success(path: Path) -> float:
    """The best validation success of a run's ``val_log.csv`` (what its checkpoint was chosen by)."""
    with path.open(newline="") as handle:
        return max(float(r["success_rate"]) for r in csv.DictReader(handle))


def summarize(scores: list[dict[str, Any]]) -> dict[str, Any]:
    """Pool a variant's runs: success with a Wilson interval, navigation time with a 95% interval."""
    outcomes = np.concatenate([np.asarray(s["outcomes"]) for s in scores])
    times = np.concatenate([np.asarray(s["times"]) for s in scores])
    ok = outcomes == "success"
    n, k = len(outcomes), int(ok.sum())
    t = times[ok]
    nav_time, nav_time_ci = normal_interval(t)
    return {
        "runs": len(scores),
        "episodes": n,
        "success": k / n,
        "success_ci": wilson_interval(k, n),
        "collision": float((outcomes == "collision").mean()),
        "nav_time": nav_time,
        "nav_time_ci": nav_time_ci,
        "safe_rate": float(np.mean([s["safe_rate"] for s in scores])),
        "per_seed_success": [s["success_rate"] for s in scores],
        "per_seed_time": [s["nav_time"] for s in scores],
        "best_val_success": [s["best_val_success"] for s in scores],
        "updates": [s["updates"] for s in scores],
        "wall_min": [s["wall_s"] / 60 for s in scores],
        "train_episodes": [s["train_episodes"] for s in scores],
    }


def rank(summary: dict[str, dict[str, Any]]) -> list[str]:
    """Variants best first: pooled held-out success, then shorter navigation time."""
    return sorted(summary, key=lambda v: (-summary[v]["success"], summary[v]["nav_time"]))


def load_scores(data_dir: Path | None = None) -> dict[tuple[str, str], list[dict[str, Any]]]:
    """Shipped scores grouped by ``(scene, variant)``."""
    root = Path(data_dir or settings.DATA_DIR) / "recipe_study"
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for path in sorted(root.glob("*/score.json")):
        score = json.loads(path.read_text())
        groups.setdefault((score["scene"], score["variant"]), []).append(score)
    return groups


def report(data_dir: Path | None = None, plan: tuple[RunSpec, ...] = PLAN) -> str:
    """The Markdown report of every shipped score, best variant first per scene."""
    groups = load_scores(data_dir)
    lines = [
        "# MIBE-DRL recipe study (validation crowds only)",
        "",
        f"Each run: {STUDY_EPISODES} training episodes, `best.pt` chosen on its own 100 validation "
        "crowds (offset = its seed) with tree search w = 2, d = 5 and the run's memory, then scored "
        f"on {HELD_OUT} held-out validation crowds (offset {HELD_OUT_OFFSET}) in the same "
        "configuration. Success pools the seeds (Wilson 95% interval); navigation time is the "
        "mean over successes with a 95% interval. Test crowds were not used. The intervals count "
        "crowds only: the per-seed column shows the spread between training seeds, which can be "
        "as large as the gaps between variants.",
        "",
        "Base recipe: " + ", ".join(f"`{k}={v}`" for k, v in BASE.items()) + ".",
        "",
    ]
    for scene in ("general_dense", "dense"):
        summary = {v: summarize(s) for (sc, v), s in groups.items() if sc == scene}
        if not summary:
            continue
        lines += [
            f"## {scene}",
            "",
            "| rank | variant | change | runs | success | nav. time (s) | "
            "collision | safety rate | per-seed success | best val success (selection) | "
            "updates | wall (min) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for i, v in enumerate(rank(summary), 1):
            m = summary[v]
            change = ", ".join(f"{k}={x}" for k, x in VARIANTS.get(v, {}).items()) or "none"
            lo, hi = m["success_ci"]
            tlo, thi = m["nav_time_ci"]
            lines.append(
                f"| {i} | {v} | {change} | {m['runs']} | {m['success']:.3f} [{lo:.3f}, {hi:.3f}] | "
                f"{m['nav_time']:.2f} [{tlo:.2f}, {thi:.2f}] | {m['collision']:.3f} | "
                f"{m['safe_rate']:.3f} | {', '.join(f'{x:.3f}' for x in m['per_seed_success'])} | "
                f"{', '.join(f'{x:.2f}' for x in m['best_val_success'])} | "
                f"{', '.join(str(x) for x in m['updates'])} | "
                f"{', '.join(f'{x:.1f}' for x in m['wall_min'])} |"
            )
        lines.append("")
    done = {(s["scene"], s["variant"], s["seed"]) for g in groups.values() for s in g}
    pending = [s.folder(RUNS).name for s in plan if (s.scene, variant_of(s.name), s.seed) not in done]
    if pending:
        lines += ["## Not finished yet", "", ", ".join(f"`{p}`" for p in pending), ""]
    return "\n".join(lines)


def write_report(data_dir: Path | None = None) -> Path:
    """Rewrite ``data/results/recipe_study.md`` atomically."""
    return write_study_report("recipe_study.md", report(data_dir), data_dir)


def write_study_report(name: str, text: str, data_dir: Path | None = None) -> Path:
    """Write a study's report ``data/results/<name>`` atomically (runs finish in several threads)."""
    path = Path(data_dir or settings.DATA_DIR) / "results" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".md.{threading.get_ident()}.tmp")
    tmp.write_text(text)
    tmp.replace(path)
    return path


def main(argv: list[str] | None = None) -> int:
    """``python -m mibe_lab.train.recipe_study [--jobs N] [--only RUN ...] [--report]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=RUNS)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--only", nargs="+", default=None, help="run folder names, in this order")
    parser.add_argument("--report", action="store_true", help="only rewrite the report")
    args = parser.parse_args(argv)
    if not args.report:
        try:
            retrain(
                args.runs, args.jobs, plan=PLAN, only=args.only, finish=finish_run, find_shipped=shipped_score
            )
        finally:
            print(f"wrote {write_report()}")
    else:
        print(f"wrote {write_report()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
