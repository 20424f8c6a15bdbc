"""Instructor scripts of the force control course (see docs/INSTRUCTOR.md).

    python instructor/regenerate.py [ASSIGNMENT ...] [--check]   notebooks/ from solutions/
    python instructor/collect.py ASSIGNMENT PATH                 place a class's submissions
    python instructor/autograde.py ASSIGNMENT                    autograde everyone, report
    python instructor/feedback.py ASSIGNMENT                     feedback HTML, leak-checked
    python instructor/export_grades.py [--to FILE]               grades CSV

Each is a thin layer over nbgrader's own API and commands, configured by
nbgrader_config.py at the repo root.
"""
