"""How students hand in, and how new assignments reach them: said once, in term.toml's [course] table.

    [course]
    name = "Robot force control, spring 2027"
    hand_in = "Upload the .ipynb file of each assignment to Moodle: Robot force control → Assignments."
    new_assignments = "New assignments are announced on Moodle; run `git pull` in this folder to get them."

The student release (instructor/release.py) writes this, with the due dates of term.toml's [due] in the
course time zone and the late-penalty rule, into its README and at the end of every notebook. Students'
extensions never reach the release: they are the instructor's. Without a [course] table the release says
only that the course will tell students how to hand in, and `make release` warns about it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from instructor.common import ROOT
from instructor.term import TermError, format_time, load_term, term_data

ENTRIES = ("name", "hand_in", "new_assignments")
UNSET = ("Hand in the `.ipynb` file of each assignment the way your course asks; "
         "your instructor tells you where and by when.")
UNSET_NEW = "New assignments arrive as new folders in `notebooks/`; your own files are never overwritten."


@dataclass
class HandIn:
    name: str = ""
    how: str = ""                      # "" when term.toml says nothing
    new_assignments: str = ""
    due: dict[str, str] = field(default_factory=dict)     # assignment -> "2027-03-01 23:59 CET (Europe/Zurich)"
    penalty: str = "none"

    def lines(self, assignment: str | None = None) -> list[str]:
        """Markdown: how to hand in, the due date(s), the penalty and how new assignments arrive."""
        out = [self.how or UNSET]
        if assignment is not None:
            if assignment in self.due:
                out.append(f"Due: **{self.due[assignment]}**.")
        elif self.due:
            out += ["", "| assignment | due |", "|---|---|"]
            out += [f"| `{a}` | {when} |" for a, when in sorted(self.due.items())]
        if self.due and self.penalty != "none":
            out.append(("" if assignment is not None else "\n") + f"Late work: {self.penalty}.")
        if assignment is None:
            out += ["", self.new_assignments or UNSET_NEW]
        return out


def load(root: Path = ROOT) -> HandIn:
    """The hand-in information of the course at `root` (TermError names a wrong entry and what would work)."""
    data = term_data(root).get("course", {})
    if not isinstance(data, dict):
        raise TermError("term.toml: course must be a table ([course]) of name, hand_in, new_assignments")
    unknown = sorted(set(data) - set(ENTRIES))
    if unknown:
        raise TermError(f"term.toml: course.{unknown[0]} is not an entry; [course] holds {', '.join(ENTRIES)}")
    for key, value in data.items():
        if not isinstance(value, str) or not value.strip():
            raise TermError(f'term.toml: course.{key} = {value!r}; write it as text, e.g. {key} = "..."')
    term = load_term(root)
    return HandIn(name=data.get("name", "").strip(), how=data.get("hand_in", "").strip(),
                  new_assignments=data.get("new_assignments", "").strip(),
                  due={a: format_time(when, root) for a, when in term.due.items()},
                  penalty=term.penalty_text())
