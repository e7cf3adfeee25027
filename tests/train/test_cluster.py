"""The Ray backend (mibe_lab.train.cluster) against the local pool, on a local Ray with 2 CPUs."""

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import torch

ray = pytest.importorskip(
    "ray",
    reason="the Ray backend's tests need the cluster extra: pip install -e '.[cluster]' (make test does)",
)

from mibe_lab import settings  # noqa: E402 -- after the skip: cluster imports ray
from mibe_lab.cli import main  # noqa: E402
from mibe_lab.results.files import Job  # noqa: E402
from mibe_lab.results.reproduce import run_jobs  # noqa: E402
from mibe_lab.train import cluster  # noqa: E402
from mibe_lab.train.plan import DONE, RunSpec, retrain  # noqa: E402

PLAN = (
    RunSpec("general_dense", "cadrl", 20),
    RunSpec("general_dense", "sarl", 20),
    RunSpec("general_dense", "sarl_seed1", 20, seed=1),
)
"""Three tiny runs: fast mode checkpoints ``last.pt`` every 10 episodes."""


@pytest.fixture(scope="module")
def fast_mode():
    patch = pytest.MonkeyPatch()
    patch.setenv("MIBE_LAB_FAST", "1")  # the training subprocesses run the smoke budget
    patch.setattr(settings, "FAST", True)  # and the plan here expects it (read at import)
    patch.setenv("MIBE_LAB_THREADS", "1")
    yield
    patch.undo()


@pytest.fixture(scope="module")
def reference(tmp_path_factory, fast_mode):
    """The plan shipped by the local pool."""
    root = tmp_path_factory.mktemp("local")
    retrain(root / "runs", jobs=2, plan=PLAN, data_dir=root / "data")
    return root / "data"


@pytest.fixture(scope="module")
def local_ray(fast_mode):
    try:
        ray.init(address="local", num_cpus=2, include_dashboard=False)
    except Exception as error:  # no shared memory, no free ports, a sandbox without sockets ...
        pytest.skip(f"a local Ray cannot start on this machine: {type(error).__name__}: {error}")
    yield
    ray.shutdown()


def shipped(data: Path, spec: RunSpec) -> Path:
    return data / "checkpoints" / spec.scene / f"{spec.name}.pt"


def assert_same_weights(a: Path, b: Path) -> None:
    one, two = (torch.load(p, map_location="cpu", weights_only=True) for p in (a, b))
    for part in ("model", "predictor"):
        assert (one.get(part) is None) == (two.get(part) is None), part
        for key, tensor in (one.get(part) or {}).items():
            assert torch.equal(tensor, two[part][key]), f"{a.name}: {part}.{key} differs"
    assert one["best_val"] == two["best_val"]
    assert {k: v for k, v in one["counters"].items() if k != "wall_s"} == {
        k: v for k, v in two["counters"].items() if k != "wall_s"
    }


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_address_parsing():
    assert cluster.endpoint("auto") is None
    assert cluster.endpoint("10.0.0.2:6380") == ("10.0.0.2", 6380)
    assert cluster.endpoint("head") == ("head", 6379)
    assert cluster.endpoint("ray://head") == ("head", 10001)
    with pytest.raises(ValueError, match="expected auto, HOST:PORT"):
        cluster.endpoint("head:port")


