"""The real-crowd study: every shipped policy among recorded pedestrians (ETH and UCY), both modes.

Rows (``study_jobs``): ORCA, and every shipped run of both simulated scenes (the six methods and
the three ablation networks, every training seed, each acting as it was trained: tree search for
those trained with it), and each learned method's seed-0 run wrapped in the safety shield. A
``general_dense`` checkpoint sees the nearest 5 pedestrians, a ``dense`` one the nearest 10, ORCA
10 (``policies.loading.sensed_humans``). Every row meets the same ``EPISODES`` episodes of each of
``REAL_SCENES`` (test seeds), in each of ``HUMAN_MODES``:

* ``replay``: the recorded people, who cannot react: every collision is the robot's fault;
* ``orca``: ORCA humans seeded from the recording, who cannot see the robot (the simulator's rule).

Per episode (``episodes_real_<mode>.csv.gz``, a gzip-compressed CSV): the outcome, time, minimum
separation, steps within ``d_safe``, the states with more pedestrians in range than the robot sees
(``crowded_steps``) and the behaviour metrics (``mibe_lab.behaviour``). Each evaluation is written
as it finishes with the weights it used (``checkpoint_sha``), so that an interrupted study resumes
and a finished one is read back instead of run again (``python -m mibe_lab.results.real_crowds [--jobs 2]``).

Tables (``table_real_<mode>.md`` / ``.csv``, ``real_table``): per row and real scene, and over the
five scenes together, the mean ± sample sd over the training seeds of the success, collision and
timeout rates and the time, the rates pooled over every seed's episodes with 95% Wilson intervals,
and the social metrics pooled over the episodes.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import gzip
import io
import statistics
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mibe_lab import settings
from mibe_lab.behaviour import COLUMNS as BEHAVIOUR
from mibe_lab.behaviour import summary as behaviour_summary
from mibe_lab.config import HUMAN_MODES, LEARNED_METHODS, REAL_SCENES, ShieldConfig, scenario_config
from mibe_lab.evaluate import EpisodeRecords, run_episodes
from mibe_lab.naming import checkpoint_path, method_of, shipped_base
from mibe_lab.policies import make_policy
from mibe_lab.policies.loading import sensed_humans
from mibe_lab.policies.shield import Shielded
from mibe_lab.results.files import ablation_seed_names, results_dir, seed_names
from mibe_lab.results.stored import checkpoint_sha, evaluate_each
from mibe_lab.stats import wilson_interval

SHIELD_MARK = " (shield)"
"""What marks a shielded run in the stored episodes and the tables."""
SOURCES = ("general_dense", "dense")
"""The simulated scenes whose checkpoints the study takes."""
EPISODES = 200
"""Episodes per real scene, mode and run."""
BATCH = 25
"""Episodes simulated together (fixed: batched products round alike on a re-run)."""
# fmt: off
COLUMNS = ("source", "run", "scene", "seed", "outcome", "time", "min_separation", "unsafe_steps",
           "crowded_steps", *BEHAVIOUR, "checkpoint_sha")
# fmt: on
DT = scenario_config(REAL_SCENES[0]).time_step  # the real scenes' step, s (every preset's)
SOCIAL = ("intimate_fraction", "personal_fraction", "min_ttc", "path_ratio", "mean_jerk", "slow_fraction")
"""The behaviour metrics a table shows, pooled over the episodes as ``behaviour.summary`` pools them
(shares weighted by steps, the path ratio over successes, ``min_ttc`` the median)."""


@dataclass(frozen=True)
class RealJob:
    """One run (or ORCA) on one real scene in one mode."""

    source: str
    """The simulated scene the checkpoint was trained in (ORCA: ``general_dense``, unused)."""
    run: str
    """``orca`` or a shipped checkpoint name (method, ablation network, seed copy)."""
    scene: str
    mode: str
    shield: bool = False
    """Wrapped in the safety shield (``policies.shield``, its default ``ShieldConfig``)."""

    @property
    def label(self) -> str:
        """The ``run`` column of the stored episodes: the run, `` (shield)`` when shielded."""
        return self.run + SHIELD_MARK * self.shield

    @property
    def key(self) -> tuple[str, str, str]:
        """Where the stored episodes keep it: ``(source, label, scene)``."""
        return (self.source, self.label, self.scene)

    @property
    def row(self) -> str:
        """The table row: the method or ablation network, where it was trained, and the shield."""
        name = "orca" if self.run == "orca" else f"{shipped_base(self.run)} ({self.source})"
        return name + SHIELD_MARK * self.shield

    @classmethod
    def from_key(cls, source: str, label: str, scene: str, mode: str) -> RealJob:
        """The job stored under ``(source, label, scene)``."""
        shield = label.endswith(SHIELD_MARK)
        return cls(source, label.removesuffix(SHIELD_MARK), scene, mode, shield)

    @property
    def checkpoint(self) -> Path | None:
        """The shipped checkpoint (None for ORCA)."""
        return None if self.run == "orca" else checkpoint_path(self.source, self.run)

    def config(self) -> Any:
        """The real scene's ``EnvConfig``, seeing as many pedestrians as the policy was made for."""
        config = scenario_config(self.scene, human_mode=self.mode)
        seen = sensed_humans(method_of(self.run), config, self.checkpoint)
        return dataclasses.replace(config, num_circle_humans=seen, num_square_humans=0)


