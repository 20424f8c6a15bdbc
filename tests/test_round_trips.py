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

    ROUND_TRIP  {student, ...}                           the submissions that go through nbgrader (default:
                conftest.round_trip_students: instructor, untouched, COMBINED, the
                alternative-correct ones (each itself or inside its COMBINED_ALTERNATIVES
                submission), BROKEN, FLAGGED, NOT_IN_PROCESS)
    COMBINED    student                                  the one submission with several typical mistakes in
                different cells (default "several_mistakes")
    COMBINED_ALTERNATIVES  {student: [part, ...]}        alternative-correct submissions that can coexist in one
                notebook (they change different cells, or different lines of one), built from
                the parts' own edits: nbgrader grades the combined one, full marks, for them
                all; each part is still a row of LOST, graded in-process on its own. Two forms
                of one answer cannot coexist (one would hide the other): they stay separate
    NOT_IN_PROCESS  {student: why}                       submissions only a kernel can grade

Every submission of LOST (but NOT_IN_PROCESS) is graded in-process (tests/in_process.py:
no nbgrader, no kernel): its points per cell and its MESSAGES are checked there, and its
code must raise no review note unless it is FLAGGED. conftest.grade runs the real round trip
(nbgrader, the course's instructor scripts) once per session for the ROUND_TRIP
submissions; the nbgrader tests below check those, feedback pages and review flags
included. A combined alternative holds every line its parts change, and no other change
(test_a_combined_alternative_holds_each_part_s_edits), so that none of them is dropped on the
way. Tests that only one assignment needs stay in its own module.
"""

from __future__ import annotations

import nbformat
import pytest

from conftest import (ASSIGNMENTS, all_submissions, assignment_module, combined_parts, nbgrader_meta, output_text,
                      read, release_path, round_trip_students, solution_path)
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


def _cases(attribute, which="all"):
    """(assignment, key) of every entry of a table attribute; which="round trip" keeps the
    submissions that go through nbgrader, "in-process" those graded in this process."""
    def student(key):
        return key[0] if isinstance(key, tuple) else key

    def wanted(table, key):
        if which == "round trip":
            return student(key) in round_trip_students(table)
        if which == "in-process":
            return student(key) not in getattr(table, "NOT_IN_PROCESS", {})
        return True
    return [(a, key) for a, table in TABLES.items() for key in getattr(table, attribute, {}) if wanted(table, key)]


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


@pytest.mark.parametrize("assignment, student", _cases("LOST", "round trip"))
def test_each_submission_loses_exactly_its_points(grading_run, assignment, student):
    run, table = grading_run(assignment), TABLES[assignment]
    lost = lost_points(table, student)
    expected = {cell: round(points - lost.get(cell, 0.0), 3) for cell, points in table.POINTS.items()}
    got = {cell: None if score is None else round(float(score), 3) for cell, score in run.cell_scores[student].items()}
    assert got == expected, (student, run.rows[student], _errors(run.autograded(student)))
    assert run.total(student) == pytest.approx(expected_scores(table)[student], abs=1e-3)


@pytest.mark.parametrize("assignment, case", _cases("MESSAGES", "round trip"))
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


@pytest.mark.parametrize("assignment, student", _cases("LOST", "round trip"))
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
    assert {s for s, row in run.rows.items() if row["status"] == "graded"} >= set(table.LOST) & round_trip_students(table)


# --- what nbgrader needs to show, and every submission in-process ---------------------------------
@pytest.mark.parametrize("assignment", list(TABLES))
def test_the_round_trip_holds_what_only_nbgrader_can_show(assignment):
    """The instructor's and the untouched notebook, the submission with several mistakes, the
    alternative-correct ones (each itself, or inside a combined submission that COMBINED_ALTERNATIVES
    names and that goes through itself), the broken, flagged and kernel-only ones go through nbgrader."""
    table = TABLES[assignment]
    combined = getattr(table, "COMBINED", "several_mistakes")
    alternatives = {s for s, lost in table.LOST.items() if not lost} - {"instructor"}
    combining = getattr(table, "COMBINED_ALTERNATIVES", {})
    parts = combined_parts(combining)
    for name, its_parts in combining.items():
        assert name in alternatives and name not in its_parts and len(set(its_parts)) >= 2, (name, its_parts)
    assert parts <= alternatives - set(combining), parts - alternatives
    # a part must be graded on its own somewhere: in-process (a kernel-only submission stays in the round trip itself)
    assert not parts & set(getattr(table, "NOT_IN_PROCESS", {}))
    must = ({"instructor", "untouched", combined} | (alternatives - parts)
            | set(getattr(table, "BROKEN", {})) | set(getattr(table, "FLAGGED", set()))
            | set(getattr(table, "NOT_IN_PROCESS", {})))
    assert must <= round_trip_students(table) <= set(table.LOST) | set(getattr(table, "BROKEN", {}))
    assert len(lost_points(table, combined)) >= 2, f"{combined} should lose several cells"
    assert len({cell for (student, cell) in table.MESSAGES if student == combined}) >= 2


_SUBMISSIONS: dict[str, dict] = {}


def _submission(assignment, student):
    if assignment not in _SUBMISSIONS:
        _SUBMISSIONS[assignment] = all_submissions(TABLES[assignment], read(release_path(assignment)),
                                                   read(solution_path(assignment)))
    return _SUBMISSIONS[assignment][student]


def _changed_lines(solution, nb) -> dict[str, tuple[set[str], set[str]]]:
    """{grade_id: (lines taken out, lines put in)} of every answer cell `nb` changed from the instructor's."""
    import difflib

    out = {}
    answers = {nbgrader_meta(c)["grade_id"]: c.source for c in solution.cells if nbgrader_meta(c).get("solution")}
    for cell in nb.cells:
        grade_id = nbgrader_meta(cell).get("grade_id")
        if grade_id in answers and cell.source != answers[grade_id]:
            diff = list(difflib.ndiff(answers[grade_id].splitlines(), cell.source.splitlines()))
            out[grade_id] = ({line[2:] for line in diff if line.startswith("- ")},
                             {line[2:] for line in diff if line.startswith("+ ")})
    return out


@pytest.mark.parametrize("assignment, combined", _cases("COMBINED_ALTERNATIVES"))
def test_a_combined_alternative_holds_each_part_s_edits(assignment, combined):
    """The combined alternative-correct submission changes, cell by cell, exactly the lines its parts
    change: each part's new lines are in it and its old lines are gone (no part dropped or hidden
    by another), and it changes nothing else."""
    solution = read(solution_path(assignment))
    parts = TABLES[assignment].COMBINED_ALTERNATIVES[combined]
    got = _changed_lines(solution, _submission(assignment, combined))
    assert got, f"{combined} is the instructor's notebook"
    expected: dict[str, tuple[set[str], set[str]]] = {}
    for part in parts:
        changes = _changed_lines(solution, _submission(assignment, part))
        assert changes, f"{part} is the instructor's notebook"
        for grade_id, (out, put_in) in changes.items():
            assert grade_id in got, f"{combined} leaves {grade_id} as the instructor wrote it: {part}'s edit is missing"
            assert put_in <= got[grade_id][1], (part, grade_id, put_in - got[grade_id][1])
            assert out <= got[grade_id][0], (part, grade_id, out - got[grade_id][0])
            old, new = expected.setdefault(grade_id, (set(), set()))
            old |= out
            new |= put_in
    assert got == expected


@pytest.mark.parametrize("assignment, student", _cases("LOST", "in-process"))
def test_each_submission_in_process(assignment, student, tmp_path):
    """Graded in this process (tests/in_process.py): the points of every cell, the text the student
    reads there, and no review note unless it is FLAGGED (nbgrader's own runs: the tests above)."""
    from in_process import grade_in_process
    from instructor.review import restored_cells, review_notes

    table, nb = TABLES[assignment], _submission(assignment, student)
    result = grade_in_process(assignment, nb)
    lost = lost_points(table, student)
    expected = {cell: round(points - lost.get(cell, 0.0), 3) for cell, points in table.POINTS.items()}
    got = {cell: round(score, 3) for cell, score in result.scores.items()}
    errors = {cell: text[:400] for cell, text in result.texts.items() if got.get(cell) != expected.get(cell)}
    assert got == expected, (student, errors)
    for (who, grade_id), message in table.MESSAGES.items():
        if who == student:
            assert message in result.text(grade_id), (grade_id, result.text(grade_id))
    if student not in getattr(table, "FLAGGED", set()):
        path = tmp_path / f"{assignment}.ipynb"
        nbformat.write(nb, str(path))
        assert review_notes(path, restored_cells(assignment, path.name), assignment) == []
        flags = {cell: text for cell, text in result.texts.items() if "Flagged for review" in text}
        assert not flags, flags
