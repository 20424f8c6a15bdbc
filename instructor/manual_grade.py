"""Manual grades without formgrader: list a student's graded cells, give a manual score, take it back.

    python instructor/manual_grade.py 02_jacobian_transpose alice --list
    python instructor/manual_grade.py 02_jacobian_transpose alice test_pi_closed_loop 1.5
    python instructor/manual_grade.py 02_jacobian_transpose alice test_pi_closed_loop 1.5 --comment "Too slow"
    python instructor/manual_grade.py 02_jacobian_transpose alice --clear test_pi_closed_loop
    python instructor/manual_grade.py 02_jacobian_transpose alice --keep test_pi_closed_loop

It writes the course's gradebook (grading/gradebook.db) through nbgrader's Gradebook API,
the same fields formgrader writes, so both can be used side by side:

- `--list`: every graded cell of the student's submission: grade_id, automatic score,
  manual score, max score, whether nbgrader says it needs manual grading; and the manual
  grades given to an earlier submission that still count.
- `GRADE_ID SCORE`: the cell's manual score (it overrides the automatic one in nbgrader's
  totals), 0 <= SCORE <= the cell's points; the cell no longer needs manual grading.
  `--comment TEXT` sets the manual comment the student reads in the feedback, on the answer
  cell of GRADE_ID (the cell itself when it is an answer cell, else the answer cell just above
  it in solutions/NN/); `--comment ""` removes it.
- `--clear GRADE_ID`: the manual score is removed, the automatic score counts again (the cell
  needs manual grading only if it has no automatic score, as nbgrader decides).
- `--keep CELL`: a manual grade (score, extra credit or comment) given to an earlier submission,
  which grade_class.py / autograde.py warn about, is kept for the current submission.

A manual grade given here (or in formgrader) belongs to the submission that was graded: it is not
"given to an earlier submission" until a newer submission of the student is graded. Regrading the
same submission (`grade_class.py --force`, a changed test or points, a changed due date in
term.toml) keeps it silently: nbgrader marks such a cell as needing manual grading again, and
grade_class.py's record step (`reapply_current_manual`) sets it back. Only a manual grade given
to an earlier submission is reported (the WARNING of grade_class.py, `--list`). The commands that write
take the instructor lock (instructor/instructor_lock.py); --list does not.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import nbformat

from instructor.common import ROOT
from instructor.failure_rules import nbgrader_meta
from instructor.gradebook_safety import check_gradebook
from instructor.grading_paths import db_file, gradebook_url, read_marker, solutions_dir, submitted_dir, write_marker
from instructor.instructor_lock import instructor_lock
from instructor.resubmissions import format_when, manual_grades, stale_manual_notes, standing_stale
from instructor.staleness import submission_hash

SCRIPT = ".venv/bin/python instructor/manual_grade.py"


def _number(value) -> str:
    return "-" if value is None else str(float(value))


# --- finding what is graded ------------------------------------------------------------------
def find_submission(gb, assignment: str, student: str):
    """The student's graded submission of `assignment`, or SystemExit listing what there is."""
    from nbgrader.api import MissingEntry

    try:
        found = gb.find_assignment(assignment)
    except MissingEntry:
        known = sorted(a.name for a in gb.assignments)
        raise SystemExit(f"unknown assignment {assignment!r}: the gradebook has {', '.join(known) or 'none'} "
                         "(an assignment is in it once it was graded: .venv/bin/python instructor/grade_class.py NN)"
                         ) from None
    graded = sorted(s.student.id for s in found.submissions if any(nb.grades for nb in s.notebooks))
    try:
        submission = gb.find_submission(assignment, student)
    except MissingEntry:
        submission = None
    if submission is None or not any(nb.grades for nb in submission.notebooks):
        first = f"none (grade them first: .venv/bin/python instructor/grade_class.py {assignment})"
        raise SystemExit(f"no graded submission of {assignment} by {student!r}; students with one: "
                         f"{', '.join(graded) or first}")
    return submission


def cell_rows(submission) -> list[dict]:
    """Every graded cell of a submission: notebook, grade_id, auto, manual, extra_credit, max, needs_manual."""
    return [{"notebook": nb.name, "grade_id": g.name, "auto": g.auto_score, "manual": g.manual_score,
             "extra_credit": g.extra_credit, "max": g.max_score, "needs_manual": bool(g.needs_manual_grade)}
            for nb in sorted(submission.notebooks, key=lambda n: n.name)
            for g in sorted(nb.grades, key=lambda g: g.name)]


