"""docs/INSTRUCTOR.md, checked: its recipe "A term, step by step" runs as written on a small
Canvas class of 02, and every command the guide documents is exercised by a named test.

1. The recipe (`term`, the module's fixture, then test_the_term_recipe_runs and the tests after
   it). The fixture copies the course (a git repository with one commit, as the instructor's
   private repository is; `.venv` a symlink to this one; the Makefile, pyproject.toml and
   jupyter/ with their mtimes, so make sees the environment up to date), then runs the bash
   block of "A term, step by step" in it, command after command, with bash, as typed. Two kinds
   of comment lines stand for the instructor's own work, which the fixture does where they
   stand: `# DOWNLOAD <file>: ...` writes that LMS download (DOWNLOADS: Canvas zips built by
   tests/lms_fixtures.py for the class the guide describes), `# EDIT <file>: ...` makes that
   edit (EDITS: a line added under a TOML table, a test cell's points). After each command the
   fixture notes the gradebook's scores and the report; the tests assert what the guide says
   each step prints and leaves.
2. test_every_documented_command_is_exercised: every command of the guide and of README.md's
   "For instructors" (bash blocks and code spans that start with `.venv/bin/python`,
   `.venv/bin/nbgrader` or `make`), reduced to its program, subcommand or make target, and
   option names (`command_key`), must be in EXERCISED with the tests that run it; each named
   test must exist and its source (with its fixtures and the helpers and constants they use)
   name the program and each option, or, for the recipe's test, the command must be one of the
   recipe's. A command or option documented without a test fails it, and so does an entry of
   EXERCISED the documentation no longer has.
3. What no other test runs: make's targets (`make -n` gives the script they run, `make sandbox`
   runs), the pytest selection of the guide's step 1, and a few quick-reference commands on the
   recipe's graded class (test_more_reference_commands_on_the_recipes_class).
"""

from __future__ import annotations

import ast
import csv
import io
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import nbformat
import pytest

from conftest import REPO, copy_course, read, release_path, solution_path, solved, with_mistakes

GUIDE = REPO / "docs" / "INSTRUCTOR.md"
RECIPE = "A term, step by step"
A2 = "02_jacobian_transpose"
ZONE = "(Europe/Zurich)"


# --- reading the guide ---------------------------------------------------------------------------
def section(markdown: str, title: str) -> str:
    """The text of the `## title` section, up to the next `## ` heading."""
    match = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", markdown, re.M | re.S)
    assert match, f"no section '## {title}' (docs/INSTRUCTOR.md, README.md)"
    return match.group(1)


def bash_blocks(markdown: str) -> list[str]:
    """The ```bash blocks of a markdown text (also those indented in a list), dedented."""
    return [textwrap.dedent(block) for block in
            re.findall(r"^[ \t]*```bash\n(.*?)^[ \t]*```[ \t]*$", markdown, re.M | re.S)]


def recipe_block(markdown: str | None = None) -> str:
    """The one bash block of "A term, step by step"."""
    blocks = bash_blocks(section(markdown if markdown is not None else GUIDE.read_text(), RECIPE))
    assert len(blocks) == 1, f"'## {RECIPE}' must hold exactly one bash block (it has {len(blocks)})"
    return blocks[0]


@dataclass
class Step:
    """One line of the recipe: a command to run ("run"; a here-document included), or the
    instructor's own work ("download", "edit") on the file `target`, described by `text`."""
    kind: str
    text: str
    target: str = ""


MARKER = re.compile(r"#\s*(DOWNLOAD|EDIT)\s+(\S+):\s*(.+)$")
HEREDOC = re.compile(r"<<-?\s*'?(\w+)'?")


def recipe_steps(block: str) -> list[Step]:
    """The recipe's steps in order: its commands (continuation lines and here-documents joined),
    and its `# DOWNLOAD file: ...` / `# EDIT file: ...` lines; other comments are skipped."""
    lines, steps, i = block.splitlines(), [], 0
    while i < len(lines):
        line, i = lines[i], i + 1
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            marker = MARKER.match(stripped)
            if marker:
                steps.append(Step(marker[1].lower(), marker[3].strip(), marker[2]))
            continue
        command = line
        while command.endswith("\\") and i < len(lines):
            command, i = command[:-1] + lines[i], i + 1
        heredoc = HEREDOC.search(command.split(" #")[0])
        if heredoc:
            end = next((j for j in range(i, len(lines)) if lines[j].strip() == heredoc[1]), None)
            assert end is not None, f"the here-document of {command!r} never ends with {heredoc[1]}"
            command, i = "\n".join([command, *lines[i:end], lines[end]]), end + 1
        steps.append(Step("run", command))
    return steps


# --- the commands of the guide, reduced to what must be exercised ---------------------------------
PROGRAMS = (".venv/bin/python ", ".venv/bin/nbgrader ", "make ")


def command_texts(markdown: str) -> list[str]:
    """Every command the guide shows: the lines of its bash blocks (here-documents left out,
    comments cut, `&&`, `||` and `;` chains split, a subshell's brackets removed) and its code
    spans, each kept when it starts with one of PROGRAMS."""
    texts = []
    for block in bash_blocks(markdown):
        for step in recipe_steps(block):
            if step.kind == "run":
                texts.append(step.text.splitlines()[0].split(" #")[0])
    without_blocks = re.sub(r"^[ \t]*```.*?^[ \t]*```", "", markdown, flags=re.M | re.S)
    texts += [span.replace("\\|", "|") for span in re.findall(r"`([^`\n]+)`", without_blocks)]
    commands = []
    for text in texts:
        for part in re.split(r"&&|\|\||;", text):
            part = part.strip().strip("()").strip()
            if part.startswith(PROGRAMS):
                commands.append(part)
    return commands


