# Two commands for a fresh machine with Python >= 3.10 and make:
#   make course   set everything up in .venv/, then open JupyterLab at the first assignment
#   make test     set everything up in .venv/, then check it: course_lib's tests and every notebook
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
# The course's JupyterLab settings (no news prompt, no update check, every cell drawn)
LAB_SETTINGS := $(VENV)/share/jupyter/lab/settings/overrides.json
# nbgrader's instructor tools (formgrader, create assignment, courses) hidden: only Validate stays
LAB_PAGE     := $(VENV)/etc/jupyter/labconfig/page_config.json
SERVER_CONF  := $(VENV)/etc/jupyter/jupyter_server_config.d/zz_course_student.json
FIRST  := {{first_assignment}}

.PHONY: course test setup

course: setup           ## open JupyterLab on notebooks/, at the first assignment
	$(BIN)/jupyter lab $(if $(filter 0,$(shell id -u)),--allow-root) --ServerApp.root_dir=notebooks \
	  --ServerApp.default_url=/lab/tree/$(FIRST)

test: setup             ## check the set-up: course_lib's tests, then every notebook run as you would
	$(BIN)/python -m pytest

setup: $(VENV)/.installed $(LAB_SETTINGS) $(LAB_PAGE) $(SERVER_CONF)

# Re-install only when the dependencies change.
$(VENV)/.installed: pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

$(LAB_SETTINGS): jupyter/overrides.json $(VENV)/.installed
	mkdir -p $(dir $@) && cp jupyter/overrides.json $@

$(LAB_PAGE): jupyter/page_config.json $(VENV)/.installed
	mkdir -p $(dir $@) && cp jupyter/page_config.json $@

$(SERVER_CONF): jupyter/jupyter_server_config.json $(VENV)/.installed
	mkdir -p $(dir $@) && cp jupyter/jupyter_server_config.json $@
