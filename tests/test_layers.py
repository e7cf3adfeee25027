"""The package's layers (``docs/architecture.md``): every import goes down the data flow, no module
imports another's private names, package imports sit at the top of a module, and no cycle exists
between modules, inside a layer included."""

import ast
from pathlib import Path

import mibe_lab

LAYERS = (
    ("settings", "state", "config", "stats"),
    ("checkpoint", "naming", "sim"),
    ("inductive_bias",),
    ("env", "nets"),
    ("policies",),
    ("rollout", "behaviour"),
    ("evaluate",),
    ("viz", "train"),
    ("results", "exercises"),
    ("cli",),
)
"""Rooms (top-level modules and sub-packages) by floor: a room imports only rooms on lower floors,
and modules of its own room."""
RANK = {room: rank for rank, rooms in enumerate(LAYERS) for room in rooms}
OPTIONAL = {"mibe_lab.train.cluster"}
"""Modules of an optional extra (Ray): imported inside the functions that need them."""
ROOT = Path(mibe_lab.__file__).parent


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in ROOT.rglob("*.py")}


def room(module: str) -> str:
    return module.split(".")[1] if "." in module else "__init__"


def imports(path: Path) -> list[tuple[int, str, list[str], bool]]:
    """``(line, module, names, inside a function)`` of every ``mibe_lab`` import in ``path``.

    ``from mibe_lab.x import y`` where ``y`` is a module counts as an import of that module.
    """
    tree = ast.parse(path.read_text())
    inner = {
        id(n)
        for f in ast.walk(tree)
        if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef))
        for n in ast.walk(f)
    }
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.split(".")[0] != "mibe_lab":
                continue
            names = [a.name for a in node.names]
            submodules = [f"{node.module}.{n}" for n in names if f"{node.module}.{n}" in MODULES]
            rest = [n for n in names if f"{node.module}.{n}" not in MODULES]
            found += [(node.lineno, m, [], id(node) in inner) for m in submodules]
            if rest:
                found.append((node.lineno, node.module, rest, id(node) in inner))
        elif isinstance(node, ast.Import):
            found += [
                (node.lineno, a.name, [], id(node) in inner)
                for a in node.names
                if a.name.startswith("mibe_lab.")
            ]
    return found


def graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (anywhere in it)."""
    return {
        name: {m for _, m, _, _ in imports(path) if m in MODULES and m != name}
        for name, path in MODULES.items()
    }


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_every_module_has_a_layer():
    rooms = {room(m) for m in MODULES} - {"__init__"}
    assert rooms <= set(RANK), sorted(rooms - set(RANK))


def test_no_import_goes_against_the_data_flow():
    wrong = []
    for name, path in sorted(MODULES.items()):
        here = room(name)
        if here == "__init__":
            continue
        for line, target, _, _ in imports(path):
            there = room(target)
            if there not in ("__init__", here) and RANK[there] >= RANK[here]:
                wrong.append(f"{path.relative_to(ROOT)}:{line} ({here}) imports {target}")
    assert wrong == []


def test_no_cycle_between_modules():
    assert cycles(graph()) == []


def test_no_module_imports_a_private_name():
    private = [
        f"{path.relative_to(ROOT)}:{line} imports {n} from {target}"
        for name, path in sorted(MODULES.items())
        for line, target, names, _ in imports(path)
        for n in names + [target.split(".")[-1]]
        if n.startswith("_") and not n.startswith("__")
    ]
    assert private == []


def test_package_imports_sit_at_the_top_of_a_module():
    inside = [
        f"{path.relative_to(ROOT)}:{line} imports {target} inside a function"
        for name, path in sorted(MODULES.items())
        for line, target, _, lazy in imports(path)
        if lazy and target not in OPTIONAL
    ]
    assert inside == []


def test_the_checks_see_what_they_forbid(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from mibe_lab.viz.curves import plot_logs\n")
    assert imports(module) == [(2, "mibe_lab.viz.curves", ["plot_logs"], True)]
    module.write_text("from mibe_lab.train import plan\nfrom mibe_lab.train.plan import _x\n")
    assert imports(module) == [
        (1, "mibe_lab.train.plan", [], False),
        (2, "mibe_lab.train.plan", ["_x"], False),
    ]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_architecture_page_lists_these_floors():
    page = (ROOT.parent / "docs" / "architecture.md").read_text()
    rows = [line.split("|") for line in page.splitlines() if line.startswith("| ") and line[2].isdigit()]
    floors = tuple(tuple(r.strip(" `") for r in row[2].split(",")) for row in rows)
    assert floors == LAYERS


def test_modules_stay_short():
    long = {
        str(p.relative_to(ROOT)): n
        for p in ROOT.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > 400 and p.relative_to(ROOT).as_posix() != "sim/orca.py"
    }
    assert long == {}
