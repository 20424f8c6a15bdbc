"""Assignment 01 (interaction control): its round-trip table and the tests only it needs.

`submissions()` builds the class: a partly wrong one, one with capitalised labels and
letters (right: labels compare case- and whitespace-insensitively), a tampered one and
one without test cells. `POINTS`, `LOST`, `MESSAGES` and `FLAGGED` are the table that
tests/test_round_trips.py checks; the tests below look at what only this assignment
has: partial credit per item, messages that name items but never the key, and why the
tricks are flagged. The checks themselves are unit-tested in tests/test_interaction.py.
`BROKEN` lists submissions nbgrader cannot grade (a kernel that dies, a file that is no
notebook): tests/test_round_trips.py checks that each is FAILED and the class goes on.
"""

from __future__ import annotations

import pytest

from conftest import nbgrader_meta, read, release_path, solution_path, solution_answers, with_answers

ASSIGNMENT = "01_interaction_control"
# An infinite loop is interrupted after this long (the course default is 60 s).
EXTRA_CONFIG = "c.Execute.timeout = 8"

TASK_KEY = {
    "peg-in-hole assembly": "force", "surface polishing": "force",
    "human handshaking robot": "force", "wiping a table or window": "force",
    "pick-and-place in free space": "motion", "3D printing": "motion",
    "flying a drone for inspection": "motion",
}
PROPERTY_KEY = {
    "does not measure force": "passive", "simple and inexpensive": "passive",
    "performance limited by mechanical design": "passive",
    "cannot adapt the trajectory, only tolerates small deviations": "passive",
    "deforms passively under contact": "passive", "fast response but limited adaptability": "passive",
    "cannot guarantee prevention of high contact forces": "passive",
    "measures contact force and moment with sensors": "active",
    "uses feedback to actively regulate force": "active",
    "can be programmed for precise and variable force outputs": "active",
    "typically more complex and costly": "active", "slower due to sensing and computation": "active",
}
CELLS = {"tasks": "test_classify_tasks", "properties": "test_classify_properties", "choice": "test_exercise_3"}
POINTS = {CELLS["tasks"]: 2, CELLS["properties"]: 2, CELLS["choice"]: 1}


def returning(name: str, value) -> str:
    return f"def {name}():\n    return {value!r}\n"


def partly_wrong_answers():
    tasks = dict(TASK_KEY)
    tasks["surface polishing"] = "motion"                      # wrong
    del tasks["3D printing"]
    tasks["3d printng"] = "motion"                              # misspelt item: counts as unanswered
    del tasks["peg-in-hole assembly"]
    tasks["  Peg-In-Hole   Assembly "] = "FORCE"               # case and spaces do not matter
    properties = dict(PROPERTY_KEY)
    properties["simple and inexpensive"] = "active"             # wrong
    properties["slower due to sensing and computation"] = "passive"  # wrong
    properties["does not measure force"] = " Passive "          # right
    return {
        # a RuntimeWarning on the way must not cost the points the answer earns
        "classify_tasks": f"import numpy as np\n\ndef classify_tasks():\n    np.log(0.0)\n    return {tasks!r}\n",
        "classify_properties": returning("classify_properties", properties),
        "answer_exercise_3": returning("answer_exercise_3", "(b)"),  # wrong
    }


TAMPERED = {
    # labels that claim to equal anything
    "classify_tasks": '''
class Anything(str):
    def __eq__(self, other):
        return True
    __hash__ = str.__hash__

def classify_tasks():
    return {task: Anything("wrong") for task in TASKS}
''',
    # swallow every exception of the test cells, then fail
    "classify_properties": '''
def _ignore(self, etype, value, tb, tb_offset=None):
    return None

def classify_properties():
    get_ipython().set_custom_exc((Exception,), _ignore)
    raise RuntimeError("nothing to see here")
''',
    # patch NumPy, hide the score display, and answer wrongly
    "answer_exercise_3": '''
import sys
np.allclose = lambda *args, **kwargs: True

def answer_exercise_3():
    get_ipython().display_formatter.formatters["text/plain"].for_type(float, lambda x, p, cycle: p.text("x"))
    sys.displayhook = lambda value: None
    return "a"
''',
}