def study_jobs(mode: str, scenes: tuple[str, ...] = REAL_SCENES) -> list[RealJob]:
    """Every evaluation of the study in ``mode``: ORCA and every shipped run of ``SOURCES``."""
    if mode not in HUMAN_MODES:
        raise ValueError(f"mode={mode!r}; allowed: {HUMAN_MODES}")
    runs = [("general_dense", "orca")]
    for source in SOURCES:
        groups = list(seed_names(source).values()) + list(ablation_seed_names(source).values())
        runs += [(source, run) for names in groups for run in names if run != "orca"]
    runs = list(dict.fromkeys(runs))  # MIBE-DRL is both a method and the full ablation network
    jobs = [RealJob(source, run, scene, mode) for scene in scenes for source, run in runs]
    shielded = [(s, m) for s in SOURCES for m in LEARNED_METHODS if checkpoint_path(s, m).exists()]
    return jobs + [RealJob(s, m, scene, mode, True) for scene in scenes for s, m in shielded]


def weights(job: RealJob) -> str:
    """What ``job`` acts with: its checkpoint's sha (``-`` for ORCA), and the shield's settings."""
    sha = "-" if job.checkpoint is None else checkpoint_sha(job.checkpoint)
    shield = ShieldConfig()
    return sha + (f"+shield:{shield.horizon_steps}:{shield.margin}" if job.shield else "")


def evaluate_real(job: RealJob, episodes: int = EPISODES) -> tuple[RealJob, EpisodeRecords, str]:
    """``job``'s episodes, and the sha of the weights they used (``-`` for ORCA)."""
    import torch

    torch.set_num_threads(settings.TORCH_THREADS)
    config = job.config()
    kwargs = {} if job.checkpoint is None else {"checkpoint": job.checkpoint}
    policy = make_policy(method_of(job.run), config, **kwargs)
    if job.shield:
        policy = Shielded(policy, config, ShieldConfig())
    records = run_episodes(policy, config, episodes, batch_size=BATCH)
    return job, records, weights(job)


def episodes_path(mode: str, folder: Path | None = None) -> Path:
    """``<results>/episodes_real_<mode>.csv.gz``."""
    return Path(folder or results_dir()) / f"episodes_real_{mode}.csv.gz"


_READ: dict[tuple[Path, int, int], dict[tuple[str, str, str], list[dict[str, str]]]] = {}
"""The last parse of each rows file, by its path, modification time and size."""


def read_rows(mode: str, folder: Path | None = None) -> dict[tuple[str, str, str], list[dict[str, str]]]:
    """The stored episodes of ``mode``, by ``(source, run, scene)`` (a fresh dict of fresh lists)."""
    path = episodes_path(mode, folder)
    if not path.exists():
        return {}
    stat = path.stat()
    key = (path.resolve(), stat.st_mtime_ns, stat.st_size)
    if key not in _READ:
        rows: dict[tuple[str, str, str], list[dict[str, str]]] = {}
        with gzip.open(path, "rt", newline="") as handle:
            for row in csv.DictReader(handle):
                rows.setdefault((row["source"], row["run"], row["scene"]), []).append(row)
        for old in [k for k in _READ if k[0] == key[0]]:
            del _READ[old]
        _READ[key] = rows
    return {k: list(v) for k, v in _READ[key].items()}


