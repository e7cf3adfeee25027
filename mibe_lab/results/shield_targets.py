"""The shield's targets on the test crowds: every learned method, every shipped seed, the scene's setting.

Reported, never chosen from: the setting of each scene (``config.shield_config``) was chosen on
validation crowds (``results.shield_sweep``) before this ran. For each simulated scene, learned
method and shipped training seed, the shielded checkpoint meets the ``EPISODES`` test crowds of
``table1``/``table2``; the same checkpoint unshielded is read from the stored evaluations
(``episodes_<scene>.csv``). The targets, pooled over the seeds (``TARGETS``):

* collisions at most ``MAX_COLLISION[scene]``;
* no method made worse: success no lower than unshielded minus ``SUCCESS_SLACK``, timeouts at
  most ``MAX_TIMEOUT``, mean navigation time at most ``MAX_EXTRA_TIME`` s longer.

Each evaluation is stored as it finishes (``shield_targets_<scene>.csv``, one row per episode with
the weights' sha and the setting), so an interrupted run resumes;
``python -m mibe_lab.results.shield_targets [--jobs 2]`` writes ``shield_targets.md``.
"""

from __future__ import annotations

import argparse
import csv
import statistics
from pathlib import Path
from typing import Any

import torch

from mibe_lab import settings
from mibe_lab.config import LEARNED_METHODS, TRANSFER_FROM, scenario_config, shield_config
from mibe_lab.evaluate import run_episodes
from mibe_lab.naming import SEEDS, checkpoint_path, method_of, run_name
from mibe_lab.policies import make_policy
from mibe_lab.policies.shield import Shielded
from mibe_lab.results.files import SHIELD_TABLES, TABLE_NAMES, read_table, results_dir
from mibe_lab.results.pairing import Paired, paired
from mibe_lab.results.shield_sweep import MAX_EXTRA_TIME, MAX_TIMEOUT, SCENES, SUCCESS_SLACK
from mibe_lab.results.stored import checkpoint_sha, evaluate_each
from mibe_lab.stats import wilson_interval

EPISODES = 500
"""Test crowds per evaluation (those of the main tables)."""
MAX_COLLISION = {"general_dense": 0.002, "dense": 0.005}
"""The collision target per scene, pooled over the seeds."""
COLUMNS = ("run", "setting", "sha", "seed", "outcome", "time")
SHIELDED = " (shield)"
"""The mark of a shielded run's label in the paired comparisons."""


def evaluate_run(scene: str, run: str, episodes: int = EPISODES) -> list[dict[str, str]]:
    """The shielded episodes of shipped run ``run`` (``mibe``, ``mibe_seed1`` ...) of ``scene``."""
    torch.set_num_threads(settings.TORCH_THREADS)
    config, setting = scenario_config(scene), shield_config(scene)
    path = checkpoint_path(scene, run)
    policy = Shielded(make_policy(method_of(run), config, checkpoint=path), config, setting)
    records = run_episodes(policy, config, episodes, phase="test")
    sha = checkpoint_sha(path)
    return [
        dict(run=run, setting=setting.label, sha=sha, seed=str(int(s)), outcome=str(o), time=f"{t:.2f}")
        for s, o, t in zip(records.seeds, records.outcome, records.time, strict=True)
    ]


def rows_path(scene: str, folder: Path | None = None) -> Path:
    """``<results>/shield_targets_<scene>.csv``."""
    return Path(folder or results_dir()) / f"shield_targets_{scene}.csv"


def read_runs(scene: str, folder: Path | None = None) -> dict[str, list[dict[str, str]]]:
    """Stored episodes by run (``episodes_<scene>.csv`` layout: ``shield_targets_<scene>.csv``)."""
    path = rows_path(scene, folder)
    out: dict[str, list[dict[str, str]]] = {}
    if path.exists():
        with path.open(newline="") as handle:
            for row in csv.DictReader(handle):
                out.setdefault(row["run"], []).append(row)
    return out