def command_key(command: str) -> str:
    """What a command must be exercised as: its program (`instructor/collect.py`, `-m pytest`,
    `nbgrader zip_collect`, `make collect`) and its sorted option names (`--force`, `-k`, or a
    make variable `FORCE=`); placeholders, values and [optional] brackets do not count."""
    tokens = shlex.split(command.replace("[", " ").replace("]", " "))
    if tokens[0] == "make":
        target = next((t for t in tokens[1:] if "=" not in t), "")
        options = {t.split("=", 1)[0] + "=" for t in tokens[1:] if "=" in t}
        program = f"make {target}".strip()
    else:
        first = tokens[1] if len(tokens) > 1 else ""
        if tokens[0].endswith("/nbgrader"):
            program, rest = f"nbgrader {first}".strip(), tokens[2:]
        elif first == "-m":
            program, rest = f"-m {tokens[2]}", tokens[3:]
        else:
            program, rest = first, tokens[2:]
        options = {t.split("=", 1)[0] for t in rest if re.match(r"--?[A-Za-z]", t)}
    return " ".join([program, *sorted(options)])


def documented_keys(markdown: str) -> dict[str, list[str]]:
    """{command_key: the commands of the guide with that key}."""
    keys: dict[str, list[str]] = {}
    for command in command_texts(markdown):
        keys.setdefault(command_key(command), []).append(command)
    return keys


RECIPE_TEST = "tests/test_instructor_guide.py::test_the_term_recipe_runs"
HERE = "tests/test_instructor_guide.py::"
LMS, EXPORTS = "tests/test_lms_collect.py::", "tests/test_exports.py::"
RESUBMISSION, PIPELINE = "tests/test_resubmission.py::", "tests/test_nbgrader_pipeline.py::"

