"""The shipped results: what each file is called and holds, and reading it back.

Names and layouts (``TABLE_NAMES``, ``CSV_FIELDS``, ``CUMULATIVE``, ``Job`` ...) live here, so that
the writer (``mibe_lab.results.reproduce``), the claims (``mibe_lab.results.claims``) and the notebooks agree
without importing each other.

``make reproduce`` writes ``data/results`` (see ``mibe_lab.results.reproduce``) and ``mibe-lab ship`` writes
``data/checkpoints/<scene>/<name>{.pt,.json,_train_log.csv,_val_log.csv}``. The notebooks and
``comparison.md`` read them through these functions, so that the numbers they show are the stored
ones, parsed one way.
"""

from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mibe_lab import settings
from mibe_lab.behaviour import COLUMNS as BEHAVIOUR
from mibe_lab.config import METHODS, SCENARIOS, TRANSFER_FROM
from mibe_lab.naming import (
    ABLATIONS,
    SEEDS,
    checkpoint_path,
    extension_bases,
    extension_row,
    method_of,
    run_name,
)
from mibe_lab.results.training_logs import training_summary

SCENES = SCENARIOS
"""The scenes ``make reproduce`` evaluates: every preset."""
CSV_FIELDS = (
    "method",
    "episodes",
    "success_rate",
    "success_rate_ci",
    "collision_rate",
    "collision_rate_ci",
    "timeout_rate",
    "timeout_rate_ci",
    "nav_time",
    "nav_time_ci",
    "safe_rate",
    "safe_rate_ci",
    "nav_time_std",
    "min_separation",
    "discomfort_frequency",
)
EPISODE_COLUMNS = ("method", "seed", "outcome", "time", "min_separation", "unsafe_steps", *BEHAVIOUR)
"""The columns of ``episodes_<scene>.csv`` (a live evaluation adds ``min_margin``)."""
ABLATION_FIELDS = ("network", "reward", "action")
BUDGET_FIELDS = ("train_episodes", "env_steps", "updates", "wall_min")
"""How much experience and time each row's checkpoint was trained with (from its shipped log)."""
FIGURE_CASE = 0
"""Index of the test episode drawn in each scene's figure."""
TABLE_NAMES = {
    "general_dense": "table1_general_dense",
    "dense": "table2_dense",
    "crowdnav_classic": "table_crowdnav_classic",
}
ABLATION_TABLES = {"general_dense": "table3_ablation_general_dense", "dense": "table4_ablation_dense"}
SEED_TABLES = {"general_dense": "table1_seeds_general_dense", "dense": "table2_seeds_dense"}
"""Tables 1-2 over the training seeds: one row per method (``SEED_FIELDS``), written beside
``seeds_<scene>.json``."""
ABLATION_SEED_TABLES = {
    "general_dense": "table3_seeds_ablation_general_dense",
    "dense": "table4_seeds_ablation_dense",
}
"""Tables 3-4 over the training seeds (``<ablation>_seed<k>``), beside ``seeds_ablation_<scene>.json``."""
SEED_METRICS = ("success_rate", "collision_rate", "timeout_rate", "nav_time", "safe_rate", "nav_time_std")
"""The per-run metrics a seed table gives as mean and sample standard deviation over the seeds."""
POOLED_RATES = ("success_rate", "collision_rate", "timeout_rate")
"""The episode rates a seed table also pools over every seed's test episodes (with a Wilson interval)."""
SEED_FIELDS = (
    "seeds",
    "runs",
    "episodes",
    *(f"{key}_{stat}" for key in SEED_METRICS for stat in ("mean", "sd")),
    "pooled_episodes",
    *(f"pooled_{key}{ci}" for key in POOLED_RATES for ci in ("", "_ci")),
)
"""Columns of a seed table between the row name (and ablation switches) and ``BUDGET_FIELDS``:
``runs`` the shipped names pooled (seed 0 / 1 / 2), ``episodes`` the test episodes of one run,
``<metric>_sd`` blank for a row of one seed, and the ``BUDGET_FIELDS`` one value per run, ``" / "``
between them."""
SHIELD_TABLES = {
    "general_dense": "table_shield_general_dense",
    "dense": "table_shield_dense",
    "crowdnav_classic": "table_shield_crowdnav_classic",
}
SHIELD_FIELDS = ("override_fraction", "shield_ms_per_call")
"""Extra columns of the shield tables: steps the shield changed the action, its time per batched act
(a batch of episodes)."""
FIGURE_NAMES = {
    "general_dense": "fig7_general_dense",
    "dense": "fig8_dense",
    "crowdnav_classic": "fig_crowdnav_classic",
}
CUMULATIVE = {
    ("mibe_plain_position", False): "baseline",
    ("mibe_position", False): "+Network",
    ("mibe", False): "+Reward",
    ("mibe", True): "+Action",
}
"""The paper's cumulative ablation rows: which (network, planning) each one is."""
_TABLE_SCENE = {
    stem: scene
    for names in (TABLE_NAMES, ABLATION_TABLES, SEED_TABLES, ABLATION_SEED_TABLES, SHIELD_TABLES)
    for scene, stem in names.items()
}
"""Scene of every table."""
_FULL_PRECISION = {
    **{stem: f"seeds_{scene}.json" for scene, stem in SEED_TABLES.items()},
    **{stem: f"seeds_ablation_{scene}.json" for scene, stem in ABLATION_SEED_TABLES.items()},
}
"""The JSON beside each seed table that holds its rows at full precision (the other tables:
``metrics_<scene>.json``)."""
_ROW_LABEL = {stem: " (shield)" for stem in SHIELD_TABLES.values()}
"""What a table's row name lacks of its ``Job.label`` in ``metrics_<scene>.json``: a shield table's
row ``mibe`` is the evaluation ``mibe (shield)``, not the unshielded ``mibe``."""


