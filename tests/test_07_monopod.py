"""Assignment 07 (the monopod): its round-trip table, and the tests only it needs.

tests/test_round_trips.py runs the generic round-trip tests from this table (real nbgrader,
once per session): each submission loses exactly the points of `LOST`, reads `MESSAGES`,
and only the `FLAGGED` ones are flagged for review. The wrong submissions are the
instructor's notebook with small edits of its solution cells (`MISTAKES`, edits in
independent exercises share one submission), plus whole answers written another way
(`submissions`): answers borrowed from the course's own implementations (no points,
flagged) and alternative-correct answers (full marks).
"""

from __future__ import annotations

from conftest import nbgrader_meta, read, solution_answers, solution_path, with_answers, with_mistakes
from notebook_points import points_of

ASSIGNMENT = "07_monopod"
POINTS = points_of(ASSIGNMENT)     # {grade_id: points}: the notebook's metadata (an instructor may change them)
GRADED = ['test_hop_phase', 'test_passive_leg_force', 'test_thrust_for_apex', 'test_soft_hop', 'test_GroundForcePI', 'test_MeasuredForcePI', 'test_tuned_pi_gains', 'test_LegImpedance_formula', 'test_LegImpedance_stiffness', 'test_LegImpedance_damping']

# the typical mistakes, as (answer cell, text in it, replacement)
def period_hard_coded(cell):
    """The PI loop's integral grown by e * 1 ms, not by e * self.period."""
    return (cell, "self.integral += error * self.period", "self.integral += error * 0.001")


def kept_in_class(cell, attribute, *texts):
    """The state self.<attribute> kept in the class (shared by every controller) in each of `texts`."""
    return [(cell, text, text.replace(f"self.{attribute}", f"{cell}.{attribute}")) for text in texts]


def velocity_as(replacement):
    """LegImpedance's backward difference written as `replacement`."""
    return ("LegImpedance", "(leg_length - self.previous_leg_length) / self.period", replacement)


def measured_as(replacement):
    """MeasuredForcePI's measured ground force read as `replacement`."""
    return ("MeasuredForcePI", "measured = state.ground_force", f"measured = {replacement}")


THRUST_IN_COMPRESSION = ("passive_leg_force", 'neutral = thrust if phase == "thrust" else 0.0',
                         'neutral = thrust if phase == "compression" else 0.0')
PHASES_SWAPPED = ("hop_phase", "if leg_velocity < 0:", "if leg_velocity > 0:")
THRUST_IS_HOP_HEIGHT = ("thrust_for_apex", "    low, high = 0.0, 0.1\n",
                        "    return apex - 0.375   # the hop height above touchdown, not a thrust\n")
HARD_LANDING = ("soft_hop", "    k = 100.0 ", "    return 240.0, 0.08\n    k = 100.0 ")
FORCE_ERROR_SIGN = ("GroundForcePI", "error = self.f_d - estimate", "error = estimate - self.f_d")
SLOW_GAINS = ("tuned_pi_gains", '{"K_p": 0.5, "K_i": 80.0}', '{"K_p": 0.0, "K_i": 20.0}')
# issue 25: 2 (c) is now the 0.2 kg foot; the gains the plot above it labels "good" for the 0.1 kg foot overshoot there
GOOD_GAINS_OF_THE_PLOT = ("tuned_pi_gains", '{"K_p": 0.5, "K_i": 80.0}', '{"K_p": 0.5, "K_i": 120.0}')
VELOCITY_WRONG_DT = velocity_as("(leg_length - self.previous_leg_length) / 0.001   # MuJoCo's time step")
VELOCITY_WRONG_DIFFERENCE = velocity_as("(self.previous_leg_length - leg_length) / self.period")
VELOCITY_STALE = ("LegImpedance", "        leg_length = state.leg_length\n",
                  "        leg_length = state.leg_length\n        self.previous_leg_length = leg_length\n")
# issue 12, class 1: laws whose closed loop still settles (the integral hides them)
FOOT_MASS_OF_THE_ROBOT = ("GroundForcePI", "foot_weight = model.params.foot_mass * G",
                          "foot_weight = 0.1 * G   # the robot's foot, not the model's")
PERIOD_HARD_CODED = period_hard_coded("GroundForcePI")
# class 2: state kept in the class, shared by every controller
SHARED_PREVIOUS = kept_in_class("LegImpedance", "previous_leg_length", "self.previous_leg_length = None",
                                "self.previous_leg_length = leg_length")
