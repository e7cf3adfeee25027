# Two entry points: `make reproduce` (the main job) and `make test`. Each creates or reuses .venv,
# installs the CPU build of torch first (so the package's torch range is already satisfied), then
# the package; a stamp file makes reruns quick when pyproject.toml has not changed.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.mibe_lab_installed
CLUSTER_STAMP := $(VENV)/.mibe_lab_cluster_installed
TORCH_SPEC ?= torch==2.13.0
OUT ?= out/reproduce

.PHONY: reproduce test lint bench notebooks clean-venv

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

reproduce: $(STAMP)
	$(BIN)/mibe-lab reproduce --out $(OUT)

test: $(CLUSTER_STAMP)
	$(BIN)/python -m pytest -q -m "not slow" tests
	$(BIN)/python -m pytest -q --nbval-lax --nbval-current-env \
		--nbval-sanitize-with notebooks/sanitize.cfg notebooks

lint: $(STAMP)
	$(BIN)/ruff check mibe_lab tests benchmarks notebooks

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_sim.py

notebooks: $(STAMP)
	$(BIN)/python -m pip install -q -e ".[notebooks]"
	$(BIN)/jupyter lab notebooks

clean-venv:
	rm -rf $(VENV)
