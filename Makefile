# Two entry points for a fresh machine with Python >= 3.10 and make:
#   make course   set everything up, then open JupyterLab on notebooks/
#   make test     set everything up, then run the whole test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: course test setup

course: setup
	$(BIN)/jupyter lab notebooks/

test: setup
	$(BIN)/python -m pytest

setup: $(VENV)/.installed

# Re-install only when the dependencies change.
$(VENV)/.installed: pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@