@dataclass(frozen=True)
class Job:
    """One evaluation: a shipped checkpoint (or ORCA) on a scene's test episodes."""

    scene: str
    name: str
    """``orca`` or a shipped checkpoint name (method, ablation network or seed copy)."""
    planning: bool | None = None
    """Tree search forced on / off; ``None`` acts as the checkpoint was trained to."""
    shield: bool = False
    """Wrapped in the safety shield (``mibe_lab.policies.shield``, default ``ShieldConfig``)."""

    @property
    def label(self) -> str:
        """Row name in the tables and the per-episode CSV."""
        label = self.name
        if self.planning is not None:
            label += f" ({'tree search' if self.planning else 'greedy'})"
        return label + (" (shield)" if self.shield else "")

    @property
    def method(self) -> str:
        """The policy in the registry."""
        return method_of(self.name)

    @property
    def checkpoint(self) -> Path | None:
        """The shipped checkpoint (``None`` for ORCA)."""
        if self.name == "orca":
            return None
        return checkpoint_path(TRANSFER_FROM.get(self.scene, self.scene), self.name)


INTERVAL_FIELDS = (
    "success_rate_ci",
    "collision_rate_ci",
    "timeout_rate_ci",
    "nav_time_ci",
    "safe_rate_ci",
    *(f"pooled_{key}_ci" for key in POOLED_RATES),
)
TEXT_FIELDS = ("method", "network", "reward", "action", "runs")
_INTERVAL = re.compile(r"^(nan|\d+(?:\.\d*)?)-(nan|\d+(?:\.\d*)?)$")
"""``write_table``'s "lo-hi" (both ends >= 0, fixed-point, or nan)."""


def results_dir() -> Path:
    """The shipped results folder, ``data/results``."""
    return settings.DATA_DIR / "results"


def _parse(key: str, value: str) -> Any:
    if key.endswith("_sd") and value == "":  # a seed table's row of one seed: no spread
        return float("nan")
    if key in TEXT_FIELDS or value in ("", "-"):  # "-": no training budget (ORCA)
        return value
    if key in BUDGET_FIELDS and " / " in value:  # a seed table's budget, one value per run
        return value
    if key in INTERVAL_FIELDS:
        match = _INTERVAL.match(value)
        if match is None:
            raise ValueError(f"{key}={value!r} is not an interval 'lo-hi'")
        return float(match[1]), float(match[2])
    return float(value)


