PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install test study bench lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml constraints.txt
	$(BIN)/python -m pip install --quiet -c constraints.txt --config-settings editable_mode=compat -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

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
