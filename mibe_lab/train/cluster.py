"""The retrain plan and the evaluations as Ray tasks: for work that outgrows one machine.

``mibe-lab retrain --backend ray [--address ADDRESS]`` (or ``mibe-lab reproduce --retrain --backend
ray``) runs every run of the plan as one Ray task with one CPU (``ray_backend``, the plan's
backend); the evaluations of ``mibe-lab reproduce --backend ray`` go the same way (``ray_mapper``).
Without an address a local Ray starts on this machine; ``auto``, ``HOST:PORT`` or
``ray://HOST:PORT`` join a running cluster.

Faults, the reason to use an engine:

* a task runs ``mibe-lab train`` in a subprocess that dies with its Ray worker (Linux), so a killed
  worker leaves no orphan writing into the run folder; Ray retries the task (``MAX_RETRIES``) and
  the retry resumes from the run's ``last.pt``, as a rerun on one machine does;
* runs already shipped are skipped; shipping into ``data/`` happens on the driver only, one run
  after another, as in the local pool (``train.ship``), so no two tasks ever write one file;
* Ctrl-C on the driver stops every task; each run resumes from its ``last.pt`` when rerun.

Every node needs the package installed at the same path and the run folder (``--runs``) on a
filesystem that the driver and every node share. Importing this module needs Ray (the ``cluster``
extra); only the command line imports it, and hands it to the plan and to the evaluations.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

try:
    import ray
    from ray.exceptions import RayError, RayTaskError
except ImportError as error:  # the core package runs without it
    raise ImportError("the ray backend needs the cluster extra: pip install -e '.[cluster]'") from error

from mibe_lab.train.plan import (
    Backend,
    FindShipped,
    Finish,
    RunSpec,
    already_shipped,
    ship,
    ship_checkpoint,
    shipped_checkpoint,
    train_run,
)

MAX_RETRIES = 3
"""Times Ray reruns a task whose worker died (killed, out of memory, node lost)."""
CONNECT_TIMEOUT_S = 5.0
"""Seconds to wait for a TCP connection to the cluster's address."""
PROBE_TIMEOUT_S = 20.0
"""Seconds a trial connection to the cluster may take (in a subprocess, so a hang is bounded)."""
DEFAULT_PORTS = {"": 6379, "ray://": 10001}
"""Port of an address without one: the GCS (``ray start --head``), or the Ray Client server."""
PR_SET_PDEATHSIG = 1
"""``prctl`` option: a signal the kernel sends a process when its parent dies (Linux)."""


