"""Resubmissions and the manual grades given to an earlier submission. A resubmission is
graded over the earlier one; the marker keeps the earlier ones (`history`, said by
`submission_notes`) and the manual grades that were given to them and still count
(`stale_manual`, said by `stale_manual_notes`; removed by `clear_stale_manual`)."""

from __future__ import annotations

import time
from datetime import datetime, timezone
from pathlib import Path

from instructor.common import ROOT, find_submission
from instructor.failure_rules import submission_score
from instructor.grading_paths import marker_path, read_marker, submitted_dir, write_marker
from instructor.staleness import deadline_of, submission_hash
from instructor.term import format_time

#: The kinds of grade a person gives in nbgrader (formgrader or instructor/manual_grade.py).
MANUAL_KINDS = ("score", "extra_credit", "comment")


def manual_grades(gb, assignment: str, student: str) -> list[dict]:
    """Every grade a person gave the student's submission of `assignment` in gradebook `gb`: manual scores
    and extra credit of graded cells, manual comments of answer cells. Each one {"notebook", "cell",
    "kind" (score, extra_credit, comment), "value", "auto" (the automatic score), "max"}."""
    submission = find_submission(gb, assignment, student)
    if submission is None:
        return []
    found = []
    for nb in sorted(submission.notebooks, key=lambda n: n.name):
        for grade in sorted(nb.grades, key=lambda g: g.name):
            base = {"notebook": nb.name, "cell": grade.name, "auto": grade.auto_score, "max": grade.max_score}
            if grade.manual_score is not None:
                found.append({**base, "kind": "score", "value": grade.manual_score})
            if grade.extra_credit:
                found.append({**base, "kind": "extra_credit", "value": grade.extra_credit})
        for comment in sorted(nb.comments, key=lambda c: c.name):
            if comment.manual_comment:
                found.append({"notebook": nb.name, "cell": comment.name, "kind": "comment",
                              "value": comment.manual_comment, "auto": None, "max": None})
    return found


def _key(entry: dict) -> tuple:
    return entry["notebook"], entry["cell"], entry["kind"]


def _recorded(entry: dict, given_to: str) -> dict:
    """A manual grade as the marker keeps it."""
    return {"notebook": entry["notebook"], "cell": entry["cell"], "kind": entry["kind"], "value": entry["value"],
            "given_to": given_to}


def standing_stale(gb, marker: dict | None, assignment: str, student: str) -> list[dict]:
    """The manual grades the marker records as given to an earlier submission that still stand in the
    gradebook exactly as given (one changed or removed since, in formgrader or manual_grade.py, is the
    instructor's grade of the current submission); with their current automatic score."""
    now = {_key(m): m for m in manual_grades(gb, assignment, student)}
    return [{**now[_key(e)], "given_to": e.get("given_to", "")} for e in (marker or {}).get("stale_manual", [])
            if _key(e) in now and now[_key(e)]["value"] == e["value"]]


def _graded_at(root: Path, assignment: str, student: str, marker: dict) -> float | None:
    when = marker.get("graded_at") or (marker.get("worker") or {}).get("finished")
    if when is None:     # a marker of an older version of the scripts: when it was written
        try:
            when = marker_path(root, assignment, student).stat().st_mtime
        except OSError:
            return None
    return float(when)


def graded_marker(gb, root: Path, assignment: str, student: str, fields: dict, version: dict | None) -> dict:
    """The marker of a grading that just finished and was merged into `gb` (`fields`: submission, status,
    seconds, ...), with: when, the assignment's version and the student's deadline it was graded against,
    the score, the earlier submissions (`history`: hash, when graded, score), and `stale_manual`: when the
    submission changed since the last grading, every manual grade in the gradebook was given to an earlier
    one (it still overrides the new automatic score, as nbgrader keeps manual grades)."""
    previous = read_marker(root, assignment, student) or {}
    score, max_score, _ = submission_score(gb, assignment, student)
    marker = {**fields, "graded_at": time.time(), "version": version,
              "deadline": deadline_of(gb, assignment, student, root), "score": score, "max_score": max_score}
    history = list(previous.get("history") or [])
    before = previous.get("submission") or ""
    if before and before != fields.get("submission"):
        history.append({"submission": before, "graded_at": _graded_at(root, assignment, student, previous),
                        "score": previous.get("score"), "max_score": previous.get("max_score"),
                        "status": previous.get("status")})
        earlier = {_key(e): e for e in standing_stale(gb, previous, assignment, student)}
        stale = [_recorded(m, earlier[_key(m)]["given_to"] if _key(m) in earlier else before)
                 for m in manual_grades(gb, assignment, student)]
    else:
        stale = [_recorded(e, e["given_to"]) for e in standing_stale(gb, previous, assignment, student)]
    marker.update(history=history, stale_manual=stale)
    for key in ("cleared_manual", "kept_manual"):
        if previous.get(key):
            marker[key] = previous[key]
    return marker