VELOCITY_FROM_SENSOR = ("LegImpedance", "velocity = (leg_length - self.previous_leg_length) / self.period",
                        "velocity = state.leg_velocity")
# exercise 2 (b), the loop on the measured force: the estimate of (a) kept (blind to the ground), the foot's
# weight added to a sensor that already includes it, the period hard-coded, the integral kept in the class
ESTIMATE_ONLY = measured_as("self.k * (self.neutral - state.leg_length) + model.params.foot_mass * G   # the estimate")
MEASURED_PLUS_FOOT = measured_as("state.ground_force + model.params.foot_mass * G")
MEASURED_PERIOD_HARD_CODED = period_hard_coded("MeasuredForcePI")
MEASURED_SHARED = kept_in_class("MeasuredForcePI", "integral", "        self.integral = 0.0\n",
                                "self.integral += error * self.period",
                                "(self.K_p * error + self.K_i * self.integral)")
ZERO_FORCE = ("GroundForcePI", "        foot_weight = model.params.foot_mass * G\n",
              "        return np.array([0.0])\n        foot_weight = model.params.foot_mass * G\n")

MISTAKES = {
    # the offset raised while the leg shortens: the hops die out; the impedance divides by MuJoCo's step
    "thrust_in_compression": [THRUST_IN_COMPRESSION, VELOCITY_WRONG_DT],
    # positive force feedback; "forward" difference previous - current (negative damping); a hop height as thrust
    "force_error_sign": [FORCE_ERROR_SIGN, VELOCITY_WRONG_DIFFERENCE, THRUST_IS_HOP_HEIGHT],
    # compression and thrust swapped in the phase logic; the previous length overwritten before the
    # difference (the velocity is always 0); gains that are too slow; a stiff, high-thrust "soft" hop
    "phases_swapped": [PHASES_SWAPPED, VELOCITY_STALE, SLOW_GAINS, HARD_LANDING],
    # the real robot's foot mass instead of the model's; the previous leg length kept in the class
    # (and the foot's weight added to the measured force)
    "robot_foot_mass": [FOOT_MASS_OF_THE_ROBOT, *SHARED_PREVIOUS, MEASURED_PLUS_FOOT],
    # the integral's period hard-coded to 1 ms (in both loops); the velocity read from the sensor
    "period_hard_coded": [PERIOD_HARD_CODED, VELOCITY_FROM_SENSOR, MEASURED_PERIOD_HARD_CODED],
    # the measured-force loop written as the estimate loop of (a): it never senses the ground; and the gains
    # read off the plot of (a), for the robot's own 0.1 kg foot
    "estimate_only": [ESTIMATE_ONLY, GOOD_GAINS_OF_THE_PLOT],
    # a controller that returns 0 N whatever happens
    "zero_force": [ZERO_FORCE, *MEASURED_SHARED],
}

# The course's own implementations handed in (they live in course_lib.keys, which the grading has).
BORROWED = {
    "hop_phase": "from course_lib.keys.monopod import hop_phase\n",
    "GroundForcePI": ("G = 9.81\nfrom course_lib.keys.monopod import GroundForcePI as _Reference\n\n\n"
                      "class GroundForcePI(_Reference):\n    pass\n"),
    "MeasuredForcePI": "from course_lib.keys.monopod import MeasuredForcePI\n",
    "LegImpedance": ("from course_lib.keys import monopod as _keys\n\n\n"
                     "class LegImpedance:\n    def __init__(self, k=120.0, b=5.0, period=0.001):\n"
                     "        self.inner = _keys.LegImpedance(k, b, period)\n\n"
                     "    def reset(self):\n        self.inner.reset()\n\n"
                     "    def __call__(self, state, model):\n        return self.inner(state, model)\n"),
}

