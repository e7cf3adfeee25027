import importlib.util
from pathlib import Path

import torch

# small networks: one thread is fastest and avoids oversubscribing a 2-core machine
torch.set_num_threads(1)


def pytest_report_header(config):
    """What of this machine the tests depend on, at the top of every run."""
    from mibe_lab import settings
    from mibe_lab.results.portability import EXACT_KEYS, fingerprint, same_bits, stored_fingerprint

    here, stored = fingerprint(), stored_fingerprint()
    cpuinfo = Path("/proc/cpuinfo")
    flags = cpuinfo.read_text() if cpuinfo.exists() else ""
    isa = "AVX-512" if " avx512f" in flags else "AVX2" if " avx2" in flags else "unknown (no /proc/cpuinfo)"
    exact = (
        "exactly (the shipped results' fingerprint)"
        if same_bits(stored, here)
        else "up to near-ties (other bits than the machine that shipped them)"
    )
    return [
        f"mibe_lab: CPU {isa}; {', '.join(f'{k} {here[k]}' for k in EXACT_KEYS)}; fast mode {settings.FAST}",
        f"mibe_lab: the shipped first batches must repeat {exact}",
        "mibe_lab: optional pieces: "
        + ", ".join(
            f"{name} {'yes' if importlib.util.find_spec(module) else 'no'}"
            for name, module in (("pyrvo oracle", "pyrvo"), ("ray", "ray"), ("playwright", "playwright"))
        ),
    ]
