"""Every assignment's nbgrader round trip, judged from its table.

An assignment's test module `tests/test_<assignment>.py` holds its table:

    POINTS      {grade_id: points}                       the graded cells, as designed
    MISTAKES    {student: [(answer cell, old text, new text), ...]}   wrong submissions,
                built by conftest.with_mistakes (or a `submissions(release, solution)`
                function for anything else, e.g. alternative-correct answers)
    LOST        {student: [grade_id, ...] or {grade_id: points lost}}   what each loses;
                "instructor" loses nothing, "untouched" everything
    MESSAGES    {(student, grade_id): text}              what the student must read there
    FLAGGED     {student, ...}                           submissions that must be flagged for
                review (every other one must not be)
    BROKEN      {student: notebook or raw text}          submissions nbgrader cannot grade: each
                must end FAILED, scored 0, while the rest of the class is graded

conftest.grade runs the round trip once per session (real nbgrader, the course's
instructor scripts); this module checks the table against it. Tests that only one
assignment needs stay in its own module.
"""

from __future__ import annotations

import pytest

from conftest import ASSIGNMENTS, assignment_module, output_text
from instructor.common import page_text

TABLES = {a: m for a in ASSIGNMENTS if (m := assignment_module(a)) is not None and hasattr(m, "LOST")}


def lost_points(table, student) -> dict[str, float]:
    """{grade_id: points lost} of a student, from a list of whole cells or a dict."""
    lost = table.LOST[student]
    return {cell: float(table.POINTS[cell]) for cell in lost} if isinstance(lost, (list, tuple, set)) \
        else {cell: float(points) for cell, points in lost.items()}


def expected_scores(table) -> dict[str, float]:
    total = sum(table.POINTS.values())
    scores = {student: round(total - sum(lost_points(table, student).values()), 3) for student in table.LOST}
    return {**scores, **{student: 0.0 for student in getattr(table, "BROKEN", {})}}


def _cases(attribute):
    return [(a, key) for a, table in TABLES.items() for key in getattr(table, attribute, {})]


def _errors(nb):
    """{cell id: error text} of an autograded notebook, to explain a wrong score."""
    return {cell.get("id"): f"{o.get('ename')}: {o.get('evalue', '')[:300]}"
            for cell in nb.cells if cell.cell_type == "code"
            for o in cell.get("outputs", []) if o.get("output_type") == "error" or o.get("name") == "stderr"}


@pytest.mark.parametrize("assignment", list(TABLES))
def test_points_per_cell_are_as_designed(grading_run, assignment):
    assert grading_run(assignment).max_scores == TABLES[assignment].POINTS


@pytest.mark.parametrize("assignment", list(TABLES))
def test_the_table_names_the_two_reference_submissions(assignment):
    table = TABLES[assignment]
    assert lost_points(table, "instructor") == {}
    assert lost_points(table, "untouched") == {c: float(p) for c, p in table.POINTS.items()}


@pytest.mark.parametrize("assignment, student", _cases("LOST"))
def test_each_submission_loses_exactly_its_points(grading_run, assignment, student):
    run, table = grading_run(assignment), TABLES[assignment]
    lost = lost_points(table, student)
    expected = {cell: round(points - lost.get(cell, 0.0), 3) for cell, points in table.POINTS.items()}
    got = {cell: None if score is None else round(float(score), 3) for cell, score in run.cell_scores[student].items()}
    assert got == expected, (student, run.rows[student], _errors(run.autograded(student)))
    assert run.total(student) == pytest.approx(expected_scores(table)[student], abs=1e-3)


@pytest.mark.parametrize("assignment, case", _cases("MESSAGES"))
def test_students_read_what_went_wrong(grading_run, assignment, case):
    """The autograded cell names the mistake, and the feedback page shows it."""
    run, (student, grade_id) = grading_run(assignment), case
    message = TABLES[assignment].MESSAGES[case]
    text = output_text(run.autograded(student), grade_id)
    assert message in text, text
    assert message in page_text(run.feedback_html(student))


@pytest.mark.parametrize("assignment", list(TABLES))
def test_feedback_shows_no_hidden_test_code(grading_run, assignment):
    assert grading_run(assignment).feedback_problems == []


@pytest.mark.parametrize("assignment, student", _cases("LOST"))
def test_only_tampering_is_flagged_for_review(grading_run, assignment, student):
    row = grading_run(assignment).rows[student]
    if student in getattr(TABLES[assignment], "FLAGGED", set()):
        assert row["review"], f"{student} should be flagged for review"
    else:
        assert not row["review"], (student, row["review"])


@pytest.mark.parametrize("assignment", [a for a, t in TABLES.items() if getattr(t, "BROKEN", None)])
def test_a_submission_that_cannot_be_graded_does_not_stop_the_class(grading_run, assignment):
    run, table = grading_run(assignment), TABLES[assignment]
    for student in table.BROKEN:
        assert run.rows[student]["status"].startswith("FAILED"), run.rows[student]
        assert run.total(student) == 0.0
    assert {s for s, row in run.rows.items() if row["status"] == "graded"} >= set(table.LOST)