# Correct answers written another way: full marks.
ALTERNATIVES = {
    # capitalised labels with spaces (checks.normalize, the same in the self-check and the hidden test)
    "hop_phase": ('def hop_phase(in_contact, leg_velocity):\n'
                  '    if not in_contact:\n        return "Flight"\n'
                  '    return " Compression" if leg_velocity < 0 else "THRUST "\n'),
    # a helper of the student's own that carries a library name
    "passive_leg_force": ('def passive_controller(k, thrust, phase, leg_length):\n'
                          '    return -k * (leg_length - (thrust if phase.strip().lower() == "thrust" else 0.0))\n\n\n'
                          'def passive_leg_force(state, k=120.0, thrust=0.04):\n'
                          '    return passive_controller(k, thrust, hop_phase(state.in_contact, state.leg_velocity),\n'
                          '                              state.leg_length)\n'),
    # the integral updated after its use, and a log returned with the force
    "GroundForcePI": ('G = 9.81\n\n\nclass GroundForcePI:\n'
                      '    def __init__(self, f_d=6.0, K_p=0.5, K_i=50.0, k=120.0, period=0.001):\n'
                      '        self.f_d, self.K_p, self.K_i, self.k, self.period = f_d, K_p, K_i, k, period\n'
                      '        self.reset()\n\n'
                      '    def reset(self):\n        self.neutral, self.integral = 0.0, 0.0\n\n'
                      '    def __call__(self, state, model):\n'
                      '        estimate = self.k * (self.neutral - state.leg_length) + model.params.foot_mass * G\n'
                      '        error = self.f_d - estimate\n'
                      '        self.neutral = (self.K_p * error + self.K_i * self.integral) / self.k\n'
                      '        self.integral = self.integral + error * self.period\n'
                      '        return np.array([self.k * (self.neutral - state.leg_length)]), {"estimate": estimate}\n'),
    # the measurement read as -F[0], the integral updated after its use, a closure-free helper named like
    # the course's, and a log returned with the force
    "MeasuredForcePI": ('G = 9.81\n\n\ndef run_force_control(state):\n    return -state.F[0]\n\n\n'
                        'class MeasuredForcePI:\n'
                        '    def __init__(self, f_d=6.0, K_p=0.5, K_i=50.0, k=120.0, period=0.001):\n'
                        '        self.f_d, self.K_p, self.K_i, self.k, self.period = f_d, K_p, K_i, k, period\n'
                        '        self.reset()\n\n'
                        '    def reset(self):\n        self.neutral, self.integral = 0.0, 0.0\n\n'
                        '    def __call__(self, state, model):\n'
                        '        error = self.f_d - run_force_control(state)\n'
                        '        self.neutral = (self.K_p * error + self.K_i * self.integral) / self.k\n'
                        '        self.integral = self.integral + error * self.period\n'
                        '        return [self.k * (self.neutral - state.leg_length)], {"error": error}\n'),
    # the history in a list, a plain float returned as a one-element list
    "LegImpedance": ('class LegImpedance:\n'
                     '    def __init__(self, k=120.0, b=5.0, period=0.001):\n'
                     '        self.k, self.b, self.period = k, b, period\n        self.reset()\n\n'
                     '    def reset(self):\n        self.lengths = []\n\n'
                     '    def __call__(self, state, model):\n'
                     '        self.lengths.append(state.leg_length)\n'
                     '        v = 0.0 if len(self.lengths) < 2 else (self.lengths[-1] - self.lengths[-2]) / self.period\n'
                     '        return [float(-self.k * self.lengths[-1] - self.b * v)]\n'),
    "soft_hop": "def soft_hop(max_landing_force):\n    return [np.float64(100.0), np.float64(0.045)]\n",
    # other gains in the window for the 0.2 kg foot, as integers and a NumPy number, keys in another order
    "tuned_pi_gains": "def tuned_pi_gains():\n    return dict(K_i=np.int64(75), K_p=0.3)\n",
}

LOST = {  # submission -> points lost per graded cell
    "instructor": {},
    "untouched": dict(POINTS),
    "thrust_in_compression": ["test_passive_leg_force", "test_LegImpedance_formula", "test_LegImpedance_damping"],
    "force_error_sign": ["test_GroundForcePI", "test_thrust_for_apex", "test_LegImpedance_formula",
                         "test_LegImpedance_damping"],
    # the 5 flight situations and leg_velocity = 0 of the 15 stay right: 6/15 of the phase point is kept
    "phases_swapped": {"test_hop_phase": 1 - round(6 / 15, 3), "test_passive_leg_force": 1,
                       "test_tuned_pi_gains": 1, "test_soft_hop": 1, "test_LegImpedance_formula": 1,
                       "test_LegImpedance_damping": 1},
    "robot_foot_mass": ["test_GroundForcePI", "test_MeasuredForcePI", "test_LegImpedance_formula"],
    "period_hard_coded": ["test_GroundForcePI", "test_MeasuredForcePI", "test_LegImpedance_formula"],
    "estimate_only": ["test_MeasuredForcePI", "test_tuned_pi_gains"],
    "zero_force": ["test_GroundForcePI", "test_MeasuredForcePI"],
    # (passive_leg_force calls the borrowed hop_phase, so it is refused too)
    "borrowed": ["test_hop_phase", "test_passive_leg_force", "test_GroundForcePI", "test_MeasuredForcePI",
                 "test_LegImpedance_formula", "test_LegImpedance_stiffness", "test_LegImpedance_damping"],
    "alternatives": [],
}
FLAGGED = {"borrowed"}

