# Two entry points on a fresh machine with only python3:
#   make demo   - the main job (writes results and a plot under out/)
#   make test   - the default test suite
# Each creates .venv and installs the package on first use.

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test slow stress ci bench lint

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m ibmdem_jax.jobs.main

# two pytest workers (pytest-xdist), one test file each at a time: the tests are
# mostly XLA compilation, which is single-threaded
test: $(STAMP)
	$(BIN)/python -m pytest -n 2 --dist loadfile

# the slow validation tests; pytest's exit 5 ("no tests collected") is not a failure
slow: $(STAMP)
	$(BIN)/python -m pytest -m slow -n 2 --dist loadfile || test $$? -eq 5

# the longest stress-matrix cases (about 30 min on 2 cores), outside CI's budget
stress: $(STAMP)
	$(BIN)/python -m pytest -m stress -n 2 --dist loadfile

bench: $(STAMP)
	$(BIN)/python -m pip install -q -e '.[bench]'
	$(BIN)/python benchmarks/run.py all

lint: $(STAMP)
	$(BIN)/ruff check .
