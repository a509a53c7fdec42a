# radopt: two commands on a fresh machine with Python 3.11 and pip.
#   make demo   creates .venv, installs radopt, runs the main job on the default problem
#   make test   creates .venv if missing, installs with dev extras, runs every test
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
OUT ?= results/demo

.PHONY: demo test lint format bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-dev: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $@ $(VENV)/.installed

# The main job: hold inertial pointing against SRP with the full thermal NMPC, on a plant
# that differs from the model (problems/hold_srp.toml, shortened to DEMO_S seconds).
DEMO_S ?= 300
demo: $(VENV)/.installed
	$(BIN)/radopt mpc problems/hold_srp.toml --controller full --duration $(DEMO_S) --out $(OUT)/hold_srp
	$(BIN)/radopt paper table1
	$(BIN)/radopt paper figures --out $(OUT)/paper
	$(BIN)/radopt geometry --plot $(OUT)/geometry.png
	@echo "demo outputs written to $(OUT)/ (closed-loop plots in $(OUT)/hold_srp/)"

# pytest workers balanced by work stealing; three on the contract's two cores, so that the
# suite keeps both cores busy while another job runs beside it (two: 1108 s of pytest beside a
# CPU-bound process). One process: make test TEST_WORKERS=0
TEST_WORKERS ?= 3
test: $(VENV)/.installed-dev
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist worksteal

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports --no-cache
	$(BIN)/mypy

format: $(VENV)/.installed-dev
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

bench: $(VENV)/.installed-dev
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done
	$(BIN)/radopt bench mpc

clean:
	rm -rf $(VENV) results .pytest_cache
