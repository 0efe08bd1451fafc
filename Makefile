# PoreSPH: `make run` runs the main case, `make test` the test suite (`make test-fast`
# without the tests marked slow).
# Each creates .venv in the repository root when it is missing and installs the
# package (pinned, wheel-only dependencies) into it.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
MAIN_CASE ?= cases/solitary_porous.toml
export OPENBLAS_NUM_THREADS ?= 1

.PHONY: run test test-fast venv bench clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --only-binary=:all: -e ".[test]"
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/poresph run $(MAIN_CASE) --force

test: $(STAMP)
	$(BIN)/python -m pytest -q

# the suite without the tests marked slow (coarse case runs, killed subprocesses): < 2 min
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_scaling.py

clean:
	rm -rf runs .pytest_cache
