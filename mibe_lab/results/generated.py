"""Put the generated reading in place, or check that the committed text is what the results give.

The README holds generated blocks between ``<!-- begin generated: NAME -->`` and ``<!-- end
generated: NAME -->`` lines: ``headline`` at the top and ``results`` for its Results section
(``mibe_lab.results.reading``), ``extension``, ``real_crowds`` and ``shield`` under "Beyond the
paper" (``mibe_lab.results.extension``, ``mibe_lab.results.real_reading``,
``mibe_lab.results.shield_targets``), and ``data/results/extension.md`` whole;
``data/results/comparison.md`` is generated whole (``mibe_lab.results.report``).
``python -m mibe_lab.results.generated`` rewrites them from the results folder (``--figure`` also
evaluates the README's figure, ``fig_speed_along_route.png``);
``--check`` lists the files whose committed text differs (``tests/test_reading.py``
fails on any). ``mibe-lab reproduce`` and ``--tables-only`` write the tables this reads.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from mibe_lab import settings
from mibe_lab.results.behaviour import speed_figure
from mibe_lab.results.extension import extension_markdown, extension_reading
from mibe_lab.results.files import results_dir
from mibe_lab.results.reading import headline, results_section
from mibe_lab.results.real_reading import real_reading
from mibe_lab.results.report import comparison_markdown
from mibe_lab.results.shield_targets import shield_reading

BLOCK = re.compile(r"(<!-- begin generated: (\w+) -->\n)(.*?)(<!-- end generated: \2 -->)", re.S)


def blocks(folder: Path, data_dir: Path | None = None) -> dict[str, str]:
    """The README's generated blocks by name."""
    return {
        "headline": headline(folder),
        "results": results_section(folder, data_dir),
        "extension": extension_reading(folder),
        "real_crowds": real_reading(folder),
        "shield": shield_reading(folder),
    }


def fill(text: str, generated: dict[str, str]) -> str:
    """``text`` with every generated block replaced by ``generated[name]``.

    Raises:
        ValueError: a block of ``text`` that ``generated`` does not name, or a name it lacks.
    """
    seen = set()

    def swap(m: re.Match[str]) -> str:
        name = m.group(2)
        if name not in generated:
            raise ValueError(f"generated block {name!r}; allowed: {sorted(generated)}")
        seen.add(name)
        return m.group(1) + generated[name].rstrip("\n") + "\n" + m.group(4)

    out = BLOCK.sub(swap, text)
    if missing := set(generated) - seen:
        raise ValueError(f"no generated block {sorted(missing)} in the text")
    return out


def outputs(folder: Path | None = None, root: Path | None = None) -> dict[Path, str]:
    """Every generated file and what it should hold now."""
    folder = Path(folder or results_dir())
    root = Path(root or settings.REPO_DATA.parent)
    readme = root / "README.md"
    return {
        readme: fill(readme.read_text(), blocks(folder)),
        folder / "comparison.md": comparison_markdown(folder) + "\n",
        folder / "extension.md": extension_markdown(folder) + "\n",
    }


def stale(folder: Path | None = None, root: Path | None = None) -> list[Path]:
    """The generated files whose text differs from what the results in ``folder`` generate."""
    return [p for p, text in outputs(folder, root).items() if not p.exists() or p.read_text() != text]


def main(argv: list[str] | None = None) -> int:
    """``python -m mibe_lab.results.generated [--check] [--results DIR]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=None, help="results folder (default data/results)")
    parser.add_argument("--check", action="store_true", help="only list the files that differ")
    parser.add_argument(
        "--figure",
        action="store_true",
        help="also evaluate the speed-along-the-route figure of the README (about a minute)",
    )
    args = parser.parse_args(argv)
    if args.figure:
        print(f"wrote {speed_figure('general_dense', Path(args.results or results_dir()))}")
    if args.check:
        old = stale(args.results)
        for path in old:
            print(f"differs from what the results generate: {path}")
        return 1 if old else 0
    for path, text in outputs(args.results).items():
        path.write_text(text)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