#: Every command of the documentation (command_key) and the tests that run it (or the function behind it).
EXERCISED: dict[str, list[str]] = {
    "-m course_lib.keys.record": ["tests/test_recorded.py::test_recorded_values_are_what_the_keys_give_now"],
    "-m pytest -k": [HERE + "test_the_documented_pytest_selection"],
    "instructor/autograde.py": [PIPELINE + "test_round_trip_scores"],
    "instructor/autograde.py --student": [HERE + "test_more_reference_commands_on_the_recipes_class"],
    "instructor/autograde.py --clear-manual --student": [
        RESUBMISSION + "test_autograde_clears_too_and_the_history_grows",
    ],
    "instructor/collect.py": [
        RECIPE_TEST,
        LMS + "test_canvas_zip_files_everyone_under_the_canvas_id",
        LMS + "test_moodle_folders_are_filed_under_the_participant_id",
        PIPELINE + "test_collect_a_folder_per_student",
        PIPELINE + "test_collect_an_lms_zip_with_nbgrader_zip_collect",
    ],
    "instructor/collect.py --force": [LMS + "test_recollecting_on_the_command_line_exits_1_and_force_replaces"],
    "instructor/collect.py --force --lms": [LMS + "test_make_collect_passes_force_and_lms"],
    "instructor/collect.py --lms": [
        LMS + "test_moodle_flat_download_is_filed_the_same",
        LMS + "test_unknown_and_mixed_downloads_are_refused_and_nothing_filed",
    ],
    "instructor/export_grades.py": [RECIPE_TEST, EXPORTS + "test_grades_csv_has_no_phantom_zeros"],
    "instructor/export_grades.py --all": [EXPORTS + "test_all_gives_nbgraders_full_table"],
    "instructor/export_grades.py --assignment --column --format --out-of": [
        RECIPE_TEST,
        EXPORTS + "test_canvas_column_and_rescale",
    ],
    "instructor/export_grades.py --assignment --feedback --format --out-of": [
        EXPORTS + "test_moodle_rescaled_and_without_feedback",
    ],
    "instructor/export_grades.py --assignment --format": [
        EXPORTS + "test_canvas_file_is_what_canvas_imports",
        EXPORTS + "test_moodle_grading_worksheet",
    ],
    "instructor/export_grades.py --assignment --format --out-of": [
        EXPORTS + "test_moodle_rescaled_and_without_feedback",
    ],
    "instructor/export_grades.py --assignment --student --to": [EXPORTS + "test_all_gives_nbgraders_full_table"],
    "instructor/feedback.py": [RECIPE_TEST],
    "instructor/feedback.py --student": [HERE + "test_more_reference_commands_on_the_recipes_class"],
    "instructor/grade_class.py": [RECIPE_TEST],
    "instructor/grade_class.py --clear-manual": [
        RECIPE_TEST,
        RESUBMISSION + "test_clear_manual_lets_the_automatic_score_count",
    ],
    "instructor/grade_class.py --force --student": [HERE + "test_more_reference_commands_on_the_recipes_class"],
    "instructor/grade_class.py --no-sandbox": ["tests/test_sandbox.py::test_no_sandbox_is_warned_in_the_report"],
    "instructor/manual_grade.py": [RESUBMISSION + "test_a_manual_grade_for_the_current_submission_is_not_stale"],
    "instructor/manual_grade.py --clear": [RESUBMISSION + "test_autograde_clears_too_and_the_history_grows"],
    "instructor/manual_grade.py --comment": [RECIPE_TEST, RESUBMISSION + "test_first_grading_and_manual_grades"],
    "instructor/manual_grade.py --keep": [
        RESUBMISSION + "test_a_manual_grade_for_the_current_submission_is_not_stale",
    ],
    "instructor/manual_grade.py --list": [RECIPE_TEST, RESUBMISSION + "test_stale_manual_notes"],
    "instructor/regenerate.py": [RECIPE_TEST],
    "instructor/regenerate.py --check": [
        HERE + "test_make_targets_run_the_documented_scripts",
        HERE + "test_more_reference_commands_on_the_recipes_class",
    ],
    "instructor/report.py": [RECIPE_TEST, "tests/test_report.py::test_the_console_lists_the_cells_that_lost_points"],
    "instructor/report.py --student": [HERE + "test_more_reference_commands_on_the_recipes_class"],
    "instructor/stats.py --names": ["tests/test_stats.py::test_names_only_when_asked"],
    "instructor/term.py": [
        RECIPE_TEST,
        "tests/test_deadlines.py::test_term_command_prints_the_deadlines_or_the_error",
    ],
    "make autograde A=": [HERE + "test_make_targets_run_the_documented_scripts"],
    "make check-notebooks": [RECIPE_TEST, HERE + "test_make_targets_run_the_documented_scripts"],
    "make collect A= FROM=": [LMS + "test_make_collect_passes_force_and_lms"],
    "make collect TIMES=": [LMS + "test_make_collect_passes_force_and_lms"],
    "make collect A= FROM= LMS=": [LMS + "test_make_collect_passes_force_and_lms"],
    "make collect A= FORCE= FROM=": [LMS + "test_make_collect_passes_force_and_lms"],
    "make collect A= FORCE= FROM= LMS=": [RECIPE_TEST, LMS + "test_make_collect_passes_force_and_lms"],
    "make feedback A=": [HERE + "test_make_targets_run_the_documented_scripts"],
    "make grades": [EXPORTS + "test_make_grades_passes_format_and_assignment"],
    "make stats A= NAMES=": ["tests/test_stats.py::test_make_stats_runs_the_script"],
    "make stats A=": [HERE + "test_make_targets_run_the_documented_scripts",
                      "tests/test_stats.py::test_make_stats_runs_the_script"],
    "make site": [HERE + "test_make_targets_run_the_documented_scripts"],
    "make site SOLUTIONS=": [HERE + "test_make_targets_run_the_documented_scripts"],
    "make grades A= FORMAT=": [EXPORTS + "test_make_grades_passes_format_and_assignment"],
    "make grades A= FORMAT= MISSING_AS_ZERO=": ["tests/test_broken_notebook.py::test_make_grades_passes_missing_as_zero"],
    "make formgrader": ["tests/test_formgrader.py::test_make_formgrader_runs_it"],
    "instructor/formgrader.py --no-browser --port": ["tests/test_formgrader.py::test_it_serves_the_course_gradebook"],
    "instructor/export_grades.py --assignment --format --missing-as-zero": [
        "tests/test_broken_notebook.py::test_canvas_records_0_when_asked",
    ],
    "make notebooks": [HERE + "test_make_targets_run_the_documented_scripts"],
    "make release": [HERE + "test_make_targets_run_the_documented_scripts"],
    "make release A=": [HERE + "test_make_targets_run_the_documented_scripts"],
    "make sandbox": [HERE + "test_make_targets_run_the_documented_scripts"],
    "make setup": [HERE + "test_make_targets_run_the_documented_scripts"],
    "make test-fast": ["tests/test_tiers.py::test_make_test_fast_runs_the_fast_tier"],
    "make test": [
        HERE + "test_make_targets_run_the_documented_scripts",
        "tests/test_release.py::test_a_fresh_copy_passes_its_own_readme_test_command",
    ],
    "nbgrader autograde": [
        PIPELINE + "test_standard_nbgrader_commands_work_from_the_course_root",
        "tests/test_deadlines.py::test_plain_nbgrader_autograde_follows_term_toml",
    ],
    "nbgrader autograde --force --student": [HERE + "test_more_reference_commands_on_the_recipes_class"],
    "nbgrader export --assignment --exporter": [EXPORTS + "test_plain_nbgrader_export_gives_the_same_files"],
    "nbgrader export --to": [PIPELINE + "test_standard_nbgrader_commands_work_from_the_course_root"],
    "nbgrader generate_assignment --force": [PIPELINE + "test_standard_nbgrader_commands_work_from_the_course_root"],
    "nbgrader generate_feedback": [PIPELINE + "test_standard_nbgrader_commands_work_from_the_course_root"],
    "nbgrader zip_collect": [LMS + "test_plain_nbgrader_zip_collect_files_no_lms_download_under_the_zips_name"],
    "nbgrader zip_collect --collector": [LMS + "test_plain_nbgrader_zip_collect_with_the_lms_collector"],
}


# --- what a named test runs: its source, its fixtures', and the helpers they call -------------------
def _module_parts(path: Path) -> dict:
    """A test module's top-level functions, its fixtures among them, and its constants (name -> node)."""
    text = path.read_text()
    parts = {"text": text, "functions": {}, "fixtures": {}, "constants": {}}
    for node in ast.parse(text).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            parts["functions"][node.name] = node
            if any("fixture" in ast.unparse(d) for d in node.decorator_list):
                parts["fixtures"][node.name] = node
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            for target in (node.targets if isinstance(node, ast.Assign) else [node.target]):
                if isinstance(target, ast.Name):
                    parts["constants"][target.id] = node
    return parts


