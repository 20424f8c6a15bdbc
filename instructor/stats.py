"""What the class got wrong: per graded cell, the scores and the misconceptions behind them.

    python instructor/stats.py                          # every assignment in the gradebook
    python instructor/stats.py 04_admittance_control 06_hybrid_control
    python instructor/stats.py --names                  # student ids on the page (default: hashed)
    make stats [A="04_... 06_..."] [NAMES=1]

Reads the gradebook (grading/gradebook.db, nbgrader's Gradebook API) and the autograded notebooks
(grading/autograded/<student>/<assignment>/) and writes, under grading/reports/ (never into feedback):

    stats.html             one page, opens from disk (plots embedded as PNG data URIs): per assignment
                           its lateness (hours late, penalties), resubmissions, manual grades and
                           flagged submissions; per graded cell full / partial / zero credit, the share
                           still a stub, the score distribution and the most frequent diagnoses of the
                           failing submissions, one anonymised example message each; the hardest cells
                           of the course in one table
    stats.csv              one row per graded cell (COLUMNS)
    stats_diagnoses.csv    one row per graded cell and diagnosis (DIAGNOSIS_COLUMNS)
    stats_assignments.csv  one row per assignment: lateness, penalties, resubmissions, manual grades, flagged
                           submissions (ASSIGNMENT_COLUMNS; hours_late lists the late ones, " | " between)

The diagnoses are the checks' own codes: every failure of a check ends with a line
"[diagnosis: <code>]" (course_lib/exercise.py), a wrong multiple-choice answer prints
"[diagnosis: chose-<letter>]". This script reads those codes and never the prose around them; a cell
that lost points without one counts as `wrong` (a failed check), `error` (it raised something else),
`not-attempted` (a stub) or `partial-credit` (a labelling that scored a share and printed its verdict).
Students are named by a hash of their id salted with the course secret (.course_secret) unless --names
is given; ids are also taken out of the example messages.
"""

from __future__ import annotations

import argparse
import base64
import csv
import hashlib
import html
import io
import math
import re
import sys
from collections import Counter
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import nbformat

from instructor.common import ROOT
from instructor.failure_rules import cell_name
from instructor.gradebook_safety import check_gradebook
from instructor.grading_paths import autograded_dir, db_file, gradebook_url, read_marker, reports_dir
from instructor.seeds import read_secret

#: the codes a failure without its own code gets (course_lib/exercise.py's names for them)
NOT_ATTEMPTED, WRONG, ERROR = "not-attempted", "wrong", "error"
#: points lost by a cell that scores a share (a labelling) and printed its verdict without a code
PARTIAL = "partial-credit"
DIAGNOSIS = re.compile(r"^\[diagnosis: ([a-z0-9][a-z0-9-]*)\]\s*$", re.MULTILINE)   # exercise.DIAGNOSIS_PATTERN
ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")
FAILED_CHECK = {"AssertionError", "CheckFailed"}
COLUMNS = ["assignment", "cell", "max_points", "students", "full", "partial", "zero", "not_attempted",
           "not_attempted_share", "mean_points", "mean_share", "manual", "diagnoses"]
DIAGNOSIS_COLUMNS = ["assignment", "cell", "diagnosis", "count", "failing", "example"]
ASSIGNMENT_COLUMNS = ["assignment", "submissions", "late", "penalised", "penalty_points", "hours_late",
                      "resubmitted", "manual_grades", "flagged"]
#: how many diagnoses per cell the page draws and lists
TOP = 8
EXAMPLE_LENGTH = 400
FIGURE_DPI = 100


# --- one submission's cell -----------------------------------------------------------------------------
def outputs_text(cell) -> tuple[str, str | None]:
    """(everything the cell showed, the ename of its error or None)."""
    parts, ename = [], None
    for output in cell.get("outputs", []):
        if output.get("output_type") == "error":
            ename = output.get("ename") or "error"
            parts.append(f"{ename}: {output.get('evalue', '')}")
        elif output.get("output_type") == "stream" and output.get("name") == "stdout":
            parts.append(output.get("text", ""))
    return ANSI.sub("", "\n".join(parts)), ename


