# Two entry points for a fresh machine with Python 3.11 to 3.14 and make:
#   make course   set everything up, then open JupyterLab on notebooks/
#   make test     set everything up, then run the whole test suite (make test-fast: its fast tier)
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
# The course's JupyterLab settings (no news prompt, every cell drawn), for every user of this environment
LAB_SETTINGS := $(VENV)/share/jupyter/lab/settings/overrides.json

.PHONY: course test test-fast setup browser sandbox notebooks check-notebooks collect autograde feedback grades release site \
        bench-browser formgrader stats

FIRST  := 01_interaction_control/01_interaction_control.ipynb

course: setup           ## open JupyterLab on notebooks/, at the first assignment
	$(BIN)/jupyter lab $(if $(filter 0,$(shell id -u)),--allow-root) --ServerApp.root_dir=notebooks \
	  --LabApp.default_url=/lab/tree/$(FIRST)

# The suite on TEST_JOBS processes (pytest-xdist): the tests that share a graded class, the round trips, or a
# module's fixtures run on one worker (tests/conftest.py xdist_group); TEST_JOBS=0 runs them in this process.
TEST_JOBS ?= 2
# The course's own modules compiled once (compileall writes them even where PYTHONDONTWRITEBYTECODE is set,
# as on the build machines): else every kernel, script and worker of the suite compiles them again.
COMPILE = $(BIN)/python -m compileall -q course_lib instructor tests benchmarks
test: setup browser sandbox
	$(COMPILE)
	$(BIN)/python -m pytest -n $(TEST_JOBS) --dist loadgroup --no-loadscope-reorder

test-fast: setup        ## the edit loop: every test that grades, drives a browser or builds the release left out
	$(COMPILE)
	$(BIN)/python -m pytest -n $(TEST_JOBS) --dist loadgroup --no-loadscope-reorder -m "not integration and not browser and not release" -q

setup: $(VENV)/.installed $(LAB_SETTINGS)

# Instructors (see docs/INSTRUCTOR.md); A is an assignment folder, e.g. A=01_interaction_control
notebooks: setup        ## regenerate notebooks/ from solutions/
	$(BIN)/python instructor/regenerate.py
check-notebooks: setup  ## fail if notebooks/ is not what solutions/ generates
	$(BIN)/python instructor/regenerate.py --check
collect: setup          ## file a folder or an LMS zip: make collect A=... FROM=... [LMS=canvas|moodle|folders] [TIMES=file] [FORCE=1]
	$(BIN)/python instructor/collect.py $(A) $(FROM)$(if $(LMS), --lms $(LMS))$(if $(TIMES), --times $(TIMES))$(if $(filter-out 0,$(FORCE)), --force)
autograde: setup sandbox ## grade every submission of A on every core: make autograde A=...
	$(COMPILE)
	$(BIN)/python instructor/grade_class.py $(A)
feedback: setup         ## feedback pages for A, checked for hidden tests: make feedback A=...
	$(BIN)/python instructor/feedback.py $(A)
grades: setup           ## grading/grades.csv, or an LMS import file of one assignment: make grades [FORMAT=canvas|moodle A=...] [MISSING_AS_ZERO=1]
	$(BIN)/python instructor/export_grades.py$(if $(FORMAT), --format $(FORMAT))$(if $(A), $(foreach a,$(A),--assignment $(a)))$(if $(filter-out 0,$(MISSING_AS_ZERO)), --missing-as-zero)
formgrader: setup sandbox ## nbgrader's formgrader on the course (manual grading in the browser): make formgrader [PORT=8890]
	$(BIN)/python instructor/formgrader.py$(if $(PORT), --port $(PORT))
stats: setup            ## what the class got wrong, per graded cell: grading/reports/stats.html and .csv: make stats [A="NN ..."] [NAMES=1]
	$(BIN)/python instructor/stats.py $(A)$(if $(filter-out 0,$(NAMES)), --names)
bench-browser: setup browser ## Run All, Validate and a slider per assignment, timed in Chromium (test-artifacts/browser/)
	COURSE_BROWSER_TIMING=1 $(BIN)/python -m pytest tests/test_browser_timing.py -q
release: setup          ## the student release in release/ (no solutions, keys or hidden tests): make release [A="01_... 02_..."]
	$(BIN)/python instructor/release.py $(A)
# SOLUTIONS=1: the instructor's site (worked solutions, explanations; no hidden test) in site-solutions/
SOLUTIONS ?= 0
site: setup             ## the course's website in site/, from the student release: make site [SOLUTIONS=1]
	$(BIN)/python instructor/site.py$(if $(filter-out 0,$(SOLUTIONS)), --solutions)

# Re-install only when the dependencies change.
$(VENV)/.installed: pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

$(LAB_SETTINGS): jupyter/overrides.json $(VENV)/.installed
	mkdir -p $(dir $@) && cp jupyter/overrides.json $@

# The browser tests drive Debian's headless Chromium (Playwright cannot download browsers here).
# Installed when missing and possible (root on Debian); otherwise those tests fail and say why.
browser:
	@if [ -z "$$CHROMIUM" ] && ! command -v chromium-headless-shell >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "Installing Debian's headless Chromium for the browser tests..."; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium-headless-shell >/dev/null \
	      || command -v chromium >/dev/null 2>&1; \
	  elif ! command -v chromium >/dev/null 2>&1; then \
	    echo "Chromium not found: the browser tests will fail. Install it (Debian: apt-get install chromium-headless-shell) or set CHROMIUM=/path/to/chromium."; \
	  fi; \
	fi

# Grading runs each student's kernel in a bubblewrap sandbox (instructor/sandbox.py).
# Installed when missing and possible (root on Debian); otherwise grading refuses and says how.
sandbox:
	@if ! command -v bwrap >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "Installing Debian's bubblewrap for the grading sandbox..."; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq bubblewrap >/dev/null; \
	  else \
	    echo "bubblewrap not found: grading will refuse to start. Install it (Debian: apt-get install bubblewrap), or grade trusted submissions with --no-sandbox."; \
	  fi; \
	fi
