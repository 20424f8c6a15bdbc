# The same two commands as `python3 course.py` and `python3 course.py test` (see README.md), for those who
# prefer make. course.py does the work: it sets up .venv/, installs the course's JupyterLab settings and
# opens JupyterLab at the first assignment, or runs the set-up check.
PYTHON ?= python3

.PHONY: course test

course:                 ## set up .venv/, then open JupyterLab at the first assignment
	$(PYTHON) course.py

test:                   ## set up .venv/, then check it: course_lib's tests and every notebook as released
	$(PYTHON) course.py test