def cell_diagnosis(cell, score: float, max_score: float) -> tuple[str | None, str]:
    """(code, the message it came with) of a graded cell of an autograded notebook: None when it kept
    its points; the checks' own code when the cell's output carries one; else NOT_ATTEMPTED for a stub,
    WRONG for a failed check, ERROR for any other exception, PARTIAL for some of the points without a
    failure (a labelling's share), WRONG for none of them without a word."""
    if score >= max_score - 1e-9:
        return None, ""
    text, ename = ("", None) if cell is None else outputs_text(cell)
    codes = DIAGNOSIS.findall(text)
    if codes:
        return codes[-1], text
    if ename == "NotImplementedError":
        return NOT_ATTEMPTED, text
    if ename is not None and ename not in FAILED_CHECK:
        return ERROR, text
    if ename is None and score > 0:
        return PARTIAL, text          # a scored cell (a labelling) that printed its verdict, no failure
    return WRONG, text


def anonymous(student: str, secret: str | None) -> str:
    """A student's name on the page: "s-" and 8 hex digits of the salted hash of the id."""
    return "s-" + hashlib.sha256(f"{secret or ''}:course-stats:{student}".encode()).hexdigest()[:8]


def example_message(text: str, students, names: dict) -> str:
    """A failure's message for the page: without its diagnosis line, student ids replaced by their names
    on the page, shortened in the middle (a check names the cause at the end)."""
    text = DIAGNOSIS.sub("", text).strip()
    for student in sorted(students, key=len, reverse=True):
        text = re.sub(rf"(?<![A-Za-z0-9_]){re.escape(student)}(?![A-Za-z0-9_])", names[student], text)
    text = re.sub(r"\s+", " ", text)
    if len(text) <= EXAMPLE_LENGTH:
        return text
    head = EXAMPLE_LENGTH // 3            # the call's start, and its end, where the checks name the cause
    return text[:head].rstrip() + " \u2026 " + text[-(EXAMPLE_LENGTH - head - 3):].lstrip()


# --- the statistics ------------------------------------------------------------------------------------
def assignment_stats(gb, root: Path, assignment: str, secret: str | None, names_shown: bool,
                     flagged: dict) -> dict:
    """Everything the page and the CSVs say of one assignment."""
    from nbgrader.api import MissingEntry

    try:
        submissions = list(gb.find_assignment(assignment).submissions)
    except MissingEntry:
        submissions = []
    students = sorted(s.student.id for s in submissions)
    names = {s: (s if names_shown else anonymous(s, secret)) for s in students}
    cells: dict[str, dict] = {}
    order: dict[str, int] = {}
    lateness = []
    for submission in sorted(submissions, key=lambda s: s.student.id):
        student = submission.student.id
        seconds = float(submission.total_seconds_late or 0)
        marker = read_marker(root, assignment, student) or {}
        lateness.append({"student": names[student], "hours_late": seconds / 3600 if seconds > 0 else 0.0,
                         "penalty": float(submission.late_submission_penalty or 0.0),
                         "resubmissions": len(marker.get("history") or []),
                         "flags": flagged.get((assignment, student), [])})
        for notebook in submission.notebooks:
            path = autograded_dir(root, assignment, student) / f"{notebook.name}.ipynb"
            try:
                nb = nbformat.read(str(path), as_version=4)
            except Exception:
                nb = nbformat.v4.new_notebook()
            by_name = {}
            for index, cell in enumerate(nb.cells):
                by_name[cell_name(index, cell)] = cell
                order.setdefault(cell_name(index, cell), index)
            for grade in notebook.grades:
                score, max_score = float(grade.score or 0.0), float(grade.max_score or 0.0)
                entry = cells.setdefault(grade.name, {"assignment": assignment, "cell": grade.name,
                                                      "max_points": max_score, "scores": [], "manual": 0,
                                                      "codes": Counter(), "examples": {}})
                entry["scores"].append(score)
                entry["manual"] += grade.manual_score is not None
                code, text = cell_diagnosis(by_name.get(grade.name), score, max_score)
                if code is not None:
                    entry["codes"][code] += 1
                    entry["examples"].setdefault(code, example_message(text, students, names))
    rows = [_cell_row(cells[name]) for name in sorted(cells, key=lambda n: order.get(n, len(order)))]
    return {"assignment": assignment, "students": len(students), "cells": rows, "lateness": lateness}


