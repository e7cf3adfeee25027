"""One name per concept: method and scene lists are defined once and every registry agrees."""

from mibe_lab import config
from mibe_lab.nets import NETWORKS
from mibe_lab.policies import METHODS
from mibe_lab.results.files import SCENES, TABLE_NAMES
from mibe_lab.train.methods import IMITATION, LEARNED_METHODS, REWARD_OF


def test_method_names_come_from_config():
    assert METHODS is config.METHODS and LEARNED_METHODS is config.LEARNED_METHODS
    assert METHODS == ("orca", "cadrl", "lstm_rl", "sarl", "rgl", "sg_dqn", "mibe")
    assert tuple(NETWORKS) == LEARNED_METHODS == tuple(REWARD_OF) == tuple(IMITATION)


def test_scene_names_come_from_config():
    assert SCENES is config.SCENARIOS and set(config.PRESETS) == set(SCENES) == set(TABLE_NAMES)


def test_a_run_has_one_name_and_one_folder_layout(tmp_path):
    from mibe_lab import naming

    assert naming.run_name("mibe", 0) == "mibe" and naming.run_name("mibe_plain", 2) == "mibe_plain_seed2"
    for name in ("sg_dqn", "mibe_position_seed1", "mibe_dir_unit+progress_seed1", "orca"):
        base, seed = naming.shipped_base(name), naming.seed_of(name)
        assert naming.run_name(base, seed) == name and naming.is_seed_copy(name) == (seed != 0)
    assert naming.method_of("mibe_plain_position_seed2") == "mibe" and naming.method_of("rgl_seed1") == "rgl"
    assert naming.ablation_name(False, "mibe_position") == "mibe_plain_position"
    assert (
        naming.checkpoint_path("dense", "sarl_seed1", tmp_path)
        == tmp_path / "checkpoints/dense/sarl_seed1.pt"
    )
    assert (
        naming.shipped_file("dense", "sarl", "val", tmp_path)
        == tmp_path / "checkpoints/dense/sarl_val_log.csv"
    )
    (tmp_path / "checkpoints/dense").mkdir(parents=True)
    for stem in ("sarl", "sarl_seed1"):
        (tmp_path / "checkpoints/dense" / f"{stem}.pt").touch()
    assert naming.shipped_names("dense", tmp_path) == ["sarl", "sarl_seed1"]
    assert naming.shipped_names("general_dense", tmp_path) == []


def test_bad_names_and_kinds_are_named():
    import pytest

    from mibe_lab import naming

    with pytest.raises(ValueError, match=r"seed=-1; must be an int >= 0"):
        naming.run_name("mibe", -1)
    with pytest.raises(
        ValueError, match=r"kind='weights'; allowed: \['checkpoint', 'config', 'train', 'val'\]"
    ):
        naming.shipped_file("dense", "mibe", "weights")
    with pytest.raises(ValueError, match="no ablation network has multi_interaction=False"):
        naming.ablation_name(False, "crowdnav")


def test_print_config_shows_the_full_effective_config(capsys, tmp_path):
    import json

    from mibe_lab.cli import main
    from mibe_lab.train.methods import run_config

    args = ["train", "--method", "sarl", "--scenario", "dense", "--seed", "1", "--out", str(tmp_path / "r")]
    assert main([*args, "--set", "train.lr=3e-4", "--print-config"]) == 0
    printed = json.loads(capsys.readouterr().out)
    expected = run_config("sarl", "dense", 1, set_items=["train.lr=3e-4"])
    assert printed == json.loads(expected.to_json()) and printed["train"]["lr"] == 3e-4
    assert not (tmp_path / "r").exists()


def test_the_campaign_s_names_leave_out_the_extensions(tmp_path):
    from mibe_lab import naming

    folder = naming.checkpoints_dir("general_dense", tmp_path)
    folder.mkdir(parents=True)
    for name in (
        "mibe",
        "mibe_seed1",
        "mibe_plain_position_seed2",
        "sarl",
        "mibe_zeta0025",
        "mibe_zeta0025_seed1",
    ):
        (folder / f"{name}.pt").write_bytes(b"")
    assert naming.campaign_names("general_dense", tmp_path) == [
        "mibe",
        "mibe_plain_position_seed2",
        "mibe_seed1",
        "sarl",
    ]
    assert naming.is_campaign_name("rgl_seed2") and not naming.is_campaign_name("mibe_zeta0025")
    assert naming.method_of("mibe_zeta0025") == "mibe"  # still MIBE-DRL's network, beside the campaign


def test_an_extension_counts_once_its_seed_0_has_shipped(tmp_path):
    from mibe_lab import naming

    folder = naming.checkpoints_dir("dense", tmp_path)
    folder.mkdir(parents=True)
    for name in ("mibe", "mibe_zeta0025_seed1", "mibe_progress", "mibe_progress_seed2"):
        (folder / f"{name}.pt").write_bytes(b"")
    assert naming.extension_bases("dense", tmp_path) == ["mibe_progress"]  # zeta0025 lacks seed 0
    assert naming.extension_bases("general_dense", tmp_path) == []  # nothing shipped there
    assert naming.extension_row("mibe_progress") == "mibe_progress (extension)"