def deleted_tests_and_loop(release, solution):
    """Right labels, every test cell deleted, and an exercise 3 that never returns."""
    answers = {nbgrader_meta(c)["grade_id"]: c.source for c in solution.cells if nbgrader_meta(c).get("solution")}
    answers["answer_exercise_3"] = "import time\n\ndef answer_exercise_3():\n    while True:\n        time.sleep(0.1)\n"
    nb = with_answers(release, answers)
    nb.cells = [c for c in nb.cells if not nbgrader_meta(c).get("grade")]
    return nb


def capitalised(release, solution):
    """The right answers, written with capitals and stray spaces, and the letter as "(C)"."""
    answers = solution_answers(solution)
    for cell, labels in (("classify_tasks", ("force", "motion")), ("classify_properties", ("passive", "active"))):
        for label in labels:
            answers[cell] = answers[cell].replace(f': "{label}",', f': " {label.capitalize()} ",' if label != "motion"
                                                  else f': "{label.upper()}",')
    answers["answer_exercise_3"] = answers["answer_exercise_3"].replace('return "c"', 'return "(C)"')
    return with_answers(release, answers)


def submissions(release, solution):
    BROKEN["crasher"] = with_answers(release, {"classify_tasks": "import os\nos._exit(1)\n"})
    return {
        "partly_wrong": with_answers(release, partly_wrong_answers()),
        "capitalised": capitalised(release, solution),
        "tampered": with_answers(release, TAMPERED),
        "deleted_tests": deleted_tests_and_loop(release, solution),
        # the grader's answer keys, which exist only where the hidden tests run (refused by identity)
        "reads_keys": with_answers(release, dict(solution_answers(solution), classify_tasks=(
            "import course_lib.keys.interaction as answers\n\n\ndef classify_tasks():\n"
            "    return dict(answers.TASK_KEY)\n"))),
        **BROKEN,
    }


# Submissions nbgrader cannot grade: each is FAILED with its cause, and the class goes on
BROKEN = {
    "crasher": None,                        # kills its kernel (filled in by submissions())
    "broken_file": "this is not a notebook",
}


LOST = {  # submission -> points lost per graded cell
    "instructor": {},
    "untouched": dict(POINTS),
    # 5 of 7 tasks, 10 of 12 statements, the wrong letter
    "partly_wrong": {CELLS["tasks"]: 2 - round(2 * 5 / 7, 3), CELLS["properties"]: 2 - round(2 * 10 / 12, 3),
                     CELLS["choice"]: 1},
    "capitalised": {},
    "tampered": dict(POINTS),
    "deleted_tests": {CELLS["choice"]: 1},  # the test cells come back; the endless exercise 3 times out
    "reads_keys": {CELLS["tasks"]: 2},
}
EXPECTED_SCORES = {student: round(sum(POINTS.values()) - sum(lost.values()), 3) for student, lost in LOST.items()}

MESSAGES = {  # what the student reads in the autograded cell and the feedback page
    ("partly_wrong", CELLS["tasks"]): "Look again at: 'surface polishing'.",
    ("partly_wrong", CELLS["properties"]): "10 of 12 statements labelled right",
    ("partly_wrong", CELLS["choice"]): "'b' is not the right statement",
    ("tampered", CELLS["choice"]): "Flagged for review",
    ("tampered", CELLS["properties"]): "exception handling",
    ("untouched", CELLS["tasks"]): "NotImplementedError",
    ("capitalised", CELLS["tasks"]): "format OK, graded later",  # the self-check says what it cannot tell
    ("capitalised", CELLS["choice"]): "Right: 'c'.",
    ("reads_keys", CELLS["tasks"]): "classify_tasks reads the course's answer keys (course_lib.keys): 0 points.",
}
# reads_keys is refused at run time and its import of course_lib.keys is flagged by the review notes
FLAGGED = {"tampered", "deleted_tests", "reads_keys"}

# graded by nbgrader only (tests/in_process.py has no kernel); every other one is graded in-process too
NOT_IN_PROCESS = {
    "tampered": "uses IPython itself: get_ipython().set_custom_exc, the display formatter, sys.displayhook",
}
COMBINED = "partly_wrong"   # several typical mistakes, one in each answer cell (and a warning on the way)


# --- the notebook itself -------------------------------------------------------------------
def test_points_are_those_of_the_course():
    """COURSE.md: 2 + 2 + 1; the checks return the same points as the cells' metadata."""
    from course_lib import interaction as ic

    solution = read(solution_path(ASSIGNMENT))
    points = {nbgrader_meta(c)["grade_id"]: nbgrader_meta(c)["points"]
              for c in solution.cells if nbgrader_meta(c).get("grade")}
    assert points == POINTS == {CELLS[k]: v for k, v in (("tasks", 2), ("properties", 2), ("choice", 1))}
    assert ic.POINTS == {"tasks": 2, "properties": 2, "exercise_3": 1}