def _cell_row(entry: dict) -> dict:
    scores, top = entry["scores"], entry["max_points"]
    full = sum(s >= top - 1e-9 for s in scores)
    zero = sum(s <= 1e-9 for s in scores) if top > 0 else 0
    failing = len(scores) - full
    diagnoses = [{"diagnosis": code, "count": count, "failing": failing, "example": entry["examples"][code]}
                 for code, count in sorted(entry["codes"].items(), key=lambda item: (-item[1], item[0]))]
    stubs = entry["codes"].get(NOT_ATTEMPTED, 0)
    mean = sum(scores) / len(scores) if scores else 0.0
    return {"assignment": entry["assignment"], "cell": entry["cell"], "max_points": top, "students": len(scores),
            "full": full, "partial": len(scores) - full - zero, "zero": zero, "not_attempted": stubs,
            "not_attempted_share": round(stubs / len(scores), 3) if scores else 0.0,
            "mean_points": round(mean, 3), "mean_share": round(mean / top, 3) if top else 1.0,
            "manual": entry["manual"], "scores": scores, "diagnoses_list": diagnoses,
            "diagnoses": "; ".join(f"{d['diagnosis']}={d['count']}" for d in diagnoses)}


def assignment_summary(assignment: dict) -> dict:
    """The per-assignment numbers of the page (and of stats_assignments.csv)."""
    entries = assignment["lateness"]
    late = [e for e in entries if e["hours_late"] > 0]
    penalised = [e for e in late if e["penalty"] > 0]
    return {"assignment": assignment["assignment"], "submissions": assignment["students"], "late": len(late),
            "penalised": len(penalised), "penalty_points": round(sum(e["penalty"] for e in penalised), 3),
            "hours_late": " | ".join(f"{e['hours_late']:.1f}" for e in sorted(late, key=lambda e: e["hours_late"])),
            "resubmitted": sum(1 for e in entries if e["resubmissions"]),
            "manual_grades": sum(row["manual"] for row in assignment["cells"]),
            "flagged": sum(1 for e in entries if e["flags"])}


def flagged_submissions(assignments, root: Path) -> dict:
    """{(assignment, student): the instructor report's flags} (instructor/report.py finds them)."""
    from instructor.report import build_report

    return {(row["assignment"], row["student"]): list(row["flags"]) for row in build_report(assignments, root=root)
            if row["flags"]}


def hardest(stats: list[dict], count: int = 10) -> list[dict]:
    """The cells of every assignment with the lowest mean share of their points (then the most zeros)."""
    rows = [row for a in stats for row in a["cells"] if row["students"] and row["max_points"] > 0]
    return sorted(rows, key=lambda r: (r["mean_share"], -r["zero"], r["assignment"], r["cell"]))[:count]


# --- plots ---------------------------------------------------------------------------------------------
def _png(fig) -> str:
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=FIGURE_DPI, bbox_inches="tight")
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode("ascii")


def score_plot(row: dict) -> str:
    """The distribution of one cell's scores: students per score, 0 to the cell's points."""
    import matplotlib.pyplot as plt

    counts = Counter(round(s, 3) for s in row["scores"])
    values = sorted(set(counts) | {0.0, round(row["max_points"], 3)})
    fig, ax = plt.subplots(figsize=(4.6, 2.6))
    ax.bar([f"{v:g}" for v in values], [counts.get(v, 0) for v in values], color="#4a7ab0")
    ax.set_xlabel(f"points scored (of {row['max_points']:g})")
    ax.set_ylabel("students")
    ax.set_title(f"{row['cell']}: scores", fontsize=10)
    ax.yaxis.get_major_locator().set_params(integer=True)
    return _png(fig)


def diagnosis_plot(row: dict) -> str | None:
    """Horizontal bars: each diagnosis of the failing submissions, "code — n of N"."""
    import matplotlib.pyplot as plt

    shown = row["diagnoses_list"][:TOP]
    if not shown:
        return None
    fig, ax = plt.subplots(figsize=(6.4, 0.5 + 0.42 * len(shown)))
    labels = [f"{d['diagnosis'].replace('-', ' ')} \u2014 {d['count']} of {d['failing']}" for d in shown]
    ax.barh(range(len(shown)), [d["count"] for d in shown], color="#c0504d")
    ax.set_yticks(range(len(shown)), labels, fontsize=9)
    ax.invert_yaxis()
    ax.set_xlabel("failing submissions")
    ax.set_title(f"{row['cell']}: why it failed", fontsize=10)
    ax.xaxis.get_major_locator().set_params(integer=True)
    return _png(fig)


