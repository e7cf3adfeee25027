import json
from pathlib import Path

import pytest

from mibe_lab.config import REWARD_KINDS
from mibe_lab.naming import ABLATIONS, ablation_name
from mibe_lab.train.methods import default_config
from mibe_lab.train.plan import DONE, PLAN, PROTOCOL_EPISODES, RunSpec, run_one, select, shipped_checkpoint


def test_ablation_switches_reach_the_config():
    for name, (multi, kind) in ABLATIONS.items():
        config = default_config("mibe", "dense", multi_interaction=multi, reward_kind=kind)
        assert (config.net.multi_interaction, config.reward.kind) == (multi, kind)
        assert ablation_name(multi, kind) == name
    assert default_config("mibe").reward.kind == "mibe" and default_config("mibe").net.multi_interaction


def test_ablation_switches_are_checked():
    with pytest.raises(ValueError, match="apply to mibe only"):
        default_config("sarl", reward_kind="mibe_position")
    with pytest.raises(ValueError, match="no ablation network"):
        default_config("mibe", reward_kind="crowdnav")
    assert "crowdnav" in REWARD_KINDS  # a valid reward, but not one of MIBE's ablations


def test_plan_is_the_equal_experience_campaign():
    names = [(s.scene, s.name) for s in PLAN]
    assert len(names) == len(set(names)) == 54
    for scene in ("general_dense", "dense"):
        for name in [*ABLATIONS, "cadrl", "lstm_rl", "sarl", "rgl", "sg_dqn"]:
            for seed, shipped in ((0, name), (1, f"{name}_seed1"), (2, f"{name}_seed2")):
                assert (scene, shipped) in names
                assert next(s for s in PLAN if (s.scene, s.name) == (scene, shipped)).seed == seed
    assert {s.episodes for s in PLAN} == {PROTOCOL_EPISODES} == {10_000}
    assert all(s.seed == 0 for s in PLAN[:18])  # seed 0 of everything first
    configs = {(s.scene, s.name): s.config() for s in PLAN}
    assert {c.train.episodes for c in configs.values()} == {10_000}
    assert not configs[("dense", "mibe_plain_position_seed2")].net.multi_interaction
    assert configs[("dense", "mibe_plain_position_seed2")].reward.kind == "mibe_position"
    assert configs[("general_dense", "sg_dqn_seed1")].seed == 1


def test_run_spec_arguments():
    spec = RunSpec("dense", "mibe_plain_position", 4000)
    args = spec.train_args(Path("runs"))
    assert spec.method == "mibe"
    assert args[args.index("--reward-kind") + 1] == "mibe_position" and "--no-multi-interaction" in args
    assert args[args.index("--episodes") + 1] == "4000" and "--max-minutes" not in args
    seed = RunSpec("general_dense", "sg_dqn_seed2", seed=2)
    seed_args = seed.train_args(Path("r"))
    assert seed.method == "sg_dqn" and seed_args[seed_args.index("--seed") + 1] == "2"
    assert "--reward-kind" not in seed_args and "--set" not in seed_args
    variant = RunSpec(
        "general_dense", "mibe_centre", 40, overrides=("reward.apf_distance=centre",), learner="mibe"
    )
    assert variant.method == "mibe" and variant.train_args(Path("r"))[-2:] == [
        "--set",
        "reward.apf_distance=centre",
    ]
    with pytest.raises(ValueError, match="episodes=0"):
        RunSpec("dense", "sarl", 0)


def test_select_keeps_the_given_order_and_names_bad_runs():
    runs = Path("runs")
    picked = select(PLAN, runs, ["dense_sarl_s0", "general_dense_cadrl_s0"])
    assert [s.folder(runs).name for s in picked] == ["dense_sarl_s0", "general_dense_cadrl_s0"]
    with pytest.raises(ValueError, match="not in the plan"):
        select(PLAN, runs, ["dense_nope_s0"])


