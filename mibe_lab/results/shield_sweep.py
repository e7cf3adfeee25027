"""The shield's setting per scene, chosen on validation crowds by a rule fixed before the sweep.

The diagnosis (``results.shield_diagnosis``) found that most collisions left under the default
shield come where no candidate passes even the contact test: the crowd closes in faster than a
one-second look-ahead opens a gap. Two remedies are swept, on the shipped seed-0 checkpoints of
the six learned methods and ``EPISODES`` validation crowds per scene (never a test crowd):

* **act earlier**: a longer horizon (``HORIZONS`` steps), so that the discomfort test steers away
  before the trap closes;
* **a fallback that keeps the gap open longest** (``ShieldConfig.fallback``: ``latest``, the latest
  predicted contact, against ``widest``, the widest gap of the horizon).

**The rule** (``choose_setting``), written before any sweep result existed: a setting is
*admissible* in a scene when, for every one of the six methods, against the same method
unshielded on the same crowds, the success is no lower than ``SUCCESS_SLACK`` below, the timeout
rate at most ``MAX_TIMEOUT`` and the mean navigation time at most ``MAX_EXTRA_TIME`` s longer (the
issue's targets, applied to validation). Among the admissible settings the one with the fewest
collisions pooled over the six methods wins; ties go to the higher pooled success, then the
shorter horizon, then ``widest`` (the simpler rule). Where none is admissible, the settings with
the fewest violated (method, target) pairs compete by the same order.

Each evaluation is stored as it finishes (``shield_sweep_<scene>.csv``: counts, time, the weights'
sha), so an interrupted sweep resumes; ``shield_sweep.md`` shows every setting and the choice
(``python -m mibe_lab.results.shield_sweep [--jobs 2] [--scene S]``).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from mibe_lab import settings
from mibe_lab.config import LEARNED_METHODS, SHIELD_FALLBACKS, ShieldConfig, scenario_config
from mibe_lab.evaluate import compute_metrics, run_episodes
from mibe_lab.naming import checkpoint_path
from mibe_lab.policies import make_policy
from mibe_lab.policies.shield import Shielded
from mibe_lab.results.files import results_dir
from mibe_lab.results.stored import checkpoint_sha, evaluate_each

SCENES = ("general_dense", "dense")
EPISODES = 500
"""Validation crowds per evaluation."""
HORIZONS = (4, 6, 8)
"""Look-ahead in steps (1, 1.5 and 2 s at 0.25 s); 4 is the shield's default."""
SUCCESS_SLACK = 0.005
MAX_TIMEOUT = 0.005
MAX_EXTRA_TIME = 0.5
"""The targets a setting must keep for every method (module docstring), s for the time."""
COLUMNS = ("scene", "method", "setting", "episodes", "success", "collision", "timeout", "nav_time", "sha")


@dataclass(frozen=True)
class Setting:
    """One shield setting of the sweep, or ``None`` fields for the unshielded policy."""

    horizon_steps: int | None
    fallback: str | None

    @property
    def label(self) -> str:
        """``unshielded`` or ``h<steps>-<fallback>``."""
        return "unshielded" if self.horizon_steps is None else f"h{self.horizon_steps}-{self.fallback}"

    @property
    def config(self) -> ShieldConfig | None:
        """The ``ShieldConfig`` (``None`` unshielded)."""
        if self.horizon_steps is None:
            return None
        return ShieldConfig(horizon_steps=self.horizon_steps, fallback=self.fallback)


UNSHIELDED = Setting(None, None)
SETTINGS = tuple(Setting(h, f) for h in HORIZONS for f in SHIELD_FALLBACKS)
"""The swept settings, in the rule's tie order (shorter horizon first, ``widest`` first)."""


