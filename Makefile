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

demo: $(VENV)/.installed
	$(BIN)/radopt paper table1
	$(BIN)/radopt paper figures --out $(OUT)/paper
	$(BIN)/radopt geometry --plot $(OUT)/geometry.png
	$(BIN)/radopt allocate --torque=2e-6,-1e-6,5e-7 --failed 3,17
	@echo "demo figures written to $(OUT)/"

test: $(VENV)/.installed-dev
	$(BIN)/python -m pytest -q

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

format: $(VENV)/.installed-dev
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

bench: $(VENV)/.installed-dev
	@for b in benchmarks/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) results .pytest_cache