def unshielded_runs(scene: str, folder: Path | None = None) -> dict[str, list[dict[str, str]]]:
    """Stored unshielded episodes of every shipped learned run (``episodes_<scene>.csv``), by run."""
    wanted = {run_name(m, k) for m in LEARNED_METHODS for k in SEEDS}
    out: dict[str, list[dict[str, str]]] = {}
    path = Path(folder or results_dir()) / f"episodes_{scene}.csv"
    if not path.exists():
        return out
    with path.open(newline="") as handle:
        for row in csv.DictReader(handle):
            if row["method"] in wanted:
                out.setdefault(row["method"], []).append(row)
    return out


def is_current(scene: str, run: str, rows: list[dict[str, str]], episodes: int = EPISODES) -> bool:
    """The stored ``episodes`` of ``run`` were made with the weights and setting shipped now."""
    path = checkpoint_path(scene, run)
    return (
        len(rows) == episodes
        and path.exists()
        and rows[0]["sha"] == checkpoint_sha(path)
        and rows[0]["setting"] == shield_config(scene).label
    )


def pooled(episodes: list[dict[str, str]]) -> dict[str, Any]:
    """Rates with Wilson intervals and the mean navigation time of the successes."""
    n = len(episodes)
    out: dict[str, Any] = {"episodes": n}
    for outcome in ("success", "collision", "timeout"):
        count = sum(e["outcome"] == outcome for e in episodes)
        out[outcome], out[f"{outcome}_ci"] = count / n, wilson_interval(count, n)
    times = [float(e["time"]) for e in episodes if e["outcome"] == "success"]
    out["nav_time"] = statistics.fmean(times) if times else float("nan")
    return out


def targets(scene: str, folder: Path | None = None) -> dict[str, dict[str, Any]]:
    """Per method with every seed stored: shielded and unshielded pools, and each target met or not."""
    shielded, plain = read_runs(scene, folder), unshielded_runs(scene, folder)
    out = {}
    for method in LEARNED_METHODS:
        runs = [run_name(method, k) for k in SEEDS]
        if not all(r in shielded and r in plain for r in runs):
            continue
        s = pooled([e for r in runs for e in shielded[r]])
        u = pooled([e for r in runs for e in plain[r]])
        met = {
            "collision": s["collision"] <= MAX_COLLISION[scene] + 1e-12,
            "success": s["success"] >= u["success"] - SUCCESS_SLACK - 1e-12,
            "timeout": s["timeout"] <= MAX_TIMEOUT + 1e-12,
            "time": s["nav_time"] <= u["nav_time"] + MAX_EXTRA_TIME,
        }
        out[method] = {"shielded": s, "unshielded": u, "met": met, "seeds": len(runs)}
        out[method]["paired"] = paired_claims(method, shielded, plain)
    return out


def paired_claims(
    method: str, shielded: dict[str, list[dict[str, str]]], plain: dict[str, list[dict[str, str]]]
) -> dict[str, Paired]:
    """Shielded against unshielded, each seed's run with itself on the same crowds (``pairing.paired``).

    ``collision``: unshielded minus shielded (above 0: the shield removes collisions);
    ``success``: shielded minus unshielded; ``time``: shielded minus unshielded, on the crowds both
    solved (s).
    """
    episodes: dict[str, list[dict[str, Any]]] = {}
    for k in SEEDS:
        run = run_name(method, k)
        for label, rows in ((run, plain[run]), (run + SHIELDED, shielded[run])):
            episodes[label] = [
                dict(seed=e["seed"], outcome=e["outcome"], time=float(e["time"])) for e in rows
            ]
    bare = {k: run_name(method, k) for k in SEEDS}
    wrapped = {k: run + SHIELDED for k, run in bare.items()}
    return {
        "collision": paired(episodes, bare, wrapped, "collision"),
        "success": paired(episodes, wrapped, bare, "success"),
        "time": paired(episodes, wrapped, bare, "time"),
    }