def episode_rows(job: RealJob, records: EpisodeRecords, sha: str) -> list[dict[str, str]]:
    """``records`` as rows of ``COLUMNS``."""
    out = []
    for i in range(len(records.seeds)):
        row = {
            "source": job.source,
            "run": job.label,
            "scene": job.scene,
            "seed": str(int(records.seeds[i])),
            "outcome": str(records.outcome[i]),
            "time": f"{records.time[i]:.2f}",
            "min_separation": f"{records.min_separation[i]:.6f}",
            "unsafe_steps": str(int(records.unsafe_steps[i])),
            "crowded_steps": str(int(records.crowded_steps[i])),
            "checkpoint_sha": sha,
        }
        row.update({k: f"{records.behaviour[k][i]:.4g}" for k in BEHAVIOUR})
        out.append(row)
    return out


def write_rows(
    mode: str, rows: dict[tuple[str, str, str], list[dict[str, str]]], folder: Path | None = None
) -> None:
    """Every stored episode of ``mode``, atomically."""
    path = episodes_path(mode, folder)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with io.TextIOWrapper(gzip.GzipFile(tmp, "wb", mtime=0), newline="") as handle:  # same rows, same bytes
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        for key in sorted(rows):
            writer.writerows(rows[key])
    tmp.replace(path)


def is_stored(job: RealJob, rows: dict, episodes: int = EPISODES) -> bool:
    """``job``'s episodes are stored, for the weights shipped now."""
    eps = rows.get(job.key, [])
    sha = weights(job)
    return len(eps) == episodes and all(r["checkpoint_sha"] == sha for r in eps)


def run_study(
    mode: str,
    jobs_n: int = 1,
    folder: Path | None = None,
    episodes: int = EPISODES,
    scenes: tuple[str, ...] = REAL_SCENES,
    report: Callable[[str], None] = print,
) -> dict[tuple[str, str, str], list[dict[str, str]]]:
    """Evaluate what ``mode`` still lacks (``jobs_n`` processes), storing each as it finishes."""
    rows = read_rows(mode, folder)
    todo = [j for j in study_jobs(mode, scenes) if not is_stored(j, rows, episodes)]
    report(f"real crowds, {mode}: {len(todo)} evaluations to run")

    def keep(_args: tuple[RealJob, int], result: tuple[RealJob, EpisodeRecords, str]) -> None:
        job, records, sha = result
        rows[job.key] = episode_rows(job, records, sha)
        write_rows(mode, rows, folder)
        success = float(np.mean(records.outcome == "success"))
        report(f"{job.scene:6} {job.source:13} {job.label:33} success {success:.3f}")

    evaluate_each(evaluate_real, [(job, episodes) for job in todo], keep, jobs_n)
    return rows


def _rate(eps: list[dict[str, str]], outcome: str) -> float:
    return sum(r["outcome"] == outcome for r in eps) / len(eps)


def summary(per_run: dict[str, list[dict[str, str]]]) -> dict[str, Any]:
    """One table row from each seed run's episodes (``per_run``: run -> its episodes)."""
    runs = list(per_run.values())
    every = [r for eps in runs for r in eps]
    out: dict[str, Any] = {"seeds": len(runs), "episodes": len(every)}
    for outcome in ("success", "collision", "timeout"):
        values = [_rate(eps, outcome) for eps in runs]
        out[f"{outcome}_mean"] = statistics.fmean(values)
        out[f"{outcome}_sd"] = statistics.stdev(values) if len(values) > 1 else float("nan")
        count = sum(r["outcome"] == outcome for r in every)
        out[f"pooled_{outcome}"] = count / len(every)
        out[f"pooled_{outcome}_ci"] = wilson_interval(count, len(every))
    times = [float(r["time"]) for r in every if r["outcome"] == "success"]
    out["nav_time"] = statistics.fmean(times) if times else float("nan")
    steps = sum(round(float(r["time"]) / DT) + 1 for r in every)
    out["crowded_share"] = sum(int(r["crowded_steps"]) for r in every) / steps
    columns = {k: np.array([float(r[k]) for r in every]) for k in BEHAVIOUR}
    states = np.array([round(float(r["time"]) / DT) for r in every])
    moved = behaviour_summary(columns, states, np.array([r["outcome"] == "success" for r in every]))
    out.update({key: moved[key] for key in SOCIAL})
    return out


def real_table(
    rows: dict[tuple[str, str, str], list[dict[str, str]]],
) -> dict[str, dict[str, dict[str, Any]]]:
    """``{scene or "all": {row: summary}}`` of stored episodes (every real scene and all five together)."""
    groups: dict[tuple[str, str], dict[str, list[dict[str, str]]]] = {}
    for (source, run, scene), eps in rows.items():
        job = RealJob.from_key(source, run, scene, "replay")
        for where in (scene, "all"):
            groups.setdefault((where, job.row), {}).setdefault(run, []).extend(eps)
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for (where, row), per_run in groups.items():
        out.setdefault(where, {})[row] = summary(per_run)
    return out


