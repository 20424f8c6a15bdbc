"""The points of an assignment as nbgrader grades them (the graded cells' nbgrader metadata), and
every statement of points in a notebook's text matched with what the metadata gives.

- `points_of(assignment, root)`: {grade_id: points} in notebook order, from solutions/NN/;
  the tests that need a cell's points or the total read them here (an instructor who changes a
  cell's points, as docs/INSTRUCTOR.md says how, changes what they expect);
- `point_statements(nb)`: every "N point(s)" (digits or one ... ten) the notebook states, each with
  the points the metadata gives for what it speaks of (tests/test_points.py requires them equal):
  the title's and the introduction's total ("· 10 points ·", "10 points in all", "Three exercises,
  10 points: ... (4 points), ... (3 points) and ... (3 points)": the exercises in order), a heading's
  "(N points)" (the graded cells of its section: up to the next heading of its level or above), the
  parts listed under a heading ("**(a) ... (1 point).**", "- **2 points — ...**", "- (a) 1 point:",
  the k-th for the section's k-th graded cell; "one point each", "Each part is one point": every
  graded cell of the section), and a test cell's "# Hidden tests: N points" comment (that cell).
  A statement none of these rules covers is returned with `expected` None: the test fails on it
  until a rule covers it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import nbformat

from conftest import REPO, nbgrader_meta, solution_path

WORDS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7, "eight": 8, "nine": 9,
         "ten": 10}
NUMBER = r"(\d+(?:\.\d+)?|" + "|".join(WORDS) + r")"
STATEMENT = re.compile(NUMBER + r"\s+points?\b", re.I)
HEADING = re.compile(r"^(#{1,6})\s")
EACH = re.compile(r"\b(?:one point each|each part is one point)\b", re.I)


def value(text: str) -> float:
    return float(WORDS.get(text.lower(), text))


def points_of(assignment: str, root: Path = REPO) -> dict[str, float]:
    """{grade_id: points} of the graded cells of solutions/NN/NN.ipynb, in notebook order."""
    nb = nbformat.read(str(solution_path(assignment, root)), as_version=4)
    return {nbgrader_meta(c)["grade_id"]: nbgrader_meta(c)["points"] for c in nb.cells
            if nbgrader_meta(c).get("grade")}


def total_of(assignment: str, root: Path = REPO) -> float:
    return float(sum(points_of(assignment, root).values()))


@dataclass
class Statement:
    cell: int          # index of the cell
    text: str          # the line that states it
    stated: float
    expected: float | None    # what the metadata gives (None: no rule covers the statement)
    what: str          # what it speaks of


def _sections(nb):
    """[(cell index, heading level, heading line, [graded cell indices of its section])] of every
    markdown heading line (a cell may hold several: each starts a section at that cell)."""
    headings = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                match = HEADING.match(line)
                if match:
                    headings.append((i, len(match.group(1)), line))
    graded = [i for i, c in enumerate(nb.cells) if nbgrader_meta(c).get("grade")]
    found = []
    for k, (i, level, line) in enumerate(headings):
        end = next((j for j, lv, _ in headings[k + 1:] if lv <= level and j > i), len(nb.cells))
        found.append((i, level, line, [g for g in graded if i < g < end]))
    return found


def units(source: str) -> list[str]:
    """A markdown cell's headings, list items and paragraphs, each as one line (a statement may wrap)."""
    found, current = [], []
    for line in source.splitlines():
        starts = HEADING.match(line) or re.match(r"\s*(?:[-*]|\d+\.)\s", line) or not line.strip()
        if starts and current:
            found.append(" ".join(current))
            current = []
        if HEADING.match(line):
            found.append(line)
        elif line.strip():
            current.append(line.strip())
    return found + ([" ".join(current)] if current else [])


def point_statements(nb) -> list[Statement]:
    """Every statement of points in the notebook, with what the metadata gives for it."""
    points = {i: float(nbgrader_meta(c)["points"]) for i, c in enumerate(nb.cells) if nbgrader_meta(c).get("grade")}
    total = sum(points.values())
    sections = _sections(nb)
    exercises = [s for s in sections if re.match(r"#+\s+Exercise\b", s[2])]
    found: list[Statement] = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            for line in cell.source.splitlines():
                match = STATEMENT.search(line) if line.lstrip().startswith("#") else None
                if match:
                    found.append(Statement(i, line.strip(), value(match.group(1)),
                                           points.get(i) if "Hidden tests" in line else None, "this test cell"))
            continue
        if cell.cell_type != "markdown":
            continue
        own = [s for s in sections if s[0] == i]
        for line in units(cell.source):
            matches = [m for m in STATEMENT.finditer(line)
                       if not any(e.start() <= m.start() < e.end() for e in EACH.finditer(line))]
            if not matches:
                continue
            heading = next((s for s in own if s[2] == line), None)
            if heading is not None:                                    # "### Exercise 3 — ... (3 points)"
                found.append(Statement(i, line, value(matches[-1].group(1)),
                                       sum(points[g] for g in heading[3]), "the section's graded cells"))
                continue
            if re.search(r"·\s*" + NUMBER + r"\s+points?\s*·", line) or re.search(r"\bpoints in all\b", line) \
                    or re.match(r"\w+ (?:exercises|graded cells), " + NUMBER + r" points?:", line):
                found.append(Statement(i, line, value(matches[0].group(1)), total, "the assignment"))
                if re.match(r"\w+ exercises, " + NUMBER + r" points?:", line):   # then one per exercise, in order
                    for match, exercise in zip(matches[1:], exercises):
                        found.append(Statement(i, line, value(match.group(1)),
                                               sum(points[g] for g in exercise[3]), exercise[2]))
                    for match in matches[1 + len(exercises):]:
                        found.append(Statement(i, line, value(match.group(1)), None, "an exercise not found"))
                continue
            found += [Statement(i, line, value(m.group(1)), None, "(parts)") for m in matches]
        # the parts listed under the cell's last heading: the k-th statement for the k-th graded cell
        parts = [s for s in found if s.cell == i and s.what == "(parts)"]
        section = own[-1] if own else next((s for s in reversed(sections) if s[0] < i), None)
        cells = section[3] if section else []
        if parts and len(parts) == len(cells):
            for statement, g in zip(parts, cells):
                statement.expected, statement.what = points[g], nbgrader_meta(nb.cells[g])["grade_id"]
        for line in units(cell.source):
            if EACH.search(line):
                for g in cells:
                    found.append(Statement(i, line, 1.0, points[g], f"each part: {nbgrader_meta(nb.cells[g])['grade_id']}"))
    return found