def test_run_one_trains_ships_and_then_skips(tmp_path, monkeypatch):
    from mibe_lab import settings

    monkeypatch.setenv("MIBE_LAB_FAST", "1")  # the training subprocess runs the smoke budget
    monkeypatch.setattr(settings, "FAST", True)  # and the plan entry means that budget here too
    spec = RunSpec("general_dense", "mibe_plain_position", 30)
    data = tmp_path / "data"
    target = run_one(spec, tmp_path / "runs", log=lambda m: None, data_dir=data)
    assert target == data / "checkpoints/general_dense/mibe_plain_position.pt" and target.exists()
    shipped = json.loads((data / "checkpoints/general_dense/mibe_plain_position.json").read_text())
    assert shipped["net"]["multi_interaction"] is False and shipped["reward"]["kind"] == "mibe_position"
    assert (spec.folder(tmp_path / "runs") / DONE).exists()
    messages = []
    assert run_one(spec, tmp_path / "runs", log=messages.append, data_dir=data) == target
    assert messages and messages[0].startswith("skip")
    # a new checkout has no run folders, only data/: the plan stamp says the run is shipped
    assert shipped["plan_entry"] == {"episodes": 30, "seed": 0, "overrides": []}
    # the stamp sits beside the config: the shipped config still loads, tree search and all
    from mibe_lab.config import ExperimentConfig

    config = ExperimentConfig.from_dict(
        {k: shipped[k] for k in ("method", "seed", "env", "reward", "net", "plan", "train")}
    )
    assert config.plan.depth >= 1 and config.plan.width >= 1
    messages = []
    assert run_one(spec, tmp_path / "fresh_runs", log=messages.append, data_dir=data) == target
    assert messages[0].startswith("skip") and not (tmp_path / "fresh_runs").exists()
    # nor once the package's recipe for the entry has changed (a new default retrains it)
    import dataclasses

    from mibe_lab.train import methods

    real = methods.default_config

    def changed(*args, **kwargs):
        config = real(*args, **kwargs)
        return dataclasses.replace(config, train=dataclasses.replace(config.train, lr=5e-4))

    monkeypatch.setattr(methods, "default_config", changed)
    assert shipped_checkpoint(spec, data) is None
    # the run folder's marker no longer counts either: a clear error names the field, and the
    # user's folder is left as it is (regression: a stale marker skipped the run silently)
    with pytest.raises(ValueError, match=r"another recipe.*train\.lr"):
        run_one(spec, tmp_path / "runs", log=lambda m: None, data_dir=data)
    assert (spec.folder(tmp_path / "runs") / DONE).exists()
    monkeypatch.setattr(methods, "default_config", real)
    assert shipped_checkpoint(spec, data) == target
    # an entry of another budget is not the shipped one
    assert shipped_checkpoint(RunSpec("general_dense", "mibe_plain_position", 40), data) is None
    # nor is a checkpoint shipped before the plan stamped its entries
    old = data / "checkpoints/general_dense/mibe_plain_position.json"
    old.write_text(json.dumps({k: v for k, v in json.loads(old.read_text()).items() if k != "plan_entry"}))
    assert shipped_checkpoint(spec, data) is None


def test_method_of_shipped_names():
    from mibe_lab.naming import method_of, shipped_base

    assert [method_of(n) for n in ("mibe_plain_position", "mibe_seed2", "sg_dqn_seed1", "sarl")] == [
        "mibe",
        "mibe",
        "sg_dqn",
        "sarl",
    ]
    assert shipped_base("mibe_position_seed1") == "mibe_position"


def test_the_plan_ships_into_the_data_root(tmp_path, monkeypatch):
    """The plan ships into settings.DATA_DIR (data/, or MIBE_LAB_DATA's root), which the tables read."""
    from mibe_lab import settings
    from mibe_lab.train import plan as retrain

    monkeypatch.setattr(settings, "DATA_DIR", tmp_path / "mine")
    spec = RunSpec("general_dense", "sarl", 30)
    seen = []
    retrain.retrain(
        tmp_path / "runs",
        jobs=1,
        plan=(spec,),
        finish=lambda s, folder, data: seen.append(data) or folder,
        find_shipped=lambda s, data: tmp_path / "mine" / "x.pt" if data is None else None,
    )
    assert seen == []  # the default data root is DATA_DIR: found there, nothing ran
    target = tmp_path / "mine/checkpoints/general_dense/sarl.pt"
    assert shipped_checkpoint(spec, None) is None
    target.parent.mkdir(parents=True)
    target.write_bytes(b"")
    target.with_suffix(".json").write_text(
        json.dumps({**spec.config().to_dict(), "plan_entry": retrain.plan_stamp(spec)})
    )
    assert shipped_checkpoint(spec, None) == target


