"""Assignment 06's labelling cells: exercise 1 (natural and artificial constraints) and exercise 4
(the course's closing table), their judges and self-checks.

    judge_constraints(answer, key=None)      the format (no key) or the score (the key, hidden test)
    check_constraints(natural_and_artificial)   the self-check: the format, and a note on equal labels
    judge_summary_table(answer, key=None)    the same for the closing table
    check_summary_table(summary_table)       the self-check: the format

The keys (which label is right) are course_lib.keys.hybrid's; its hidden checks call these judges
with them.
"""

from __future__ import annotations

from .. import checks, exercise

TASKS = ("sliding on a flat surface", "peg in a hole", "crank rotation")
COMPONENTS = ("vx", "vy", "vz", "wx", "wy", "wz", "fx", "fy", "fz", "mx", "my", "mz")
CONSTRAINT_TYPES = ("natural", "artificial")
POINTS = {"constraints": 3, "hybrid_errors": 2, "stroke_controller": 4, "summary_table": 2}

SCHEMES = ("position", "force", "impedance", "hybrid")
COLUMNS = {
    "work space": ("task space", "joint space", "position subspace, force subspace"),
    "measured variables": ("position", "contact force", "position, contact force"),
    "applied situations": ("free motion", "constrained motion", "all kinds of motion"),
    "control objectives": ("desired position", "desired contact force", "impedance",
                           "desired position, desired contact force"),
}

GRADED_LATER = ("Self-check passed: format OK, graded later. This check cannot tell a right label from a "
                "wrong one; the hidden tests score each {what} when your work is graded.")


def nested_labels(answer, what, kind):
    """{"group: column": label} from the student's nested dict {group: {column: label}} (plain str
    copies); None, after saying why (`exercise.complain`), if it is not a dict of dicts."""
    value = checks.call(answer) if callable(answer) and not isinstance(answer, (dict, type)) else answer
    if not isinstance(value, dict):
        exercise.complain(f"{what} should return a dict {{{kind}: {{...}}}}, got a {type(value).__name__}. Hint: "
                          "copy the template in the docstring and replace every `...`.")
        return None
    flat = {}
    for group, labels in value.items():
        if not isinstance(group, str):
            continue
        if not isinstance(labels, dict):
            exercise.complain(f"{what}: the entry for {group!r} should be a dict {{name: label}}, got a "
                              f"{type(labels).__name__}. Hint: copy the template in the docstring.")
            return None
        for column, label in labels.items():
            if isinstance(column, str):
                flat[f"{checks.normalize(group)}: {checks.normalize(column)}"] = label
    return flat


# -- exercise 1: natural and artificial constraints -----------------------------------------------------
def constraint_pairs(flat):
    """Directions whose velocity (or angular velocity) and force (or moment) carry the same label."""
    pairs = []
    for task in TASKS:
        for motion, force in (("v", "f"), ("w", "m")):
            for axis in "xyz":
                a = flat.get(f"{task}: {motion}{axis}")
                b = flat.get(f"{task}: {force}{axis}")
                if isinstance(a, str) and isinstance(b, str) and checks.normalize(a) == checks.normalize(b):
                    pairs.append(f"{task}: {motion}{axis} and {force}{axis} are both {checks.normalize(a)!r}")
    return pairs


@exercise.check
def judge_constraints(natural_and_artificial, key=None):
    """Exercise 1. Without `key` the format (12 components per task, each "natural" or "artificial"),
    plus a note where a direction's motion and force carry the same label; with `key` ({task:
    {component: label}}, the hidden test's) the score, 3 points shared among the 36 labels, a float."""
    flat = nested_labels(natural_and_artificial, "natural_and_artificial", "task")
    items = [f"{task}: {c}" for task in TASKS for c in COMPONENTS]
    if key is None:
        if flat is None:
            return None
        checks.check_label_format(flat, items, CONSTRAINT_TYPES, what="component")
        pairs = constraint_pairs(flat)
        if pairs:
            print("Note: along every direction one of (motion, force) is fixed by the contact and the other is "
                  "yours to command, so the two never share a label; look again at: " + "; ".join(pairs) + ".")
        elif set(flat) == set(items):
            print(GRADED_LATER.format(what="label"))
        return None
    flat_key = {f"{task}: {c}": label for task, labels in key.items() for c, label in labels.items()}
    return checks.check_labels(flat if flat is not None else {}, flat_key, CONSTRAINT_TYPES,
                               points=POINTS["constraints"], what="component")


@exercise.check
def check_constraints(natural_and_artificial):
    """Exercise 1's self-check: the format, not whether the labels are right (the hidden test,
    course_lib.keys.hybrid.check_constraints, scores them)."""
    judge_constraints(natural_and_artificial)


# -- exercise 4: the course's closing table -------------------------------------------------------------
def canonical(label):
    """A label with its comma-separated parts in a fixed order ("contact force, position" is
    "position, contact force")."""
    if not isinstance(label, str):
        return label
    parts = sorted(checks.normalize(p) for p in label.split(",") if p.strip())
    return ", ".join(parts)


@exercise.check
def judge_summary_table(summary_table, key=None):
    """Exercise 4. Without `key` the format (16 cells, each from its column's options); with `key`
    ({scheme: {column: label or tuple of right labels}}, the hidden test's) the score, 2 points shared among
    the 16 cells, a float. Parts of a two-part label may come in either order."""
    flat = nested_labels(summary_table, "summary_table", "scheme")
    items = [f"{scheme}: {column}" for scheme in SCHEMES for column in COLUMNS]
    if key is None:
        if flat is None:
            return None
        problems = []
        for scheme in SCHEMES:
            for column, options in COLUMNS.items():
                item = f"{scheme}: {column}"
                if item not in flat:
                    problems.append(f"no label for {item!r}")
                elif canonical(flat[item]) not in {canonical(o) for o in options}:
                    problems.append(f"{item!r} -> {flat[item]!r} is not one of {list(options)}")
        extra = sorted(set(flat) - set(items))
        if extra:
            problems.append(f"not a cell of the table (a typo?): {extra}")
        if problems:
            exercise.complain("Your table does not have the expected format:\n  - " + "\n  - ".join(problems)
                              + "\nHint: copy the template from the docstring; each cell takes one of its column's "
                                "options.")
            return None
        print(f"Format OK: all {len(items)} cells carry one of their column's options. "
              + GRADED_LATER.format(what="cell"))
        exercise.graded_later()
        return None
    answers = {item: canonical(label) for item, label in (flat or {}).items()}
    flat_key = {}
    for scheme, row in key.items():
        for column, label in row.items():   # a tuple of labels: each is right (the course met two forms)
            item, accepted = f"{scheme}: {column}", [canonical(a) for a in (label if isinstance(label, tuple) else (label,))]
            flat_key[item] = answers[item] if answers.get(item) in accepted else accepted[0]
    vocabulary = sorted({canonical(o) for options in COLUMNS.values() for o in options})
    return checks.check_labels(answers, flat_key, vocabulary, points=POINTS["summary_table"], what="cell")


@exercise.check
def check_summary_table(summary_table):
    """Exercise 4's self-check: the format, not whether the cells are right (the hidden test,
    course_lib.keys.hybrid.check_summary_table, scores them)."""
    judge_summary_table(summary_table)