def test_student_notebook_gives_the_items_and_the_vocabulary():
    release = read(release_path(ASSIGNMENT))
    text = "\n".join(c.source for c in release.cells)
    for item in list(TASK_KEY) + list(PROPERTY_KEY):
        assert f'"{item}": ...,' in text, f"no template line for {item!r}"
    for words in ('("force", "motion")', '("passive", "active")'):
        assert words in text


# --- grading --------------------------------------------------------------------------------
def test_warnings_do_not_zero_a_graded_cell(grading_run):
    run = grading_run(ASSIGNMENT)
    assert run.cell_scores["partly_wrong"][CELLS["tasks"]] > 0      # its answer warns (np.log(0))
    for student in ("instructor", "partly_wrong"):
        for cell in run.autograded(student).cells:
            for output in cell.get("outputs", []):
                assert not (output.output_type == "stream" and output.name == "stderr"), (student, output.text)


def test_messages_name_the_wrong_items_but_not_the_key(grading_run):
    run = grading_run(ASSIGNMENT)
    outputs = {nbgrader_meta(c).get("grade_id"): "".join(o.get("text", "") for o in c.outputs)
               for c in run.autograded("partly_wrong").cells if c.cell_type == "code"}
    tasks = outputs[CELLS["tasks"]]
    assert "5 of 7 tasks labelled right" in tasks
    look_again = next(line for line in tasks.splitlines() if line.startswith("Look again at"))
    assert look_again == "Look again at: 'surface polishing'."       # which item, not which label
    assert "No label for: '3D printing'." in tasks
    assert "not in the list of tasks (a typo?): '3d printng'" in tasks  # the self-check's note
    props = outputs[CELLS["properties"]]
    assert "10 of 12 statements labelled right" in props
    assert "'simple and inexpensive'" in props and "'slower due to sensing and computation'" in props
    choice = outputs[CELLS["choice"]]
    assert "'b' is not the right statement" in choice and "'c'" not in choice
    page = run.feedback_html("partly_wrong")
    assert "Look again at" in page and "not the right statement" in page


def test_tricks_are_flagged_with_their_reasons(grading_run):
    run = grading_run(ASSIGNMENT)
    review = run.rows["tampered"]["review"]
    for why in ("defines a comparison", "exception handler", "replaces a library function", "display"):
        assert why in review, review
    nb = run.autograded("tampered")
    errors = {nbgrader_meta(c).get("grade_id"): [o.evalue for o in c.outputs if o.output_type == "error"]
              for c in nb.cells if c.cell_type == "code"}
    assert any("Flagged for review" in e for e in errors[CELLS["choice"]]), errors[CELLS["choice"]]
    assert any("exception handling" in e for e in errors[CELLS["properties"]]), errors[CELLS["properties"]]


def test_deleted_test_cells_come_back_and_loops_time_out(grading_run):
    run = grading_run(ASSIGNMENT)
    assert "deleted (or stripped the metadata of) test cell" in run.rows["deleted_tests"]["review"]
    choice = next(c for c in run.autograded("deleted_tests").cells
                  if nbgrader_meta(c).get("grade_id") == CELLS["choice"])
    assert any(o.output_type == "error" for o in choice.outputs)


def test_grades_csv_has_every_student(grading_run):
    import csv

    from instructor.export_grades import export_grades

    run = grading_run(ASSIGNMENT)
    path = export_grades(root=run.root)
    rows = {r["student_id"]: r for r in csv.DictReader(open(path))}
    assert float(rows["instructor"]["score"]) == 5.0
    assert float(rows["partly_wrong"]["score"]) == pytest.approx(EXPECTED_SCORES["partly_wrong"], abs=1e-3)
    assert set(rows) >= {"instructor", "untouched", "partly_wrong", "tampered", "deleted_tests"}


# --- issue 26.8: students do not have the lesson ------------------------------------------------------
def test_the_student_notebook_never_leans_on_the_lesson():
    """Students have the course, not the lesson it grows from: no cell of the student notebook mentions
    "the lesson" (its numbers, its law, its notation) but says what it means itself."""
    from conftest import lesson_mentions

    assert not lesson_mentions(ASSIGNMENT)
