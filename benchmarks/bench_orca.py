"""Cost of one ORCA call as the robot's policy makes it: checked entry, unchecked entry, kernel.

Run: ``python benchmarks/bench_orca.py``. Prints microseconds per call for the robot's scene
(the robot plus 5 or 10 humans, batch 1 and 16) through ``orca_velocities`` (validates every
call), ``orca_velocities_unchecked`` (the same result, no checks), the validation alone and the
numba kernel alone; plus a crowded 30-agent scene, where the kernel walks RVO2's kd-tree.
Numbers are only comparable within one run on an otherwise idle machine.
"""

from __future__ import annotations

import time

import numpy as np

from mibe_lab.sim import orca


def _timeit(fn, min_time: float = 0.5) -> float:
    """Microseconds per call, repeating until ``min_time`` has passed (after one warm-up call)."""
    fn()
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < min_time:
        fn()
        calls += 1
    return (time.perf_counter() - start) / calls * 1e6


def scene(batch: int, agents: int, side: float, seed: int = 0) -> tuple[np.ndarray, ...]:
    """Float64 inputs as the policy builds them: positions, velocities, prefs, radii, max speeds."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-side / 2, side / 2, (batch, agents, 2))
    vel = rng.uniform(-1, 1, (batch, agents, 2))
    pref = np.zeros((batch, agents, 2))
    pref[:, 0] = (0.0, 1.0)
    return pos, vel, pref, np.full((batch, agents), 0.31), np.ones((batch, agents))


def main() -> None:
    kw = dict(neighbor_dist=10.0, max_neighbors=10, time_horizon=5.0, dt=0.25)
    print(f"{'scene':>24} {'checked':>9} {'unchecked':>10} {'validate':>9} {'kernel':>8}  (us/call)")
    for batch, agents, side in ((1, 6, 8.0), (16, 6, 8.0), (1, 11, 8.0), (1, 30, 3.0)):
        args = scene(batch, agents, side)
        *arrays, mask = orca._validate(*args, None)
        constants = orca._constants(**kw, num_agents=agents)
        out = np.empty((batch, agents, 2), np.float32)
        used = np.empty((batch, agents), np.bool_)
        times = (
            _timeit(lambda: orca.orca_velocities(*args, **kw)),  # noqa: B023
            _timeit(lambda: orca.orca_velocities_unchecked(*args, **kw)),  # noqa: B023
            _timeit(lambda: orca._validate(*args, None)),  # noqa: B023
            _timeit(lambda: orca.orca_kernel(*arrays, mask, *constants, out, used)),  # noqa: B023
        )
        label = f"B={batch} N={agents} ({side:g} m)"
        print(f"{label:>24} " + " ".join(f"{t:9.1f}" for t in times))


if __name__ == "__main__":
    main()
