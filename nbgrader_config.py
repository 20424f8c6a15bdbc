"""nbgrader configuration of the force control course (read from the repo root).

Layout:

    solutions/NN_name/NN_name.ipynb     instructor notebooks (nbgrader "source")
    notebooks/NN_name/NN_name.ipynb     student notebooks (nbgrader "release", committed)
    grading/                            git-ignored: submitted/, autograded/, feedback/,
                                        downloaded/ (LMS zips) and gradebook.db

So the standard commands work from the repo root, e.g.

    nbgrader generate_assignment 01_interaction_control --force
    nbgrader autograde 01_interaction_control
    nbgrader generate_feedback 01_interaction_control
    nbgrader export --to grading/grades.csv

See docs/INSTRUCTOR.md for the whole workflow and the `instructor/` scripts.
"""

import os
import sys

c = get_config()  # noqa: F821 -- injected by traitlets when nbgrader loads this file

ROOT = os.path.dirname(os.path.abspath(__file__))
GRADING = os.path.join(ROOT, "grading")
os.makedirs(GRADING, exist_ok=True)  # sqlite creates the file, not its folder

# nbgrader runs `alembic` (next to the Python it runs on) when it opens a gradebook;
# make that work even when the virtual environment is not activated.
os.environ["PATH"] = os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", "")

# Our nbgrader plugins (feedback filter, LMS zip collector) live in instructor/.
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
from instructor.nbgrader_hooks import (AfterGradingExplanations, CourseZipCollector, DropAfterGrading,  # noqa: E402
                                       DropDuplicateIds, HideHiddenTests)

# --- where things are ----------------------------------------------------------
c.CourseDirectory.root = ROOT
c.CourseDirectory.course_id = "force-control"   # only used by the JupyterHub exchange
c.CourseDirectory.source_directory = "solutions"
c.CourseDirectory.release_directory = "notebooks"
c.CourseDirectory.submitted_directory = "grading/submitted"
c.CourseDirectory.autograded_directory = "grading/autograded"
c.CourseDirectory.feedback_directory = "grading/feedback"
c.CourseDirectory.solution_directory = "grading/solution"
c.CourseDirectory.source_with_tests_directory = "grading/source_with_tests"
c.CourseDirectory.db_url = "sqlite:///" + os.path.join(GRADING, "gradebook.db")
c.CourseDirectory.ignore = [".ipynb_checkpoints", "*.pyc", "__pycache__", "feedback", ".DS_Store"]

# --- the student notebooks (generate_assignment) ------------------------------------
# An explanation of a graded answer is a markdown cell of solutions/ with the metadata
# {"course": {"after_grading": "<grade_id>"}}: it stays out of notebooks/ (and the release)
# and reaches the student in the feedback page, right after that graded cell.
from nbgrader.converters import GenerateAssignment  # noqa: E402

c.GenerateAssignment.preprocessors = [DropAfterGrading,
                                      *GenerateAssignment.class_traits()["preprocessors"].default()]

# --- autograding ---------------------------------------------------------------
# A cell that runs longer than this is interrupted and scores 0 (infinite loops).
c.Execute.timeout = 60
c.Execute.interrupt_on_timeout = True
# nbgrader scores a test cell 0 when anything reaches its stderr. course_lib's
# setup() silences library warnings at the source; this drops whatever warning
# text still gets through (NumPy RuntimeWarnings, MuJoCo "WARNING: ..." lines).
c.IgnorePattern.enabled = True
c.IgnorePattern.pattern = r"(?i)warn"
# A submission whose test cells were deleted gets them back, so they still run.
c.OverwriteCells.add_missing_cells = True
# A graded cell copied by the student (two cells, one grade_id) must not make
# nbgrader 0.9 fail the whole notebook: DropDuplicateIds turns the copy into a plain cell.
from nbgrader.preprocessors import (CheckCellMetadata, ClearOutput, OverwriteCells,  # noqa: E402
                                    OverwriteKernelspec)

c.Autograde.sanitize_preprocessors = [ClearOutput, DropDuplicateIds, OverwriteKernelspec, OverwriteCells,
                                      CheckCellMetadata]
# The student's code runs in a sandbox (instructor/sandbox.py, bubblewrap): the kernel sees
# only the environment, course_lib and its own working folder, has no network, runs as an
# unprivileged uid under memory, process, file-size and CPU-time limits, and leaves no
# process behind. nbgrader itself (which writes the gradebook) is not sandboxed. Set
# COURSE_NO_SANDBOX=1 (grade_class.py / autograde.py: --no-sandbox) for trusted submissions only.
# The same executor, sandboxed or not, gives each student's kernel (only the kernel) the
# student's grading seed, derived from nbgrader's student and assignment ids and the course
# secret (instructor/seeds.py): plain `nbgrader autograde`, the formgrader and the scripts
# draw the same hidden inputs for a student.
from nbconvert.preprocessors import ClearMetadataPreprocessor  # noqa: E402
from nbgrader.preprocessors import (AssignLatePenalties, IgnorePattern, LimitOutput,  # noqa: E402
                                    SaveAutoGrades)

from instructor.sandbox import SandboxedExecute  # noqa: E402

c.Autograde.autograde_preprocessors = [SandboxedExecute, IgnorePattern, ClearMetadataPreprocessor, LimitOutput,
                                       SaveAutoGrades, AssignLatePenalties, CheckCellMetadata]
# Limits of the sandboxed kernel (defaults in instructor/sandbox.py `Limits`), e.g.
# c.SandboxedKernelManager.memory_limit = 8 * 2**30      # bytes of address space per process
c.LimitOutput.max_lines = 200

# --- late penalties ------------------------------------------------------------
# term.toml (course root; docs/term.example.toml) holds the time zone, the due dates, the
# students' extensions and the [late_penalty] method. CourseLatePenalty (instructor/term.py)
# writes the term's due date and the student's extension into the gradebook right before
# nbgrader measures the lateness, then takes the term's penalty: plain `nbgrader autograde`
# and the instructor scripts agree. (c.LateSubmissionPlugin.penalty_method is not used.)
from instructor.term import CourseLatePenalty  # noqa: E402

c.AssignLatePenalties.plugin_class = CourseLatePenalty

# --- feedback ------------------------------------------------------------------
# nbgrader's feedback shows the autograded notebook, hidden tests included.
# HideHiddenTests removes the hidden regions from the sources and replaces the
# tracebacks of those cells (which quote the hidden code) by their last line.
# AfterGradingExplanations puts each explanation of solutions/ (course.after_grading
# metadata) right after the graded cell it explains.
c.GenerateFeedback.preprocessors = [
    "nbgrader.preprocessors.GetGrades",
    HideHiddenTests,
    AfterGradingExplanations,
    "nbconvert.preprocessors.CSSHTMLHeaderPreprocessor",
]

# --- collecting an LMS zip (nbgrader zip_collect) -------------------------------
# Put the LMS download in grading/downloaded/<assignment>/archive/; the zip holds
# one folder per student (named by the student id) with the notebook inside.
# Adapt named_regexp to your LMS (it is matched against the extracted file path).
c.ZipCollectApp.downloaded_directory = os.path.join("grading", "downloaded")
c.ZipCollectApp.collector_plugin = CourseZipCollector
c.FileNameCollectorPlugin.named_regexp = (
    r".*/extracted/(?:.+/)?(?P<student_id>[^/]+)/(?P<file_id>[^/]+\.ipynb)$"
)
