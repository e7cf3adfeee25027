"""Why a shielded policy still collides: every collision left under the shield, and its cause.

``diagnose(policy, config, episodes)`` runs the shielded policy (``policies.shield.Shielded``) on
fixed-seed episodes (validation crowds by default: a diagnosis chooses what to fix, so it never
looks at the test crowds) and records, for the step of each collision and the steps before it
within the shield's horizon:

* which rule chose the action (``last_tier``: ``discomfort``, ``contact`` or ``fallback``) and
  whether it was the policy's own velocity (``last_choice`` 0);
* the clearance the shield predicted for the chosen action (``last_clearance``) against the
  separation the step then had;
* whether the human hit had just taken a new goal (a turning point within the horizon: the
  constant-velocity prediction could not know it).

The cause of a collision is the first of:

* ``no safe candidate``: at some step of the horizon the shield had no candidate that passed even
  the contact test, so it took the widest gap (tier ``fallback``);
* ``re-sampled goal``: the human hit turned to a new goal within the horizon;
* ``prediction error``: the shield predicted the chosen action clear, and the humans did otherwise
  (they turn and slow as ORCA makes them, which constant velocity does not follow).

``breakdown(rows)`` counts the causes. ``python -m mibe_lab.results.shield_diagnosis [--default]
[--prediction learned]`` stores and prints them (``shield_diagnosis.csv``) for the shipped seed-0
checkpoints on 500 validation crowds of both scenes, behind each scene's shield setting or the
default, with constant-velocity humans or a learned crowd model (``crowd_model``).
"""

from __future__ import annotations

import argparse
import csv
from collections import Counter
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from mibe_lab import settings
from mibe_lab.config import (
    LEARNED_METHODS,
    Q_METHODS,
    SHIELD_PREDICTIONS,
    EnvConfig,
    ShieldConfig,
    scenario_config,
    shield_config,
)
from mibe_lab.evaluate import episode_seeds
from mibe_lab.naming import checkpoint_path
from mibe_lab.policies import make_policy
from mibe_lab.policies.shield import TIERS, Shielded
from mibe_lab.results.files import results_dir
from mibe_lab.results.stored import checkpoint_sha
from mibe_lab.rollout import rollout
from mibe_lab.sim.real_crowd import simulator

CAUSES = ("no safe candidate", "re-sampled goal", "prediction error")


def diagnose(
    policy: Shielded, config: EnvConfig, episodes: int, *, phase: str = "val", seed: int = 0
) -> list[dict[str, Any]]:
    """One row per collision of ``policy`` on ``episodes`` fixed-seed episodes of ``phase``.

    Row: ``episode``, ``step``, ``human``, ``cause``, ``tiers`` (the rule of each step of the
    horizon before it, oldest first), ``own`` (the policy's own velocity kept at the collision
    step), ``predicted`` (the chosen action's predicted clearance there, m) and ``actual`` (the
    step's separation, m).
    """
    seeds = episode_seeds(phase, episodes, seed)
    sim = simulator(config, len(seeds))
    sim.reset(seeds)
    policy.reset(len(seeds))
    horizon = policy.config.horizon_steps
    history: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    rows = []
    for step in rollout(sim, policy):
        b = np.arange(len(seeds))
        chosen = np.maximum(policy.last_choice, 0)
        predicted = policy.last_clearance[b, chosen]
        entry = (policy.last_tier.copy(), policy.last_choice.copy(), predicted)
        history = [*history, entry][-horizon:]  # the horizon's steps up to this one
        for i in np.flatnonzero(step.events.collision):
            human = int(np.argmin(step.events.separation[i]))
            now = int(sim.steps[i]) - 1
            tiers = [TIERS[t[0][i] - 1] for t in history if t[0][i] > 0]
            turned = any(h == human and now - horizon <= s <= now + 1 for s, h, _, _ in sim.turning_points[i])
            if "fallback" in tiers:
                cause = CAUSES[0]
            elif turned:
                cause = CAUSES[1]
            else:
                cause = CAUSES[2]
            rows.append(
                {
                    "episode": int(i),
                    "step": now,
                    "human": human,
                    "cause": cause,
                    "tiers": tiers,
                    "own": bool(history[-1][1][i] == 0),
                    "predicted": float(history[-1][2][i]),
                    "actual": float(step.events.min_separation[i]),
                }
            )
    return rows


def breakdown(rows: list[dict[str, Any]]) -> dict[str, int]:
    """How many collisions each cause explains (every ``CAUSES`` entry, 0 where none)."""
    counts = Counter(r["cause"] for r in rows)
    return {cause: counts.get(cause, 0) for cause in CAUSES}


STORED = ("scene", "method", "setting", "episodes", "sha", *CAUSES)
"""Columns of ``shield_diagnosis.csv``: one row per (scene, method, setting), the count per cause."""


def diagnosis_path(folder: Path | None = None) -> Path:
    """``<results>/shield_diagnosis.csv``."""
    return Path(folder or results_dir()) / "shield_diagnosis.csv"


