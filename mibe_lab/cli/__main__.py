"""``python -m mibe_lab.cli``: the ``mibe-lab`` command line."""

from mibe_lab.cli import main

raise SystemExit(main())