def endpoint(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of a ``HOST[:PORT]`` or ``ray://HOST[:PORT]`` address; None for ``auto``."""
    if address == "auto":
        return None
    scheme = "ray://" if address.startswith("ray://") else ""
    rest = address[len(scheme) :]
    host, _, port = rest.rpartition(":") if ":" in rest else (rest, "", "")
    if not host or (port and not port.isdigit()):
        raise ValueError(f"address={address!r}; expected auto, HOST:PORT or ray://HOST:PORT")
    return host, int(port) if port else DEFAULT_PORTS[scheme]


def check_address(
    address: str, connect_timeout_s: float = CONNECT_TIMEOUT_S, probe_timeout_s: float = PROBE_TIMEOUT_S
) -> None:
    """Raise a clear error, within the two timeouts, unless a Ray cluster answers at ``address``.

    ``ray.init`` itself may wait minutes on a dead address and then end the process, so the port is
    tried first, then a trial connection runs in a subprocess that is killed when it takes too long.

    Raises:
        ConnectionError: nothing listens at ``address``, or no Ray cluster answers there in time.
    """
    hint = "start one with `ray start --head` there, or leave --address out to run a local Ray"
    target = endpoint(address)
    if target is not None:
        try:
            socket.create_connection(target, timeout=connect_timeout_s).close()
        except OSError as error:
            raise ConnectionError(
                f"cannot reach a Ray cluster at address {address!r} "
                f"({target[0]}:{target[1]}: {error}); {hint}"
            ) from error
    probe = "import sys, ray; ray.init(address=sys.argv[1], log_to_driver=False); ray.shutdown()"
    try:
        out = subprocess.run(
            [sys.executable, "-c", probe, address], capture_output=True, text=True, timeout=probe_timeout_s
        )
    except subprocess.TimeoutExpired as error:
        raise ConnectionError(
            f"no Ray cluster answered at address {address!r} within "
            f"{probe_timeout_s:.0f} s ({_last_line(error.stderr)}); {hint}; a "
            "cluster with token authentication needs RAY_AUTH_MODE=token and its "
            "token here (environment.md)"
        ) from error
    if out.returncode != 0:
        raise ConnectionError(
            f"cannot connect to a Ray cluster at address {address!r} ({_last_line(out.stderr)}); {hint}"
        )


def _last_line(stderr: str | bytes | None) -> str:
    """The last line a failed trial connection printed, to name the cause."""
    text = stderr.decode(errors="replace") if isinstance(stderr, bytes) else stderr or ""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[-1][-300:] if lines else "it printed nothing"


@contextlib.contextmanager
def session(address: str | None = None, num_cpus: int | None = None) -> Iterator[None]:
    """Be connected to Ray inside the block: the caller's session if ``ray.init`` ran, else a new one.

    A new session joins the cluster at ``address`` (checked first, ``check_address``) or, with no
    address, starts a local Ray with ``num_cpus`` CPUs; it is shut down on leaving the block.
    """
    if ray.is_initialized():
        yield
        return
    if address is None:
        ray.init(address="local", num_cpus=num_cpus, include_dashboard=False)
    else:
        check_address(address)
        ray.init(address=address)
    try:
        yield
    finally:
        ray.shutdown()


def forwarded_env() -> dict[str, Any] | None:
    """A ``runtime_env`` carrying the driver's ``MIBE_LAB_*`` switches (fast mode, threads) to tasks."""
    switches = {k: v for k, v in os.environ.items() if k.startswith("MIBE_LAB_")}
    return {"env_vars": switches} if switches else None


def _dies_with_parent() -> Callable[[], None] | None:
    """A ``preexec_fn`` by which a subprocess is killed when the process starting it dies (Linux)."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    prctl, parent = ctypes.CDLL(None, use_errno=True).prctl, os.getpid()

    def arm() -> None:
        prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent:  # the parent died before the signal was armed
            os._exit(1)

    return arm


@ray.remote(num_cpus=1, max_retries=MAX_RETRIES)
def train_task(spec: RunSpec, runs: str) -> float:
    """Train (or resume) one run of the plan on a Ray worker; returns the wall time in s."""
    return train_run(spec, Path(runs), log=lambda message: None, preexec_fn=_dies_with_parent())


def _reason(error: Exception) -> Exception:
    """The error a task raised, without Ray's wrapping (the traceback is in the run's train.out)."""
    if isinstance(error, RayTaskError) and getattr(error, "cause", None) is not None:
        return error.cause
    return error


def retrain_on_ray(
    todo: Sequence[RunSpec],
    runs: Path,
    data_dir: Path | None = None,
    finish: Finish = ship_checkpoint,
    address: str | None = None,
    num_cpus: int | None = None,
    progress: bool = True,
    find_shipped: FindShipped = shipped_checkpoint,
) -> list[Path]:
    """Train the runs ``todo`` as Ray tasks and ``finish`` each on the driver as it returns.

    A progress bar counts the runs; a line per finished run gives its episodes, wall time and
    shipped path. Returns the shipped paths in ``todo``'s order.

    Raises:
        ValueError: two runs of ``todo`` share a run folder.
        RuntimeError: some runs failed (the others are shipped); a rerun resumes them.
    """
    from tqdm.auto import tqdm

    names = [spec.folder(runs).name for spec in todo]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise ValueError(f"runs {repeated} are listed twice; each run folder is trained by one task")
    shipped: dict[RunSpec, Path] = {}
    for spec in todo:
        found = already_shipped(spec, runs, data_dir, find_shipped)
        if found is not None:
            shipped[spec] = found
            print(f"skip {spec.folder(runs).name}: already shipped", flush=True)
    failures: list[str] = []
    left = [spec for spec in todo if spec not in shipped]
    with session(address, num_cpus) if left else contextlib.nullcontext():
        bar = tqdm(
            total=len(todo),
            initial=len(shipped),
            desc="runs",
            unit="run",
            disable=not progress,
            dynamic_ncols=True,
        )
        task = train_task.options(runtime_env=forwarded_env())
        pending = {task.remote(spec, str(runs.resolve())): spec for spec in left}
        try:
            while pending:
                [ref], _ = ray.wait(list(pending), num_returns=1)
                spec = pending.pop(ref)
                name = spec.folder(runs).name
                try:
                    wall_s = ray.get(ref)
                    shipped[spec] = ship(spec, runs, data_dir, finish)
                    bar.write(
                        f"done {name}: {spec.episodes} episodes in {wall_s / 60:.1f} min -> {shipped[spec]}"
                    )
                except (RayError, RuntimeError, ValueError) as error:  # the others go on
                    bar.write(f"failed {name}: {_reason(error)}")
                    failures.append(name)
                bar.update(1)
        except KeyboardInterrupt:
            for ref in pending:
                ray.cancel(ref, force=True)
            bar.write(f"interrupted: {len(pending)} run(s) stopped; a rerun resumes them from last.pt")
            raise
        finally:
            bar.close()
    if failures:
        raise RuntimeError(f"{len(failures)} run(s) failed: {failures}; rerun to resume them")
    return [shipped[spec] for spec in todo if spec in shipped]


def ray_backend(address: str | None = None) -> Backend:
    """A ``train.plan.Backend`` that trains each run as a Ray task (``retrain_on_ray``).

    On the cluster at ``address``, or on a local Ray with the plan's ``jobs`` CPUs when None.
    """

    def backend(
        todo: list[RunSpec],
        runs: Path,
        jobs: int,
        data_dir: Path | None,
        finish: Finish,
        find_shipped: FindShipped,
    ) -> list[Path]:
        return retrain_on_ray(
            todo,
            runs,
            data_dir=data_dir,
            finish=finish,
            address=address,
            num_cpus=jobs,
            find_shipped=find_shipped,
        )

    return backend


def ray_mapper(address: str | None = None, num_cpus: int | None = None) -> Callable:
    """``map_unordered`` bound to a cluster: the ``mapper`` of ``results.reproduce.run_jobs``."""

    def mapper(fn: Callable[..., Any], calls: Sequence[tuple]) -> Iterator[Any]:
        return map_unordered(fn, calls, address=address, num_cpus=num_cpus)

    return mapper


def map_unordered(
    fn: Callable[..., Any], calls: Sequence[tuple], address: str | None = None, num_cpus: int | None = None
) -> Iterator[Any]:
    """``fn(*args)`` for every ``args`` of ``calls``, each a Ray task with one CPU, as they finish.

    ``fn`` must be importable by the workers (a module-level function of the package).
    """
    with session(address, num_cpus):
        task = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(fn).options(runtime_env=forwarded_env())
        pending = [task.remote(*args) for args in calls]
        try:
            while pending:
                [ref], pending = ray.wait(pending, num_returns=1)
                yield ray.get(ref)
        finally:
            for ref in pending:  # left early: an error or Ctrl-C
                ray.cancel(ref, force=True)