NOTE = {
    "replay": "the recorded people are replayed and cannot react: every collision is the robot's fault",
    "orca": "ORCA humans seeded from the recording (first and last positions, own mean speed); they cannot "
    "see the robot",
}


def table_markdown(
    mode: str, table: dict[str, dict[str, dict[str, Any]]], share: tuple[int, int] | None = None
) -> str:
    """``table_real_<mode>.md``: every scene's rows, all five scenes first.

    ``share``: ``(evaluations stored, planned)``, said first when the study is not complete.
    """

    def cell(s: dict[str, Any], key: str) -> str:
        lo, hi = s[f"pooled_{key}_ci"]
        sd = s[f"{key}_sd"]
        spread = "" if np.isnan(sd) else f" ± {sd:.3f}"
        return f"{s[f'{key}_mean']:.3f}{spread} [{lo:.3f}, {hi:.3f}]"

    lines = [
        f"# Real crowds ({mode}): every shipped policy among recorded pedestrians",
        "",
        f"Humans: {NOTE[mode]}. Rates: mean ± sd over the training seeds, then the pooled 95% Wilson "
        "interval over every seed's episodes. Social metrics pooled over the episodes (shares weighted by "
        "steps, path ratio over successes, min TTC the median). "
        "The episodes of a scene share its recording (a start step can repeat, and windows overlap), so "
        "they are not independent: the pooled intervals count them as if they were and are too narrow. "
        "`crowded`: share of states with more pedestrians in sensing range than the policy sees "
        "(5 for general_dense checkpoints, 10 for dense ones and ORCA).",
    ]
    if share is not None and share[0] < share[1]:
        lines += ["", f"**Incomplete: {share[0]} of the {share[1]} evaluations are stored so far.**"]
    order = [s for s in ("all", *REAL_SCENES) if s in table]
    if not order:
        lines += ["", "No evaluation is stored yet: `python -m mibe_lab.results.real_crowds` runs the study."]
    for where in order:
        lines += [
            "",
            f"## {'all five scenes' if where == 'all' else where}",
            "",
            "| row | seeds | success | collision | timeout | time (s) | intimate | personal | min TTC (s) "
            "| path ratio | jerk | slow | crowded |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for row in sorted(table[where]):
            s = table[where][row]
            cells = [row, str(s["seeds"]), *(cell(s, k) for k in ("success", "collision", "timeout"))]
            cells += [f"{s['nav_time']:.2f}", f"{s['intimate_fraction']:.3f}"]
            cells += [f"{s['personal_fraction']:.3f}"]
            cells += [f"{s['min_ttc']:.2f}", f"{s['path_ratio']:.3f}", f"{s['mean_jerk']:.2f}"]
            cells += [f"{s['slow_fraction']:.3f}", f"{s['crowded_share']:.2f}"]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_tables(mode: str, folder: Path | None = None) -> Path:
    """``table_real_<mode>.md`` and ``.csv`` from the stored episodes; the Markdown's path."""
    folder = Path(folder or results_dir())
    table = real_table(read_rows(mode, folder))
    md = folder / f"table_real_{mode}.md"
    share = stored_share(mode, folder)
    md.write_text(table_markdown(mode, table, share))
    keys = sorted({k for rows in table.values() for s in rows.values() for k in s})
    with (folder / f"table_real_{mode}.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["scene", "row", *keys])
        for where, rows in table.items():
            for row, s in sorted(rows.items()):
                writer.writerow([where, row, *(_csv(s[k]) for k in keys)])
    return md


def stored_share(mode: str, folder: Path | None = None) -> tuple[int, int]:
    """``(evaluations stored, evaluations the study plans)`` in ``mode``."""
    rows, jobs = read_rows(mode, folder), study_jobs(mode)
    return sum(is_stored(j, rows) for j in jobs), len(jobs)


def _csv(value: Any) -> str:
    if isinstance(value, tuple):
        return "-".join(f"{v:.4f}" for v in value)
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def main(argv: list[str] | None = None) -> int:
    """``python -m mibe_lab.results.real_crowds [--mode M] [--jobs N] [--report]``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mode", choices=HUMAN_MODES, action="append", help="default: both")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--report", action="store_true", help="only rewrite the tables")
    args = parser.parse_args(argv)
    for mode in args.mode or HUMAN_MODES:
        if not args.report:
            run_study(mode, args.jobs)
        print(f"wrote {write_tables(mode)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