@pytest.mark.parametrize("command", ["cli", "retrain"])
def test_unreachable_address_is_a_clear_error_not_a_hang(tmp_path, command):
    address = f"127.0.0.1:{free_port()}" if command == "cli" else f"ray://127.0.0.1:{free_port()}"
    args = (
        ["-m", "mibe_lab.cli", "reproduce", "--retrain", "--out", str(tmp_path / "out")]
        if command == "cli"
        else ["-m", "mibe_lab.cli", "retrain"]
    )
    start = time.perf_counter()
    out = subprocess.run(
        [sys.executable, *args, "--runs", str(tmp_path / "runs"), "--backend", "ray", "--address", address],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert time.perf_counter() - start < 30
    assert out.returncode == 2 and f"cannot reach a Ray cluster at address '{address}'" in out.stderr
    assert not (tmp_path / "runs").exists()


def test_silent_addresses_fail_within_the_timeouts():
    assert cluster.CONNECT_TIMEOUT_S + cluster.PROBE_TIMEOUT_S < 30
    start = time.perf_counter()
    with pytest.raises(ConnectionError, match="10.255.255.1"):  # nothing routes there
        cluster.check_address("10.255.255.1:6379", probe_timeout_s=3)
    with socket.socket() as listener:  # accepts connections, speaks no Ray
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        address = f"127.0.0.1:{listener.getsockname()[1]}"
        with pytest.raises(ConnectionError, match="no Ray cluster answered"):
            cluster.check_address(address, probe_timeout_s=3)
    assert time.perf_counter() - start < 30


def test_plan_on_ray_ships_the_local_pool_checkpoints(local_ray, reference, tmp_path, capsys):
    paths = retrain(tmp_path / "runs", plan=PLAN, data_dir=tmp_path / "data", backend=cluster.ray_backend())
    assert paths == [shipped(tmp_path / "data", spec) for spec in PLAN]
    for spec in PLAN:
        assert_same_weights(shipped(tmp_path / "data", spec), shipped(reference, spec))
    out = capsys.readouterr().out
    assert "done general_dense_sarl_seed1_s1: 20 episodes in" in out and f"-> {paths[2]}" in out
    assert (
        retrain(tmp_path / "runs", plan=PLAN, data_dir=tmp_path / "data", backend=cluster.ray_backend())
        == paths
    )
    assert capsys.readouterr().out.count("already shipped") == 3


def _training_process(folder: Path) -> int | None:
    """Pid of the ``mibe-lab train`` subprocess writing into ``folder``."""
    for entry in Path("/proc").iterdir():
        try:
            command = (entry / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"mibe_lab.cli" in command and str(folder).encode() in command:
            return int(entry.name)
    return None


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0] != "Z"
    except (OSError, IndexError):
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds processes through /proc")
def test_killed_worker_is_retried_from_last_checkpoint(local_ray, reference, tmp_path):
    runs, data = tmp_path / "runs", tmp_path / "data"
    victim = PLAN[0].folder(runs.resolve())
    outcome: list = []
    driver = threading.Thread(target=lambda: outcome.append(_retrain_or_error(runs, data)))
    driver.start()
    deadline = time.monotonic() + 600  # a busy machine starts Ray workers and torch slowly
    while not (victim / "last.pt").exists():
        assert time.monotonic() < deadline and driver.is_alive(), "no last.pt appeared"
        time.sleep(0.01)
    child = _training_process(victim)
    assert child is not None, "the run finished before it could be killed"
    worker = int(Path(f"/proc/{child}/stat").read_text().split(") ")[1].split()[1])
    assert worker != os.getpid()  # the training runs under a Ray worker, not the driver
    os.kill(worker, signal.SIGKILL)
    deadline = time.monotonic() + 10
    while _alive(child):  # dies with its worker: no second writer in the run folder
        assert time.monotonic() < deadline, "the training outlived its worker"
        time.sleep(0.05)
    driver.join(timeout=900)  # the retried run starts over its Ray worker: minutes when busy
    assert not driver.is_alive() and not isinstance(outcome[0], BaseException), outcome
    assert outcome[0] == [shipped(data, spec) for spec in PLAN]
    assert all((spec.folder(runs) / DONE).exists() for spec in PLAN)
    commands = [line for line in (victim / "train.out").read_text().splitlines() if line.startswith("$")]
    assert len(commands) == 2 and commands[1].endswith("--resume")
    for spec in PLAN[1:]:
        assert_same_weights(shipped(data, spec), shipped(reference, spec))


def _retrain_or_error(runs: Path, data: Path):
    try:
        return retrain(runs, plan=PLAN, data_dir=data, backend=cluster.ray_backend())
    except BaseException as error:  # reported by the test thread
        return error


def test_evaluations_on_ray_match_local(local_ray):
    jobs = [Job("general_dense", "orca"), Job("general_dense", "cadrl")]
    here = run_jobs(jobs, episodes=3, n_procs=1, progress=False)
    there = run_jobs(jobs, episodes=3, n_procs=2, progress=False, mapper=cluster.ray_mapper(None, 2))
    for job in jobs:
        np.testing.assert_array_equal(here[job][0].outcome, there[job][0].outcome)
        np.testing.assert_array_equal(here[job][0].time, there[job][0].time)


def test_core_package_does_not_import_ray():
    code = (
        "import sys, mibe_lab.cli, mibe_lab.results.reproduce, mibe_lab.train.plan; "
        "print('ray' in sys.modules)"
    )
    assert (
        subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout.strip()
        == "False"
    )


def test_a_resumed_run_keeps_its_stored_config():
    variant = RunSpec(
        "general_dense", "mibe_centre", 40, overrides=("reward.apf_distance=centre",), learner="mibe"
    )
    args = variant.train_args(Path("runs"), resume=True)
    assert args[-1] == "--resume" and "--set" not in args  # `mibe-lab train` refuses --set with it


def test_backend_arguments_are_checked(tmp_path):
    assert main(["retrain", "--runs", str(tmp_path), "--address", "auto"]) == 2
    assert main(["reproduce", "--out", str(tmp_path), "--address", "auto"]) == 2
    assert not any(tmp_path.iterdir())
    with pytest.raises(ValueError, match="listed twice"):
        cluster.retrain_on_ray([PLAN[0], PLAN[0]], tmp_path)
