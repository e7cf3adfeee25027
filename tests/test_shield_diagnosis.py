"""The diagnosis finds exactly the collisions an evaluation counts, each with one cause."""

from __future__ import annotations

import numpy as np

from mibe_lab.config import ShieldConfig, scenario_config
from mibe_lab.evaluate import run_episodes
from mibe_lab.policies import make_policy
from mibe_lab.policies.shield import TIERS, Shielded
from mibe_lab.results.shield_diagnosis import CAUSES, breakdown, diagnose


def test_every_collision_under_the_shield_is_found_once_with_a_cause():
    config = scenario_config("general_dense")

    def shielded():
        return Shielded(make_policy("orca", config), config, ShieldConfig(horizon_steps=2))

    rows = diagnose(shielded(), config, 60)
    records = run_episodes(shielded(), config, 60, phase="val")
    assert len(rows) >= 3  # ORCA, shielded, still collides on these crowds: the test has cases
    assert sorted(r["episode"] for r in rows) == list(np.flatnonzero(records.outcome == "collision"))
    assert sum(breakdown(rows).values()) == len(rows) and set(breakdown(rows)) == set(CAUSES)
    for r in rows:
        assert r["actual"] < 0 and len(r["tiers"]) <= 2 and set(r["tiers"]) <= set(TIERS)
        assert (r["cause"] == "no safe candidate") == ("fallback" in r["tiers"])
