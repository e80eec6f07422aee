# gddpg: `make demo` runs the main job, `make test` runs every test (notebooks included), `make course` opens the
# notebooks, `make docs` builds the documentation site offline (build/site/), `make docs-test` checks it in Chromium.
# Each creates .venv from environment.txt when it is missing or older than environment.txt.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# One BLAS thread: the linear algebra here is small, and threads only contend on 2 cores.
export OPENBLAS_NUM_THREADS ?= 1
STAMP := $(VENV)/.installed

.PHONY: demo test lint format bench clean course docs docs-test

$(STAMP): environment.txt pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r environment.txt
	$(PY) -m pip install --quiet --no-deps -e .
	touch $(STAMP)

demo: $(STAMP)
	$(PY) -m gddpg demo --out runs/demo

lint: $(STAMP)
	$(PY) -m ruff check gddpg tests
	$(PY) -m ruff format --check gddpg tests

format: $(STAMP)
	$(PY) -m ruff format gddpg tests
	$(PY) -m ruff check --fix gddpg tests

test: $(STAMP) lint
	bash tests/ensure_chromium.sh
	bash tests/ensure_mathjax.sh
	$(PY) -m pytest -n auto -m "not docs" tests
	FAST=1 GDDPG_SOLUTIONS=1 $(PY) -m pytest -n auto --nbmake --nbmake-timeout=600 notebooks

course: $(STAMP)
	$(VENV)/bin/jupyter lab notebooks/

# Every notebook executed in fast mode, the results pages, the replays, the CLI and API references; offline.
docs: $(STAMP)
	$(PY) docs/build.py

# Builds a subset of the site (every page, one notebook) and opens it in headless Chromium.
docs-test: $(STAMP)
	bash tests/ensure_chromium.sh
	$(PY) -m pytest -m docs tests/test_docs_site.py

bench: $(STAMP)
	$(PY) -m gddpg bench env
	$(PY) -m gddpg bench viz

clean:
	rm -rf runs .pytest_cache build