def read_diagnosis(folder: Path | None = None) -> dict[tuple[str, str, str], dict[str, str]]:
    """Stored breakdowns by ``(scene, method, setting label)``."""
    path = diagnosis_path(folder)
    if not path.exists():
        return {}
    with path.open(newline="") as handle:
        return {(r["scene"], r["method"], r["setting"]): r for r in csv.DictReader(handle)}


def crowd_model(scene: str, method: str, setting: ShieldConfig) -> Any:
    """The predictor behind ``setting`` for ``method``: None (constant velocity, or a Q method's own).

    With ``prediction="learned"`` a Q method (``Q_METHODS``) predicts with its own state predictor;
    the others borrow that of the scene's seed-0 MIBE-DRL. The humans never see the robot, so one
    learned crowd model serves every robot: it needs only what each policy observes already (the
    humans' positions and velocities).
    """
    if setting.prediction != "learned" or method in Q_METHODS:
        return None
    return make_policy("mibe", scenario_config(scene), checkpoint=checkpoint_path(scene, "mibe")).predictor


def store_breakdown(
    scene: str, method: str, setting: ShieldConfig, episodes: int, folder: Path | None = None
) -> dict[str, str]:
    """Diagnose ``method``'s seed-0 checkpoint behind ``setting`` and store its breakdown (resumable)."""
    path = checkpoint_path(scene, method)
    stored = read_diagnosis(folder)
    key = (scene, method, setting.label)
    sha = checkpoint_sha(path)
    if key in stored and stored[key]["sha"] == sha and int(stored[key]["episodes"]) == episodes:
        return stored[key]
    config = scenario_config(scene)
    policy = make_policy(method, config, checkpoint=path)
    policy = Shielded(policy, config, setting, predictor=crowd_model(scene, method, setting))
    counts = breakdown(diagnose(policy, config, episodes))
    row = dict(scene=scene, method=method, setting=setting.label, episodes=str(episodes), sha=sha)
    row.update({cause: str(n) for cause, n in counts.items()})
    stored = read_diagnosis(folder)
    stored[key] = row
    diagnosis_path(folder).parent.mkdir(parents=True, exist_ok=True)
    with diagnosis_path(folder).open("w", newline="") as handle:
        writer = csv.DictWriter(handle, STORED, lineterminator="\n")
        writer.writeheader()
        writer.writerows(stored[k] for k in sorted(stored))
    return row


def diagnosis_markdown(folder: Path | None = None) -> str:
    """The stored breakdowns as one table per (scene, setting): a row per method and the total."""
    stored = read_diagnosis(folder)
    lines = []
    for scene, label in sorted({(k[0], k[2]) for k in stored}, key=lambda k: (k[0] != "general_dense", k)):
        rows = [stored[k] for k in sorted(stored) if k[0] == scene and k[2] == label]
        rows.sort(key=lambda r: LEARNED_METHODS.index(r["method"]))
        lines += [f"**{scene}**, shield {label}, {rows[0]['episodes']} validation crowds per method:", ""]
        lines += ["| method | collisions | " + " | ".join(CAUSES) + " |", "|---" * (2 + len(CAUSES)) + "|"]
        for r in [*rows, {"method": "all", **{c: str(sum(int(x[c]) for x in rows)) for c in CAUSES}}]:
            total = sum(int(r[c]) for c in CAUSES)
            lines.append(f"| {r['method']} | {total} | " + " | ".join(r[c] for c in CAUSES) + " |")
        lines.append("")
    return "\n".join(lines) or "No breakdown is stored yet (`python -m mibe_lab.results.shield_diagnosis`).\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m mibe_lab.results.shield_diagnosis [--episodes N] [--scene S] [--method M] [--default]``.

    Stores each breakdown in ``shield_diagnosis.csv`` (the scene's setting, or with ``--default``
    the default ``ShieldConfig()``; ``--prediction`` overrides its prediction), skipping those
    stored for the same weights.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=500)
    parser.add_argument("--scene", action="append", choices=("general_dense", "dense"))
    parser.add_argument("--method", action="append", choices=LEARNED_METHODS)
    parser.add_argument("--default", action="store_true", help="the default setting, not the scene's")
    parser.add_argument("--prediction", choices=SHIELD_PREDICTIONS, help="override the setting's prediction")
    args = parser.parse_args(argv)
    torch.set_num_threads(settings.TORCH_THREADS)
    for scene in args.scene or ("general_dense", "dense"):
        setting = ShieldConfig() if args.default else shield_config(scene)
        setting = replace(setting, prediction=args.prediction or setting.prediction)
        for method in args.method or LEARNED_METHODS:
            row = store_breakdown(scene, method, setting, args.episodes)
            total = sum(int(row[c]) for c in CAUSES)
            print(
                f"{scene:13s} {method:8s} {total:3d} collisions in {args.episodes} validation crowds "
                f"({setting.label}): " + ", ".join(f"{c} {row[c]}" for c in CAUSES),
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
