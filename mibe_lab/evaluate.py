"""Run N test episodes of a policy, batched, and compute the paper's metrics with intervals.

Episodes are seeded per phase (``PHASE_SEEDS``) so every method meets the same crowds: episode ``i``
of phase ``p`` with seed offset ``S`` uses seed ``PHASE_SEEDS[p] + S * SEED_STRIDE + i``.

Metrics: success / collision / timeout rates with 95% Wilson intervals; navigation time =
mean over successes, its std (the paper's "Stan. devi."); safety rate = steps where every human is
farther than ``d_safe`` (closest approach during the step) over all steps, its interval clustered
by episode (``stats.cluster_ratio_interval``: steps of one episode are not independent); the mean
over episodes of the minimum separation; discomfort frequency = steps closer than ``d_safe`` over
all steps (CrowdNav's "frequency of being in danger", the complement of the safety rate). Each
episode's behaviour (``mibe_lab.behaviour``) is computed from its trajectory.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mibe_lab import behaviour as moves
from mibe_lab.config import NUM_ROOT_SEEDS, PHASE_SEEDS, SEED_STRIDE, EnvConfig
from mibe_lab.policies.base import Policy, decision_margins
from mibe_lab.rollout import rollout
from mibe_lab.sim.real_crowd import check_supply, simulator
from mibe_lab.stats import cluster_ratio_interval, normal_interval, wilson_interval

METRIC_KEYS = ("success_rate", "collision_rate", "timeout_rate", "nav_time", "nav_time_std", "safe_rate")


def episode_seeds(phase: str, episodes: int, seed: int = 0) -> np.ndarray:
    """The fixed seeds of the first ``episodes`` episodes of ``phase`` (offset by ``seed``)."""
    if phase not in PHASE_SEEDS:
        raise ValueError(f"phase={phase!r}; allowed: {tuple(PHASE_SEEDS)}")
    if episodes < 1:
        raise ValueError(f"episodes={episodes!r}; must be >= 1")
    if not 0 <= seed < NUM_ROOT_SEEDS:
        raise ValueError(
            f"seed={seed!r}; allowed 0..{NUM_ROOT_SEEDS - 1} (each offsets the seeds by {SEED_STRIDE})"
        )
    if episodes > SEED_STRIDE:
        raise ValueError(
            f"episodes={episodes!r}; at most {SEED_STRIDE} per phase and seed (more would "
            "reach the next seed's crowds)"
        )
    return PHASE_SEEDS[phase] + seed * SEED_STRIDE + np.arange(episodes)


@dataclass
class EpisodeRecords:
    """Per-episode outcomes of an evaluation, plus optional trajectories."""

    seeds: np.ndarray
    outcome: np.ndarray
    """``(E,)`` strings: ``success``, ``collision`` or ``timeout``."""
    time: np.ndarray
    """``(E,)`` episode duration, s."""
    steps: np.ndarray
    unsafe_steps: np.ndarray
    """``(E,)`` steps with some human within ``d_safe``."""
    min_separation: np.ndarray
    """``(E,)`` smallest surface distance to any human over the episode, m."""
    min_margin: np.ndarray | None = None
    """``(E,)`` the nearest tie among the episode's decisions (``policies.base.decision_margins``):
    an episode whose every choice won by more than the CPUs' rounding differences takes the same
    path on every CPU (``mibe_lab.results.portability.NEAR_TIE``). Not stored with the results."""
    behaviour: dict[str, np.ndarray] | None = None
    """Per episode, how the robot moved: one ``(E,)`` array per ``mibe_lab.behaviour.COLUMNS``
    entry (always computed by ``run_episodes``; None for records built without trajectories)."""
    robot_path: list[np.ndarray] = field(default_factory=list)
    """Per episode ``(T + 1, 9)`` robot states (when recorded)."""
    human_path: list[np.ndarray] = field(default_factory=list)
    """Per episode ``(T + 1, N, 5)`` human states (when recorded); in a real crowd every pedestrian
    on the scene (``RealCrowdSim.crowd``, NaN rows where none), not only those the robot saw."""
    turning_points: list[list[tuple[int, int, float, float]]] = field(default_factory=list)
    margins: list[np.ndarray] = field(default_factory=list)
    """Per episode ``(T,)`` the margin of each decision (when recorded; ``min_margin`` is their min)."""
    crowded_steps: np.ndarray | None = None
    """``(E,)`` real crowds: states with more pedestrians in sensing range than the robot sees
    (``RealCrowdSim.crowded_steps``); None in the simulator, whose robot sees every human."""


def run_episodes(
    policy: Policy,
    config: EnvConfig,
    episodes: int,
    *,
    phase: str = "test",
    seed: int = 0,
    batch_size: int = 500,
    record: bool = False,
) -> EpisodeRecords:
    """Simulate ``episodes`` fixed-seed episodes of ``policy`` in batches of ``batch_size``."""
    if batch_size < 1:
        raise ValueError(f"batch_size={batch_size!r}; must be >= 1")
    seeds = episode_seeds(phase, episodes, seed)
    if config.real:
        check_supply(config, episodes)
    parts: list[EpisodeRecords] = []
    for start in range(0, episodes, batch_size):
        parts.append(_run_batch(policy, config, seeds[start : start + batch_size], record))
    cat = {
        k: np.concatenate([getattr(p, k) for p in parts])
        for k in ("seeds", "outcome", "time", "steps", "unsafe_steps", "min_separation", "min_margin")
    }
    crowded = [p.crowded_steps for p in parts]
    return EpisodeRecords(
        **cat,
        crowded_steps=None if crowded[0] is None else np.concatenate(crowded),
        behaviour={k: np.concatenate([p.behaviour[k] for p in parts]) for k in moves.COLUMNS},
        robot_path=sum((p.robot_path for p in parts), []),
        human_path=sum((p.human_path for p in parts), []),
        turning_points=sum((p.turning_points for p in parts), []),
        margins=sum((p.margins for p in parts), []),
    )


def run_case(
    policy: Policy, config: EnvConfig, case: int, *, phase: str = "test", record: bool = True
) -> EpisodeRecords:
    """Simulate only episode ``case`` of ``phase`` (the ``case``-th of ``run_episodes``), alone.

    Alone means batch size 1: its outcome matches the batched evaluation's except where batched
    matrix products round differently (rare; the stored tables use ``reproduce.BATCH``).
    """
    if case < 0:
        raise ValueError(f"case={case!r}; must be >= 0")
    return _run_batch(policy, config, episode_seeds(phase, case + 1)[case:], record)


def _run_batch(policy: Policy, config: EnvConfig, seeds: np.ndarray, record: bool) -> EpisodeRecords:
    b = len(seeds)
    sim = simulator(config, b)
    sim.reset(seeds)
    crowd = getattr(sim, "crowd", None)  # a real crowd: every pedestrian, not only those seen
    policy.reset(b)
    outcome = np.full(b, "", dtype=object)
    unsafe = np.zeros(b, dtype=np.int64)
    min_sep, min_margin = np.full(b, np.inf), np.full(b, np.inf)

    def everyone() -> np.ndarray:
        return (sim.humans if crowd is None else sim.crowd).copy()

    robots, humans, margins = [sim.robot.copy()], [everyone()], []
    for step in rollout(sim, policy):
        live, events = step.live, step.events
        margin = decision_margins(policy, b)
        min_margin = np.where(live, np.fmin(min_margin, margin), min_margin)
        unsafe += (live & (events.min_separation < config.d_safe)).astype(np.int64)
        min_sep = np.where(live, np.minimum(min_sep, events.min_separation), min_sep)
        for name in ("collision", "success", "timeout"):
            outcome[getattr(events, name)] = name
        robots.append(sim.robot.copy())
        humans.append(everyone())
        if record:
            margins.append(margin)
    rec = EpisodeRecords(
        seeds=np.asarray(seeds),
        outcome=outcome.astype(str),
        time=sim.time.copy(),
        steps=sim.steps.copy(),
        unsafe_steps=unsafe,
        min_separation=min_sep,
        min_margin=min_margin,
        crowded_steps=None if crowd is None else sim.crowded_steps.copy(),
    )
    r, h = np.stack(robots, 1), np.stack(humans, 1)
    robot_path = [r[i, : sim.steps[i] + 1] for i in range(b)]
    human_path = [h[i, : sim.steps[i] + 1] for i in range(b)]
    rec.behaviour = moves.batch_behaviour(robot_path, human_path, config.time_step)
    if record:
        rec.robot_path, rec.human_path = robot_path, human_path
        rec.turning_points = [list(tp) for tp in sim.turning_points]
        m = np.stack(margins, 1) if margins else np.zeros((b, 0))
        rec.margins = [m[i, : sim.steps[i]] for i in range(b)]
    return rec


def compute_metrics(records: EpisodeRecords) -> dict[str, Any]:
    """The paper's metrics (plus intervals and CrowdNav's extras) from episode records."""
    n = len(records.outcome)
    counts = {k: int((records.outcome == k).sum()) for k in ("success", "collision", "timeout")}
    times = records.time[records.outcome == "success"]
    total_steps = int(records.steps.sum())
    unsafe = int(records.unsafe_steps.sum())
    metrics: dict[str, Any] = {"episodes": n}
    for k, c in counts.items():
        metrics[f"{k}_rate"] = c / n
        metrics[f"{k}_rate_ci"] = wilson_interval(c, n)
    mean, interval = normal_interval(times)
    metrics["nav_time"] = mean
    metrics["nav_time_std"] = float(times.std()) if len(times) else float("nan")
    metrics["nav_time_ci"] = interval
    metrics["safe_rate"] = 1 - unsafe / total_steps if total_steps else float("nan")
    metrics["safe_rate_ci"] = cluster_ratio_interval(records.steps - records.unsafe_steps, records.steps)[1]
    metrics["discomfort_frequency"] = unsafe / total_steps if total_steps else float("nan")
    metrics["min_separation"] = float(np.mean(records.min_separation))
    metrics["total_steps"] = total_steps
    return metrics


def behaviour(records: EpisodeRecords) -> dict[str, float]:
    """How the robot moved over an evaluation: ``mibe_lab.behaviour.summary`` of its episodes.

    ``mean_speed``, ``slow_fraction``, ``path_ratio`` and the rest of ``behaviour.COLUMNS``.
    """
    if records.behaviour is None:
        raise ValueError("records hold no behaviour columns; evaluate them with run_episodes")
    return moves.summary(records.behaviour, records.steps, records.outcome == "success")


def format_table(
    rows: dict[str, dict[str, Any]], extra: tuple[str, ...] = (), trailing: tuple[str, ...] = ()
) -> str:
    """A Markdown table of metrics, one row per method, 95% intervals in brackets.

    ``extra`` names further columns taken from each row as they are (e.g. the ablation switches),
    after the method; ``trailing`` the same at the end (e.g. the training budget; ``-`` if absent).
    """
    names = "".join(f" {k} |" for k in extra)
    tail = "".join(f" {k.replace('_', ' ')} |" for k in trailing)
    head = (
        f"| method |{names} success | collision | timeout | nav. time (s) | safety rate | "
        f"time std |{tail}\n|---|{'---|' * len(extra)}---|---|---|---|---|---|"
        f"{'---|' * len(trailing)}"
    )
    lines = [head]
    for name, m in rows.items():

        def rate(key: str, m: dict[str, Any] = m) -> str:
            lo, hi = m[f"{key}_ci"]
            return f"{m[key]:.3f} [{lo:.3f}, {hi:.3f}]"

        lo, hi = m.get("nav_time_ci", (float("nan"), float("nan")))
        cells = "".join(f" {m[k]} |" for k in extra)
        tail = "".join(f" {m.get(k, '-')} |" for k in trailing)
        lines.append(
            f"| {name} |{cells} {rate('success_rate')} | {rate('collision_rate')} | "
            f"{rate('timeout_rate')} | {m['nav_time']:.2f} [{lo:.2f}, {hi:.2f}] | "
            f"{rate('safe_rate')} | {m['nav_time_std']:.3f} |{tail}"
        )
    return "\n".join(lines)


def save_metrics(metrics: dict[str, Any], path: str | Path) -> None:
    """Write metrics as JSON atomically (temp file + rename), never leaving a half file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(metrics, indent=2, default=float))
    tmp.replace(path)
