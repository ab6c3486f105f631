# dexlab: the two commands for a fresh machine are `make run` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-dev

.PHONY: run test install lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip setuptools wheel

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

## Run the whole system on its embedded defaults (SQLite, embedded broker) until Ctrl-C.
run: $(STAMP)
	$(BIN)/dexlab up

## Run the whole test suite (and PostgreSQL + Redis too when DEXLAB_TEST_* are set).
test: $(STAMP)
	bash scripts/ensure-test-tools.sh
	$(BIN)/ruff check backend worker gateway tests benchmarks scripts
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/episode_storage.py

clean:
	rm -rf var .pytest_cache .ruff_cache
