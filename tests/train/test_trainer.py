"""Smoke trainings, determinism and resume (small budgets; CI runs them)."""

import json

import numpy as np
import pytest
import torch

from mibe_lab.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from mibe_lab.train.methods import LEARNED_METHODS, default_config
from mibe_lab.train.trainer import Trainer

SMALL = dict(
    episodes=12,
    num_envs=4,
    warmup_transitions=64,
    batch_size=16,
    eval_interval=12,
    val_episodes=4,
    checkpoint_interval=6,
    imitation_episodes=8,
    imitation_epochs=1,
    target_update=20,
    replay_size=5000,
)


def _trainer(method, out, **kw):
    config = default_config(method, "general_dense", seed=0, **{**SMALL, **kw})
    return Trainer(config, out, progress=False)


@pytest.mark.parametrize("method", LEARNED_METHODS)
def test_smoke_training_every_method(method, tmp_path):
    summary = _trainer(method, tmp_path / method).train()
    assert summary["episodes"] >= 12 and summary["updates"] > 0
    run = tmp_path / method
    for name in ("config.json", "train_log.csv", "val_log.csv", "last.pt", "best.pt"):
        assert (run / name).exists(), name
    assert not (run / "learning_curve.png").exists()  # training draws nothing; the CLI does
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["method"] == method and "git_commit" in cfg and "package_version" in cfg
    data = load_checkpoint(run / "last.pt", method=method)
    assert data["counters"]["episodes"] == summary["episodes"]
    validated = [r.split(",")[0] for r in (run / "val_log.csv").read_text().splitlines()[1:]]
    assert len(validated) == len(set(validated)), "the same weights were validated twice"


def test_train_twice_same_seed_identical_weights(tmp_path):
    a = _trainer("mibe", tmp_path / "a")
    a.train()
    b = _trainer("mibe", tmp_path / "b")
    b.train()
    for (ka, va), (kb, vb) in zip(a.net.state_dict().items(), b.net.state_dict().items(), strict=True):
        assert ka == kb and torch.equal(va, vb), ka


def test_resume_continues_counters(tmp_path):
    out = tmp_path / "run"
    first = _trainer("sg_dqn", out, episodes=6)
    first.train()
    episodes, updates = first.counters["episodes"], first.counters["updates"]
    config = default_config("sg_dqn", "general_dense", seed=0, **{**SMALL, "episodes": 14})
    with pytest.raises(ValueError, match="already holds a run"):
        Trainer(config, out, progress=False)
    resumed = Trainer(config, out, resume=True, progress=False)
    assert resumed.counters["episodes"] == episodes and resumed.counters["updates"] == updates
    assert resumed.config.train.episodes == 14  # the longer budget replaces the stored one
    summary = resumed.train()
    assert summary["episodes"] >= 14 and summary["updates"] > updates
    rows = (out / "train_log.csv").read_text().strip().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == list(range(1, len(rows) + 1))


def test_resume_refuses_a_changed_recipe(tmp_path):
    out = tmp_path / "run"
    _trainer("sg_dqn", out, episodes=6).train()
    changed = default_config("sg_dqn", "general_dense", seed=0, **{**SMALL, "episodes": 8, "lr": 1e-4})
    with pytest.raises(ValueError, match=r"different train\.lr"):
        Trainer(changed, out, resume=True, progress=False)
    other_scene = default_config("sg_dqn", "dense", seed=0, **{**SMALL, "episodes": 8})
    with pytest.raises(ValueError, match=r"env\.num_square_humans"):
        Trainer(other_scene, out, resume=True, progress=False)


def test_corrupt_and_mismatched_checkpoints(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="corrupt"):
        load_checkpoint(bad)
    with pytest.raises(CheckpointError, match="does not exist"):
        load_checkpoint(tmp_path / "missing.pt")
    save_checkpoint(tmp_path / "x.pt", {"config": "{}", "method": "sarl", "model": {}})
    with pytest.raises(CheckpointError, match="holds method 'sarl', not 'mibe'"):
        load_checkpoint(tmp_path / "x.pt", method="mibe")
    torch.save({"format": "other"}, tmp_path / "y.pt")
    with pytest.raises(CheckpointError, match="format"):
        load_checkpoint(tmp_path / "y.pt")


def test_loss_falls_on_fixed_batch(tmp_path):
    t = _trainer("mibe", tmp_path / "fixed")
    rng = np.random.default_rng(0)
    from mibe_lab.sim.crowd import CrowdSim

    sim = CrowdSim(t.config.env, 32)
    sim.reset(np.arange(32))
    windows = [(sim.robot.copy(), sim.humans.copy())]
    for _ in range(t.history):
        sim.step(rng.uniform(-1, 1, (32, 2)))
        windows.append((sim.robot.copy(), sim.humans.copy()))
    robot = np.stack([w[0] for w in windows], 1).astype(np.float32)
    humans = np.stack([w[1] for w in windows], 1).astype(np.float32)
    from mibe_lab.train.replay import Batch

    batch = Batch(
        robot,
        humans,
        rng.integers(0, 81, 32),
        rng.uniform(-0.3, 0.3, 32).astype(np.float32),
        np.ones(32, bool),
    )
    losses = []
    for _ in range(200):
        loss = t.td_loss(batch)
        t.optimizer.zero_grad()
        loss.backward()
        t.optimizer.step()
        losses.append(float(loss))
    assert losses[-1] < losses[0] / 5