def evaluate_setting(scene: str, method: str, setting: Setting, episodes: int = EPISODES) -> dict[str, str]:
    """One stored row: ``method``'s seed-0 checkpoint with ``setting`` on ``episodes`` validation crowds."""
    torch.set_num_threads(settings.TORCH_THREADS)
    config = scenario_config(scene)
    path = checkpoint_path(scene, method)
    policy = make_policy(method, config, checkpoint=path)
    if setting.config is not None:
        policy = Shielded(policy, config, setting.config)
    metrics = compute_metrics(run_episodes(policy, config, episodes, phase="val"))
    counts = {k: str(round(metrics[f"{k}_rate"] * episodes)) for k in ("success", "collision", "timeout")}
    nav = metrics["nav_time"]
    return dict(scene=scene, method=method, setting=setting.label, episodes=str(episodes), **counts,
                nav_time=f"{nav:.6f}", sha=checkpoint_sha(path))  # fmt: skip


def sweep_path(scene: str, folder: Path | None = None) -> Path:
    """``<results>/shield_sweep_<scene>.csv``."""
    return Path(folder or results_dir()) / f"shield_sweep_{scene}.csv"


def read_sweep(scene: str, folder: Path | None = None) -> dict[tuple[str, str], dict[str, str]]:
    """Stored rows of ``scene`` by ``(method, setting label)``."""
    path = sweep_path(scene, folder)
    if not path.exists():
        return {}
    with path.open(newline="") as handle:
        return {(r["method"], r["setting"]): r for r in csv.DictReader(handle)}


def write_sweep(scene: str, rows: dict[tuple[str, str], dict[str, str]], folder: Path | None = None) -> None:
    """Write ``rows`` (sorted by method, then setting) to ``shield_sweep_<scene>.csv``."""
    path = sweep_path(scene, folder)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows[k] for k in sorted(rows))


def planned(scene: str) -> list[tuple[str, Setting]]:
    """Every ``(method, setting)`` the sweep of a scene evaluates (the same in each), unshielded included."""
    return [(m, s) for m in LEARNED_METHODS for s in (UNSHIELDED, *SETTINGS)]


def _rates(row: dict[str, str]) -> dict[str, float]:
    n = int(row["episodes"])
    out = {k: int(row[k]) / n for k in ("success", "collision", "timeout")}
    return out | {"nav_time": float(row["nav_time"])}


def judge(rows: dict[tuple[str, str], dict[str, str]], setting: Setting) -> dict[str, Any]:
    """``setting``'s pooled counts and the (method, target) pairs it violates, against unshielded."""
    violations, collisions, successes = [], 0, 0
    for method in LEARNED_METHODS:
        plain, shielded = _rates(rows[(method, UNSHIELDED.label)]), _rates(rows[(method, setting.label)])
        collisions += int(rows[(method, setting.label)]["collision"])
        successes += int(rows[(method, setting.label)]["success"])
        if shielded["success"] < plain["success"] - SUCCESS_SLACK - 1e-12:
            violations.append((method, "success"))
        if shielded["timeout"] > MAX_TIMEOUT + 1e-12:
            violations.append((method, "timeout"))
        if shielded["nav_time"] > plain["nav_time"] + MAX_EXTRA_TIME:
            violations.append((method, "time"))
    return {"setting": setting, "collisions": collisions, "successes": successes, "violations": violations}


def choose_setting(rows: dict[tuple[str, str], dict[str, str]]) -> dict[str, Any]:
    """The rule of the module docstring over one scene's complete rows; the winner's ``judge``.

    Raises:
        ValueError: a (method, setting) of the sweep is not stored yet.
    """
    missing = [
        (m, s.label) for m in LEARNED_METHODS for s in (UNSHIELDED, *SETTINGS) if (m, s.label) not in rows
    ]
    if missing:
        raise ValueError(f"the sweep is incomplete: {len(missing)} evaluations missing, first {missing[0]}")
    judged = [judge(rows, s) for s in SETTINGS]
    fewest = min(len(j["violations"]) for j in judged)
    pool = [j for j in judged if len(j["violations"]) == fewest]  # all admissible ones where any is
    return min(pool, key=lambda j: (j["collisions"], -j["successes"], SETTINGS.index(j["setting"])))


