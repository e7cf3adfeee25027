"""Evaluations a results folder already holds: reading them back, journalling new ones, checking them.

A results folder (``data/results``, a campaign's, or a run's ``unfinished/`` journal) stores each
evaluation as its rows of ``episodes_<scene>.csv`` and ``metrics_<scene>.json``; the metrics name the
weights evaluated (``checkpoint_sha``). ``stored_evaluations`` reads back those of the checkpoints
shipped now, ``journal`` keeps each finished evaluation of a run in progress in that layout, and
``with_drawn_paths`` re-attaches the drawn episode's path to a reused row from a re-run first batch
that must repeat it. Evaluations are deterministic (``mibe_lab.results.reproduce.BATCH``), so a stored row
of the same weights and episodes is what a re-run would write.
"""

from __future__ import annotations

import csv
import hashlib
import json
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from mibe_lab.behaviour import COLUMNS as BEHAVIOUR
from mibe_lab.config import ShieldConfig, scenario_config, shield_config
from mibe_lab.evaluate import EpisodeRecords, save_metrics
from mibe_lab.results.files import Job
from mibe_lab.results.tables import stored_outcomes, write_episodes

__all__ = ["checkpoint_sha", "evaluate_each", "journal", "stored_evaluations", "with_drawn_paths"]

T = TypeVar("T")

DEFAULT_SHIELD = ShieldConfig().label
"""The setting of a stored shielded evaluation that does not record one (all were the default)."""


def checkpoint_sha(path: Path) -> str:
    """First 16 hex digits of the SHA-256 of a checkpoint file: which weights an evaluation used."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def stored_evaluations(
    jobs: list[Job], episodes: int, folder: Path
) -> dict[Job, tuple[EpisodeRecords, dict[str, Any]]]:
    """The evaluations of ``jobs`` that ``folder`` already holds, for the same weights.

    A job counts when ``metrics_<scene>.json`` has its row with the same number of episodes and the
    ``checkpoint_sha`` of the checkpoint shipped now (a shielded job also the scene's shield
    setting, ``shield_setting``; rows from before it was recorded were made with the default), and
    ``episodes_<scene>.csv`` has its episodes.
    Its records carry what that CSV stores (seed, outcome, time, minimum separation, the steps within
    ``d_safe`` and the behaviour columns; a CSV without them is evaluated again); the metrics are
    the stored ones. Evaluations are deterministic, so re-running these would rewrite the same
    numbers.
    """
    found: dict[Job, tuple[EpisodeRecords, dict[str, Any]]] = {}
    for scene in sorted({j.scene for j in jobs}):
        metrics_path, episodes_path = folder / f"metrics_{scene}.json", folder / f"episodes_{scene}.csv"
        if not (metrics_path.exists() and episodes_path.exists()):
            continue
        stored = json.loads(metrics_path.read_text())
        rows: dict[str, list[dict[str, str]]] = {}
        with episodes_path.open(newline="") as handle:
            for row in csv.DictReader(handle):
                rows.setdefault(row["method"], []).append(row)
        dt = scenario_config(scene).time_step
        for job in (j for j in jobs if j.scene == scene and j.checkpoint is not None):
            m, eps = stored.get(job.label), rows.get(job.label, [])
            if (
                m is None
                or int(m.get("episodes", -1)) != episodes
                or len(eps) != episodes
                or not job.checkpoint.exists()
                or m.get("checkpoint_sha") != checkpoint_sha(job.checkpoint)
                or any(not eps[0].get(k) for k in ("unsafe_steps", *BEHAVIOUR))
                or (job.shield and m.get("shield_setting", DEFAULT_SHIELD) != shield_config(scene).label)
            ):
                continue
            time_s = np.array([float(r["time"]) for r in eps])
            records = EpisodeRecords(
                seeds=np.array([int(r["seed"]) for r in eps]),
                outcome=np.array([r["outcome"] for r in eps]),
                time=time_s,
                steps=np.round(time_s / dt).astype(np.int64),
                unsafe_steps=np.array([int(r["unsafe_steps"]) for r in eps], dtype=np.int64),
                min_separation=np.array([float(r["min_separation"]) for r in eps]),
                min_margin=np.array([float(r["min_margin"]) for r in eps])
                if eps[0].get("min_margin")
                else None,
                behaviour={k: np.array([float(r[k]) for r in eps]) for k in BEHAVIOUR},
            )
            metrics = {k: tuple(v) if k.endswith("_ci") else v for k, v in m.items()}
            found[job] = (records, metrics)
    return found


def evaluate_each(
    evaluate: Callable[..., T],
    jobs: Sequence[tuple[Any, ...]],
    keep: Callable[[tuple[Any, ...], T], None],
    processes: int = 1,
) -> None:
    """``keep(job, evaluate(*job))`` for every job, as each finishes, so nothing done is lost.

    Serial for ``processes <= 1``, else in that many spawned processes (``evaluate`` must be a
    module-level function); ``keep`` always runs in this process, one result at a time.
    """
    if processes <= 1:
        for job in jobs:
            keep(job, evaluate(*job))
        return
    with ProcessPoolExecutor(processes, mp_context=get_context("spawn")) as pool:
        futures = {pool.submit(evaluate, *job): job for job in jobs}
        for future in as_completed(futures):
            keep(futures[future], future.result())


def journal(
    folder: Path, kept: dict[Job, tuple[EpisodeRecords, dict[str, Any]]]
) -> Callable[[Job, EpisodeRecords, dict[str, Any]], None]:
    """``run_jobs``'s ``on_done``: keep ``kept`` and each finished evaluation in ``folder``.

    ``folder`` takes a results folder's layout (``episodes_<scene>.csv``, ``metrics_<scene>.json``,
    rewritten atomically after every evaluation), so ``stored_evaluations`` reads it back.
    """
    per_scene: dict[str, dict[Job, tuple[EpisodeRecords, dict[str, Any]]]] = {}
    for job, value in kept.items():
        per_scene.setdefault(job.scene, {})[job] = value

    def keep(job: Job, records: EpisodeRecords, metrics: dict[str, Any]) -> None:
        rows = per_scene.setdefault(job.scene, {})
        rows[job] = (records, dict(metrics))
        folder.mkdir(parents=True, exist_ok=True)
        write_episodes({j.label: r for j, (r, _) in rows.items()}, folder / f"episodes_{job.scene}.csv")
        save_metrics({j.label: m for j, (_, m) in rows.items()}, folder / f"metrics_{job.scene}.json")

    return keep


def with_drawn_paths(
    reused: dict[Job, tuple[EpisodeRecords, dict[str, Any]]],
    first_batches: dict[Job, tuple[EpisodeRecords, dict[str, Any]]],
) -> dict[Job, tuple[EpisodeRecords, dict[str, Any]]]:
    """Stored rows given the drawn episode's path from a re-run first batch that repeats them.

    Raises:
        RuntimeError: a first batch's outcomes or times differ from the stored ones.
    """
    out = {}
    for job, (fresh, _) in first_batches.items():
        records, metrics = reused[job]
        n = len(fresh.seeds)
        if stored_outcomes(fresh) != stored_outcomes(records)[:n]:
            raise RuntimeError(
                f"{job.scene} {job.label}: its first {n} episodes no longer repeat the stored ones; "
                "the simulator or the policy changed since they were written: evaluate every row "
                "(reproduce without --only-new)"
            )
        out[job] = (
            replace(
                records,
                robot_path=fresh.robot_path,
                human_path=fresh.human_path,
                turning_points=fresh.turning_points,
            ),
            metrics,
        )
    return out
