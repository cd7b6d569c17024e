# Two set-up commands for a new user: `make run` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test lint bench clean constraints

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml constraints.txt | $(BIN)/python
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/uvms run config/missions/paper.yaml --force --html

test: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist loadfile
	$(BIN)/ruff check uvms tests tools examples
	$(BIN)/lint-imports --no-cache

bench: $(STAMP)
	$(BIN)/python tools/bench.py dynamics

# after a dependency change has passed `make test`: pin what it passed with
constraints: $(STAMP)
	(echo "# The versions the test suite last passed with (make constraints rewrites this file from .venv)."; \
	 $(BIN)/python -m pip freeze --exclude-editable | grep -v '^uvms') > constraints.txt

clean:
	rm -rf $(VENV) results
