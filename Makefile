# Two commands on a fresh machine: `make demo` (the main job) and `make test` (the test suite).
# `make docs` builds the documentation site into site/.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: venv demo test docs bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

venv: $(BIN)/python
	$(BIN)/pip install -q -e ".[test,cluster,docs]"

demo: venv
	$(BIN)/safeplan demo --out out

test: venv
	$(BIN)/python -m pytest -q tests

docs: venv
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict -d site

bench: venv
	$(BIN)/python benchmarks/bench_reach.py

clean:
	rm -rf $(VENV) out build site .cache *.egg-info