def source_of_test(test_id: str) -> str:
    """The source a test runs: the test function, the fixtures it asks for (in its module or
    tests/conftest.py, recursively), and the module's functions and constants each of them uses."""
    path, _, name = test_id.partition("::")
    name = name.split("[")[0]
    file = REPO / path
    assert file.is_file(), f"{test_id}: no file {path}"
    module, conftest = _module_parts(file), _module_parts(REPO / "tests" / "conftest.py")
    assert name in module["functions"] and name.startswith("test"), f"{test_id}: {path} defines no test {name}"
    seen, todo, parts = set(), [(module["functions"][name], module)], []
    while todo:
        node, where = todo.pop()
        if (id(where), id(node)) in seen:
            continue
        seen.add((id(where), id(node)))
        parts.append(ast.get_source_segment(where["text"], node))
        for arg in getattr(node, "args", ast.arguments(args=[])).args:
            owner = next((m for m in (where, module, conftest) if arg.arg in m["fixtures"]), None)
            if owner is not None:
                todo.append((owner["fixtures"][arg.arg], owner))
        for used in ast.walk(node):
            if isinstance(used, ast.Name):
                for kind in ("functions", "constants"):
                    if used.id in where[kind]:
                        todo.append((where[kind][used.id], where))
    return "\n".join(parts)


def names_of(key: str) -> tuple[str, list[str]]:
    """(the program's name as a test would write it, the option names) of a command_key:
    `instructor/collect.py --lms` -> ("collect", ["--lms"]); `make collect A=` -> ("collect", ["A="])."""
    words = key.split()
    if words[0] in ("make", "nbgrader", "-m"):
        program, options = words[1].split(".")[-1] if words[0] == "-m" else words[1], words[2:]
    else:
        program, options = Path(words[0]).stem, words[1:]
    return program, options


def mentions(source: str, option: str) -> bool:
    """Does a test's source name an option: as typed (`--out-of`, `FORCE=`), or as the
    keyword of the function behind it (`out_of`), or a make variable by its name."""
    plain = option.rstrip("=")
    return any(form in source for form in {option, plain, plain.lstrip("-").replace("-", "_")} if form)


def recipe_keys() -> set[str]:
    return {command_key(command) for command in command_texts("```bash\n" + recipe_block() + "```\n")}


def documentation() -> str:
    """What instructors read: docs/INSTRUCTOR.md and the "For instructors" section of README.md."""
    return GUIDE.read_text() + "\n" + section((REPO / "README.md").read_text(), "For instructors")


def test_every_documented_command_is_exercised():
    documented = documented_keys(documentation())
    missing = {key: commands[0] for key, commands in documented.items() if key not in EXERCISED}
    assert not missing, ("docs/INSTRUCTOR.md or README.md documents commands no test is named for; add each "
                         "(command_key: the tests that run it) to EXERCISED in tests/test_instructor_guide.py:\n"
                         + "\n".join(f"  {key!r}: e.g. {command}" for key, command in sorted(missing.items())))
    stale = sorted(set(EXERCISED) - set(documented))
    assert not stale, f"EXERCISED names commands the documentation no longer has; remove them: {stale}"
    in_recipe, problems = recipe_keys(), []
    for key, tests in sorted(EXERCISED.items()):
        assert tests, f"{key!r}: EXERCISED names no test"
        program, options = names_of(key)
        for test_id in tests:
            if test_id == RECIPE_TEST:
                if key not in in_recipe:
                    problems.append(f"{key!r}: not a command of the recipe '{RECIPE}', "
                                    f"so {RECIPE_TEST} does not run it")
                continue
            source = source_of_test(test_id)
            unnamed = [word for word in (program, *options) if not mentions(source, word)]
            if unnamed:
                problems.append(f"{key!r}: {test_id} (with its fixtures and helpers) never names {unnamed}")
    assert not problems, "\n".join(problems)


def test_the_checks_of_the_command_table_can_fail():
    """The reduction and the checks above see a new option, a new command, a missing test."""
    assert command_key(".venv/bin/python instructor/collect.py NN x.zip [--lms canvas|moodle] --force") == \
        "instructor/collect.py --force --lms"
    assert command_key('make release A="01 02"') == "make release A="
    assert command_key(".venv/bin/nbgrader export --exporter=a.B --assignment=NN") == \
        "nbgrader export --assignment --exporter"
    guide = "Run `.venv/bin/python instructor/collect.py NN x --brand-new` and\n```bash\nmake frobnicate X=1\n```\n"
    assert set(documented_keys(guide)) == {"instructor/collect.py --brand-new", "make frobnicate X="}
    assert not set(documented_keys(guide)) & set(EXERCISED)
    with pytest.raises(AssertionError, match="defines no test"):
        source_of_test("tests/test_instructor_guide.py::test_that_does_not_exist")
    assert not mentions(source_of_test(HERE + "test_make_targets_run_the_documented_scripts"), "--brand-new")


# --- the recipe's class and the instructor's own steps -------------------------------------------
NO_GRAVITY = [("PIForceController",
               "        return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))",
               "        return joint_torques(model.jacobian(state.q), F_command)")]


