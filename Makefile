# neurorl: every target creates .venv when it is missing and installs the package into it.
VENV ?= .venv
PYTHON ?= python3
BIN := $(VENV)/bin
STAMP := $(VENV)/.neurorl-installed
export PYTHONHASHSEED := 0

.PHONY: setup demo test test-slow lint typecheck clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -e ".[deep,dev]"
	touch $(STAMP)

setup: $(STAMP)

# The main job: every reproduction in its quick form (see docs/scaling.md for the full scale).
demo: setup
	$(BIN)/neurorl reproduce lectures --quick --out results/demo/lectures
	$(BIN)/neurorl reproduce massi2022 --quick --out results/demo/massi2022
	@echo "figures: results/demo/*/*/figures/  report: results/demo/*/report.md"

lint: setup
	$(BIN)/ruff check src tests benchmarks

typecheck: setup
	$(BIN)/mypy

test: setup lint typecheck
	$(BIN)/pytest -m "not slow" -n 2 -q
	$(BIN)/pytest --doctest-modules src/neurorl -q -p no:cacheprovider

test-slow: setup
	$(BIN)/pytest -m slow -q

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
