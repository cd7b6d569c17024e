# Two set-up commands for a new user: `make run` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint bench clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/uvms run config/missions/paper.yaml --force --html

test: $(STAMP)
	$(BIN)/python -m pytest -q
	$(BIN)/ruff check uvms tests tools examples

bench: $(STAMP)
	$(BIN)/python tools/bench.py dynamics

clean:
	rm -rf $(VENV) results
