"""Assignment 07's hidden tests: random cases, the reference law and the wrong variants built from
it, judged by the same judges as the visible self-checks (`course_lib.monopod.judges`).

Each `check_<exercise>(answer, rng=None)` draws its cases from `exercise.hidden_rng(rng)` and refuses
the course's public code (`monopod.COURSE_CODE`) and the references of reference.py.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ... import exercise, monopod
from . import reference as ref

NAN = float("nan")

#: What the hidden tests refuse as an answer: the course's code and the reference answers.
REFUSED = {**monopod.COURSE_CODE,
           **{f"course_lib.keys.monopod.{f.__qualname__}": f
              for f in (ref.hop_phase, ref.passive_leg_force, ref.hopper, ref.GroundForcePI, ref.MeasuredForcePI,
                        ref.LegImpedance, ref.ground_force_pi_outputs, ref.measured_force_pi_outputs,
                        ref.leg_impedance_outputs)}}


@exercise.check
def check_hop_phase(hop_phase, rng=None, points=1.0):
    """15 random situations (5 in flight, 5 shortening, 4 lengthening, leg_velocity = 0): `points` times
    the share labelled right."""
    rng = exercise.hidden_rng(rng)
    situations = ([(False, float(v)) for v in rng.uniform(-2.0, 2.0, 5)]
                  + [(True, -float(v)) for v in rng.uniform(0.01, 2.0, 5)]
                  + [(True, float(v)) for v in rng.uniform(0.01, 2.0, 4)] + [(True, 0.0)])
    return monopod.judge_hop_phase(hop_phase, situations, ref.hop_phase, REFUSED, points=points)


@exercise.check
def check_passive_leg_force(passive_leg_force, rng=None):
    """12 random calls (every phase, both signs in flight, touchdown while lengthening) at a random k and
    thrust, then a hopper built from it hops as high as the reference one."""
    rng = exercise.hidden_rng(rng)
    k, thrust = float(rng.uniform(100.0, 170.0)), float(rng.uniform(0.02, 0.05))
    cases = []
    for n in range(12):
        in_contact, sign = (False, True, True)[n % 3], (-1.0) ** (n // 3)
        cases.append(((in_contact, float(rng.uniform(-0.15, 0.05)), sign * float(rng.uniform(0.05, 1.5))),
                      k, thrust))

    def law(in_contact, leg_length, leg_velocity, k, thrust):
        state = SimpleNamespace(in_contact=in_contact, leg_length=leg_length, leg_velocity=leg_velocity)
        return ref.passive_leg_force(state, k, thrust)
    monopod.judge_passive_leg_force(passive_leg_force, cases, law, REFUSED, hop=(k, thrust, ref.hopper(k, thrust)))


@exercise.check
def check_thrust_for_apex(thrust_for_apex, rng=None):
    """A random k in 120-180 N/m and apex in 0.42-0.50 m (the answer searches with hops of its own, each
    case costs a dozen of them: one case tells a wrong search as well as two)."""
    rng = exercise.hidden_rng(rng)
    monopod.judge_thrust_for_apex(thrust_for_apex, [(float(rng.uniform(120.0, 180.0)),
                                                      float(rng.uniform(0.42, 0.50))) for _ in range(1)])


@exercise.check
def check_soft_hop(soft_hop, rng=None):
    """A random bound in 26-34 N."""
    monopod.judge_soft_hop(soft_hop, float(exercise.hidden_rng(rng).uniform(26.0, 34.0)))


def _pi_parameters(rng):
    """Random (f_d, K_p, K_i, k, period) of a direct call: periods other than 1 ms."""
    return (float(rng.uniform(3.0, 9.0)), float(rng.uniform(0.2, 0.9)), float(rng.uniform(20.0, 300.0)),
            float(rng.uniform(80.0, 200.0)), float(rng.choice([0.002, 0.004, 0.005])))


def _pi_cases(rng, draw_steps):
    """(foot_mass, first, second, closed) of a PI loop's hidden test: a model 25-60 % heavier in the foot
    than the robot, two random direct calls ((params, `draw_steps(rng)`)) and random f_d at 1 kHz and
    500 Hz."""
    foot_mass = monopod.LEG_FOOT_MASS * float(rng.uniform(1.25, 1.6))
    runs = []
    for _ in range(2):
        params = _pi_parameters(rng)
        runs.append((params, draw_steps(rng)))
    closed = [(float(rng.uniform(3.0, 9.0)), 1000.0), (float(rng.uniform(3.0, 9.0)), 500.0)]
    return foot_mass, runs[0], runs[1], closed


LEG = monopod.LEG_FOOT_MASS   # kg, the robot's foot (not the model's)


def _both_orders(outputs, args, message):
    """A wrong variant's forces, the integral updated before and after its use: [(forces, message)]."""
    return [(outputs(*args, update_first=order), message) for order in (True, False)]


