"""Assignment 05's judge and self-checks of Exercises 3 and 4: where x_com settles, and why.

    judge_command_beyond_wall(command_beyond_wall, cases, law, refused, rtol, said, otherwise)
    simulated_prediction(f_d, k_w, K_in, model_foot_mass)   the self-check's law: read off the worked example's run
    check_command_beyond_wall(answer)        two cases, against the simulation (no answer key needed)
    check_inner_loop_question(answer)        the form of Exercise 4's letter (its points: the hidden test)
"""

from __future__ import annotations

import math

import numpy as np

from .. import checks, exercise
from ..sim import simulate
from .scenes import (CommandPI, PositionControlledLeg, demo_law, gap, press_summary, run, settling_by_rate,
                     steady_force_by_reading)

#: Exercise 3's self-check, (f_d, k_w, K_in, model_foot_mass): the worked example's robot with an inner loop that
#: believes a foot of 20 g, and a stiff wall, a soft inner loop and a model foot of 250 g
PREDICTION_CASES = [(6.0, 5000.0, 3000.0, 0.02), (8.0, 12000.0, 1500.0, 0.25)]
#: the course's simulation of this robot (or what runs it): a prediction must be worked out, not run
SIMULATION = {f"the course's simulation ({name})": obj for name, obj in [
    ("df.run", run), ("df.press_summary", press_summary), ("df.PositionControlledLeg", PositionControlledLeg),
    ("df.steady_force_by_reading", steady_force_by_reading), ("df.settling_by_rate", settling_by_rate),
    ("df.CommandPI", CommandPI), ("df.demo_law", demo_law), ("cl.simulate", simulate)]}
PREDICTION_TASK = "Predict the position from the steady state instead."
#: how the self-check says what it compared with, and what it says when no usual mistake fits
SIMULATED_SAID = ("; the simulation of the worked example's law with these numbers ends with x_com {expected:.6g} m "
                  "beyond the unloaded surface (2 % allowed)")
SIMULATED_OTHERWISE = ("split it as (x - x_wall) + (x_com - x) and ask, for each part, what holds it at the "
                       "steady state, where the force is f_d and nothing moves; write the balance of the forces on "
                       "the foot, its weight and the inner loop's gravity term included.")


def simulated_prediction(f_d, k_w, K_in, model_foot_mass):
    """(expected, variants): how far beyond the unloaded wall surface x_com ends (m) in the worked
    example's run with these numbers (the inner loop's gravity term believing a foot of
    `model_foot_mass` kg), and the usual wrong predictions read off the same run ((value, message) for
    `exercise.diagnose`): the self-check's law, which needs no answer key."""
    end = press_summary(run(demo_law(f_d), k_w, 0.6, inner_K_p=K_in, model_foot_mass=model_foot_mass))
    foot, lead = end["x"] - gap(), end["x_com"] - end["x"]
    expected = foot + lead
    return expected, [
        (foot + f_d / K_in, "that is where the command would end if the inner loop's gravity term cancelled the "
                            "foot's weight exactly; here it believes another foot mass, so the foot's weight and "
                            "the gravity term no longer cancel, and the rest of the push has to come from the "
                            "position error."),
        (foot, "that is only how far the yielding wall lets the foot in (the simulated x - x_wall); the "
               "command is further still, by the lead the inner loop needs to push."),
        (lead, "that is only the inner loop's lead x_com - x (simulated); the foot itself is already "
               "beyond the unloaded surface."),
        (foot - lead, "the command is beyond the foot, not short of it: the inner loop pushes down only "
                      "while x_com > x."),
        (expected + gap(), "that is measured from the leg's zero, x = 0; measure from the unloaded "
                           "wall surface (5 mm further down)."),
        (1000 * expected, "that is in mm: return metres."),
    ]


@exercise.check
def judge_command_beyond_wall(command_beyond_wall, cases, law, refused, rtol, said, otherwise):
    """Exercise 3: `command_beyond_wall(f_d, k_w, K_in, model_foot_mass)` predicts how far beyond the
    unloaded wall surface the command x_com settles (m), on this notebook's robot (PD inner loop of gain
    K_in whose gravity term believes a foot of `model_foot_mass` kg; the robot's foot is FOOT_MASS).

    At every (f_d, k_w, K_in, model_foot_mass) of `cases` (plain floats) one finite number within `rtol`
    of what `law(f_d, k_w, K_in, model_foot_mass)` expects; `law` returns (expected, variants), the
    variants (value, message) the usual mistakes there. A failure says "returned ... m" + `said`
    (formatted with `expected`) and the mistake's message, or `otherwise`. Refused ({label: object}) if
    it runs `refused`.
    """
    exercise.refuse("command_beyond_wall", command_beyond_wall, refused, PREDICTION_TASK)
    for f_d, k_w, K_in, model_foot_mass in cases:
        where = (f"command_beyond_wall(f_d={f_d!r}, k_w={k_w!r}, K_in={K_in!r}, "
                 f"model_foot_mass={model_foot_mass!r})")
        got = checks.call(command_beyond_wall, f_d, k_w, K_in, model_foot_mass, name="command_beyond_wall")
        try:
            value = float(np.asarray(got, dtype=float).reshape(()))
        except (TypeError, ValueError):
            value = None
        if value is None or not math.isfinite(value):
            exercise.fail(f"{where} returned {got!r}: expected one finite number, a distance in m.")
        expected, variants = law(f_d, k_w, K_in, model_foot_mass)
        if not abs(value - expected) <= rtol * abs(expected):
            why = exercise.diagnose(value, variants, rtol=rtol, atol=0.0) or otherwise
            exercise.fail(f"{where} returned {value:.6g} m{said.format(expected=expected)}: {why}")


@exercise.check
def check_command_beyond_wall(command_beyond_wall):
    """Exercise 3's self-check: PREDICTION_CASES compared with the simulation of the worked example's
    law within 2 % (no answer key needed). Running the course's simulation is refused: the exercise
    is to predict it."""
    return judge_command_beyond_wall(command_beyond_wall, PREDICTION_CASES, simulated_prediction, SIMULATION,
                                     0.02, SIMULATED_SAID, SIMULATED_OTHERWISE)


EXERCISE_4_OPTIONS = {
    "a": "the force sensor is slow, so the command overshoots the wall and has not come back yet",
    "b": "this robot's inner loop is PD: it pushes only through its position error, so holding f_d takes "
         "x_com - x = f_d / K_p^in; with integral action in the inner loop (the lesson's PID) the integral "
         "would supply the push and x_com would end at the foot, x_com = x",
    "c": "the derivative term K_v keeps adding to the command as long as the force is constant",
    "d": "the outer law starts from the previous command; with the lesson's reading x_com = x + x_e (x measured) "
         "the same robot would push with f_d and hold x_com = x",
    "e": "every position-controlled robot, also one with the lesson's PID inner loop, has to hold "
         "x_com - x = f_d / K_p^in while it pushes with f_d",
}


@exercise.check
def check_inner_loop_question(answer):
    """Exercise 4's self-check: only the form (one of the letters of EXERCISE_4_OPTIONS); the hidden
    test gives the points."""
    return exercise.choice(answer, EXERCISE_4_OPTIONS)