def the_class(root: Path) -> dict:
    """The notebooks the guide's class hands in: correct ones and 12347's first, without gravity."""
    release, solution = read(release_path(A2, root)), read(solution_path(A2, root))
    return {"correct": solved(release, solution),
            "no gravity": with_mistakes(release, solution, {"s": NO_GRAVITY})["s"]}


def first_download(root: Path, path: Path) -> None:
    """Canvas's download after the due date (the table of "A term, step by step")."""
    from lms_fixtures import canvas_zip

    canvas_zip(path, first_submissions(the_class(root)), assignment=A2)


def first_submissions(nb: dict) -> dict:
    """{Canvas user id: (sortable name, notebook, when[, marked late])} of the first download."""
    return {12345: ("doejane", nb["correct"], datetime(2027, 3, 15, 21, 10)),
            12346: ("roesmith", nb["correct"], datetime(2027, 3, 17, 9, 0), True),
            12347: ("leejo", nb["no gravity"], datetime(2027, 3, 15, 22, 30)),
            12348: ("mullerfrancois", nb["correct"], datetime(2027, 3, 17, 10, 0), True)}


def second_download(root: Path, path: Path) -> None:
    """Canvas's download again: the same, but 12347's corrected notebook of 2027-03-19 18:00."""
    from lms_fixtures import canvas_zip

    nb = the_class(root)
    students = first_submissions(nb)
    students[12347] = ("leejo", nb["correct"], datetime(2027, 3, 19, 18, 0), True)
    canvas_zip(path, students, assignment=A2)


#: The files of the recipe's `# DOWNLOAD <file>: ...` lines: how the test makes each.
DOWNLOADS = {"downloads/02_canvas.zip": first_download, "downloads/02_canvas_2.zip": second_download}


def add_line_under(path: Path, table: str, line: str) -> None:
    """`under [table] add the line X`: X becomes the last line of that TOML table."""
    lines = path.read_text().splitlines()
    assert table in lines, f"{path.name} has no table {table}"
    end = next((i for i in range(lines.index(table) + 1, len(lines)) if lines[i].startswith("[")), len(lines))
    while end > 0 and not lines[end - 1].strip():
        end -= 1
    lines.insert(end, line)
    path.write_text("\n".join(lines) + "\n")


def set_points(path: Path, grade_id: str, old: str, new: str) -> None:
    """`<grade_id>'s points A -> B`: the test cell's points in the notebook's nbgrader metadata."""
    nb = nbformat.read(str(path), as_version=4)
    cells = [c for c in nb.cells if c.metadata.get("nbgrader", {}).get("grade_id") == grade_id]
    assert len(cells) == 1, f"{path.name} has no cell {grade_id}"
    meta = cells[0].metadata["nbgrader"]
    assert meta.get("points") == int(old), f"{grade_id} has {meta.get('points')} points, not {old}"
    meta["points"] = int(new)
    nbformat.write(nb, str(path))


#: The recipe's `# EDIT <file>: <what>` lines the test knows how to make: (pattern of <what>, edit).
EDITS = [(r"under (?P<table>\[.+\]) add the line (?P<line>.+)", add_line_under),
         (r"(?P<grade_id>\w+)'s points (?P<old>\d+) -> (?P<new>\d+)", set_points)]


def instructors_work(root: Path, step: Step) -> None:
    """Do what a DOWNLOAD or EDIT line of the recipe says, exactly."""
    if step.kind == "download":
        assert step.target in DOWNLOADS, (f"the recipe downloads {step.target}, which the test cannot make "
                                          f"(it makes {sorted(DOWNLOADS)})")
        (root / step.target).parent.mkdir(parents=True, exist_ok=True)
        DOWNLOADS[step.target](root, root / step.target)
        return
    for pattern, edit in EDITS:
        match = re.fullmatch(pattern, step.text)
        if match:
            edit(root / step.target, **match.groupdict())
            return
    pytest.fail(f"the recipe asks for an edit the test cannot make: '# EDIT {step.target}: {step.text}' "
                f"(it knows {[p for p, _ in EDITS]})")


# --- running the recipe ----------------------------------------------------------------------------
def git(root: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=str(root), check=True, capture_output=True, text=True).stdout


def course_for_the_recipe(dest: Path) -> Path:
    """A copy of the course as an instructor's clone is: a git repository, `.venv` (here a symlink
    to this one), the Makefile with what it depends on (mtimes kept: make sees `setup` done)."""
    root = copy_course(dest)
    for name in ("Makefile", "pyproject.toml", ".gitignore"):
        shutil.copy2(REPO / name, root / name)
    shutil.copytree(REPO / "jupyter", root / "jupyter")
    (root / "docs").mkdir()
    shutil.copy2(REPO / "docs" / "term.example.toml", root / "docs" / "term.example.toml")
    (root / ".venv").symlink_to(REPO / ".venv")
    git(root, "init", "-q", "-b", "main")
    git(root, "config", "user.email", "instructor@example.org")
    git(root, "config", "user.name", "Instructor")
    git(root, "add", "-A")
    git(root, "commit", "-q", "-m", "The course")
    done = subprocess.run(["make", "-q", "setup"], cwd=str(root), capture_output=True, text=True)
    if done.returncode != 0:   # make would reinstall the shared .venv from the copy: never
        pytest.fail("make setup is not up to date in the repository (run `make setup` there first): "
                    f"{done.stdout}{done.stderr}")
    return root


def shell_environment() -> dict:
    """An instructor's shell: the course's .venv is not on PATH (the guide types .venv/bin/...)."""
    venv_bin = str(REPO / ".venv" / "bin")
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "").split(os.pathsep)
                                  if p and os.path.realpath(p) != os.path.realpath(venv_bin))
    return env


