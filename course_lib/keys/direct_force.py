"""Answer key and hidden tests of assignment 05 (direct force control), for the grading machine only.

The hidden tests draw random cases (`exercise.hidden_rng`) and call the judges of
`course_lib.direct_force` with the real laws: `keys.laws.direct_force_offset` for Exercises 1
and 2, the closed form below for Exercise 3; Exercise 4's points come from its key.

    check_force_to_position(force_to_position, rng=None, cases=8)
    check_direct_force_law(law_class, rng=None, offset=None, cases=2, duration=0.6)
    check_command_beyond_wall(command_beyond_wall, rng=None, cases=8)
    check_inner_loop_question(answer, rng=None)
    command_beyond_wall(f_d, k_w, K_in, model_foot_mass), command_beyond_wall_mistakes(...)   Exercise 3's key
    INNER_LOOP_QUESTION                                                       Exercise 4's key
"""

from __future__ import annotations

from .. import direct_force as df
from .. import exercise
from . import laws

# Exercise 4, why x_com ends beyond the foot: the notebook's inner loop is PD, so it needs the
# lead f_d / K_p^in to push; a PID inner loop's integral would push instead, with x_com = x.
INNER_LOOP_QUESTION = "b"
INNER_LOOP_HINT = ("at the steady state nothing moves: which term of the inner loop produces the push, and what "
                   "does it need for that?")
#: what Exercise 1's answer must not be or run: the course's law
OFFSET_REFUSED = {"the course's own course_lib.keys.laws.direct_force_offset": laws.direct_force_offset}


def command_beyond_wall(f_d, k_w, K_in, model_foot_mass):
    """Exercise 3: at the steady state the wall is pushed in by f_d / k_w (the foot, x, is there). The
    foot is at rest: the leg's push u = K_in (x_com - x) - m_model g0 and the foot's weight m g0 are
    carried by the ground, u + m g0 = f_d, so x_com - x = (f_d - (m - m_model) g0) / K_in and
    x_com - x_wall = f_d / k_w + (f_d - (m - m_model) g0) / K_in (m), m = df.FOOT_MASS."""
    return f_d / k_w + (f_d - (df.FOOT_MASS - model_foot_mass) * df.G0) / K_in


def command_beyond_wall_mistakes(f_d, k_w, K_in, model_foot_mass):
    """(value, what went wrong) of the usual wrong predictions, for the hidden test's messages."""
    right = command_beyond_wall(f_d, k_w, K_in, model_foot_mass)
    unbalanced = (df.FOOT_MASS - model_foot_mass) * df.G0
    return [
        (f_d / k_w + f_d / K_in, "that is where the command would end if the inner loop's gravity term cancelled "
                                 "the foot's weight exactly; here it believes another foot mass, so what is left "
                                 "of the foot's weight pushes too (or pulls), and the position error supplies "
                                 "only the rest."),
        (f_d / k_w + (f_d + unbalanced) / K_in, "the gravity mismatch has the wrong sign: a model that believes "
                                                "the foot lighter than it is leaves part of the real weight "
                                                "pushing down, so the inner loop needs less position error, "
                                                "not more."),
        (f_d / k_w, "that is only how far the yielding wall lets the foot in, f_d / k_w; the command is further "
                    "still, by the lead the inner loop needs to push."),
        ((f_d - unbalanced) / K_in, "that is only the inner loop's lead x_com - x; the foot itself is already "
                                    "beyond the unloaded surface, by how far the wall yields."),
        (f_d / (k_w + K_in), "the wall and the inner loop are not springs side by side (f_d / (k_w + K_in)): the "
                             "force goes through both, one after the other, and their displacements add."),
        (0.005 + right, "that is measured from the leg's zero, x = 0; measure from the unloaded wall surface "
                        "(5 mm further down)."),
        (1000 * right, "that is in mm: return metres."),
    ]


def prediction(f_d, k_w, K_in, model_foot_mass):
    """(expected, variants) of Exercise 3 from the closed form: the hidden test's law for the judge."""
    return (command_beyond_wall(f_d, k_w, K_in, model_foot_mass),
            command_beyond_wall_mistakes(f_d, k_w, K_in, model_foot_mass))


# -- random cases -------------------------------------------------------------------------------

def offset_inputs(rng):
    """One random case of the law where both of its terms matter: f_previous is 1 to 4 N away from f,
    K_v is 1 to 10 times K_p dt, dt is never 1 ms, and the two terms never nearly cancel."""
    while True:
        f_d, f = rng.uniform(2.0, 20.0), rng.uniform(0.0, 25.0)
        step = rng.uniform(1.0, 4.0) * rng.choice([-1.0, 1.0])
        f_previous = f + step if f + step >= 0 else f - step
        dt = float(rng.choice([0.0005, 0.002, 0.0025, 0.005]))
        K_p = 10 ** rng.uniform(-5.3, -3.3)
        K_v = K_p * dt * rng.uniform(1.0, 10.0)
        e, e_previous = f_d - f, f_d - f_previous
        proportional, derivative = K_p * e, K_v * (e - e_previous) / dt
        if abs(e) >= 1.0 and abs(proportional + derivative) >= 0.2 * max(abs(proportional), abs(derivative)):
            return f_d, f, f_previous, K_p, K_v, dt


