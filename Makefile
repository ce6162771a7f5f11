# mesosteel — two commands that work on a fresh machine:
#   make demo   creates .venv, installs mesosteel, runs the default case, says where the pictures are
#   make test   same environment plus test dependencies, runs the test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
DEMO_OUT ?= outputs/demo

.PHONY: demo test test-slow bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(VENV)/.base: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install -q -e .
	touch $@

$(VENV)/.test: $(VENV)/.base
	$(BIN)/python -m pip install -q -e ".[test]"
	touch $@

demo: $(VENV)/.base
	$(BIN)/mesosteel run --out $(DEMO_OUT) --force

test: $(VENV)/.test
	$(BIN)/python -m pytest -m "not slow" -q

test-slow: $(VENV)/.test
	$(BIN)/python -m pytest -m slow -q

bench: $(VENV)/.base
	$(BIN)/python benchmarks/pf_stencil.py

clean:
	rm -rf $(VENV) outputs build src/*.egg-info
