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


def test_a_stored_breakdown_is_reused_for_the_same_weights(tmp_path, monkeypatch):
    from mibe_lab.results import shield_diagnosis

    calls = []

    def counted(policy, config, episodes, **kwargs):
        calls.append(episodes)
        return [{"cause": CAUSES[0]}, {"cause": CAUSES[2]}, {"cause": CAUSES[0]}]

    monkeypatch.setattr(shield_diagnosis, "diagnose", counted)
    setting = ShieldConfig(horizon_steps=6, fallback="latest")
    row = shield_diagnosis.store_breakdown("general_dense", "sarl", setting, 20, tmp_path)
    assert [row[c] for c in CAUSES] == ["2", "0", "1"] and row["setting"] == setting.label
    assert shield_diagnosis.store_breakdown("general_dense", "sarl", setting, 20, tmp_path) == row
    assert calls == [20]  # the second call read it back
    shield_diagnosis.store_breakdown("general_dense", "sarl", ShieldConfig(), 20, tmp_path)
    assert len(shield_diagnosis.read_diagnosis(tmp_path)) == 2 and calls == [20, 20]
    text = shield_diagnosis.diagnosis_markdown(tmp_path)
    assert (
        text.count("**general_dense**") == 2 and "| sarl | 3 | 2 | 0 | 1 |" in text and "| all | 3 |" in text
    )


def test_a_learned_crowd_model_is_the_q_method_s_own_or_mibe_drl_s():
    from mibe_lab.naming import checkpoint_path
    from mibe_lab.results.shield_diagnosis import crowd_model

    learned = ShieldConfig(prediction="learned")
    assert crowd_model("general_dense", "sarl", ShieldConfig()) is None  # constant velocity
    assert crowd_model("general_dense", "sg_dqn", learned) is None  # Shielded takes its own
    borrowed = crowd_model("general_dense", "sarl", learned)
    mibe = make_policy(
        "mibe", scenario_config("general_dense"), checkpoint=checkpoint_path("general_dense", "mibe")
    )
    for mine, theirs in zip(
        borrowed.state_dict().values(), mibe.predictor.state_dict().values(), strict=True
    ):
        assert np.array_equal(mine.numpy(), theirs.numpy())
    config = scenario_config("general_dense")
    sarl = make_policy("sarl", config, checkpoint=checkpoint_path("general_dense", "sarl"))
    shielded = Shielded(sarl, config, learned, predictor=borrowed)  # a value method with a crowd model
    plain = Shielded(sarl, config, ShieldConfig())
    learned_runs = run_episodes(shielded, config, 3, phase="val")
    plain_runs = run_episodes(plain, config, 3, phase="val")
    assert shielded.predictor is borrowed and plain.predictor is None
    assert not np.array_equal(shielded.last_clearance, plain.last_clearance)  # another crowd model
    assert len(learned_runs.outcome) == len(plain_runs.outcome) == 3