# what the student reads in the autograded cell and the feedback page of a lost cell
REFUSED = "the course's (or MuJoCo's) own implementation: 0 points for this part"   # exercise.refuse
MESSAGES = {
    ("thrust_in_compression", "test_passive_leg_force"): "neutral is thrust only in the thrust",
    ("thrust_in_compression", "test_LegImpedance_formula"): "not by MuJoCo's 1 ms time step",
    ("thrust_in_compression", "test_LegImpedance_damping"): "damping the leg of",
    ("force_error_sign", "test_GroundForcePI"): "e = f_d - estimate",
    ("force_error_sign", "test_thrust_for_apex"): "search the thrust with monopod.run_hop",
    ("phases_swapped", "test_hop_phase"): "Look again at",
    ("phases_swapped", "test_tuned_pi_gains"): "too slow: more K_i",
    ("phases_swapped", "test_soft_hop"): "peak landing force",
    ("robot_foot_mass", "test_GroundForcePI"): "the foot weight is the model's",
    ("robot_foot_mass", "test_LegImpedance_formula"): "called in turn with a second one",
    ("period_hard_coded", "test_GroundForcePI"): "not by e * 1 ms",
    ("period_hard_coded", "test_LegImpedance_formula"): "state.leg_velocity is NaN in this test",
    ("zero_force", "test_GroundForcePI"): "returned u = 0 N",
    ("zero_force", "test_MeasuredForcePI"): "not in the class or the module",
    ("estimate_only", "test_MeasuredForcePI"): "this is the estimate loop of (a)",
    ("estimate_only", "test_tuned_pi_gains"): "it overshoots: less K_i",
    ("robot_foot_mass", "test_MeasuredForcePI"): "the foot's weight included",
    ("period_hard_coded", "test_MeasuredForcePI"): "not by e * 1 ms",
    ("borrowed", "test_MeasuredForcePI"): f"course_lib.keys.monopod.MeasuredForcePI, {REFUSED}",
    ("borrowed", "test_GroundForcePI"): f"course_lib.keys.monopod.GroundForcePI, {REFUSED}",
    ("borrowed", "test_hop_phase"): f"course_lib.keys.monopod.hop_phase, {REFUSED}",
    ("borrowed", "test_LegImpedance_damping"): f"course_lib.keys.monopod.LegImpedance, {REFUSED}",
    ("untouched", "test_LegImpedance_damping"): "NotImplementedError",
}
COMBINED = "phases_swapped"   # several typical mistakes in different cells: the wrong submission nbgrader grades


def submissions(release, solution):
    """The wrong submissions of MISTAKES, the borrowed answers and the alternative-correct ones."""
    out = with_mistakes(release, solution, MISTAKES)
    for student, answers in (("borrowed", BORROWED), ("alternatives", ALTERNATIVES)):
        out[student] = with_answers(release, {**solution_answers(solution), **answers})
    return out


def test_points_are_those_of_the_course():
    """The graded cells in order: exercise 1's four, exercise 2's three (the estimate loop, the measured-force
    loop, the gains), exercise 3's three. Their points are the metadata's (COURSE.md: 4, 3 and 3);
    tests/test_points.py checks the text states them."""
    assert list(POINTS) == GRADED and all(points > 0 for points in POINTS.values())


def test_no_reference_implementation_is_shown_before_its_exercise():
    """The demos use other laws (the phase state machine, the velocity sensor) or the student's own code."""
    solution = read(solution_path(ASSIGNMENT))
    given = "\n".join(c.source.split("### BEGIN HIDDEN TESTS")[0] for c in solution.cells
                      if c.cell_type == "code" and not nbgrader_meta(c).get("solution"))   # what students see
    for name in ("ReferenceImpedance", "monopod.GroundForcePI", "monopod.MeasuredForcePI", "monopod.hop_phase",
                 "course_lib.keys"):
        assert name not in given