def _ground_variants(foot_mass):
    """The typical mistakes of the estimate loop (a), as the forces they give at these inputs."""
    def variants(steps, params):
        f_d, K_p, K_i, k, period = params
        lengths, out = [x for x, _ in steps], []
        for args, message in [((LEG, f_d, K_p, K_i, k, period), monopod.PI_FOOT_HINT),
                              ((foot_mass, f_d, K_p, K_i, k, 0.001), monopod.PI_PERIOD_HINT),
                              ((foot_mass, f_d, 0.5, 50.0, k, period), "use the gains self.K_p and self.K_i"),
                              ((foot_mass, f_d, K_p, K_i, 120.0, period), "use the spring constant self.k"),
                              ((foot_mass, f_d, -K_p, -K_i, k, period), monopod.PI_SIGN_HINT)]:
            out += _both_orders(ref.ground_force_pi_outputs, (lengths, *args), message)
        return out
    return variants


def _measured_steps(rng):
    """Random (leg_length, ground_force) calls: the foot in the air (0 N) for a few, then on the ground,
    with forces the estimate never gives."""
    forces = np.concatenate([np.zeros(int(rng.integers(2, 4))), rng.uniform(1.0, 12.0, 7)])
    return [(float(x), float(f)) for x, f in zip(rng.uniform(-0.06, 0.01, len(forces)), forces)]


def _measured_variants(foot_mass):
    """The typical mistakes of the measured-force loop (b), as the forces they give at these inputs."""
    def variants(steps, params):
        f_d, K_p, K_i, k, period = params
        lengths, forces = [x for x, _ in steps], np.array([f for _, f in steps])
        out = _both_orders(ref.ground_force_pi_outputs, (lengths, foot_mass, *params), monopod.MEASURED_ESTIMATE_HINT)
        out += _both_orders(ref.ground_force_pi_outputs, (lengths, LEG, *params), monopod.MEASURED_ESTIMATE_HINT)
        for m in (foot_mass, LEG):
            out += _both_orders(ref.measured_force_pi_outputs, (lengths, forces + m * monopod.G, *params),
                                monopod.MEASURED_FOOT_HINT)
        for args, message in [((-forces, *params), monopod.MEASURED_SIGN_HINT),
                              ((forces, f_d, -K_p, -K_i, k, period),
                               "the error is e = f_d - state.ground_force (f_d minus the measurement)"),
                              ((forces, f_d, K_p, K_i, k, 0.001), monopod.PI_PERIOD_HINT),
                              ((forces, f_d, 0.5, 50.0, k, period), "use the gains self.K_p and self.K_i"),
                              ((forces, f_d, K_p, K_i, 120.0, period), "use the spring constant self.k")]:
            out += _both_orders(ref.measured_force_pi_outputs, (lengths, *args), message)
        return out
    return variants