def run_in(root: Path, command: str) -> subprocess.CompletedProcess:
    return subprocess.run(command, shell=True, executable="/bin/bash", cwd=str(root), env=shell_environment(),
                          capture_output=True, text=True, timeout=1800)


def gradebook_scores(root: Path) -> dict:
    """{student: (score, max_score, late penalty)} of 02 in the copy's gradebook."""
    from nbgrader.api import Gradebook, MissingEntry

    from instructor.common import load_config

    if not (root / "grading" / "gradebook.db").is_file():
        return {}
    with Gradebook(load_config(root).CourseDirectory.db_url) as gb:
        try:
            submissions = gb.assignment_submissions(A2)
        except MissingEntry:   # the assignment is not in the gradebook yet
            return {}
        return {s.student_id: (s.score, s.max_score, s.late_submission_penalty) for s in submissions}


def report_rows(root: Path) -> dict:
    path = root / "grading" / "reports" / "report.csv"
    if not path.is_file():
        return {}
    return {row["student"]: row for row in csv.DictReader(io.StringIO(path.read_text())) if row["assignment"] == A2}


@dataclass
class Ran:
    """A command of the recipe, what it printed, and the gradebook and report after it."""
    command: str
    done: subprocess.CompletedProcess
    scores: dict
    report: dict

    @property
    def out(self) -> str:
        return self.done.stdout + self.done.stderr


@dataclass
class Term:
    root: Path
    steps: list[Step]
    ran: list[Ran] = field(default_factory=list)

    def runs(self, command: str) -> list[Ran]:
        """The runs of exactly this command (its inline comment cut)."""
        found = [r for r in self.ran if r.command.split(" #")[0].strip() == command]
        assert found, f"the recipe no longer runs `{command}`; it ran:\n" + "\n".join(r.command for r in self.ran)
        return found

    def scores_last(self) -> dict:
        """The gradebook's scores after the recipe's last command."""
        return self.ran[-1].scores

    def one(self, command: str) -> Ran:
        found = self.runs(command)
        assert len(found) == 1, f"the recipe runs `{command}` {len(found)} times"
        return found[0]


@pytest.fixture(scope="module")
def term(tmp_path_factory):
    """The recipe of docs/INSTRUCTOR.md, run as typed in a course copy; stops at a failing command."""
    root = course_for_the_recipe(tmp_path_factory.mktemp("guide") / "course")
    seen = Term(root, recipe_steps(recipe_block()))
    for step in seen.steps:
        if step.kind != "run":
            instructors_work(root, step)
            continue
        done = run_in(root, step.text)
        seen.ran.append(Ran(step.text, done, gradebook_scores(root), report_rows(root)))
        if done.returncode != 0:
            break
    return seen


GRADE = f".venv/bin/python instructor/grade_class.py {A2}"


def test_the_term_recipe_runs(term):
    for ran in term.ran:
        assert ran.done.returncode == 0, (f"`{ran.command}` exited {ran.done.returncode}:\n"
                                          f"{ran.done.stdout[-3000:]}\n{ran.done.stderr[-3000:]}")
    assert len(term.ran) == sum(s.kind == "run" for s in term.steps)
    checked, later = term.runs(".venv/bin/python instructor/term.py")
    assert f"02_jacobian_transpose: due 2027-03-15 23:59 CET {ZONE}" in checked.out
    assert f"  12348: due 2027-03-17 23:59 CET {ZONE} (extension)" in checked.out
    assert f"  12347: due 2027-03-20 23:59 CET {ZONE} (extension)" in later.out
    collected = term.one(f".venv/bin/python instructor/collect.py {A2} downloads/02_canvas.zip").out
    assert "12346  collected (roesmith; marked LATE by Canvas)" in collected
    assert f"4 collected this run (0 replaced), 0 unchanged, 0 refused; 4 submission(s) of {A2} in grading/submitted/" \
        in collected
    stamp = term.root / "grading" / "submitted" / "12346" / A2 / "timestamp.txt"
    assert stamp.read_text().strip() == "2027-03-17T09:00:00+01:00"
    assert git(term.root, "log", "--format=%s", "--", "term.toml").splitlines() == \
        ["02: 12347 may resubmit until 2027-03-20", "Deadlines of the term"]


def test_the_first_grading_takes_the_late_penalty_and_honours_the_extension(term):
    first = term.runs(GRADE)[0]
    assert first.scores == {"12345": (9.0, 9.0, 0.0), "12346": (9.0, 9.0, 1.8),    # 2 started days x 10 % of 9
                            "12347": (7.0, 9.0, 0.0), "12348": (9.0, 9.0, 0.0)}    # 12348: the extension
    report = term.one(f".venv/bin/python instructor/report.py {A2}")
    lines = report.out.splitlines()
    under_12347 = lines[next(i for i, line in enumerate(lines) if " 12347 " in line) + 1]
    assert under_12347.strip().startswith("cell: test_pi_closed_loop: 0/2 CheckFailed: PIForceController("), under_12347
    late = report.report["12346"]
    assert (late["due"], late["submitted"], late["late_by"], float(late["penalty"]), float(late["final_score"])) == \
        (f"2027-03-15 23:59 CET {ZONE}", f"2027-03-17 09:00 CET {ZONE}", "1 d 9 h 1 min", 1.8, 7.2)
    assert report.report["12345"]["late_by"] == "" and float(report.report["12345"]["final_score"]) == 9.0
    extended = report.report["12348"]
    assert (extended["due"], extended["late_by"], float(extended["penalty"])) == \
        (f"2027-03-17 23:59 CET {ZONE} (extension)", "", 0.0)


def test_a_manual_grade_then_a_resubmission_warns_and_clear_manual_gives_9_of_9(term):
    given = term.one(f".venv/bin/python instructor/manual_grade.py {A2} 12347 test_pi_closed_loop 1.0 "
                     '--comment "The gravity torques are missing"')
    assert f"{A2} 12347: test_pi_closed_loop manual 1.0 (auto 0.0, max 2.0); total now 8 / 9" in given.out
    assert given.scores["12347"] == (8.0, 9.0, 0.0)
    recollected = term.one(f"make collect A={A2} FROM=downloads/02_canvas_2.zip LMS=canvas FORCE=1").out
    assert "12347  collected, replaced the submission collected " in recollected
    assert "submitted 2027-03-15 22:30 CET (leejo; marked LATE by Canvas)" in recollected
    assert "12345  unchanged (the same submission was collected " in recollected
    assert f"1 collected this run (1 replaced), 3 unchanged, 0 refused; 4 submission(s) of {A2}" in recollected
    regraded = term.runs(GRADE)[1]
    assert f"{A2}: 1 student(s) resubmitted since they were graded: grading the newest submission (12347)" \
        in regraded.out
    assert "WARNING: manual grades given to an earlier submission still count for the newest one" in regraded.out
    assert (f"  {A2} 12347: test_pi_closed_loop: manual 1.0 overrides auto 2.0 (given to an earlier submission): "
            f"keep it with manual_grade.py {A2} 12347 --keep test_pi_closed_loop, or regrade with --clear-manual") \
        in regraded.out
    assert regraded.scores["12347"] == (8.0, 9.0, 0.0)      # the stale 1.0 still counts; on time (the extension)
    notes = regraded.report["12347"]["notes"]
    assert "resubmitted: graded the newest submission" in notes and "manual 1.0 overrides auto 2.0" in notes
    cleared = term.one(f"{GRADE} --clear-manual")
    assert (f"{A2} 12347: cleared the manual grades given to an earlier submission (--clear-manual): "
            "test_pi_closed_loop manual 1.0") in cleared.out
    assert "WARNING" not in cleared.out
    assert cleared.scores["12347"] == (9.0, 9.0, 0.0)
    assert {s: v for s, v in cleared.scores.items() if s != "12347"} == \
        {s: v for s, v in regraded.scores.items() if s != "12347"}


def test_an_extension_given_before_the_first_grading_is_not_a_change(term):
    """12348's extension was in term.toml from the start: the run after the resubmission regrades
    12347 only (its new extension counts as part of its resubmission)."""
    regraded = term.runs(GRADE)[1]
    assert f"{A2} 12348: graded" not in regraded.out and "the due date or late penalty" not in regraded.out
    assert f"{A2}: 3 student(s) already graded, skipped (--force regrades them)" in regraded.out


def test_a_test_changed_mid_term_regrades_everyone_without_false_flags(term):
    assert f"notebooks/{A2}/ regenerated" in term.one(f".venv/bin/python instructor/regenerate.py {A2}").out
    assert "notebooks/ is up to date with solutions/" in term.one("make check-notebooks").out
    assert git(term.root, "log", "-1", "--format=%s", "--", f"notebooks/{A2}").strip() == \
        "02: test_pi_reset is worth 2 points"
    last = term.runs(GRADE)[-1]
    assert (f"{A2} changed since 4 student(s) were graded (max score 9 -> 10; test_pi_reset changed): "
            "regrading them") in last.out
    assert last.scores == {"12345": (10.0, 10.0, 0.0), "12346": (10.0, 10.0, 2.0),
                           "12347": (10.0, 10.0, 0.0), "12348": (10.0, 10.0, 0.0)}
    assert set(last.report) == {"12345", "12346", "12347", "12348"}
    for student, row in last.report.items():
        assert "edited" not in row["flags"] and "metadata" not in row["flags"], (student, row["flags"])
        assert row["status"] == "graded", (student, row["status"])


def test_feedback_and_the_grades_for_canvas(term):
    assert "4 feedback page(s) in grading/feedback/" in term.one(f".venv/bin/python instructor/feedback.py {A2}").out
    page = (term.root / "grading" / "feedback" / "12347" / A2 / f"{A2}.html").read_text()
    assert "The gravity torques are missing" not in page    # the comment on the earlier notebook was cleared
    assert "BEGIN HIDDEN TESTS" not in page
    grades = list(csv.DictReader(io.StringIO((term.root / "grading" / "grades.csv").read_text())))
    assert {(r["student_id"], r["raw_score"], r["late_submission_penalty"], r["score"]) for r in grades} == \
        {("12345", "10.0", "0.0", "10.0"), ("12346", "10.0", "2.0", "8.0"),
         ("12347", "10.0", "0.0", "10.0"), ("12348", "10.0", "0.0", "10.0")}
    canvas = (term.root / "grading" / "exports" / f"{A2}_canvas.csv").read_text()
    assert list(csv.reader(io.StringIO(canvas))) == [
        ["Student", "ID", "SIS User ID", "SIS Login ID", "Section", "Jacobian transpose (4242)"],
        ["doejane", "12345", "", "", "", "100"], ["leejo", "12347", "", "", "", "100"],
        ["mullerfrancois", "12348", "", "", "", "100"], ["roesmith", "12346", "", "", "", "80"]]