def _value(entry: dict) -> str:
    if entry["kind"] == "comment":
        text = " ".join(str(entry["value"]).split())
        return repr(text if len(text) <= 60 else text[:57] + "...")
    return str(float(entry["value"]))


def stale_manual_notes(gb, root: Path, assignment: str, student: str) -> list[str]:
    """One line per manual grade given to an earlier submission that still counts for the current one,
    e.g. "test_pi_closed_loop: manual 1.0 overrides auto 2.0 (given to an earlier submission): keep it
    with manual_grade.py 02_jacobian_transpose alice --keep test_pi_closed_loop, or regrade with
    --clear-manual"."""
    notes = []
    for entry in standing_stale(gb, read_marker(root, assignment, student), assignment, student):
        what = {"score": f"manual {_value(entry)} overrides auto "
                         f"{'(none)' if entry['auto'] is None else float(entry['auto'])}",
                "extra_credit": f"extra credit {_value(entry)} is added",
                "comment": f"manual comment {_value(entry)} is shown in the feedback"}[entry["kind"]]
        notes.append(f"{entry['cell']}: {what} (given to an earlier submission): keep it with manual_grade.py "
                     f"{assignment} {student} --keep {entry['cell']}, or regrade with --clear-manual")
    return notes


def clear_stale_manual(gb, root: Path, assignment: str, student: str, digest: str) -> list[dict]:
    """--clear-manual: remove from `gb` the manual grades given to an earlier submission of the student
    than `digest` (the submission about to be graded): all of them when the submission changed since the
    last grading, else those recorded as stale that still stand. Scores, extra credit and manual comments
    alike (a comment on the earlier code would mislead in the feedback). They are kept in the marker
    (`cleared_manual`), and in the gradebook backup of the run. Returns them."""
    marker = read_marker(root, assignment, student)
    if not marker or not marker.get("submission"):
        return []       # no record of what was graded: nothing is known to be stale
    if marker["submission"] != digest:
        entries = [_recorded(m, marker["submission"]) for m in manual_grades(gb, assignment, student)]
    else:
        entries = [_recorded(e, e["given_to"]) for e in standing_stale(gb, marker, assignment, student)]
    for entry in entries:
        if entry["kind"] == "comment":
            gb.find_comment(entry["cell"], entry["notebook"], assignment, student).manual_comment = None
        else:
            grade = gb.find_grade(entry["cell"], entry["notebook"], assignment, student)
            setattr(grade, "manual_score" if entry["kind"] == "score" else "extra_credit", None)
    if entries:
        gb.db.commit()
        now = time.time()
        cleared = {_key(e) for e in entries}
        marker["stale_manual"] = [e for e in marker.get("stale_manual", []) if _key(e) not in cleared]
        marker["cleared_manual"] = list(marker.get("cleared_manual") or []) + [{**e, "cleared_at": now}
                                                                              for e in entries]
        write_marker(root, assignment, student, marker)
    return entries


def describe_manual(entries) -> str:
    """"test_pi_closed_loop manual 1.0, PIForceController comment 'Look at ...'" """
    names = {"score": "manual", "extra_credit": "extra credit", "comment": "comment"}
    return ", ".join(f"{e['cell']} {names[e['kind']]} {_value(e)}" for e in entries)


def format_when(epoch: float, root: Path = ROOT) -> str:
    """A time of the grading state (epoch seconds), to the minute, in the course's time zone with the
    zone named: "2026-12-16 09:00 CET (Europe/Zurich)" (instructor/term.py's format_time)."""
    return format_time(datetime.fromtimestamp(int(float(epoch)) // 60 * 60, timezone.utc), root)


def submission_notes(root: Path, assignment: str, student: str) -> list[str]:
    """The report's lines about the student's submissions: a resubmission (the newest one is graded;
    which ones it replaced, when those were graded), manual grades cleared with --clear-manual, and a
    submission in grading/submitted/ newer than the graded one."""
    marker = read_marker(root, assignment, student)
    if not marker:
        return []
    notes = []
    history = marker.get("history") or []
    if history:
        times = [format_when(h["graded_at"], root) if h.get("graded_at") else "at a time not recorded"
                 for h in history]
        notes.append("resubmitted: graded the newest submission; replaced the one graded " + times[0]
                     if len(history) == 1 else
                     f"resubmitted {len(history)} times: graded the newest submission; replaced the ones graded "
                     + ", ".join(times))
    cleared = marker.get("cleared_manual") or []
    if cleared:
        notes.append(f"manual grades given to an earlier submission were cleared (--clear-manual) on "
                     f"{format_when(cleared[-1]['cleared_at'], root)}: {describe_manual(cleared)}")
    if marker.get("submission") and submitted_dir(root, assignment, student).is_dir() \
            and submission_hash(root, assignment, student) != marker["submission"]:
        notes.append(f"the submission in grading/submitted/ is newer than the graded one: run "
                     f".venv/bin/python instructor/grade_class.py {assignment} to grade it")
    return notes