def read_table(stem: str, folder: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """Rows of ``<folder>/<stem>.csv`` (default ``data/results``) keyed by row name, numbers parsed.

    The CSV holds 4 decimals; where the folder has the scene's ``metrics_<scene>.json`` (what
    ``make reproduce`` writes beside it; ``seeds_<scene>.json`` / ``seeds_ablation_<scene>.json``
    for the seed tables), the numbers come at full precision from there, so that anything computed
    or rounded from a table agrees with the ``.md`` tables written from the same metrics.

    Raises:
        FileNotFoundError: naming the missing table and the command that writes it.
    """
    path = Path(folder or results_dir()) / f"{stem}.csv"
    if not path.exists():
        raise FileNotFoundError(
            f"no result table {path}; `make reproduce` (or mibe-lab reproduce --out {path.parent}) writes it"
        )
    with path.open() as handle:
        rows = {row["method"]: {k: _parse(k, v) for k, v in row.items()} for row in csv.DictReader(handle)}
    scene = _TABLE_SCENE.get(stem)
    metrics = path.parent / _FULL_PRECISION.get(stem, f"metrics_{scene}.json")
    if scene is None or not metrics.exists():
        return rows
    stored = json.loads(metrics.read_text())
    suffix = _ROW_LABEL.get(stem, "")
    for label, row in rows.items():
        job_label = label.split(" = ")[0] + suffix  # "<job label> = <row name>"
        full = stored.get(label + suffix, stored.get(job_label))
        if full is None or not _describes(full, row):
            continue
        for key in row.keys() & full.keys():
            if key in INTERVAL_FIELDS:
                row[key] = (float(full[key][0]), float(full[key][1]))
            elif key not in TEXT_FIELDS and key not in BUDGET_FIELDS:
                row[key] = float(full[key])
    return rows


def _describes(full: dict[str, Any], row: dict[str, Any]) -> bool:
    """Whether a full-precision ``metrics`` row is the CSV ``row``, else the CSV's numbers stand.

    The same episodes, and the same rates and time to the CSV's 4 decimals.
    """
    if int(full.get("episodes", -1)) != int(row["episodes"]):
        return False
    for key in ("success_rate", "collision_rate", "nav_time"):
        if key not in full or key not in row:
            continue
        a, b = float(full[key]), float(row[key])
        if not (math.isnan(a) and math.isnan(b)) and not abs(a - b) <= 5.1e-5:
            return False
    return True


def read_episodes(scene: str, folder: str | Path | None = None) -> dict[str, list[dict[str, Any]]]:
    """Per-episode outcomes of ``scene`` keyed by row name.

    Each episode: ``seed``, ``outcome``, ``time``, ``min_separation``, ``min_margin`` (None unless
    recorded), ``unsafe_steps`` and the behaviour metrics (``mibe_lab.behaviour.COLUMNS``; None
    where the file predates them).
    """
    path = Path(folder or results_dir()) / f"episodes_{scene}.csv"
    if not path.exists():
        raise FileNotFoundError(f"no per-episode outcomes {path}; `make reproduce` writes them")
    out: dict[str, list[dict[str, Any]]] = {}
    with path.open() as handle:
        for row in csv.DictReader(handle):
            episode: dict[str, Any] = {
                "seed": int(row["seed"]),
                "outcome": row["outcome"],
                "time": float(row["time"]),
                "min_separation": float(row["min_separation"]),
                "min_margin": float(row["min_margin"]) if row.get("min_margin") else None,
                "unsafe_steps": int(row["unsafe_steps"]) if row.get("unsafe_steps") else None,
            }
            for key in BEHAVIOUR:
                episode[key] = float(row[key]) if row.get(key) else None
            out.setdefault(row["method"], []).append(episode)
    return out


# ----------------------------------------------------------------------------- shipped rows
def available_methods(scene: str) -> list[str]:
    """ORCA plus every learned method with a shipped checkpoint for ``scene``, in table order."""
    source = TRANSFER_FROM.get(scene, scene)
    return ["orca"] + [m for m in METHODS if m != "orca" and checkpoint_path(source, m).exists()]


def _with_seeds(scene: str, name: str) -> list[str]:
    return [name] + [
        run_name(name, k) for k in SEEDS[1:] if checkpoint_path(scene, run_name(name, k)).exists()
    ]


def seed_names(scene: str) -> dict[str, list[str]]:
    """Every row of ``scene``'s main table -> its shipped runs, seed 0 first (the seed table's rows).

    A method with no extra seed has one run; so has ORCA (not trained). Extra seeds count only
    beside a shipped seed 0 (the row is the main table's).
    """
    if scene not in SEED_TABLES:
        return {}
    return {m: ["orca"] if m == "orca" else _with_seeds(scene, m) for m in available_methods(scene)}


def extension_seed_names(scene: str) -> dict[str, list[str]]:
    """Every extension beyond the paper shipped for ``scene`` -> its shipped runs, seed 0 first.

    Keyed by the row name it takes in the seed tables (``naming.extension_row``), after the paper's
    methods; only the scenes with seed tables have them.
    """
    if scene not in SEED_TABLES:
        return {}
    return {extension_row(base): _with_seeds(scene, base) for base in extension_bases(scene)}


def ablation_names(scene: str) -> list[str]:
    """The shipped ablation networks of ``scene``, in ``ABLATIONS`` order."""
    if scene not in ABLATION_TABLES:
        return []
    return [n for n in ABLATIONS if checkpoint_path(scene, n).exists()]


def ablation_seed_names(scene: str) -> dict[str, list[str]]:
    """Every shipped ablation network of ``scene`` -> its shipped runs (``<ablation>_seed<k>``)."""
    return {name: _with_seeds(scene, name) for name in ablation_names(scene)}


def run_budget(scene: str, label: str) -> dict[str, Any]:
    """``BUDGET_FIELDS`` of a table row (``-`` for ORCA or a checkpoint without shipped logs)."""
    name = label.split(" (")[0]
    try:
        summary = training_summary(TRANSFER_FROM.get(scene, scene), name)
    except FileNotFoundError:
        return dict.fromkeys(BUDGET_FIELDS, "-")
    return {
        "train_episodes": summary["episodes"],
        "env_steps": summary["env_steps"],
        "updates": summary["updates"],
        "wall_min": f"{summary['wall_min']:.1f}",
    }
