import json

import pytest

from mibe_lab.config import ExperimentConfig, RewardConfig
from mibe_lab.train import direction_study as ds
from mibe_lab.train.plan import CONFIG_SECTIONS


def test_each_variant_is_a_reward_switch_on_the_campaign_recipe():
    assert len(ds.STAGE_ONE) == len(set(ds.STAGE_ONE)) == len(ds.VARIANTS) * len(ds.SEEDS)
    for spec in ds.STAGE_ONE:
        assert spec.method == "mibe" and spec.episodes == 4000 and spec.scene == "general_dense"
        assert all(item.startswith("reward.") for item in spec.overrides)
        reward = spec.config().reward
        assert isinstance(reward, RewardConfig) and reward.kind == "mibe"
    both = ds.variant_spec("unit+progress", seed=1).config().reward
    assert (both.attraction, both.direction_form, both.zeta) == ("unit", "progress", 0.1)
    assert ds.variant_spec("zeta0.025").config().reward.zeta == 0.025
    assert ds.variant_spec("paper").config().reward == RewardConfig()


def test_the_reference_is_the_shipped_campaign_recipe_on_a_shorter_budget():
    shipped = json.loads((ds.settings.DATA_DIR / "checkpoints" / "general_dense" / "mibe.json").read_text())
    shipped = ExperimentConfig.from_dict({k: shipped[k] for k in CONFIG_SECTIONS})
    paper = ds.variant_spec("paper").config()
    assert (paper.env, paper.reward, paper.net, paper.plan) == (
        shipped.env,
        shipped.reward,
        shipped.net,
        shipped.plan,
    )
    budget = {"episodes", *ds.settings.FAST_TRAIN}  # fast mode shrinks the whole budget
    differ = {
        f for f in paper.train.__dataclass_fields__ if getattr(paper.train, f) != getattr(shipped.train, f)
    }
    assert differ <= budget and paper.train.episodes == 4000
    assert ds.variant_of(ds.variant_spec("zeta0.05", seed=1).name) == "zeta0.05"
    assert ds.extension_name("unit+progress") == "mibe_unit_progress"
    assert ds.extension_name("zeta0.05") == "mibe_zeta005"
    with pytest.raises(ValueError, match="unknown direction variant 'fast'"):
        ds.variant_spec("fast")


def _ship(root, scene, variant, seed, outcomes, times):
    folder = root / ds.FOLDER / f"{scene}_mibe_dir_{variant}_s{seed}"
    folder.mkdir(parents=True)
    wins = [t for o, t in zip(outcomes, times, strict=True) if o == "success"]
    score = {
        "scene": scene,
        "variant": variant,
        "seed": seed,
        "outcomes": outcomes,
        "times": times,
        "min_separations": [0.3] * len(outcomes),
        "success_rate": len(wins) / len(outcomes),
        "nav_time": sum(wins) / max(1, len(wins)),
        "safe_rate": 0.99,
        "mean_speed": 0.8,
        "slow_fraction": 0.1,
        "path_ratio": 1.1,
        "best_val_success": 1.0,
        "updates": 10,
        "wall_s": 60.0,
        "train_episodes": 4000,
    }
    (folder / "score.json").write_text(json.dumps(score))


def test_stage_two_and_the_choice_follow_the_fixed_rule(tmp_path):
    assert ds.stage_two(tmp_path) == () and ds.plan(tmp_path) == ds.STAGE_ONE
    assert ds.extension_plan(tmp_path) == ()
    # stage 1: progress and unit solve everything, progress faster; the paper loses one crowd
    quality = {"progress": (1.0, 10.0), "unit": (1.0, 11.0), "paper": (0.5, 9.0)}
    for variant in ds.VARIANTS:
        win, time = quality.get(variant, (0.5, 12.0))
        for seed in ds.SEEDS:
            outcomes = ["success", "success" if win == 1.0 else "collision"]
            _ship(tmp_path, "general_dense", variant, seed, outcomes, [time, time])
    assert ds.stage_two(tmp_path) == ("progress", "unit", "paper")
    dense = [s for s in ds.plan(tmp_path) if s.scene == "dense"]
    assert [(ds.variant_of(s.name), s.seed) for s in dense] == [
        (v, s) for s in ds.SEEDS for v in ("progress", "unit", "paper")
    ]
    assert ds.chosen(tmp_path) is None
    # dense: every variant solves every crowd; the paper is fastest but is only the reference
    for variant, time in (("progress", 15.0), ("unit", 12.0)):
        for seed in ds.SEEDS:
            _ship(tmp_path, "dense", variant, seed, ["success", "success"], [time, time])
    assert ds.chosen(tmp_path) == "unit"  # the reference's runs cannot change the candidates' order
    for seed in ds.SEEDS:
        _ship(tmp_path, "dense", "paper", seed, ["success", "success"], [8.0, 8.0])
    # pooled time: progress (10 + 15) / 2 = 12.5, unit (11 + 12) / 2 = 11.5; the paper is never chosen
    assert ds.chosen(tmp_path) == "unit"
    text = ds.report(tmp_path)
    assert "Chosen for the campaign's protocol: `unit` (method name `mibe_unit`)" in text
    assert "| 1 | paper |" in text.split("## dense")[1] and "Not finished yet" not in text
    extension = ds.extension_plan(tmp_path)
    assert [(s.scene, s.name, s.seed) for s in extension] == [
        (scene, name, seed)
        for seed, name in ((0, "mibe_unit"), (1, "mibe_unit_seed1"), (2, "mibe_unit_seed2"))
        for scene in ("general_dense", "dense")
    ]
    assert all(s.episodes == 10_000 and s.method == "mibe" for s in extension)
    assert extension[0].overrides == ('reward.attraction="unit"',)


def test_a_shipped_score_is_not_trained_again(tmp_path):
    spec = ds.variant_spec("unit")
    assert ds.shipped_score(spec, tmp_path) is None
    _ship(tmp_path, "general_dense", "unit", 0, ["success"], [9.0])
    assert ds.shipped_score(spec, tmp_path) == tmp_path / ds.FOLDER / spec.folder(ds.RUNS).name
