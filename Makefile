PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
PIP_VERSION := 26.3.1
# pip arguments for the install, e.g. PIP_ARGS='--extra-index-url https://download.pytorch.org/whl/cpu'
# on a machine whose pip does not already find torch 2.13.0+cpu
PIP_ARGS ?=
# uv arguments for `make lock`: LOCK_ARGS=--upgrade moves every package to its newest release
LOCK_ARGS ?=
# where `make lock` finds the CPU build of torch (this project's machines keep it in /opt/wheels)
TORCH_WHEELS ?= /opt/wheels

.PHONY: install lock test study bench lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet pip==$(PIP_VERSION)

# every package, runtime and development, at the exact version and hash of requirements.lock;
# navdoe itself is built with the lock's setuptools (no build isolation, nothing resolved)
$(STAMP): $(BIN)/python pyproject.toml requirements.lock
	$(BIN)/python -m pip install --quiet --require-hashes --no-deps $(PIP_ARGS) -r requirements.lock
	$(BIN)/python -m pip install --quiet --no-deps --no-build-isolation \
		--config-settings editable_mode=compat -e .
	touch $(STAMP)

install: $(STAMP)

# requirements.lock from pyproject.toml (the dev extra and the build group) and constraints.txt
lock: $(STAMP)
	$(BIN)/uv pip compile pyproject.toml --extra dev --group build --constraint constraints.txt \
		--generate-hashes --python-version 3.11 --python-platform x86_64-unknown-linux-gnu \
		--find-links $(TORCH_WHEELS) --custom-compile-command 'make lock' --quiet $(LOCK_ARGS) \
		--output-file requirements.lock

TEST_WORKERS ?= 2   # pytest-xdist processes (CI has 2 cores); each test file runs in one of them

test: lint
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile

study: $(STAMP)
	$(BIN)/doe run studies/paper.yaml
	$(BIN)/doe confirm studies/paper.yaml
	$(BIN)/doe report studies/paper.yaml

bench: $(STAMP)
	for f in bench/bench_*.py; do $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) runs build *.egg-info

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy
