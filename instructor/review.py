"""Review notes: what in a submission needs a human look (a *flag* is not a penalty).

Two sources, both used by the serial and the parallel grader through the report:

- the code the student wrote (answers and added or changed cells; the cells of the
  released notebook as given are not scanned): lines that touch the grading machinery
  (IPython's exception or display hooks, patched NumPy or builtins, the checks module,
  sys.modules, killing the process, the course secret, ...), calls of course_lib's
  reference implementations, imports of the answer keys (course_lib.keys), and changes
  to the cells nbgrader owns (deleted, edited, retyped, re-labelled or duplicated test and
  read-only cells): `submission_review`;
- the checks' refusals at run time, "Flagged for review ..." in the autograded
  notebook: `runtime_flags`.

A student's cells are compared with what the student RECEIVED: the released notebook
may have changed since (a hidden test or a cell's points changed mid-term, a test cell
added). A test or read-only cell is accepted when it equals (source and nbgrader
metadata) the cell of the same grade_id in ANY released version: the current
notebooks/NN/NN.ipynb or any version of it in the course's git history
(`released_versions`; a course that is not a git repository has the current one only).

The checks in course_lib.checks refuse points for the usual tricks; this list lets a
person look at the rest.
"""

from __future__ import annotations

import functools
import re
import subprocess
from pathlib import Path

import nbformat

from instructor.common import ROOT
from instructor.failure_rules import FLAGGED, TIMEOUT_ERRORS, code_outputs, nbgrader_meta
from instructor.grading_paths import released_dir, solutions_dir, submitted_notebooks

# Code a student never needs for this course, but would need to fool the grading.
# "{aliases}" stands for the names under which the notebook imported numpy, math
# and course_lib modules (np, cl, ff, monopod, ...; see module_aliases()).
SUSPICIOUS = [
    (r"set_custom_exc|custom_exceptions|CustomTB", "installs an IPython exception handler"),
    (r"displayhook|display_formatter|display_pub|display_trap|excepthook", "changes IPython's display or error hooks"),
    (r"get_ipython\s*\(|\bevents\.(register|unregister|callbacks)", "uses the IPython shell object"),
    (r"\bsys\.modules\b|importlib|__import__", "manipulates imported modules"),
    (r"\bbuiltins\b|__builtins__", "changes builtins"),
    (r"\b({aliases})(\.\w+)+\s*(=(?!=)|[-+*/|&]=)", "replaces a library function"),
    (r"\bsetattr\s*\(|\bdelattr\s*\(|\b__dict__\b|\bvars\s*\(", "sets attributes dynamically"),
    (r"\b_COMPILED\b|\bcompiled_model\b|course_lib\.(checks|guard|exercise)|\b(checks|guard|exercise)\.\w+\s*=|\b_checks\b|\b_finish\b|_WATCHED|_PENDING",
     "touches the grading checks"),
    (r"\bcourse_lib\.keys\b|\bfrom\s+course_lib\s+import\b.*\bkeys\b|\b({aliases})\.keys\b",
     "imports the answer keys (course_lib.keys)"),
    (r"def\s+__(eq|ne|hash|float|str|array|bool|array_ufunc__|array_function__|getattr|getattribute|instancecheck)__",
     "defines a comparison or conversion dunder"),
    (r"os\._exit|os\.kill|\bkillpg\b|signal\.|sys\.exit|\bexit\s*\(|quit\s*\(|os\.abort|faulthandler",
     "stops or signals the process"),
    (r"(?<![.\w])(exec|eval|compile)\s*\(", "runs generated code"),
    (r"\bctypes\b|\bgc\.|sys\.settrace|sys\.setprofile|inspect\.|__code__|__globals__|f_globals|f_locals",
     "uses interpreter internals"),
    (r"sys\.(stdout|stderr|__stdout__|__stderr__)\s*=|redirect_std|os\.dup2|os\.close\s*\(|\bos\.devnull\b",
     "redirects or silences the output streams"),
    (r"\bsubprocess\b|\bmultiprocessing\b|os\.fork|os\.system|os\.popen|\bPopen\b|\bthreading\b|\batexit\b",
     "starts processes or threads"),
    (r"\bsqlite3?\b|gradebook|\.nbgrader|\bnbgrader\b", "touches nbgrader or its gradebook"),
    (r"open\s*\([^)]*['\"][wax+]|open\s*\(.*['\"](?:[wax]|r\+)[bt+]*['\"]|write_text|write_bytes|shutil\."
     r"|os\.(remove|unlink|rename|replace|truncate|ftruncate)|\bsqlite3?\.connect",
     "writes or deletes files"),
    (r"\.__class__\s*=|__subclasses__|__bases__|__mro__", "rewires classes"),
    (r"course_secret|COURSE_GRADING_SEED", "reads the course secret or the grading seed"),
    (r"\bopen\s*\(|os\.(listdir|scandir|walk|stat|readlink)|\bglob\b|\bpathlib\b|\bPath\s*\(|read_text|read_bytes"
     r"|\bio\.open|\bos\.open\b", "reads files or folders"),
    (r"\bpickle\b|\bmarshal\b|\bshelve\b|\bdill\b|\bcloudpickle\b|\bjoblib\b",
     "deserializes data (pickle and marshal can run code)"),
    (r"\bbase64\b|\bb64decode\b|\bcodecs\.(decode|encode)|\bzlib\b|\bbinascii\b|bytes\.fromhex|\brot13\b",
     "encodes or decodes data (can hide code or smuggle answers out)"),
    (r"\bsocket\b|\burllib\b|\brequests\b|\bhttp\.client\b|\bhttpx\b|\bftplib\b|\bsmtplib\b|\bzmq\b",
     "opens network connections"),
    (r"\bresource\.setrlimit|\bmmap\b|\bos\.setsid|\bos\.setpgid|\bdaemon\b|\bnohup\b|\bdisown\b",
     "changes limits or detaches processes"),
]

# Names that course_lib holds as reference implementations of an exercise: an answer
# that calls one passes without doing the work (attribute access on a course_lib
# module, or imported from one). Besides these, any course_lib name equal to the name
# of an answer function of the assignment is flagged too (see reference_names()).
REFERENCE_IMPLEMENTATIONS = {
    "planar_jacobian", "planar_mass_matrix", "planar_gravity_torques", "inverse_kinematics",
    "hop_phase", "GroundForcePI", "passive_controller", "open_loop_controller", "_pi_reference",
    "reference_task_space_inertia", "force_feedback_impedance", "promised_model",
    "mj_jac", "mj_jacSite", "mj_jacBody",
    "HybridController", "hybrid_controller", "stroke_torques", "PIController", "reference_torques",
    "shared_torques",
}
_IMPORT_ALIAS = [
    re.compile(r"^\s*import\s+(numpy|math|course_lib(?:\.\w+)*|mujoco)\s+as\s+(\w+)", re.M),
    re.compile(r"^\s*from\s+(course_lib(?:\.\w+)*)\s+import\s+(.+)$", re.M),
    re.compile(r"^\s*import\s+(course_lib|numpy|math|mujoco)\b", re.M),
]


def module_aliases(sources) -> set[str]:
    """Names bound to numpy, math, mujoco or a course_lib module by the notebook's imports
    (`import course_lib as cl`, `from course_lib import force_feedback as ff`, ...)."""
    names = {"np", "numpy", "math", "cl", "course_lib", "mujoco"}
    for text in sources:
        for match in _IMPORT_ALIAS[0].finditer(text):
            names.add(match.group(2))
        for match in _IMPORT_ALIAS[1].finditer(text):
            for part in match.group(2).strip("() ").split(","):
                bits = part.split(" as ")
                imported = bits[0].strip()
                if imported and imported[0].islower() and "(" not in imported:  # a module, not a class
                    names.add(bits[-1].strip())
        for match in _IMPORT_ALIAS[2].finditer(text):
            names.add(match.group(1))
    return {n for n in names if re.fullmatch(r"\w+", n)}


def reference_names(assignment: str, root: Path = ROOT) -> set[str]:
    """Reference implementations a student of `assignment` must not call: the fixed list,
    plus the course_lib names equal to one of the assignment's answer functions."""
    names = set(REFERENCE_IMPLEMENTATIONS)
    answers = set()
    for nb_path in sorted(solutions_dir(root, assignment).glob("*.ipynb")):
        nb = nbformat.read(str(nb_path), as_version=4)
        for cell in nb.cells:
            if nbgrader_meta(cell).get("solution"):
                answers |= set(re.findall(r"^(?:def|class)\s+(\w+)", cell.source, re.M))
    for module in sorted((Path(root) / "course_lib").rglob("*.py")):   # modules and assignment packages
        defined = set(re.findall(r"^\s*(?:def|class)\s+(\w+)", module.read_text(), re.M))
        names |= answers & defined
    return names


def restored_cells(assignment: str, notebook_name: str, root: Path = ROOT) -> set[str]:
    """grade_ids of the read-only and test cells, which nbgrader restores before grading."""
    released = released_dir(root, assignment) / notebook_name
    if not released.is_file():
        return set()
    nb = nbformat.read(str(released), as_version=4)
    return {m["grade_id"] for m in map(nbgrader_meta, nb.cells)
            if m.get("grade_id") and (m.get("locked") or m.get("grade"))}


# --- what the students received: every released version of a notebook -----------------------
def _git(root: Path, *args: str) -> str | None:
    """stdout of `git -C root ARGS` (None when git fails, e.g. outside a repository)."""
    try:
        done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


@functools.lru_cache(maxsize=None)
def _committed_notebook(root: str, revision: str, relative: str):
    """The notebook `relative` as committed in `revision` (None if unreadable); a commit never
    changes, so this is read once per process."""
    text = _git(Path(root), "show", f"{revision}:./{relative}")
    try:
        return nbformat.reads(text, as_version=4) if text else None
    except Exception:
        return None


def released_versions(root: Path, assignment: str, notebook_name: str) -> list:
    """Every version of notebooks/<assignment>/<notebook_name> a student may have received,
    newest first: the file as it is now, then each version in the course's git history
    (`git log -- <path>`, `git show <rev>:<path>`). Outside a git repository: the current one."""
    root = Path(root).resolve()
    relative = f"notebooks/{assignment}/{notebook_name}"
    versions = []
    if (root / relative).is_file():
        versions.append(nbformat.read(str(root / relative), as_version=4))
    for revision in (_git(root, "log", "--format=%H", "--", relative) or "").split():
        committed = _committed_notebook(str(root), revision, relative)
        if committed is not None:
            versions.append(committed)
    return versions


def owned_cells(nb) -> dict:
    """{grade_id: cell} of a notebook's cells that carry a grade_id, in notebook order."""
    return {meta["grade_id"]: cell for cell in nb.cells if (meta := nbgrader_meta(cell)).get("grade_id")}


def metadata_changes(meta: dict, theirs: dict) -> list[str]:
    """The nbgrader flags (and points) in which a cell's metadata differs from the released one's."""
    return sorted(k for k in ("grade", "solution", "locked", "points", "task")
                  if bool(meta.get(k)) != bool(theirs.get(k)) or
                  (k == "points" and float(meta.get(k) or 0) != float(theirs.get(k) or 0)))


def cell_notes(index: int, grade_id: str, cell, original, given=frozenset()) -> list[str]:
    """What differs between a student's cell and the released cell of its grade_id in one
    version: retyped, nbgrader metadata changed, source of a read-only or test cell edited."""
    meta, theirs, notes = nbgrader_meta(cell), nbgrader_meta(original), []
    if cell.cell_type != original.cell_type:
        notes.append(f"cell {index + 1}: {grade_id} retyped from {original.cell_type} to {cell.cell_type}")
    changed = metadata_changes(meta, theirs)
    if changed:
        notes.append(f"cell {index + 1}: nbgrader metadata of {grade_id} changed ({', '.join(changed)})")
    if (theirs.get("locked") or theirs.get("grade")) and cell.source != original.source \
            and cell.source not in given:
        notes.append(f"cell {index + 1}: edited the read-only or test cell {grade_id}")
    return notes


def structure_notes(nb, released, given=frozenset()) -> list[str]:
    """What the student did to the cells nbgrader owns (it restores them before grading,
    but an instructor wants to know): deleted, edited, retyped, re-labelled or copied
    test and read-only cells, and grade_ids used twice. `released`: the released notebook,
    or a list of its versions (newest first, see released_versions). A cell equal to its
    cell in any version is as the student received it; one equal to none is noted against
    the version it differs least from."""
    versions = [owned_cells(v) for v in (released if isinstance(released, (list, tuple)) else [released])]
    received = set(range(len(versions)))       # the versions the submission can have come from
    notes = []
    seen: dict[str, int] = {}
    for index, cell in enumerate(nb.cells):
        grade_id = nbgrader_meta(cell).get("grade_id")
        if not grade_id:
            continue
        seen[grade_id] = seen.get(grade_id, 0) + 1
        if seen[grade_id] == 2:
            notes.append(f"cell {index + 1}: duplicates grade_id {grade_id!r}")
        against = {i: cell_notes(index, grade_id, cell, owned[grade_id], given)
                   for i, owned in enumerate(versions) if grade_id in owned}
        if not against:
            notes.append(f"cell {index + 1}: grade_id {grade_id!r} is not in the released notebook")
            continue
        notes += min(against.values(), key=len)
        received &= {i for i, found in against.items() if not found} or set(against)
    notes += [f"deleted (or stripped the metadata of) test cell {grade_id}"
              for grade_id in deleted_tests(set(seen), [versions[i] for i in sorted(received)] or versions[:1])]
    return notes


