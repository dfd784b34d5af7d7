# clampopt — every target runs inside .venv (created by `make venv`).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
CONFIG ?= configs/pocket.yaml

.PHONY: venv test bench static optimize clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python benchmarks/bench.py

static: $(STAMP)
	$(BIN)/clampopt static $(CONFIG) --pass first

clean:
	rm -rf $(VENV) results/*/ 