def lateness_plot(assignment: dict) -> str:
    """Hours late of the late submissions (on time ones not drawn), with the penalties counted."""
    import matplotlib.pyplot as plt

    hours = [entry["hours_late"] for entry in assignment["lateness"] if entry["hours_late"] > 0]
    fig, ax = plt.subplots(figsize=(4.6, 2.6))
    if hours:
        width = max(1, math.ceil(max(hours) / 12))          # at most 12 bins of whole hours, from 0
        ax.hist(hours, bins=[width * k for k in range(math.ceil(max(hours) / width) + 1)], color="#9b7bb5",
                edgecolor="white")
        ax.set_xlim(0, None)
    else:
        ax.text(0.5, 0.5, "every submission on time", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("hours late")
    ax.set_ylabel("submissions")
    ax.set_title(f"{assignment['assignment']}: late submissions", fontsize=10)
    ax.yaxis.get_major_locator().set_params(integer=True)
    return _png(fig)


# --- the page and the CSVs -----------------------------------------------------------------------------
def _e(value) -> str:
    return html.escape(str(value))


def _img(src: str, alt: str) -> str:
    return f'<img src="{src}" alt="{_e(alt)}">'


def page(stats: list[dict], names_shown: bool) -> str:
    """The whole page (no network: styles inline, plots as data URIs)."""
    import matplotlib

    matplotlib.use("Agg")
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             "<title>What the class got wrong</title>",
             "<style>body{font-family:sans-serif;max-width:1300px;margin:1em auto;padding:0 1em}"
             "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:2px 6px;"
             "text-align:left;vertical-align:top}td.n{text-align:right}.plots{display:flex;flex-wrap:wrap;"
             "gap:1em;align-items:flex-start}img{max-width:100%}section{border-top:2px solid #ccc;margin-top:1em}"
             "q{font-family:monospace;font-size:90%}</style></head><body>",
             "<h1>What the class got wrong</h1>",
             "<p>For the instructor only: nothing of this page goes to the students' feedback. Students are "
             + ("named by their ids (--names)." if names_shown else "anonymous (salted hashes of their ids).")
             + " Diagnoses are the checks' own codes; the example is one failing submission's message.</p>"]
    parts += ["<h2>The hardest cells of the course</h2>", "<table id='hardest'><tr><th>assignment</th><th>cell</th>"
              "<th>mean</th><th>full</th><th>partial</th><th>zero</th><th>not attempted</th>"
              "<th>most frequent diagnosis</th></tr>"]
    for row in hardest(stats):
        first = next((d for d in row["diagnoses_list"] if d["diagnosis"] != NOT_ATTEMPTED), None)
        parts.append(f"<tr><td>{_e(row['assignment'])}</td><td>{_e(row['cell'])}</td>"
                     f"<td class=n>{row['mean_points']:g} of {row['max_points']:g}</td><td class=n>{row['full']}</td>"
                     f"<td class=n>{row['partial']}</td><td class=n>{row['zero']}</td>"
                     f"<td class=n>{row['not_attempted']}</td><td>"
                     + (f"{_e(first['diagnosis'])} \u2014 {first['count']} of {first['failing']}" if first else "")
                     + "</td></tr>")
    parts.append("</table>")
    for assignment in stats:
        name = assignment["assignment"]
        late = [e for e in assignment["lateness"] if e["hours_late"] > 0]
        flagged = [e for e in assignment["lateness"] if e["flags"]]
        summary = assignment_summary(assignment)
        parts += [f"<section id='{_e(name)}'><h2>{_e(name)}</h2>",
                  f"<p class=summary>{summary['submissions']} submissions; {summary['late']} late, "
                  f"{summary['penalised']} with a late penalty ({summary['penalty_points']:g} points in all); "
                  f"{summary['resubmitted']} resubmitted; {summary['manual_grades']} manual grades; "
                  f"{summary['flagged']} flagged.</p>",
                  "<div class=plots>" + _img(lateness_plot(assignment), f"{name}: hours late") + "<div>"]
        if late:
            parts.append("<table class=late><tr><th>student</th><th>hours late</th><th>penalty</th></tr>"
                         + "".join(f"<tr><td>{_e(e['student'])}</td><td class=n>{e['hours_late']:.1f}</td>"
                                   f"<td class=n>{e['penalty']:g}</td></tr>" for e in late) + "</table>")
        if flagged:
            parts.append("<table class=flagged><tr><th>flagged</th><th>why</th></tr>"
                         + "".join(f"<tr><td>{_e(e['student'])}</td><td>{_e(' | '.join(e['flags'])[:600])}</td></tr>"
                                   for e in flagged) + "</table>")
        parts.append("</div></div>")
        parts.append("<table class=cells><tr><th>cell</th><th>points</th><th>students</th><th>full</th><th>partial"
                     "</th><th>zero</th><th>not attempted</th><th>mean</th></tr>")
        for row in assignment["cells"]:
            parts.append(f"<tr><td>{_e(row['cell'])}</td><td class=n>{row['max_points']:g}</td>"
                         f"<td class=n>{row['students']}</td><td class=n>{row['full']}</td>"
                         f"<td class=n>{row['partial']}</td><td class=n>{row['zero']}</td>"
                         f"<td class=n>{row['not_attempted']} ({100 * row['not_attempted_share']:.0f} %)</td>"
                         f"<td class=n>{row['mean_points']:g}</td></tr>")
        parts.append("</table>")
        for row in assignment["cells"]:
            parts.append(f"<h3 id='{_e(name)}-{_e(row['cell'])}'>{_e(row['cell'])}</h3><div class=plots>"
                         + _img(score_plot(row), f"{row['cell']}: scores"))
            bars = diagnosis_plot(row)
            if bars:
                parts.append(_img(bars, f"{row['cell']}: diagnoses"))
            parts.append("</div>")
            if row["diagnoses_list"]:
                parts.append("<table class=diagnoses><tr><th>diagnosis</th><th>submissions</th><th>example</th></tr>"
                             + "".join(f"<tr><td>{_e(d['diagnosis'])}</td><td class=n>{d['count']} of "
                                       f"{d['failing']}</td><td><q>{_e(d['example'])}</q></td></tr>"
                                       for d in row["diagnoses_list"][:TOP]) + "</table>")
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts)