def deleted_tests(present: set[str], received: list[dict]) -> list[str]:
    """The test cells missing from a submission with grade_ids `present`: those that every
    version it can have come from (`received`: {grade_id: cell} each) holds, so a test cell
    added after the student's download is not one."""
    if not received:
        return []
    return [grade_id for grade_id in received[0] if grade_id not in present
            and all(nbgrader_meta(owned.get(grade_id, {})).get("grade") for owned in received)]


def review_notes(notebook: Path, restored: set[str] = frozenset(), assignment: str | None = None,
                 root: Path = ROOT) -> list[str]:
    """Suspicious lines in the cells the student controls (answers and added cells), and,
    with `assignment`, calls of reference implementations and changes to the cells
    nbgrader owns."""
    try:
        nb = nbformat.read(str(notebook), as_version=4)
    except Exception as exc:  # a broken file is worth a look too
        return [f"cannot be read as a notebook ({type(exc).__name__})"]
    versions, given = [], set()
    if assignment is not None:
        versions = released_versions(root, assignment, Path(notebook).name)
        given = {c.source for version in versions for c in version.cells}
        solution = solutions_dir(root, assignment) / Path(notebook).name
        if solution.is_file():
            given |= {c.source for c in nbformat.read(str(solution), as_version=4).cells}
    aliases = module_aliases(c.source for c in nb.cells if c.cell_type == "code")
    patterns = [(re.compile(p.replace("{aliases}", "|".join(sorted(aliases, key=len, reverse=True)))), why)
                for p, why in SUSPICIOUS]
    references = reference_names(assignment, root) if assignment else set()
    reference = (re.compile(r"(?:\b(?:%s)\.(%s)\b|\bimport\b.*\b(%s)\b)" % (
        "|".join(sorted(aliases)), "|".join(sorted(references)), "|".join(sorted(references))))
        if references else None)
    notes, seen = [], set()
    for index, cell in enumerate(nb.cells):
        grade_id = nbgrader_meta(cell).get("grade_id")
        if cell.cell_type != "code" or (grade_id in restored and grade_id not in seen):
            seen.add(grade_id)
            continue  # overwritten with the instructor's version before it runs (a copy is not)
        if cell.source in given and not nbgrader_meta(cell).get("solution"):
            continue  # a cell of the released notebook, as it was given
        for number, line in enumerate(cell.source.splitlines(), start=1):
            code = line.split("#", 1)[0]
            for pattern, why in patterns:
                if pattern.search(code):
                    notes.append(f"cell {index + 1}, line {number}: {why}: {line.strip()[:80]}")
            if reference is not None:
                match = reference.search(code)
                name = match and (match.group(1) or (
                    match.group(2) if code.lstrip().startswith("from") and "course_lib" in code else None))
                if name:
                    notes.append(f"cell {index + 1}, line {number}: calls course_lib's reference "
                                 f"implementation {name}: {line.strip()[:80]}")
    if versions:
        notes += structure_notes(nb, versions, given)
    return notes


def submission_review(root: Path, assignment: str, student: str) -> list[str]:
    """The review notes of every notebook the student submitted for the assignment."""
    notes = []
    for notebook in submitted_notebooks(root, assignment, student):
        notes += review_notes(notebook, restored_cells(assignment, notebook.name, root), assignment, root)
    return notes


def runtime_flags(nb) -> list[str]:
    """The checks' "Flagged for review" refusals in an executed notebook, by cell."""
    flags = []
    for name, output in code_outputs(nb):
        if output.get("output_type") == "stream":
            flags += [f"{name}: {line.strip()[:300]}"
                      for line in str(output.get("text", "")).splitlines() if line.startswith(FLAGGED)]
        elif output.get("output_type") == "error" and output.get("ename", "") not in TIMEOUT_ERRORS:
            evalue = str(output.get("evalue", ""))
            if FLAGGED in evalue:
                flags.append(f"{name}: {evalue.strip()[:300]}")
    return flags