def test_more_reference_commands_on_the_recipes_class(term):
    """Quick-reference commands the recipe does not type, on its graded class (after the recipe)."""
    def typed(command: str) -> str:
        done = run_in(term.root, command)
        assert done.returncode == 0, \
            f"`{command}` exited {done.returncode}:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
        return done.stdout + done.stderr

    out = typed(f".venv/bin/python instructor/grade_class.py {A2} --student 12345 --force")
    assert f"[1/1] {A2} 12345: graded" in out and gradebook_scores(term.root)["12345"] == (10.0, 10.0, 0.0)
    out = typed(f".venv/bin/python instructor/autograde.py {A2} --student 12346")
    assert "12346" in out and gradebook_scores(term.root)["12346"] == (10.0, 10.0, 2.0)
    out = typed(f".venv/bin/python instructor/report.py {A2} --student 12346")
    assert f"{A2}  12346" in out and "12345" not in out.replace(str(term.root), "")
    kept = json.loads((term.root / "grading" / "reports" / "report.json").read_text())
    assert sorted(r["student"] for r in kept) == sorted(term.scores_last())   # the rest of the class kept
    pages = {s: term.root / "grading" / "feedback" / s / A2 / f"{A2}.html" for s in term.scores_last()}
    before = {s: page.stat().st_mtime_ns for s, page in pages.items()}
    out = typed(f".venv/bin/python instructor/feedback.py {A2} --student 12347")
    assert "4 feedback page(s) in grading/feedback/" in out
    assert [s for s, page in pages.items() if page.stat().st_mtime_ns != before[s]] == ["12347"]   # only that one again
    assert "notebooks/ is up to date with solutions/" in typed(".venv/bin/python instructor/regenerate.py --check")
    out = typed(f".venv/bin/nbgrader autograde {A2} --student 12345 --force")
    assert "12345" in out and gradebook_scores(term.root)["12345"] == (10.0, 10.0, 0.0)


# --- make's targets and the pytest selection of the guide ---------------------------------------------
#: `make ARGS` of the guide -> a line `make -n` must show (what the target runs).
MAKE_RUNS = {
    ("notebooks",): ".venv/bin/python instructor/regenerate.py",
    ("check-notebooks",): ".venv/bin/python instructor/regenerate.py --check",
    ("autograde", f"A={A2}"): f".venv/bin/python instructor/grade_class.py {A2}",
    ("feedback", f"A={A2}"): f".venv/bin/python instructor/feedback.py {A2}",
    ("release",): ".venv/bin/python instructor/release.py ",
    ("release", "A=01_interaction_control 02_jacobian_transpose"):
        ".venv/bin/python instructor/release.py 01_interaction_control 02_jacobian_transpose",
    ("test",): ".venv/bin/python -m pytest",
    ("site",): ".venv/bin/python instructor/site.py",
    ("site", "SOLUTIONS=1"): ".venv/bin/python instructor/site.py --solutions",
    ("stats", f"A={A2}"): f".venv/bin/python instructor/stats.py {A2}",
}


def test_make_targets_run_the_documented_scripts(tmp_path):
    for args, line in MAKE_RUNS.items():
        done = subprocess.run(["make", "-n", *args], cwd=str(REPO), capture_output=True, text=True, timeout=120)
        shown = done.stdout.splitlines()      # make test adds pytest's options (two processes) after it
        assert done.returncode == 0 and any(s == line or s.startswith(line + " -") for s in shown), (
            args, done.stdout, done.stderr)
    # make setup, on a fresh clone: the virtual environment with the course installed
    fresh = tmp_path / "clone"
    fresh.mkdir()
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy2(REPO / name, fresh / name)
    shutil.copytree(REPO / "jupyter", fresh / "jupyter")
    shown = subprocess.run(["make", "-n", "setup"], cwd=str(fresh), capture_output=True, text=True, timeout=120).stdout
    assert "python3 -m venv .venv" in shown and ".venv/bin/python -m pip install --quiet -e '.[test]'" in shown, shown
    # make sandbox: nothing to do where bubblewrap is installed, as here
    if shutil.which("bwrap"):
        done = subprocess.run(["make", "sandbox"], cwd=str(REPO), capture_output=True, text=True, timeout=120)
        assert done.returncode == 0 and "bubblewrap" not in done.stdout + done.stderr, done


def test_the_documented_pytest_selection():
    """The guide's `-m pytest ... -k NN` selects that assignment's nbval run, round trip and feedback checks."""
    command = next(c for c in command_texts(GUIDE.read_text()) if command_key(c) == "-m pytest -k")
    args = shlex.split(command)[3:]
    env = dict(os.environ, COURSE_TESTS_NO_PREFETCH="1")
    done = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", *args],
                          cwd=str(REPO), env=env, capture_output=True, text=True, timeout=300)
    selected = [line for line in done.stdout.splitlines() if "::" in line]
    assignment = args[args.index("-k") + 1]
    assert done.returncode == 0 and selected, done.stdout + done.stderr
    assert all(f"[{assignment}]" in line for line in selected), selected
    for test in ("test_solution_notebook_runs_under_nbval", "test_round_trip_scores",
                 "test_feedback_shows_no_hidden_tests"):
        assert any(f"::{test}[{assignment}]" in line for line in selected), (test, selected)