def test_data_root_from_the_environment(tmp_path):
    import subprocess
    import sys

    code = "from mibe_lab import settings; print(settings.DATA_DIR)"
    (tmp_path / "good" / "checkpoints").mkdir(parents=True)
    env = {"MIBE_LAB_DATA": str(tmp_path / "good"), "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == str((tmp_path / "good").resolve())
    env["MIBE_LAB_DATA"] = str(tmp_path / "missing")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode != 0 and "has no checkpoints/ folder" in out.stderr
    assert "missing" in out.stderr


def test_status_says_where_each_run_stands(tmp_path, capsys):
    from mibe_lab.train.status import print_status, status

    runs = tmp_path / "runs"
    plan = (
        RunSpec("general_dense", "cadrl", 40),
        RunSpec("general_dense", "sarl", 40),
        RunSpec("dense", "cadrl", 40),
        RunSpec("dense", "sarl", 40),
    )
    shipped_path = tmp_path / "data/checkpoints/general_dense/cadrl.pt"
    partial = plan[1].folder(runs)
    partial.mkdir(parents=True)
    (partial / "train_log.csv").write_text(
        "episode,env_steps,updates,outcome,time,return,loss,epsilon,wall_s\n"
        "1,40,0,timeout,25.0,-0.1,0.0,0.5,3.0\n"
        "17,700,90,success,11.0,0.4,0.01,0.5,120.0\n"
    )
    other = plan[3].folder(runs)
    other.mkdir(parents=True)
    (other / DONE).write_text("somewhere.pt")
    stored = plan[3].config().to_dict()
    stored["train"]["lr"] = 5e-4
    (other / "config.json").write_text(json.dumps(stored))

    def find(spec, data_dir):
        return shipped_path if spec == plan[0] else None

    half_written = plan[2].folder(runs)
    half_written.mkdir(parents=True)
    (half_written / "train_log.csv").write_text("episode,wall_s\n")  # header only: nothing yet
    (partial / "train_log.csv").write_text((partial / "train_log.csv").read_text() + "18,")
    rows = status(plan, runs, find_shipped=find)
    assert [r["state"] for r in rows] == ["shipped", "partial", "pending", "other recipe"]
    assert rows[0]["episodes"] == 40 and rows[0]["checkpoint"] == str(shipped_path)
    assert rows[1]["episodes"] == 17 and rows[1]["of"] == 40 and rows[1]["wall_min"] == 2.0
    assert rows[2]["episodes"] == 0 and rows[2]["wall_min"] is None
    print_status(rows)
    out = capsys.readouterr().out
    assert "general_dense_sarl_s0" in out and "17/40" in out
    assert out.strip().endswith("1 shipped, 1 partial, 1 pending, 1 other recipe of 4 runs")


def test_each_log_line_of_the_pool_is_one_write(tmp_path, monkeypatch):
    """Runs log from threads side by side: a message and its newline must not be two writes."""
    import sys

    from mibe_lab.train import plan as retrain

    writes = []

    class Recorder:
        def write(self, text):
            writes.append(text)

        def flush(self):
            pass

    def fake_run_one(spec, runs, log, **kwargs):
        log(f"start {spec.name}")
        return tmp_path / f"{spec.name}.pt"

    monkeypatch.setattr(retrain, "run_one", fake_run_one)
    monkeypatch.setattr(sys, "stdout", Recorder())
    specs = tuple(RunSpec("general_dense", name, 30) for name in ("sarl", "cadrl"))
    retrain.retrain(tmp_path / "runs", jobs=2, plan=specs)
    assert sorted(w for w in writes if w.strip()) == ["start cadrl\n", "start sarl\n"]