#: Each force loop's reference class, random direct calls and wrong variants.
LOOPS = {"GroundForcePI": (ref.GroundForcePI, lambda rng: [(float(x), NAN) for x in rng.uniform(-0.06, 0.01, 10)],
                           _ground_variants),
         "MeasuredForcePI": (ref.MeasuredForcePI, _measured_steps, _measured_variants)}


def _check_force_pi(answer, loop, rng):
    """The hidden test of the force loop `loop` (see LOOPS): random cases (`_pi_cases`), the reference
    class's forces (the integral updated before or after its use) and its wrong variants."""
    reference, draw_steps, variants = LOOPS[loop]
    cases = _pi_cases(exercise.hidden_rng(rng), draw_steps)
    foot_mass = cases[0]
    law = monopod.pi_law(lambda steps, params, update_first: ref.leg_forces(
        reference(*params, update_first=update_first), steps, foot_mass), variants(foot_mass))
    monopod.judge_force_pi(answer, loop, cases, law, REFUSED)


@exercise.check
def check_ground_force_pi(GroundForcePI, rng=None):
    """The PI loop of exercise 2 (a) with random gains, k, f_d, period, model and leg lengths (NaN
    velocities and force readings), then on the clamped leg at random f_d, 1 kHz and 500 Hz."""
    _check_force_pi(GroundForcePI, "GroundForcePI", rng)


@exercise.check
def check_measured_force_pi(MeasuredForcePI, rng=None):
    """The PI loop of exercise 2 (b) with random gains, k, f_d, period, model and a random sequence of
    leg lengths and ground forces, on the clamped leg at random f_d (1 kHz and 500 Hz), and with the
    foot pulled up by LIFT = 8 N."""
    _check_force_pi(MeasuredForcePI, "MeasuredForcePI", rng)


@exercise.check
def check_tuned_pi_gains(tuned_pi_gains, rng=None):
    """The course's reference loop with these gains on the clamped leg with a 0.2 kg foot
    (monopod.HEAVY_FOOT_MASS), a random f_d in 4-8 N: settles within ±2 % by 0.085 s, overshoots at most 3 %
    after 10 ms. (Issue 25: the 0.1 kg foot's gains were labelled "good" in a plot above the exercise.)"""
    rng = exercise.hidden_rng(rng)
    monopod.judge_tuned_pi_gains(tuned_pi_gains, float(rng.uniform(4.0, 8.0)), reference=ref.GroundForcePI)


@exercise.check
def check_leg_impedance(LegImpedance, rng=None):
    """(a) Two controllers with random k, b and period, called in turn on random leg lengths, A reset
    half-way."""
    rng = exercise.hidden_rng(rng)
    parameters = {name: (float(rng.uniform(60.0, 200.0)), float(rng.uniform(1.0, 10.0)),
                         float(rng.choice([0.002, 0.004, 0.005]))) for name in "AB"}
    first, second, again = ([float(x) for x in rng.uniform(-0.15, 0.05, 6)] for _ in range(3))
    script = [step for pair in zip(first, second) for step in (("A", pair[0]), ("B", pair[1]))]
    script += [("reset A", again[0])] + [("A", x) for x in again[1:]]
    monopod.judge_leg_impedance(LegImpedance, parameters, script,
                                lambda lengths, k, b, period: float(ref.leg_impedance_outputs(lengths, k, b,
                                                                                              period)[-1]),
                                REFUSED)


@exercise.check
def check_leg_stiffness(LegImpedance, rng=None):
    """(b) A random k in 80-200 N/m, b = 0."""
    monopod.judge_leg_stiffness(LegImpedance, float(exercise.hidden_rng(rng).uniform(80.0, 200.0)), REFUSED)


@exercise.check
def check_leg_damping(LegImpedance, rng=None):
    """(c) A random k in 80-200 N/m, b in 3-8 N·s/m."""
    rng = exercise.hidden_rng(rng)
    k, b = float(rng.uniform(80.0, 200.0)), float(rng.uniform(3.0, 8.0))
    monopod.judge_leg_damping(LegImpedance, k, b, REFUSED)