def paired_verdict(claim: Paired, better_above: bool) -> str:
    """``better`` / ``worse`` where the interval excludes 0 that way, else ``not resolved``."""
    lo, hi = claim.interval
    if lo > 0 or hi < 0:
        return "better" if (lo > 0) == better_above else "worse"
    return "not resolved"


def targets_markdown(folder: Path | None = None) -> str:
    """``shield_targets.md``: per scene and method, shielded against unshielded, and the targets."""
    lines = [
        "# The shield on the test crowds: every learned method, every shipped seed",
        "",
        "Each scene's shield setting was chosen on validation crowds (`shield_sweep.md`); the test "
        "crowds of Tables 1-2 for every shipped seed, pooled over the seeds. Targets: collisions at most "
        + ", ".join(f"{v:.1%} on {k}" for k, v in MAX_COLLISION.items())
        + f"; success no lower than unshielded minus {SUCCESS_SLACK}; timeouts at most {MAX_TIMEOUT:.1%}; "
        f"navigation time at most {MAX_EXTRA_TIME} s longer.",
    ]
    for scene in SCENES:
        found = targets(scene, folder)
        lines += ["", f"## {scene} ({shield_config(scene).label})", ""]
        if not found:
            lines.append("No method has every seed evaluated yet.")
            continue
        lines += [
            "| method | crowds | collision, unshielded -> shielded | success | timeout | time (s) "
            "| targets missed |",
            "|---|---|---|---|---|---|---|",
        ]
        for method, t in found.items():
            s, u = t["shielded"], t["unshielded"]
            lo, hi = s["collision_ci"]
            missed = ", ".join(k for k, ok in t["met"].items() if not ok) or "none"
            lines.append(
                f"| {method} | {s['episodes']} | {u['collision']:.4f} -> {s['collision']:.4f} "
                f"[{lo:.4f}, {hi:.4f}] | "
                f"{u['success']:.4f} -> {s['success']:.4f} | {u['timeout']:.4f} -> {s['timeout']:.4f} | "
                f"{u['nav_time']:.2f} -> {s['nav_time']:.2f} | {missed} |"
            )
        lines += [
            "",
            "Paired claims, each seed's run with and without the shield on the same crowds "
            "(`results.pairing.paired`, 95% intervals): collisions removed (unshielded minus "
            "shielded), the change in success, and the change in time on the crowds both solved.",
            "",
            "| method | collisions removed | verdict | success change | verdict | time change (s) "
            "| verdict |",
            "|---|---|---|---|---|---|---|",
        ]
        for method, t in found.items():
            c, w, d = (t["paired"][k] for k in ("collision", "success", "time"))
            lines.append(
                f"| {method} | {c.text(4, signed=True)} | {paired_verdict(c, True)} | "
                f"{w.text(4, signed=True)} | {paired_verdict(w, True)} | {d.text(2, signed=True)} | "
                f"{paired_verdict(d, False)} |"
            )
    return "\n".join(lines) + "\n"


def shield_reading(folder: Path | None = None) -> str:
    """The README's ``shield`` block: per scene, its setting and the targets pooled over seeds."""
    lines = []
    for scene in SCENES:
        found = targets(scene, folder)
        if len(found) < len(LEARNED_METHODS):
            lines.append(
                f"* **{scene}**: {len(found)} of {len(LEARNED_METHODS)} methods evaluated on every seed."
            )
            continue
        before = sum(t["unshielded"]["collision"] for t in found.values()) / len(found)
        after = sum(t["shielded"]["collision"] for t in found.values()) / len(found)
        every = [m for m, t in found.items() if all(t["met"].values())]
        missed = "; ".join(
            f"{m} misses {', '.join(k for k, ok in t['met'].items() if not ok)}"
            for m, t in found.items()
            if not all(t["met"].values())
        )
        lines.append(
            f"* **{scene}** (shield {shield_config(scene).label}): collisions, averaged over the "
            f"{len(found)} learned methods and pooled over their seeds, {before:.4f} unshielded and "
            f"{after:.4f} shielded; {len(every)} of {len(found)} methods meet every target"
            + (f" ({missed})" if missed else "")
            + "; paired, each seed's run with itself: "
            + paired_summary(found)
            + "."
        )
    lines += [transfer_line(scene, folder) for scene in TRANSFER_FROM]
    return "\n".join(lines)