def write(stats: list[dict], names_shown: bool, root: Path = ROOT) -> list[Path]:
    folder = reports_dir(root)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [folder / "stats.html", folder / "stats.csv", folder / "stats_diagnoses.csv",
             folder / "stats_assignments.csv"]
    paths[0].write_text(page(stats, names_shown), encoding="utf-8")
    with open(paths[1], "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, COLUMNS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(row for a in stats for row in a["cells"])
    with open(paths[2], "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, DIAGNOSIS_COLUMNS)
        writer.writeheader()
        for a in stats:
            for row in a["cells"]:
                for d in row["diagnoses_list"]:
                    writer.writerow({"assignment": row["assignment"], "cell": row["cell"], **d})
    with open(paths[3], "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, ASSIGNMENT_COLUMNS)
        writer.writeheader()
        writer.writerows(assignment_summary(a) for a in stats)
    return paths


def build(assignments=(), names_shown: bool = False, root: Path = ROOT) -> list[dict]:
    from nbgrader.api import Gradebook

    root = Path(root).resolve()
    url = gradebook_url(root)
    check_gradebook(root, db_file(url))
    secret = read_secret(root)
    with Gradebook(url) as gb:
        names = list(assignments) or sorted(a.name for a in gb.assignments)
    flagged = flagged_submissions(names, root)
    with Gradebook(url) as gb:
        return [assignment_stats(gb, root, name, secret, names_shown, flagged) for name in names]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("assignments", nargs="*", help="assignment folders (default: every one in the gradebook)")
    parser.add_argument("--names", action="store_true", help="show student ids instead of salted hashes")
    parser.add_argument("--root", default=str(ROOT), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    root = Path(args.root)
    from instructor.common import check_assignments

    names = check_assignments(args.assignments, root) if args.assignments else []
    stats = build(names, args.names, root)
    for path in write(stats, args.names, root):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