def call_sequences(rng):
    """Two objects' parameters (f_d, K_p, K_v, dt) (two different dt, never 1 ms), their start
    commands and six measured forces each, as plain floats."""
    out = []
    for dt in rng.permutation([0.0005, 0.002, 0.005])[:2]:
        K_p = rng.uniform(1e-5, 5e-5)
        forces = [rng.uniform(1.0, 10.0)]
        for _ in range(5):
            step = rng.uniform(0.5, 3.0) * rng.choice([-1.0, 1.0])
            forces.append(forces[-1] + step if forces[-1] + step >= 0 else forces[-1] - step)
        out.append(((rng.uniform(3.0, 12.0), K_p, K_p * float(dt) * rng.uniform(2.0, 10.0), float(dt)),
                    rng.uniform(0.0, 0.008), forces))
    return [((*(float(v) for v in p),), float(x0), [float(f) for f in fs]) for p, x0, fs in out]


def run_inputs(rng):
    """One simulated run's (f_d, wall stiffness, K_p, K_v): moderate gains around the lesson's."""
    f_d, k_wall = float(rng.uniform(3.0, 12.0)), float(rng.uniform(2000.0, 20000.0))
    K_p, K_v = float(rng.uniform(2e-5, 3.5e-5)), float(rng.uniform(1e-7, 3e-7))
    return f_d, k_wall, K_p, K_v


def prediction_inputs(rng):
    """One random case of Exercise 3: the wall and the inner loop at least 1.3 times apart in stiffness, a model
    foot mass 50 to 250 g away from the robot's 100 g (lighter or heavier), and the right answer and every usual
    mistake of `command_beyond_wall_mistakes` at least 2 % apart (four times the 0.5 % allowed), so that each
    mistake fails and is named on every draw (ignoring the weight's mismatch included)."""
    while True:
        f_d, k_w, K_in = rng.uniform(2.0, 10.0), rng.uniform(1500.0, 25000.0), rng.uniform(1000.0, 8000.0)
        model_foot_mass = rng.uniform(0.02, 0.35)
        if max(k_w, K_in) < 1.3 * min(k_w, K_in) or abs(model_foot_mass - df.FOOT_MASS) < 0.05:
            continue
        values = [command_beyond_wall(f_d, k_w, K_in, model_foot_mass)]
        values += [value for value, _ in command_beyond_wall_mistakes(f_d, k_w, K_in, model_foot_mass)]
        if all(abs(a - b) >= 0.02 * max(abs(a), abs(b)) for i, a in enumerate(values) for b in values[i + 1:]):
            return float(f_d), float(k_w), float(K_in), float(model_foot_mass)


# -- the hidden tests ---------------------------------------------------------------------------

@exercise.check
def check_force_to_position(force_to_position, rng=None, cases=8):
    """Exercise 1: `cases` random draws (plain floats, see `offset_inputs`) compared with
    `laws.direct_force_offset`, so a missing or wrong-signed derivative, or a hard-coded period, fails
    every draw. The course's law, run by the answer, is refused."""
    rng = exercise.hidden_rng(rng)
    inputs = [offset_inputs(rng) for _ in range(cases)]
    return df.judge_force_to_position(force_to_position, inputs, laws.direct_force_offset, OFFSET_REFUSED)


@exercise.check
def check_direct_force_law(law_class, rng=None, offset=None, cases=2, duration=0.6):
    """Exercise 2: two objects called directly with random numbers (`call_sequences`, dt never 1 ms),
    compared with x_com_previous + laws.direct_force_offset (or + `offset`, the student's
    force_to_position); then `cases` runs with random f_d, wall stiffness and gains."""
    rng = exercise.hidden_rng(rng)
    calls = call_sequences(rng)
    runs = [run_inputs(rng) for _ in range(cases)]
    return df.judge_direct_force_law(law_class, calls, runs, laws.direct_force_offset, df.DEMO_LAW,
                                     offset=offset, duration=duration)


@exercise.check
def check_command_beyond_wall(answer, rng=None, cases=8):
    """Exercise 3: `answer`, the student's command_beyond_wall(f_d, k_w, K_in, model_foot_mass), at `cases`
    random draws (`prediction_inputs`) compared with the closed form within 0.5 %, each usual mistake named;
    running the course's simulation (or this key) is refused."""
    rng = exercise.hidden_rng(rng)
    inputs = [prediction_inputs(rng) for _ in range(cases)]
    refused = {**df.SIMULATION, "the course's answer key (course_lib.keys.direct_force.command_beyond_wall)":
               command_beyond_wall}
    return df.judge_command_beyond_wall(answer, inputs, prediction, refused, 5e-3,
                                        ", expected {expected:.6g} m",
                                        "split it as (x - x_wall) + (x_com - x): what holds each part at the "
                                        "steady state? Balance the forces on the foot, its weight and the inner "
                                        "loop's gravity term included.")


@exercise.check
def check_inner_loop_question(answer, rng=None):
    """Exercise 4: 1 point or 0, from INNER_LOOP_QUESTION (the message never names the right letter)."""
    return exercise.choice(answer, df.EXERCISE_4_OPTIONS, key=INNER_LOOP_QUESTION, points=1, hint=INNER_LOOP_HINT)
