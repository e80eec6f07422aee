# gddpg: `make demo` runs the main job, `make test` runs every test (notebooks included).
# Both create .venv from environment.txt when it is missing or older than environment.txt.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
# One BLAS thread: the linear algebra here is small, and threads only contend on 2 cores.
export OPENBLAS_NUM_THREADS ?= 1
STAMP := $(VENV)/.installed

.PHONY: demo test lint format bench clean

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
	$(PY) -m pytest tests
	FAST=1 GDDPG_SOLUTIONS=1 $(PY) -m pytest --nbmake --nbmake-timeout=600 notebooks

bench: $(STAMP)
	$(PY) -m gddpg bench env
	$(PY) -m gddpg bench viz

clean:
	rm -rf runs .pytest_cache
