# Two entry points: `make reproduce` (the main job) and `make test`. Each creates or reuses .venv,
# installs the CPU build of torch first (so the package's torch range is already satisfied), then
# the package; a stamp file makes reruns quick when pyproject.toml has not changed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.mibe_lab_installed
CLUSTER_STAMP := $(VENV)/.mibe_lab_cluster_installed
BROWSER_STAMP := $(VENV)/.mibe_lab_browser_installed
TORCH_SPEC ?= torch==2.13.0
OUT ?= out/reproduce

.PHONY: reproduce test test-full test-browser lint bench notebooks notebooks-sync clean-venv

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q "$(TORCH_SPEC)"
	$(BIN)/python -m pip install -q -e ".[test]"
	$(BIN)/python -m pip install -q --no-deps pyrvo==0.4.3
	touch $(STAMP)

# the Ray backend's tests need the optional extra; `make reproduce` does not install it
$(CLUSTER_STAMP): $(STAMP)
	$(BIN)/python -m pip install -q -e ".[test,cluster]"
	touch $(CLUSTER_STAMP)

# the browser tests need JupyterLab and Playwright (the `browser` extra) and a system Chromium;
# Playwright never downloads a browser of its own (no `playwright install`)
$(BROWSER_STAMP): $(STAMP)
	$(BIN)/python -m pip install -q -e ".[test,browser]"
	touch $(BROWSER_STAMP)

reproduce: $(STAMP)
	$(BIN)/mibe-lab reproduce --out $(OUT)

# `make test`: the unit and property tests in the mode the environment sets (full unless
# MIBE_LAB_FAST=1), then every notebook under nbval in fast mode (small episode counts, minutes);
# `make test-full` runs the notebooks in full mode too, as a user's kernel would (see README)
NBVAL := -m pytest -q --nbval-lax --nbval-current-env --nbval-sanitize-with notebooks/sanitize.cfg notebooks
test: $(CLUSTER_STAMP)
	$(BIN)/python -m pytest -rs -m "not slow" tests
	MIBE_LAB_FAST=1 $(BIN)/python $(NBVAL)

test-full: $(CLUSTER_STAMP)
	MIBE_LAB_FAST=0 $(BIN)/python -m pytest -rs tests
	MIBE_LAB_FAST=0 $(BIN)/python $(NBVAL)

# the notebooks' explorers in JupyterLab and headless Chromium (tests/browser, fast mode); as root,
# Debian's chromium is installed when no Chromium is found
CHROMIUM_NAMES := /usr/lib/chromium/chromium chromium chromium-browser google-chrome google-chrome-stable
test-browser: $(BROWSER_STAMP)
	@found=$${MIBE_LAB_CHROMIUM:-}; \
	for name in $(CHROMIUM_NAMES); do \
		[ -n "$$found" ] || found=$$(command -v $$name 2>/dev/null || true); \
	done; \
	if [ -z "$$found" ]; then \
		if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
			echo "no Chromium found: apt-get install chromium"; \
			{ apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; } \
				|| { echo "make test-browser: apt-get could not install chromium; install a Chromium" \
					"or set MIBE_LAB_CHROMIUM to one" >&2; exit 1; }; \
		else \
			echo "make test-browser: no Chromium found ($(CHROMIUM_NAMES)); install Debian's" \
				"chromium (as root: apt-get install chromium) or set MIBE_LAB_CHROMIUM" >&2; exit 1; \
		fi; \
	fi
	MIBE_LAB_FAST=1 $(BIN)/python -m pytest -q tests/browser

lint: $(STAMP)
	$(BIN)/ruff check mibe_lab tests benchmarks notebooks
	$(BIN)/ruff format --check mibe_lab tests benchmarks

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_sim.py

notebooks: $(STAMP)
	$(BIN)/python -m pip install -q -e ".[notebooks]"
	$(BIN)/jupyter lab notebooks

# each notebooks/NN_topic.ipynb and its py:percent source NN_topic.py (notebooks/jupytext.toml):
# carry an edit of either to the other, then drop the cells' run timings;
# tests/test_notebook_sources.py fails while a pair disagrees
notebooks-sync: $(STAMP)
	$(BIN)/jupytext --sync notebooks/[0-9][0-9]_*.ipynb
	$(BIN)/python -m mibe_lab.viz.notebook strip notebooks/[0-9][0-9]_*.ipynb

clean-venv:
	rm -rf $(VENV)
