"""The package's layers: data flows config -> sim -> inductive_bias -> nets -> policies ->
train/evaluate -> results/reproduce/viz -> cli, and no module imports against that direction
(lazy imports inside functions included)."""

import ast
from pathlib import Path

import mibe_lab

LAYERS = (
    ("settings", "frames", "published", "config", "checkpoint"),
    ("sim",),
    ("inductive_bias", "env"),
    ("nets",),
    ("policies",),
    ("train", "evaluate", "rollout"),
    (
        "results",
        "tables",
        "stored",
        "reproduce",
        "comparison",
        "viz",
        "retrain",
        "recipe_study",
        "direction_study",
        "cluster",
        "portability",
    ),
    ("exercises",),
    ("cli",),
)
RANK = {unit: rank for rank, units in enumerate(LAYERS) for unit in units}
ROOT = Path(mibe_lab.__file__).parent


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, imported unit) of every ``mibe_lab`` import in ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            parts = node.module.split(".")
            if parts[0] != "mibe_lab":
                continue
            units = parts[1:2] or [alias.name for alias in node.names]
        elif isinstance(node, ast.Import):
            units = [a.name.split(".")[1] for a in node.names if a.name.startswith("mibe_lab.")]
        else:
            continue
        found += [(node.lineno, u) for u in units if u != "__version__"]
    return found


def test_every_module_has_a_layer():
    units = {p.relative_to(ROOT).parts[0].removesuffix(".py") for p in ROOT.rglob("*.py")}
    assert units - {"__init__"} <= set(RANK), sorted(units - set(RANK) - {"__init__"})


def test_no_import_goes_against_the_data_flow():
    back_edges = []
    for path in sorted(ROOT.rglob("*.py")):
        unit = path.relative_to(ROOT).parts[0].removesuffix(".py")
        if unit == "__init__":
            continue
        for line, target in _imports(path):
            if RANK[target] > RANK[unit]:
                back_edges.append(f"{path.relative_to(ROOT)}:{line} ({unit}) imports {target}")
    assert back_edges == []


def test_the_check_sees_a_back_edge(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from mibe_lab.viz.curves import plot_logs\n")
    assert _imports(module) == [(2, "viz")]
