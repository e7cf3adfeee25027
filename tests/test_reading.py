"""The reading is generated: the committed README blocks and comparison.md are what the results give."""

import re
from pathlib import Path

import pytest

from mibe_lab import settings
from mibe_lab.results.generated import BLOCK, fill, stale

ROOT = settings.REPO_DATA.parent
RESULTS = ROOT / "data" / "results"


def test_the_committed_reading_is_what_the_shipped_results_generate():
    if not (RESULTS / "episodes_general_dense.csv").exists():
        pytest.skip("no shipped results")
    old = stale(RESULTS, ROOT)
    assert not old, (
        f"{[str(p.relative_to(ROOT)) for p in old]} differ from what data/results generates: "
        "run `python -m mibe_lab.results.generated`"
    )


def test_fill_replaces_only_named_blocks():
    text = "a\n<!-- begin generated: one -->\nold\n<!-- end generated: one -->\nb\n"
    assert (
        fill(text, {"one": "new"})
        == "a\n<!-- begin generated: one -->\nnew\n<!-- end generated: one -->\nb\n"
    )
    with pytest.raises(ValueError, match="no generated block \\['two'\\]"):
        fill(text, {"one": "x", "two": "y"})
    with pytest.raises(ValueError, match="generated block 'one'"):
        fill(text, {"two": "y"})


def test_the_readme_top_fits_in_fifteen_lines_and_cites_the_paper():
    readme = (ROOT / "README.md").read_text()
    top = readme.split("Read on:")[0].rstrip("\n").splitlines()
    assert len(top) <= 15, len(top)
    head = "\n".join(top)
    assert "doi:10.1007/s40747-024-01493-1" in head and "Complex & Intelligent Systems" in head
    assert "make notebooks" in head and "make reproduce" in head
    names = [m.group(2) for m in BLOCK.finditer(readme)]
    assert names == ["headline", "results", "extension", "real_crowds", "shield"]


def test_no_file_cites_a_path_outside_the_repository():
    """A user's clone has only the repository: no text may point at ``../shared`` or this machine."""
    pattern = re.compile(r"\.\./shared|/work/")
    suffixes = {".py", ".md", ".toml", ".cfg", ".txt", ".ipynb"}
    hits = []
    for path in ROOT.rglob("*"):
        parts = path.relative_to(ROOT).parts
        if path.suffix not in suffixes or not path.is_file() or parts[0] in {".venv", "out", "runs", ".git"}:
            continue
        if parts[0] == "tests" and path.name == Path(__file__).name:
            continue
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
            if pattern.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{n}")
    assert not hits, hits