def test_ship_run_small_checkpoint_loads_as_policy(tmp_path):
    from mibe_lab.config import GENERAL_DENSE
    from mibe_lab.evaluate import run_episodes
    from mibe_lab.policies import make_policy
    from mibe_lab.train.ship import ship_run

    run = tmp_path / "run"
    _trainer("mibe", run, episodes=4, eval_interval=4).train()
    shipped = ship_run(run, "general_dense", "mibe", data_dir=tmp_path / "data")
    assert shipped.stat().st_size < (run / "best.pt").stat().st_size / 2
    assert (tmp_path / "data/checkpoints/general_dense/mibe.json").exists()
    policy = make_policy("mibe", GENERAL_DENSE, checkpoint=shipped, planning_depth=2)
    rec = run_episodes(policy, GENERAL_DENSE, 2)
    assert set(rec.outcome) <= {"success", "collision", "timeout"}


def test_cli_resume_extends_the_run_with_its_own_config(tmp_path, monkeypatch, capsys):
    from mibe_lab import settings
    from mibe_lab.cli import main

    monkeypatch.setattr(settings, "FAST", True)  # smoke budget: 40 episodes
    out = tmp_path / "run"
    base = ["train", "--method", "sg_dqn", "--out", str(out), "--no-progress"]
    assert main([*base, "--episodes", "16", "--reward-kind", "mibe"]) == 2  # sg_dqn has no ablations
    assert "apply to mibe only" in capsys.readouterr().err
    assert main([*base, "--episodes", "16"]) == 0
    assert (out / "learning_curve.png").exists()
    assert main([*base, "--resume", "--episodes", "32"]) == 0
    data = load_checkpoint(out / "last.pt")
    assert data["counters"]["episodes"] >= 32
    stored = json.loads(data["config"])
    assert stored["train"]["episodes"] == 32 and stored["train"]["batch_size"] == 32  # fast recipe kept


def test_resuming_a_finished_run_does_not_validate_again(tmp_path):
    out = tmp_path / "run"
    _trainer("sg_dqn", out, episodes=6).train()
    rows = (out / "val_log.csv").read_text().splitlines()
    config = default_config("sg_dqn", "general_dense", seed=0, **{**SMALL, "episodes": 6})
    Trainer(config, out, resume=True, progress=False).train()
    assert (out / "val_log.csv").read_text().splitlines() == rows


def test_ship_drops_repeated_log_rows(tmp_path):
    from mibe_lab.train.ship import copy_log

    src = tmp_path / "val_log.csv"
    src.write_bytes(b"episode,success_rate\r\n10,0.5\r\n20,0.7\r\n20,0.7\r\n20,0.7\r\n")
    copy_log(src, tmp_path / "out.csv")
    assert (tmp_path / "out.csv").read_bytes() == b"episode,success_rate\r\n10,0.5\r\n20,0.7\r\n"


def test_shipped_train_logs_keep_every_kth_row_and_the_last(tmp_path):
    from mibe_lab.train.ship import copy_log

    src = tmp_path / "train_log.csv"
    src.write_text("episode,wall_s\n" + "".join(f"{k},{k / 10}\n" for k in range(1, 26)))
    copy_log(src, tmp_path / "out.csv", every=10)
    assert (tmp_path / "out.csv").read_text() == "episode,wall_s\n10,1.0\n20,2.0\n25,2.5\n"
    copy_log(src, tmp_path / "same.csv", every=1)
    assert (tmp_path / "same.csv").read_text() == src.read_text()
    with pytest.raises(ValueError, match="every=0; must be an int >= 1"):
        copy_log(src, tmp_path / "bad.csv", every=0)


@pytest.mark.parametrize(
    ("rule", "kept"),
    [("success_then_time", [True, False, True, False, True]), ("success", [True, False, False, False, True])],
)
def test_best_checkpoint_rule(tmp_path, monkeypatch, rule, kept):
    """Success first; ``success_then_time`` then keeps the shorter validation time among equal
    successes (``success`` keeps the first of them). A run with no success yet has no time."""
    from mibe_lab.train import trainer as trainer_module

    trainer = _trainer("cadrl", tmp_path / "run", checkpoint_select=rule)
    validations = iter(
        [(0.9, 13.0), (0.8, 11.0), (0.9, 12.0), (0.9, 12.5), (1.0, 14.0)]  # success, nav time
    )
    monkeypatch.setattr(trainer_module, "run_episodes", lambda *a, **k: None)
    monkeypatch.setattr(
        trainer_module,
        "compute_metrics",
        lambda records: dict(zip(("success_rate", "nav_time"), next(validations), strict=True)),
    )
    monkeypatch.setattr(trainer, "_log", lambda *args: None)
    saved = []
    monkeypatch.setattr(trainer, "save", lambda name: saved.append(name))
    for expect in kept:
        before = len(saved)
        trainer.validate()
        assert (len(saved) > before) == expect
    assert trainer.best_val == 1.0 and trainer.best_time == 14.0


def test_configs_written_before_the_rule_read_as_first_best():
    """A stored config without ``checkpoint_select`` was trained with the first-best rule."""
    from mibe_lab.config import ExperimentConfig

    stored = default_config("sarl", "general_dense", 0).to_dict()
    del stored["train"]["checkpoint_select"]
    assert ExperimentConfig.from_dict(stored).train.checkpoint_select == "success"
    assert default_config("sarl", "general_dense", 0).train.checkpoint_select == "success_then_time"
    with pytest.raises(ValueError, match="checkpoint_select='latest'"):
        default_config("sarl", "general_dense", 0, checkpoint_select="latest")
