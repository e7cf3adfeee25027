"""``mibe-lab bench``: this machine's speed on the loop's steps, beside CrowdNav's and the targets.

Each row times one thing a user of the package waits for, by the definitions of
``benchmarks/bench_sim.py`` and ``benchmarks/bench_planning.py`` (which import the timers here):

* the full loop at batch 1 (the ORCA robot acting, the simulator stepping, resets included), 5 and
  10 humans, and at batch 256 (a still robot, as a training collector steps many episodes);
* one ORCA robot decision inside the loop, and one gymnasium ``CrowdNavEnv.step`` (reward included);
* one MIBE-DRL decision (eq. 25, w = 2, d = 5) at batch 1 on one torch thread, with the real network
  and state predictor, untrained: the time does not depend on the weights.

The CrowdNav figures are the original code (Python-RVO2 built -O3, gym 0.21) on a quiet 2-core AMD
EPYC with AVX2 and no AVX-512, by the same definitions (``REFERENCE``). ``--cpu avx2`` makes torch,
MKL, numba and NumPy act as on such a CPU (``AVX2``), by setting their variables and starting the
process again, then checks that each took effect. Timings move by 2-4x while other processes share
the cores: compare only runs on a quiet machine.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np
import torch
from numpy._core._multiarray_umath import __cpu_features__

from mibe_lab.config import PlanConfig, RewardConfig, scenario_config
from mibe_lab.env import CrowdNavEnv
from mibe_lab.nets import MIBE, StatePredictor
from mibe_lab.policies.learned import QPlanningPolicy
from mibe_lab.policies.orca import OrcaPolicy
from mibe_lab.sim.crowd import CrowdSim

AVX2 = {
    "ATEN_CPU_CAPABILITY": "avx2",
    "MKL_ENABLE_INSTRUCTIONS": "AVX2",
    "NUMBA_CPU_NAME": "haswell",
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
}
"""The variables that turn off the AVX-512 paths of torch, MKL, numba and NumPy (NumPy 2.4's groups)."""
CPUS = {"native": {}, "avx2": AVX2}
SCENES = {5: "general_dense", 10: "dense"}


@dataclass(frozen=True)
class Row:
    """One benchmark row: what is timed, its unit, CrowdNav's figure and the target."""

    name: str
    unit: str
    crowdnav: tuple[float, float] | None
    """CrowdNav's range over two runs (``REFERENCE``), or None where it has no such figure."""
    target: float
    higher_is_better: bool

    def met(self, value: float) -> bool:
        """Whether ``value`` meets the target."""
        return value >= self.target if self.higher_is_better else value <= self.target


ROWS = (
    Row("full loop, ORCA robot, batch 1, 5 humans", "steps/s", (5273, 5386), 16000, True),
    Row("full loop, ORCA robot, batch 1, 10 humans", "steps/s", (2003, 2239), 6000, True),
    Row("full loop, still robot, batch 256, 5 humans", "steps/s", None, 250000, True),
    Row("full loop, still robot, batch 256, 10 humans", "steps/s", None, 100000, True),
    Row("ORCA robot act, batch 1, 5 humans", "us", (16.7, 17.1), 17.0, False),
    Row("gymnasium env.step, reward included, 5 humans", "us", (156, 159), 75.0, False),
    Row("MIBE-DRL decision, w = 2, d = 5, batch 1 (median)", "ms", None, 10.0, False),
)
"""The rows and their targets: 3x CrowdNav's loop, 2x its ``env.step``, RVO2's robot decision."""


def timeit(fn: Callable[[], object], min_time: float = 1.0, windows: int = 5) -> float:
    """Seconds per call: the median over ``windows`` windows of ``min_time / windows`` s each.

    After one warm-up call. The median of short windows, not one long mean, so that a burst of
    another process (or of the host, on a virtual machine) moves one window, not the figure.
    """
    fn()
    per_call = []
    for _ in range(windows):
        calls, start = 0, time.perf_counter()
        while time.perf_counter() - start < min_time / windows:
            fn()
            calls += 1
        per_call.append((time.perf_counter() - start) / calls)
    return float(np.median(per_call))


def call_times(fn: Callable[[], object], repeats: int) -> np.ndarray:
    """Per-call wall times in ms (after three warm-up calls)."""
    for _ in range(3):
        fn()
    out = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter()
        fn()
        out[i] = (time.perf_counter() - start) * 1e3
    return out


def loop_rate(batch: int, humans: int, robot: str = "still", min_time: float = 1.0) -> float:
    """Env-steps per second of the full loop: robot decision (``orca`` or ``still``), step, resets."""
    config = scenario_config(SCENES[humans])
    sim = CrowdSim(config, batch)
    sim.reset(np.arange(batch))
    policy = OrcaPolicy(config)
    next_seed = [batch]

    def one_step() -> None:
        velocity = policy.act(sim.robot, sim.humans) if robot == "orca" else np.zeros((batch, 2))
        sim.step(velocity)
        if sim.done.any():
            idx = np.nonzero(sim.done)[0]
            sim.reset(np.arange(next_seed[0], next_seed[0] + len(idx)), idx)
            next_seed[0] += len(idx)

    return batch / timeit(one_step, min_time)


def robot_act_us(humans: int, min_time: float = 1.0) -> float:
    """Microseconds per ORCA robot decision at batch 1, on states of a running episode."""
    config = scenario_config(SCENES[humans])
    sim = CrowdSim(config, 1)
    sim.reset([0])
    policy = OrcaPolicy(config)
    for _ in range(8):  # mid-episode, humans moving
        sim.step(policy.act(sim.robot, sim.humans))
    return 1e6 * timeit(lambda: policy.act(sim.robot, sim.humans), min_time)


def env_step_us(humans: int, min_time: float = 1.0) -> float:
    """Microseconds per gymnasium ``CrowdNavEnv.step`` (random actions, reward included)."""
    env = CrowdNavEnv(scenario_config(SCENES[humans]))
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def one() -> None:
        _, _, terminated, truncated, _ = env.step(int(rng.integers(81)))
        if terminated or truncated:
            env.reset()

    return 1e6 * timeit(one, min_time)


def mid_episode_states(batch: int, humans: int) -> tuple[np.ndarray, np.ndarray]:
    """States after a few steps of a robot walking to its goal through a crowd."""
    sim = CrowdSim(scenario_config(SCENES[humans]), batch)
    sim.reset(np.arange(batch))
    for _ in range(8):
        to_goal = sim.robot[:, 5:7] - sim.robot[:, :2]
        sim.step(0.5 * to_goal / np.linalg.norm(to_goal, axis=-1, keepdims=True))
    return sim.robot.copy(), sim.humans.copy()


def decision_ms(humans: int = 5, repeats: int = 200) -> np.ndarray:
    """Per-decision ms of MIBE-DRL's planner (w = 2, d = 5) at batch 1 on one torch thread."""
    torch.set_num_threads(1)
    config = scenario_config(SCENES[humans])
    policy = QPlanningPolicy(
        MIBE().eval(),
        StatePredictor().eval(),
        config,
        RewardConfig(),
        PlanConfig(width=2, depth=5),
        gamma=0.9,
    )
    robot, people = mid_episode_states(1, humans)
    return call_times(lambda: policy.act(robot, people), repeats)


def measure(quick: bool = False) -> list[float]:
    """Every row's figure on this machine, in ``ROWS`` order (``quick``: shorter, noisier timings)."""
    t = 0.3 if quick else 1.0
    return [
        loop_rate(1, 5, "orca", t),
        loop_rate(1, 10, "orca", t),
        loop_rate(256, 5, "still", t),
        loop_rate(256, 10, "still", t),
        robot_act_us(5, t),
        env_step_us(5, t),
        float(np.median(decision_ms(5, 30 if quick else 200))),
    ]


def cpu_report() -> str:
    """What this process runs: the ISA torch picked, numba's target CPU, NumPy's AVX-512 groups."""
    v4 = "on" if __cpu_features__.get("X86_V4") else "off"
    return (
        f"torch kernels {torch.backends.cpu.get_cpu_capability()}, "
        f"numba CPU {numba.config.CPU_NAME or 'host'}, NumPy AVX-512 (X86_V4) {v4}"
    )


def check_cpu(name: str) -> None:
    """Raise ``RuntimeError`` unless every variable of ``CPUS[name]`` took effect in this process."""
    if name != "avx2":
        return

    wrong = []
    if torch.backends.cpu.get_cpu_capability() not in ("AVX2", "DEFAULT"):
        wrong.append(f"torch runs {torch.backends.cpu.get_cpu_capability()}")
    if numba.config.CPU_NAME != AVX2["NUMBA_CPU_NAME"]:
        wrong.append(f"numba targets {numba.config.CPU_NAME!r}")
    if any(__cpu_features__.get(f) for f in AVX2["NPY_DISABLE_CPU_FEATURES"].split()):
        wrong.append("NumPy still dispatches AVX-512")
    if wrong:
        raise RuntimeError(f"--cpu avx2 did not take effect: {'; '.join(wrong)}")


def use_cpu(name: str, argv: list[str]) -> None:
    """Start this command again with ``CPUS[name]``'s variables unless they are already set."""
    if name not in CPUS:
        raise ValueError(f"cpu={name!r}; allowed: {tuple(CPUS)}")
    missing = {k: v for k, v in CPUS[name].items() if os.environ.get(k) != v}
    if missing:  # the libraries read them at import: only a new process sees them
        os.execve(sys.executable, [sys.executable, *argv], {**os.environ, **missing})


def verdict(row: Row, value: float) -> str:
    """One line: the ratio to CrowdNav (where it has the figure) and whether the target is met."""
    ratio = ""
    if row.crowdnav:
        lo, hi = row.crowdnav
        mid = (lo + hi) / 2
        times = value / mid if row.higher_is_better else mid / value
        ratio = f"{times:.1f}x CrowdNav"
    sign = ">=" if row.higher_is_better else "<="
    met = "met" if row.met(value) else "MISSED"
    return f"{ratio + '; ' if ratio else ''}target {sign} {row.target:,g} {row.unit}: {met}"


def table(values: list[float]) -> str:
    """The rows as a Markdown table: this machine, CrowdNav's range, the verdict."""
    lines = ["| what | this machine | CrowdNav (AVX2 EPYC) | verdict |", "|---|---|---|---|"]
    for row, value in zip(ROWS, values, strict=True):
        ours = f"{value:,.0f} {row.unit}" if row.unit == "steps/s" else f"{value:.1f} {row.unit}"
        ref = f"{row.crowdnav[0]:,g}-{row.crowdnav[1]:,g} {row.unit}" if row.crowdnav else "-"
        lines.append(f"| {row.name} | {ours} | {ref} | {verdict(row, value)} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``mibe-lab bench [--cpu native|avx2] [--quick]``."""
    parser = argparse.ArgumentParser(prog="mibe-lab bench", description=__doc__.splitlines()[0])
    parser.add_argument("--cpu", choices=tuple(CPUS), default="native", help="act as this CPU (avx2)")
    parser.add_argument("--quick", action="store_true", help="shorter timings (noisier)")
    args = parser.parse_args(argv)
    use_cpu(args.cpu, ["-m", "mibe_lab.cli.bench", *(argv if argv is not None else sys.argv[1:])])
    check_cpu(args.cpu)
    print(f"{cpu_report()}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(table(measure(args.quick)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
