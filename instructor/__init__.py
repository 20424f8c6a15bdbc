"""Instructor scripts of the force control course (see docs/INSTRUCTOR.md, whose recipe
"A term, step by step" goes through them in order). From the repo root:

    .venv/bin/python instructor/term.py                          check term.toml, print every deadline
    .venv/bin/python instructor/regenerate.py [ASSIGNMENT ...] [--check]   notebooks/ from solutions/
    .venv/bin/python instructor/collect.py ASSIGNMENT PATH [--lms canvas|moodle|folders] [--force]
                                                                 file a folder or a Canvas / Moodle zip
    .venv/bin/python instructor/grade_class.py ASSIGNMENT [...] [--student S] [--force] [--clear-manual]
                                                                 autograde the class in parallel (recommended)
    .venv/bin/python instructor/autograde.py ASSIGNMENT [--student S]   the same grader, one worker
    .venv/bin/python instructor/report.py [ASSIGNMENT ...]       instructor report (CSV + JSON)
    .venv/bin/python instructor/manual_grade.py ASSIGNMENT STUDENT [GRADE_ID SCORE | --list | --clear ID | --keep CELL]
                                                                 manual grades without formgrader
    .venv/bin/python instructor/feedback.py ASSIGNMENT [--student S]    feedback HTML, leak-checked
    .venv/bin/python instructor/export_grades.py [--format canvas|moodle --assignment A]
                                                                 grading/grades.csv, or an LMS import file
    .venv/bin/python instructor/release.py [ASSIGNMENT ...]      the student release (make release)

Each is a thin layer over nbgrader's own API, commands and plugins, configured by
nbgrader_config.py at the repo root; deadlines come from term.toml.

What they share: common.py (nbgrader's API, assignments, leak check); the grading state:
grading_paths.py (where it lives on disk, markers, logs), instructor_lock.py, gradebook_safety.py
(damage check, copies, backups), staleness.py (what a grade depends on), resubmissions.py
(earlier submissions, their manual grades), failure_rules.py (statuses, what makes a student
FAILED); the grader grade_class.py = grading_plan.py + grading_workers.py + grading_record.py
(autograde.py is it with one worker); term.py (term.toml,
the late-penalty plugin, times in the course zone), lms_collect.py and lms_export.py (the
Canvas and Moodle collector and export plugins), review.py (what needs a human look),
seeds.py (the course secret and each student's grading seed), sandbox.py and integrity.py
(what a student's kernel can reach and change), report.py (the report), safe_unzip.py (LMS zips
unpacked for collect.py), nbgrader_hooks.py (the other nbgrader plugins).
"""