def _ids(submission) -> list[str]:
    rows = cell_rows(submission)
    several = len({r["notebook"] for r in rows}) > 1
    return [f"{r['notebook']}/{r['grade_id']}" if several else r["grade_id"] for r in rows]


def find_grade(submission, grade_id: str):
    """(notebook name, Grade) of `grade_id` ("notebook/grade_id" when several notebooks have it), or
    SystemExit listing the valid grade_ids."""
    notebook, _, name = grade_id.rpartition("/")
    found = [(nb.name, g) for nb in submission.notebooks for g in nb.grades
             if g.name == name and notebook in ("", nb.name)]
    if len(found) == 1:
        return found[0]
    if found:
        raise SystemExit(f"grade_id {grade_id!r} is in several notebooks; name one of: "
                         f"{', '.join(f'{nb}/{name}' for nb, _ in found)}")
    raise SystemExit(f"unknown grade_id {grade_id!r} in {submission.assignment.name}; its graded cells: "
                     f"{', '.join(_ids(submission))}")


def comment_cell(gb, root: Path, submission, notebook: str, grade_id: str) -> str:
    """The answer cell that takes the comment of `grade_id`: itself when it is an answer cell (nbgrader
    keeps comments of answer cells only), else the answer cell just above it in solutions/NN/."""
    comments = {c.name for nb in submission.notebooks if nb.name == notebook for c in nb.comments}
    if grade_id in comments:
        return grade_id
    assignment = submission.assignment.name
    path = solutions_dir(root, assignment) / f"{notebook}.ipynb"
    above = None
    for cell in nbformat.read(str(path), as_version=4).cells if path.is_file() else []:
        meta = nbgrader_meta(cell)
        if meta.get("grade_id") == grade_id:
            break
        if meta.get("solution") and meta.get("grade_id") in comments:
            above = meta["grade_id"]
    if above is None:
        raise SystemExit(f"--comment: {grade_id} has no answer cell above it in solutions/{assignment}/ to take the "
                         f"comment; nbgrader keeps comments on the answer cells: {', '.join(sorted(comments))} "
                         "(give the comment in formgrader)")
    return above


def parse_score(text: str) -> float:
    """SCORE as a number of points (argparse type)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"SCORE must be a number of points, e.g. 1.5 (got {text!r})")
    return value


# --- the marker: which manual grades were given to an earlier submission -------------------------
def _forget_stale(root: Path, assignment: str, student: str, keys) -> dict | None:
    """Take (notebook, cell, kind) out of the marker's stale manual grades: the instructor's grade now
    belongs to the graded submission. The marker (None when the student has none)."""
    marker = read_marker(root, assignment, student)
    if marker is None:
        return None
    keys = set(keys)
    marker["stale_manual"] = [e for e in marker.get("stale_manual") or []
                              if (e["notebook"], e["cell"], e["kind"]) not in keys]
    write_marker(root, assignment, student, marker)
    return marker


def _newer_submission_note(root: Path, assignment: str, student: str) -> list[str]:
    marker = read_marker(root, assignment, student) or {}
    if marker.get("submission") and submitted_dir(root, assignment, student).is_dir() \
            and submission_hash(root, assignment, student) != marker["submission"]:
        return [f"note: {student} handed in a newer submission that is not graded yet; this grade is for the graded "
                f"one and counts as given to an earlier submission once the newer one is graded "
                f"(.venv/bin/python instructor/grade_class.py {assignment})"]
    return []


# --- regrades keep the manual grades of the graded submission -------------------------------------
def reapply_current_manual(gb, root: Path, assignment: str, student: str, previous: dict | None,
                           digest: str) -> list[str]:
    """After a regrade of the student's submission `digest` was merged into `gb` (grade_class.py's record
    step), with `previous` the marker as it was before: nbgrader marks every cell with a manual score as
    needing manual grading again (SaveAutoGrades), even when the instructor gave that score to this very
    submission. When `previous` says the graded submission was this one (same content hash), the manual
    scores given to it count again, silently: needs_manual_grade is cleared, except for the manual grades
    the marker records as given to an earlier submission (still reported, until kept or cleared). A score
    above the cell's points (the points were lowered since) keeps the flag. The cells set back (grade_ids)."""
    from instructor.resubmissions import standing_stale

    if not previous or previous.get("submission") != digest:
        return []            # a new submission: the manual grades were given to an earlier one
    submission = gb.find_submission(assignment, student)
    stale = {(e["notebook"], e["cell"]) for e in standing_stale(gb, previous, assignment, student)
             if e["kind"] == "score"}
    restored = []
    for nb in submission.notebooks:
        for grade in nb.grades:
            if grade.manual_score is None or not grade.needs_manual_grade or (nb.name, grade.name) in stale:
                continue
            if grade.max_score is not None and grade.manual_score > grade.max_score:
                continue
            grade.needs_manual_grade = False
            restored.append(grade.name)
    if restored:
        gb.db.commit()
    return restored


