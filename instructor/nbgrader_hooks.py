"""Small nbgrader plugins, wired in by nbgrader_config.py.

`DropAfterGrading`  generate_assignment preprocessor: the explanations of graded answers stay out of
                    the student notebooks (and so out of the release).
`HideHiddenTests`   feedback preprocessor: the feedback HTML shows no hidden test code.
`AfterGradingExplanations`  feedback preprocessor: each explanation, taken from solutions/, right
                    after the graded cell it explains.
`CourseZipCollector` zip_collect plugin: tolerant of renamed notebooks and LMS clutter
                     (Canvas and Moodle downloads: instructor/lms_collect.py).
`DropDuplicateIds`  autograde sanitizer: a copied graded cell cannot crash the autograder.
"""

from __future__ import annotations

import os

import nbformat
from nbgrader.coursedir import CourseDirectory
from nbgrader.plugins import FileNameCollectorPlugin
from nbgrader.preprocessors import ClearHiddenTests, DeduplicateIds, NbGraderPreprocessor
from traitlets import List

from instructor.grading_paths import unsafe_id
from instructor.lms_collect import MOODLE_NAME, canvas_entry, nbgrader_unpacked, released_name


#: The metadata of an explanation of a graded answer (a markdown cell of solutions/ only):
#: {"course": {"after_grading": "<grade_id of the graded cell it explains>"}}.
AFTER_GRADING = "after_grading"


def explains(cell) -> str | None:
    """The grade_id an after-grading explanation cell explains, else None."""
    course = cell.get("metadata", {}).get("course", {})
    grade_id = course.get(AFTER_GRADING) if isinstance(course, dict) else None
    return grade_id if isinstance(grade_id, str) and grade_id else None


class DropAfterGrading(NbGraderPreprocessor):
    """generate_assignment: leave the explanations of graded answers (`explains(cell)`) out of the
    student notebook. They reach the student in the feedback page (`AfterGradingExplanations`)."""

    def preprocess(self, nb, resources):
        nb.cells = [cell for cell in nb.cells if explains(cell) is None]
        return nb, resources


class AfterGradingExplanations(NbGraderPreprocessor):
    """generate_feedback: put each explanation cell of the instructor's notebook (solutions/NN/NN.ipynb,
    metadata course.after_grading = grade_id) right after the graded cell it explains. The feedback is
    made from the student's autograded notebook, which never held these cells; one whose graded cell is
    missing there goes at the end. Cells the student added with such metadata are dropped: only the
    instructor's source speaks here."""

    display_data_priority = List(
        ["text/html", "application/pdf", "text/latex", "image/svg+xml", "image/png", "image/jpeg",
         "text/plain"]).tag(config=True)

    def preprocess(self, nb, resources):
        explanations = self.explanations(resources)
        cells = [cell for cell in nb.cells if explains(cell) is None]
        if explanations:
            placed = []
            for cell in cells:
                placed.append(cell)
                grade_id = cell.get("metadata", {}).get("nbgrader", {}).get("grade_id")
                placed += explanations.pop(grade_id, [])
            cells = placed + [cell for rest in explanations.values() for cell in rest]
        nb.cells = cells
        return nb, resources

    def explanations(self, resources) -> dict:
        """{grade_id: [explanation cells]} of the source notebook of this feedback, in source order."""
        info = resources.get("nbgrader", {})
        assignment, notebook = info.get("assignment"), info.get("notebook")
        if not assignment or not notebook:
            return {}
        coursedir = CourseDirectory(config=self.config)
        source = os.path.join(coursedir.format_path(coursedir.source_directory, ".", assignment),
                              f"{notebook}.ipynb")
        if not os.path.isfile(source):
            return {}
        found = {}
        for cell in nbformat.read(source, as_version=nbformat.NO_CONVERT).cells:
            grade_id = explains(cell)
            if grade_id is not None:
                found.setdefault(grade_id, []).append(nbformat.from_dict(dict(cell)))
        return found


class HideHiddenTests(ClearHiddenTests):
    """Remove hidden tests from the feedback a student gets.

    nbgrader builds feedback from the autograded notebook, whose test cells hold
    the hidden tests again. For every cell with a hidden region this removes the
    region from the source (as `generate_assignment` does) and shortens its error
    tracebacks to the final "ErrorName: message" line, because a traceback quotes
    the lines around the failing one, i.e. hidden code. Printed output and the
    score stay: the course's checks write student-facing messages that do not
    reveal the answer key.
    """

    # nbgrader hands this to every feedback preprocessor; accept it to keep the log quiet.
    display_data_priority = List(["text/html", "application/pdf", "text/latex", "image/svg+xml",
                                  "image/png", "image/jpeg", "text/plain"]).tag(config=True)

    def preprocess_cell(self, cell, resources, cell_index):
        meta = cell.get("metadata", {}).get("nbgrader", {})
        is_test = isinstance(meta, dict) and meta.get("grade") and not meta.get("solution")
        if not is_test:
            # the student's own cell: the marker text in it (or printed by it) is the student's,
            # not a hidden test; defuse it so that neither nbgrader nor the leak check trips
            _defuse(cell, self.begin_test_delimeter, self.end_test_delimeter)
            return cell, resources
        if cell.cell_type != "code" or self.begin_test_delimeter not in cell.source:
            return cell, resources
        try:
            self._remove_hidden_test_region(cell)
        except Exception:     # an unbalanced region: show none of the cell's code
            cell.source = "# (hidden tests)"
        _defuse(cell, self.begin_test_delimeter, self.end_test_delimeter)   # a student's text in the output
        for output in cell.get("outputs", []):
            if output.get("output_type") == "error":
                output["traceback"] = [f"{output.get('ename', 'Error')}: {output.get('evalue', '')}",
                                       "(details hidden: this cell holds hidden tests)"]
        return cell, resources


