# Two commands on a fresh clone (README's quick start):
#   make run    set up .venv and run the main job on its defaults
#   make test   set up .venv and run the test suite
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
# extras installed by the set-up; torch is pinned in pyproject.toml (2.13.0, the CPU build)
EXTRAS ?= all

.PHONY: setup run test test-all lint bench clean clean-cache

$(BIN)/prosthesis: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[$(EXTRAS)]"
	touch $@

setup: $(BIN)/prosthesis

# the main job on its defaults: PPO on the walking patient (about 5 minutes on 2 cores), then the
# policy beside the constant and finite-state devices on 20 episode seeds: table, figure and
# summary.json in runs/quickstart (a second `make run` reuses the finished run and re-prints)
run: setup
	$(BIN)/prosthesis quickstart --config configs/envs/quickstart.yaml --out runs/quickstart
	@echo "(prosthesis is installed in $(VENV), not on your PATH: run 'source $(VENV)/bin/activate' first, or type $(BIN)/prosthesis)"

# the fast subset (tests marked slow are skipped by pyproject's addopts)
test: setup
	$(BIN)/python -m pytest -q

# everything, the slow tests included (what CI runs)
test-all: setup
	$(BIN)/python -m pytest -q -m "slow or not slow"

# ruff over the tree, configured in pyproject.toml (CI runs it before the tests: .ci/run)
lint: setup
	$(BIN)/ruff check .

bench: setup
	$(BIN)/prosthesis bench

clean:
	rm -rf $(VENV) build *.egg-info

# numba's on-disk cache does not notice edits to a *called* kernel in another file: after editing
# physics/ or gait/ kernels, clear it (or the stale compiled code keeps running)
clean-cache:
	find prosthesis_env -name "*.nbi" -delete -o -name "*.nbc" -delete