# --- the commands ---------------------------------------------------------------------------------
def list_cells(gb, root: Path, assignment: str, student: str) -> list[str]:
    """--list: the lines to print."""
    submission = find_submission(gb, assignment, student)
    rows = cell_rows(submission)
    names = _ids(submission)
    width = max(len("grade_id"), *(len(n) for n in names))
    marker = read_marker(root, assignment, student) or {}
    when = f", graded {format_when(marker['graded_at'], root)}" if marker.get("graded_at") else ""
    lines = [f"{assignment} {student}: {float(submission.score):g} / {float(submission.max_score):g}{when}",
             f"{'grade_id':<{width}}  {'auto':>5}  {'manual':>6}  {'max':>5}  needs manual grading"]
    for name, row in zip(names, rows):
        extra = f"  (extra credit {float(row['extra_credit'])})" if row["extra_credit"] else ""
        lines.append(f"{name:<{width}}  {_number(row['auto']):>5}  {_number(row['manual']):>6}  "
                     f"{_number(row['max']):>5}  {'yes' if row['needs_manual'] else 'no'}{extra}")
    lines += [f"given to an earlier submission: {note}" for note in stale_manual_notes(gb, root, assignment, student)]
    return lines + _newer_submission_note(root, assignment, student)


def set_manual(gb, root: Path, assignment: str, student: str, grade_id: str, score: float,
               comment: str | None = None) -> list[str]:
    """GRADE_ID SCORE [--comment TEXT]: the lines to print."""
    submission = find_submission(gb, assignment, student)
    notebook, grade = find_grade(submission, grade_id)
    if not 0 <= score <= grade.max_score:
        raise SystemExit(f"SCORE {score:g} for {grade.name} is outside [0, {float(grade.max_score):g}] "
                         f"(0 up to the cell's points)")
    target = comment_cell(gb, root, submission, notebook, grade.name) if comment is not None else None
    grade.manual_score, grade.needs_manual_grade = float(score), False
    keys = [(notebook, grade.name, "score")]
    if target is not None:
        gb.find_comment(target, notebook, assignment, student).manual_comment = comment or None
        keys.append((notebook, target, "comment"))
    gb.db.commit()
    _forget_stale(root, assignment, student, keys)
    lines = [f"{assignment} {student}: {grade.name} manual {float(score)} (auto {_number(grade.auto_score)}, "
             f"max {float(grade.max_score)}); total now {float(submission.score):g} / {float(submission.max_score):g}"]
    if target is not None:
        lines.append(f"comment on {target}: {comment!r}" if comment else f"comment on {target} removed")
    return lines + _newer_submission_note(root, assignment, student)


def clear_manual(gb, root: Path, assignment: str, student: str, grade_id: str) -> list[str]:
    """--clear GRADE_ID: the lines to print."""
    submission = find_submission(gb, assignment, student)
    notebook, grade = find_grade(submission, grade_id)
    if grade.manual_score is None:
        return [f"{assignment} {student}: {grade.name} has no manual score (auto {_number(grade.auto_score)} counts)"]
    before = grade.manual_score
    grade.manual_score = None
    grade.needs_manual_grade = grade.auto_score is None      # nbgrader's rule (SaveAutoGrades)
    gb.db.commit()
    _forget_stale(root, assignment, student, [(notebook, grade.name, "score")])
    return [f"{assignment} {student}: {grade.name} manual {float(before)} removed, auto {_number(grade.auto_score)} "
            f"counts; total now {float(submission.score):g} / {float(submission.max_score):g}"]


