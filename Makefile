# Quick start: `make reproduce` (the paper's results) and `make test` (the test suite).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
OUT ?= results

.PHONY: reproduce test lint typecheck docs bench clean clean-cache

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-dev: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $@ $(VENV)/.installed

reproduce: $(VENV)/.installed
	$(BIN)/mesc reproduce --out $(OUT)

# pytest on every core (at most 4 workers, a test file per worker at a time, the files that
# compile drivers of their own first); the drivers of the built-in controller kinds are
# compiled before, split over the workers (tests/conftest.py)
test: $(VENV)/.installed-dev
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m mypy
	$(BIN)/python -m pytest -n auto --maxprocesses 4 --dist loadfile --no-loadscope-reorder

# mypy over src/ (configured in pyproject.toml)
typecheck: $(VENV)/.installed-dev
	$(BIN)/python -m mypy

# API reference from the docstrings (mkdocs + mkdocstrings) into site/
docs: $(VENV)/.installed-dev
	$(BIN)/python -m mkdocs build --strict

lint: $(VENV)/.installed-dev
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff format --check src tests benchmarks

clean:
	rm -rf $(VENV) results .pytest_cache site

clean-cache:
	rm -rf "$${MESC_CACHE_DIR:-$${XDG_CACHE_HOME:-$$HOME/.cache}/mesc}"
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
