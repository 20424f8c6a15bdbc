"""Assignment 07 (the monopod) through the real nbgrader round trip: full marks, zero, typical mistakes.

Each wrong submission is the instructor's notebook with small edits of its solution
cells, the way a student gets it wrong. Edits in independent exercises share one
submission, so the module grades only five notebooks; `LOST` says which graded
cells each submission must lose. tests/conftest.py grades them all once per test
session (`grading_run`); tests/test_nbgrader_pipeline.py checks `EXPECTED_SCORES` too.
"""

from __future__ import annotations

import pytest

from conftest import nbgrader_meta, read, solution_path, output_text, with_mistakes
from instructor.common import page_text

ASSIGNMENT = "07_monopod"
POINTS = {"test_hop_phase": 1, "test_passive_leg_force": 1, "test_thrust_for_apex": 1, "test_soft_hop": 1,
          "test_GroundForcePI": 2, "test_tuned_pi_gains": 1,
          "test_LegImpedance_formula": 1, "test_LegImpedance_stiffness": 1, "test_LegImpedance_damping": 1}
TOTAL = sum(POINTS.values())

# the typical mistakes, as (answer cell, text in it, replacement)
THRUST_IN_COMPRESSION = ("passive_leg_force", 'neutral = thrust if phase == "thrust" else 0.0',
                         'neutral = thrust if phase == "compression" else 0.0')
PHASES_SWAPPED = ("hop_phase", "if leg_velocity < 0:", "if leg_velocity > 0:")
THRUST_IS_HOP_HEIGHT = ("thrust_for_apex", "    low, high = 0.0, 0.1\n",
                        "    return apex - 0.375   # the hop height above touchdown, not a thrust\n")
HARD_LANDING = ("soft_hop", "    k = 100.0 ", "    return 240.0, 0.08\n    k = 100.0 ")
FORCE_ERROR_SIGN = ("GroundForcePI", "error = self.f_d - estimate", "error = estimate - self.f_d")
SLOW_GAINS = ("tuned_pi_gains", '{"K_p": 0.5, "K_i": 120.0}', '{"K_p": 0.0, "K_i": 20.0}')
VELOCITY_WRONG_DT = ("LegImpedance", "(leg_length - self.previous_leg_length) / self.period",
                     "(leg_length - self.previous_leg_length) / 0.001   # MuJoCo's time step")
VELOCITY_WRONG_DIFFERENCE = ("LegImpedance", "(leg_length - self.previous_leg_length) / self.period",
                             "(self.previous_leg_length - leg_length) / self.period")
VELOCITY_STALE = ("LegImpedance", "        leg_length = state.leg_length\n",
                  "        leg_length = state.leg_length\n        self.previous_leg_length = leg_length\n")

MISTAKES = {
    # the offset raised while the leg shortens: the hops die out; the impedance divides by MuJoCo's step
    "thrust_in_compression": [THRUST_IN_COMPRESSION, VELOCITY_WRONG_DT],
    # positive force feedback; "forward" difference previous - current (negative damping); a hop height as thrust
    "force_error_sign": [FORCE_ERROR_SIGN, VELOCITY_WRONG_DIFFERENCE, THRUST_IS_HOP_HEIGHT],
    # compression and thrust swapped in the phase logic; the previous length overwritten before the
    # difference (the velocity is always 0); gains that are too slow; a stiff, high-thrust "soft" hop
    "phases_swapped": [PHASES_SWAPPED, VELOCITY_STALE, SLOW_GAINS, HARD_LANDING],
}

LOST = {  # submission -> points lost per graded cell
    "instructor": {},
    "untouched": dict(POINTS),
    "thrust_in_compression": {"test_passive_leg_force": 1, "test_LegImpedance_formula": 1,
                              "test_LegImpedance_damping": 1},
    "force_error_sign": {"test_GroundForcePI": 2, "test_thrust_for_apex": 1, "test_LegImpedance_formula": 1,
                         "test_LegImpedance_damping": 1},
    # the 5 flight situations of the 15 stay right: 1/3 of the phase point is kept
    "phases_swapped": {"test_hop_phase": 1 - round(5 / 15, 3), "test_passive_leg_force": 1,
                       "test_tuned_pi_gains": 1, "test_soft_hop": 1, "test_LegImpedance_formula": 1,
                       "test_LegImpedance_damping": 1},
}
EXPECTED_SCORES = {student: round(TOTAL - sum(lost.values()), 3) for student, lost in LOST.items()}

# what the student reads in the autograded cell and the feedback page of a lost cell
MESSAGES = {
    ("thrust_in_compression", "test_passive_leg_force"): "neutral is thrust only in the thrust phase",
    ("thrust_in_compression", "test_LegImpedance_formula"): "the controller's period, not MuJoCo's time step",
    ("thrust_in_compression", "test_LegImpedance_damping"): "damping your leg shows",
    ("force_error_sign", "test_GroundForcePI"): "e = f_d - estimate",
    ("force_error_sign", "test_thrust_for_apex"): "search the thrust with monopod.run_hop",
    ("phases_swapped", "test_hop_phase"): "Look again at",
    ("phases_swapped", "test_tuned_pi_gains"): "too slow: more K_i",
    ("phases_swapped", "test_soft_hop"): "peak landing force",
    ("untouched", "test_LegImpedance_damping"): "NotImplementedError",
}


def submissions(release, solution):
    """The wrong submissions: the instructor's answers with the edits of MISTAKES."""
    return with_mistakes(release, solution, MISTAKES)


@pytest.fixture(scope="module")
def run(grading_run):
    return grading_run(ASSIGNMENT)


def test_points_are_those_of_the_course():
    """Exercise 1: 4 points, exercise 2: 3, exercise 3: 3 (COURSE.md)."""
    solution = read(solution_path(ASSIGNMENT))
    points = {nbgrader_meta(c)["grade_id"]: nbgrader_meta(c)["points"]
              for c in solution.cells if nbgrader_meta(c).get("grade")}
    assert points == POINTS
    assert sum(points[c] for c in list(POINTS)[:4]) == 4
    assert sum(points[c] for c in list(POINTS)[4:6]) == 3
    assert sum(points[c] for c in list(POINTS)[6:]) == 3


def test_points_per_cell_are_as_graded(run):
    assert run.max_scores == POINTS


@pytest.mark.parametrize("student", list(LOST))
def test_each_submission_loses_exactly_its_points(run, student):
    scores = run.cell_scores[student]
    expected = {cell: round(points - LOST[student].get(cell, 0), 3) for cell, points in POINTS.items()}
    assert {cell: round(float(score), 3) for cell, score in scores.items()} == expected, \
        f"{student}: {run.rows[student]}"
    assert run.total(student) == pytest.approx(EXPECTED_SCORES[student], abs=1e-3)


@pytest.mark.parametrize("student, grade_id", list(MESSAGES))
def test_students_read_what_went_wrong(run, student, grade_id):
    """The autograded cell says what is wrong, and the feedback page shows it."""
    text = output_text(run.autograded(student), grade_id)
    assert MESSAGES[(student, grade_id)] in text, text
    assert MESSAGES[(student, grade_id)] in page_text(run.feedback_html(student))