def keep_manual(gb, root: Path, assignment: str, student: str, cell: str) -> list[str]:
    """--keep CELL: the lines to print."""
    find_submission(gb, assignment, student)
    marker = read_marker(root, assignment, student)
    standing = standing_stale(gb, marker, assignment, student)
    chosen = [e for e in standing if cell in (e["cell"], f"{e['notebook']}/{e['cell']}")]
    if not chosen:
        current = [m for m in manual_grades(gb, assignment, student)
                   if cell in (m["cell"], f"{m['notebook']}/{m['cell']}")]
        if current:
            raise SystemExit(f"--keep {cell}: {student}'s manual grade of {cell} was given to the graded submission: "
                             "it counts already, and regrades keep it (nothing to keep)")
        raise SystemExit(f"--keep {cell}: {student} has no manual grade of {cell} given to an earlier submission; "
                         + (f"those there are: {', '.join(sorted({e['cell'] for e in standing}))}" if standing
                            else "there is none to keep"))
    for entry in chosen:
        if entry["kind"] != "comment":
            gb.find_grade(entry["cell"], entry["notebook"], assignment, student).needs_manual_grade = False
    gb.db.commit()
    marker = _forget_stale(root, assignment, student, [(e["notebook"], e["cell"], e["kind"]) for e in chosen])
    marker["kept_manual"] = list(marker.get("kept_manual") or []) + [
        {**{k: e[k] for k in ("notebook", "cell", "kind", "value", "given_to")}, "kept_at": time.time()}
        for e in chosen]
    write_marker(root, assignment, student, marker)
    return [f"{assignment} {student}: kept {e['cell']} "
            f"{'comment' if e['kind'] == 'comment' else e['kind'].replace('_', ' ')} {e['value']!r} for the current "
            f"submission" for e in chosen]


def run(root: Path, args) -> list[str]:
    """Open the gradebook and do what the arguments say (writes under the instructor lock)."""
    from nbgrader.api import Gradebook

    db_url = gradebook_url(root)
    check_gradebook(root, db_file(db_url))
    if args.list:
        with Gradebook(db_url) as gb:
            return list_cells(gb, root, args.assignment, args.student)
    with instructor_lock(root, "manual_grade.py"), Gradebook(db_url) as gb:
        if args.clear:
            return clear_manual(gb, root, args.assignment, args.student, args.clear)
        if args.keep:
            return keep_manual(gb, root, args.assignment, args.student, args.keep)
        return set_manual(gb, root, args.assignment, args.student, args.grade_id, args.score, args.comment)


def parse(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignment", help="assignment folder, e.g. 02_jacobian_transpose")
    parser.add_argument("student", help="student id")
    parser.add_argument("grade_id", nargs="?", help="graded cell to give a manual score (see --list)")
    parser.add_argument("score", nargs="?", type=parse_score, help="its manual score, 0 up to the cell's points")
    parser.add_argument("--comment", help="with GRADE_ID SCORE: the manual comment on its answer cell ('' removes it)")
    parser.add_argument("--list", action="store_true", help="list the graded cells and their scores")
    parser.add_argument("--clear", metavar="GRADE_ID", help="remove the manual score: the automatic score counts")
    parser.add_argument("--keep", metavar="CELL",
                        help="keep a manual grade given to an earlier submission for the current one")
    args = parser.parse_args(argv)
    modes = [m for m, on in (("--list", args.list), ("--clear", args.clear), ("--keep", args.keep),
                             ("GRADE_ID SCORE", args.grade_id is not None)) if on]
    if len(modes) != 1:
        parser.error("give one of: --list, GRADE_ID SCORE, --clear GRADE_ID, --keep CELL"
                     + (f" (got {' and '.join(modes)})" if modes else ""))
    if args.grade_id is not None and args.score is None:
        parser.error(f"GRADE_ID {args.grade_id} needs a SCORE, e.g. {args.grade_id} 1.5 (--list shows the points)")
    if args.comment is not None and args.grade_id is None:
        parser.error("--comment goes with GRADE_ID SCORE")
    return args


def main(argv=None, root: Path = ROOT) -> int:
    for line in run(Path(root), parse(sys.argv[1:] if argv is None else argv)):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
