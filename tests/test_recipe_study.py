import json

import pytest

from mibe_lab.train import recipe_study as rs


def test_every_run_spells_out_the_whole_recipe():
    assert (
        len(rs.PLAN)
        == len(set(rs.PLAN))
        == 2 * len(rs.SINGLE)
        + 2 * len(rs.COMBINED)
        + len(rs.DENSE_VARIANTS)
        + len(rs.DENSE_SECOND_SEED)
        + 4 * len(rs.LONGER_WINDOW)
        + 2 * len(rs.SECOND_COMBINED)
    )
    assert set(rs.DENSE_SECOND_SEED) <= set(rs.DENSE_VARIANTS)
    for spec in rs.PLAN:
        keys = [item.split("=")[0] for item in spec.overrides]
        assert keys == list(rs.BASE) and spec.method == "mibe" and spec.episodes == 4000
    window_lr = rs.variant_spec("window+lr3e-4", seed=1)
    assert 'train.memory="window"' in window_lr.overrides and "train.lr=0.0003" in window_lr.overrides
    assert rs.variant_of(window_lr.name) == "window+lr3e-4" and window_lr.seed == 1


def test_bad_variants_are_named():
    with pytest.raises(ValueError, match="unknown variant 'fast'"):
        rs.variant_spec("fast")
    with pytest.raises(ValueError, match=r"unknown recipe factors \['train.gamma'\]"):
        rs.recipe_overrides({"train.gamma": 0.5})


def _score(variant, seed, outcomes, times):
    n, wins = len(outcomes), outcomes.count("success")
    done = [t for o, t in zip(outcomes, times, strict=True) if o == "success"]
    return {
        "scene": "general_dense",
        "variant": variant,
        "seed": seed,
        "outcomes": outcomes,
        "times": times,
        "success_rate": wins / n,
        "nav_time": sum(done) / max(1, wins),
        "safe_rate": 0.99,
        "best_val_success": 1.0,
        "updates": 10,
        "wall_s": 60.0,
        "train_episodes": 4000,
    }


def test_pooling_ranking_and_report(tmp_path):
    runs = {
        ("base", 0): (["success", "collision"], [10.0, 3.0]),
        ("base", 1): (["success", "success"], [12.0, 14.0]),
        ("huber", 0): (["success", "success"], [11.0, 11.0]),
    }
    for (variant, seed), (outcomes, times) in runs.items():
        folder = tmp_path / "recipe_study" / f"general_dense_mibe_{variant}_s{seed}_{seed}"
        folder.mkdir(parents=True)
        (folder / "score.json").write_text(json.dumps(_score(variant, seed, outcomes, times)))
    groups = rs.load_scores(tmp_path)
    base = rs.summarize(groups[("general_dense", "base")])
    assert base["episodes"] == 4 and base["success"] == 0.75 and base["nav_time"] == 12.0
    assert base["success_ci"][0] < 0.75 < base["success_ci"][1]
    summary = {v: rs.summarize(s) for (_, v), s in groups.items()}
    assert rs.rank(summary) == ["huber", "base"]
    text = rs.report(tmp_path)
    assert text.index("| 1 | huber |") < text.index("| 2 | base |") and "Not finished yet" in text


def test_a_shipped_score_is_not_trained_again(tmp_path):
    spec = rs.variant_spec("centre")
    assert rs.shipped_score(spec, tmp_path) is None
    folder = tmp_path / "recipe_study" / spec.folder(rs.RUNS).name
    folder.mkdir(parents=True)
    (folder / "score.json").write_text("{}")
    assert rs.shipped_score(spec, tmp_path) == folder