def paired_summary(found: dict[str, dict[str, Any]]) -> str:
    """Which methods' paired claims resolve: fewer collisions, and a change in time either way."""
    verdicts = {
        m: (paired_verdict(t["paired"]["collision"], True), paired_verdict(t["paired"]["time"], False))
        for m, t in found.items()
    }
    fewer = [m for m, (c, _) in verdicts.items() if c == "better"]
    more = [m for m, (c, _) in verdicts.items() if c == "worse"]
    slower = [m for m, (_, d) in verdicts.items() if d == "worse"]
    text = f"fewer collisions resolved for {', '.join(fewer) or 'none'}"
    if more:
        text += f", more for {', '.join(more)}"
    return text + f", longer navigation time resolved for {', '.join(slower) or 'none'}"


def transfer_line(scene: str, folder: Path | None = None) -> str:
    """One reading line for a scene whose robots trained elsewhere: seed-0 rows with and without it."""
    source = TRANSFER_FROM[scene]
    try:
        plain, shielded = read_table(TABLE_NAMES[scene], folder), read_table(SHIELD_TABLES[scene], folder)
    except FileNotFoundError:
        return f"* **{scene}**: not evaluated with the shield yet (`mibe-lab reproduce --shield`)."
    methods = [m for m in LEARNED_METHODS if m in plain and m in shielded]

    def mean(table: dict[str, dict[str, Any]], key: str) -> float:
        return statistics.fmean(table[m][key] for m in methods)

    worse = [m for m in methods if shielded[m]["success_rate"] < plain[m]["success_rate"] - SUCCESS_SLACK]
    return (
        f"* **{scene}** (humans stop at their goals; {source}'s seed-0 robots with {source}'s shield, "
        f"{len(methods)} learned methods, the test crowds of its table): collisions averaged "
        f"{mean(plain, 'collision_rate'):.4f} unshielded and {mean(shielded, 'collision_rate'):.4f} "
        f"shielded, timeouts {mean(plain, 'timeout_rate'):.4f} and {mean(shielded, 'timeout_rate'):.4f}; "
        f"success lower by more than {SUCCESS_SLACK} for {', '.join(worse) or 'none'}."
    )


def run_targets(
    scenes: tuple[str, ...] = SCENES, jobs: int = 1, folder: Path | None = None, episodes: int = EPISODES
) -> None:
    """Evaluate what is not stored for the weights and setting of now, then ``shield_targets.md``."""
    todo = []
    for scene in scenes:
        stored = read_runs(scene, folder)
        runs = [run_name(m, k) for m in LEARNED_METHODS for k in SEEDS]
        todo += [(scene, r, episodes) for r in runs if not is_current(scene, r, stored.get(r, []), episodes)]
    print(f"shield targets: {len(todo)} evaluations to run", flush=True)

    def keep(job: tuple[str, str, int], rows: list[dict[str, str]]) -> None:
        scene = job[0]
        stored = read_runs(scene, folder)
        stored[rows[0]["run"]] = rows
        path = rows_path(scene, folder)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", newline="") as handle:
            writer = csv.DictWriter(handle, COLUMNS, lineterminator="\n")
            writer.writeheader()
            for run in sorted(stored):
                writer.writerows(stored[run])
        print(f"{scene:13s} {rows[0]['run']:14s} collisions {sum(r['outcome'] == 'collision' for r in rows)}",
              flush=True)  # fmt: skip

    evaluate_each(evaluate_run, todo, keep, jobs)
    (Path(folder or results_dir()) / "shield_targets.md").write_text(targets_markdown(folder))


def main(argv: list[str] | None = None) -> int:
    """``python -m mibe_lab.results.shield_targets [--jobs N] [--scene S ...]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", action="append", choices=SCENES)
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args(argv)
    run_targets(tuple(args.scene or SCENES), args.jobs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