def sweep_markdown(folder: Path | None = None) -> str:
    """``shield_sweep.md``: every setting per scene, the rule and the choice."""
    lines = [
        "# The shield's setting per scene, chosen on validation crowds",
        "",
        f"Seed-0 checkpoints of the six learned methods, {EPISODES} validation crowds per scene; no test "
        "crowd. The rule, fixed before the sweep (`mibe_lab.results.shield_sweep`): admissible where every "
        f"method keeps its success within {SUCCESS_SLACK} of unshielded, times out in at most "
        f"{MAX_TIMEOUT:.1%} and takes at most {MAX_EXTRA_TIME} s longer; the fewest pooled collisions among "
        "the admissible (else among the fewest violations), then the higher pooled success, the shorter "
        "horizon, `widest` before `latest`.",
    ]
    for scene in SCENES:
        rows = read_sweep(scene, folder)
        done = sum((m, s.label) in rows for m, s in planned(scene))
        lines += ["", f"## {scene}", ""]
        if done < len(planned(scene)):
            lines.append(f"Incomplete: {done} of {len(planned(scene))} evaluations stored.")
            continue
        chosen = choose_setting(rows)["setting"]
        plain = {m: rows[(m, UNSHIELDED.label)] for m in LEARNED_METHODS}
        lines += [
            "| setting | collisions (of "
            + str(6 * EPISODES)
            + ") | success (pooled) | violations | chosen |",
            "|---|---|---|---|---|",
            f"| unshielded | {sum(int(r['collision']) for r in plain.values())} | "
            f"{sum(int(r['success']) for r in plain.values()) / (6 * EPISODES):.3f} | | |",
        ]
        for setting in SETTINGS:
            j = judge(rows, setting)
            broken = ", ".join(f"{m} {t}" for m, t in j["violations"]) or "none"
            lines.append(
                f"| {setting.label} | {j['collisions']} | {j['successes'] / (6 * EPISODES):.3f} | {broken} | "
                f"{'**yes**' if setting == chosen else ''} |"
            )
    return "\n".join(lines) + "\n"


def run_sweep(scenes: tuple[str, ...] = SCENES, jobs: int = 1, folder: Path | None = None) -> None:
    """Evaluate what is not stored yet (rows written as each finishes), then ``shield_sweep.md``."""
    todo = []
    for scene in scenes:
        rows = read_sweep(scene, folder)
        sha = {m: checkpoint_sha(checkpoint_path(scene, m)) for m in LEARNED_METHODS}
        todo += [(scene, m, s) for m, s in planned(scene) if rows.get((m, s.label), {}).get("sha") != sha[m]]
    print(f"shield sweep: {len(todo)} evaluations to run", flush=True)

    def keep(_job: tuple[Any, ...], row: dict[str, str]) -> None:
        rows = read_sweep(row["scene"], folder)
        rows[(row["method"], row["setting"])] = row
        write_sweep(row["scene"], rows, folder)
        print(f"{row['scene']:13s} {row['method']:8s} {row['setting']:12s} collisions {row['collision']}",
              flush=True)  # fmt: skip

    evaluate_each(evaluate_setting, todo, keep, jobs)
    (Path(folder or results_dir()) / "shield_sweep.md").write_text(sweep_markdown(folder))


def chosen_settings(folder: Path | None = None) -> dict[str, ShieldConfig]:
    """``{scene: ShieldConfig}`` the rule picks from the stored sweep (complete scenes only)."""
    out = {}
    for scene in SCENES:
        rows = read_sweep(scene, folder)
        if all((m, s.label) in rows for m, s in planned(scene)):
            out[scene] = dataclasses.replace(choose_setting(rows)["setting"].config)
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m mibe_lab.results.shield_sweep [--jobs N] [--scene S ...]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", action="append", choices=SCENES)
    parser.add_argument("--jobs", type=int, default=1)
    args = parser.parse_args(argv)
    run_sweep(tuple(args.scene or SCENES), args.jobs)
    for scene, config in chosen_settings().items():
        print(f"{scene}: {config}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
