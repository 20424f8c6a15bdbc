"""Instructor scripts of the force control course (see docs/INSTRUCTOR.md).

    python instructor/regenerate.py [ASSIGNMENT ...] [--check]   notebooks/ from solutions/
    python instructor/collect.py ASSIGNMENT PATH                 place a class's submissions
    python instructor/grade_class.py ASSIGNMENT [...]            autograde the class in parallel (recommended)
    python instructor/report.py [ASSIGNMENT ...]                 instructor report (CSV + JSON)
    python instructor/autograde.py ASSIGNMENT                    autograde everyone, one at a time, report
    python instructor/feedback.py ASSIGNMENT                     feedback HTML, leak-checked
    python instructor/export_grades.py [--to FILE]               grades CSV

Each is a thin layer over nbgrader's own API and commands, configured by
nbgrader_config.py at the repo root.

What they share: common.py (nbgrader's API, assignments, leak check), grading_state.py
(the grading state on disk and the failure rules), review.py (what needs a human look),
seeds.py (the course secret and each student's grading seed), report.py (the report).
"""