def _defuse(cell, *markers) -> None:
    """Rewrite the marker text in a cell's source and printed output ("BEGIN HIDDEN TESTS"
    becomes "BEGIN-HIDDEN-TESTS (student text)")."""
    def clean(text):
        for marker in markers:
            text = text.replace(marker, marker.replace(" ", "-") + " (student text)")
        return text

    if any(m in cell.get("source", "") for m in markers):
        cell.source = clean(cell.source)
    for output in cell.get("outputs", []):
        if "text" in output:
            output["text"] = clean(output["text"] if isinstance(output["text"], str) else "".join(output["text"]))
        data = output.get("data", {})
        for kind in ("text/plain", "text/html", "text/markdown"):
            if kind in data:
                value = data[kind] if isinstance(data[kind], str) else "".join(data[kind])
                data[kind] = clean(value)
        if output.get("output_type") == "error":
            output["evalue"] = clean(str(output.get("evalue", "")))
            output["traceback"] = [clean(line) for line in output.get("traceback", [])]


class CourseZipCollector(FileNameCollectorPlugin):
    """`nbgrader zip_collect` collector for this course (one folder per student).

    On top of nbgrader's file-name matching (`FileNameCollectorPlugin.named_regexp`):
    skips macOS/Jupyter clutter; accepts a student folder that itself holds the
    assignment folder (nbgrader's own layout); when the assignment has a single
    notebook, files a renamed notebook ("01_interaction_control (2).ipynb") under
    the released name, so that autograde finds it; and skips, with a warning, a file
    that is in no student folder (directly in a zip: nbgrader would file it under the
    zip's name) or whose student id is unsafe (a Moodle folder name with spaces,
    `*`): Canvas and Moodle downloads are for instructor.lms_collect's collectors.
    """

    def collect(self, submitted_file):
        parts = submitted_file.replace(os.sep, "/").split("/")
        if any(p == "__MACOSX" or p == ".ipynb_checkpoints" or p.startswith("._") for p in parts):
            return None
        info = super().collect(submitted_file)
        if not info:
            return info
        coursedir = getattr(self.parent, "coursedir", None)
        if coursedir is None:
            return info
        assignment = coursedir.assignment_id
        if info["student_id"] == assignment and len(parts) >= 3 and parts[-2] == assignment:
            info["student_id"] = parts[-3]   # .../<student>/<assignment>/<notebook>.ipynb
        folder = os.path.dirname(os.path.abspath(submitted_file))
        hint = ("a Canvas download? use --collector=instructor.lms_collect.CanvasCollector"
                if canvas_entry((parts[-1],)) else
                "a Moodle download? use --collector=instructor.lms_collect.MoodleCollector"
                if MOODLE_NAME.match(info["student_id"]) or MOODLE_NAME.match(parts[-1]) else
                "instructor/collect.py files it and says what it found")
        if any(folder == own for _, own in nbgrader_unpacked(self.parent)):
            self.log.warning("Skipping %s: it is in no student folder, so it would be filed under the zip's "
                             "name (%s)", submitted_file, hint)
            return None
        why = unsafe_id(info["student_id"])
        if why:
            self.log.warning("Skipping %s: %s (%s)", submitted_file, why, hint)
            return None
        released_dir = coursedir.format_path(coursedir.release_directory, ".", assignment)
        released = sorted(f for f in os.listdir(released_dir) if f.endswith(".ipynb")) \
            if os.path.isdir(released_dir) else []
        file_id = released_name(info["file_id"], released)
        if file_id != info["file_id"]:
            self.log.warning("Filing %s of student %s as %s", info["file_id"], info["student_id"], file_id)
            info["file_id"] = file_id
        return info


class DropDuplicateIds(DeduplicateIds):
    """nbgrader's DeduplicateIds, fixed: the extra copies become plain cells.

    A cell copied in JupyterLab keeps its nbgrader metadata, so a notebook can hold
    two cells with one grade_id (by accident, or to fool the grading). nbgrader 0.9
    keeps the last copy and empties the metadata of the others to `{}`, on which its
    own OverwriteCells then fails (KeyError 'grade_id'): the whole notebook scores 0.
    Here the emptied metadata is removed, so the copy is an ordinary cell of the
    student's; the kept cell is restored and graded as usual (review notes of
    instructor/autograde.py report the duplicate).
    """

    def preprocess(self, nb, resources):
        nb, resources = super().preprocess(nb, resources)
        for cell in nb.cells:
            if "nbgrader" in cell.metadata and not cell.metadata["nbgrader"]:
                del cell.metadata["nbgrader"]
        return nb, resources
