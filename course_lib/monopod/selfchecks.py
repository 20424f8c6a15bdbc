"""Assignment 07's visible self-checks: the lesson's fixed inputs, the law's values there, and the
messages of the typical mistakes at those inputs; each calls its judge (judges.py).

The hidden tests (`course_lib.keys.monopod`) call the same judges with random inputs and the
reference law, and refuse the course's code of `COURSE_CODE` plus their own.

    check_hop_phase, check_passive_leg_force, check_thrust_for_apex, check_soft_hop    exercise 1
    check_ground_force_pi, check_measured_force_pi, check_tuned_pi_gains             exercise 2
    check_leg_impedance, check_leg_stiffness, check_leg_damping                      exercise 3
"""

from __future__ import annotations

import numpy as np

from .. import exercise
from . import judges
from .calls import NAN, pi_law
from .scenes import PassiveHopper, passive_controller, sensor_spring_damper

#: The course's own code a student must not hand in as an answer, by the name a message gives it.
COURSE_CODE = {f"course_lib.monopod.{f.__qualname__}": f
               for f in (PassiveHopper, passive_controller, sensor_spring_damper)}

# Exercise 1 (a): the situations the table of section 2 states outright.
PHASE_EXAMPLES = [((False, -0.5), "flight"), ((False, 0.5), "flight"), ((True, -0.5), "compression"),
                  ((True, 0.5), "thrust"), ((True, 0.0), "thrust")]

# Exercise 1 (b): (state, k, thrust, expected u): the lesson's spring in each phase.
PASSIVE_EXAMPLES = [((False, 0.03, 0.2), 120.0, 0.04, -3.6), ((True, -0.1, -0.3), 120.0, 0.04, 12.0),
                    ((True, -0.1, 0.3), 120.0, 0.04, 16.8)]

# Exercise 2 (a): f_d = 6 N, K_p = 0.5, K_i = 50 1/s, k = 120 N/m, period 2 ms, a model whose foot is
# 0.12 kg (the robot's is 0.1 kg), and these leg lengths (m) -> leg forces (N).
PI_EXAMPLE = dict(f_d=6.0, K_p=0.5, K_i=50.0, k=120.0, period=0.002, foot_mass=0.12)
PI_EXAMPLE_LENGTHS = [0.0, -0.01, -0.02, -0.025, -0.03]
PI_EXAMPLE_FORCES = [2.89368, 2.119752, 3.8570208, 3.92496432, 4.52077613]
PI_EXAMPLE_FORCES_LATE = [2.4114, 2.28798, 3.67083, 4.012887, 4.4970555]   # the integral updated after its use
PI_FOOT_HINT = "the foot weight is the model's: model.params.foot_mass * G, not the real robot's"
PI_PERIOD_HINT = "the integral grows by e * self.period, not by e * 1 ms"
PI_SIGN_HINT = "the error is e = f_d - estimate (f_d minus the estimate)"
PI_EXAMPLE_MISTAKES = {PI_FOOT_HINT: [3.0114, 2.18646, 3.962184, 4.0200036, 4.6309934],   # what they give
                       PI_PERIOD_HINT: [2.65254, 1.974783, 3.5960623, 3.7167596, 4.281713],
                       PI_SIGN_HINT: [-2.89368, -3.192168, -2.8229088, -3.0428501, -3.2793857]}

# Exercise 2 (b): the same law closed on the measured ground force, with PI_EXAMPLE's gains, period and
# model, PI_EXAMPLE_LENGTHS, and these ground forces (N): the foot landing, then pressing.
MEASURED_EXAMPLE_GROUND_FORCES = [0.0, 0.0, 3.0, 5.5, 6.4]
MEASURED_EXAMPLE_FORCES = [3.6, 5.4, 5.4, 4.8, 4.91]
MEASURED_EXAMPLE_FORCES_LATE = [3.0, 4.8, 5.1, 4.75, 4.95]   # the integral updated after its use
MEASURED_ESTIMATE_HINT = ("this is the estimate loop of (a): here the error is e = f_d - state.ground_force, the "
                          "force the sensor measures, not k (neutral - leg_length) + foot weight")
MEASURED_FOOT_HINT = ("the sensor measures the whole ground force, the foot's weight included: e = f_d - "
                      "state.ground_force, with no foot weight added")
MEASURED_SIGN_HINT = ("state.F[0] is the force on the ground in the world frame, negative while the foot presses: "
                      "use state.ground_force (= -state.F[0])")
MEASURED_EXAMPLE_MISTAKES = {MEASURED_ESTIMATE_HINT: PI_EXAMPLE_FORCES,   # what they give
                             MEASURED_FOOT_HINT: [2.89368, 4.57596, 4.45824, 3.74052, 3.7328],
                             MEASURED_SIGN_HINT: [3.6, 5.4, 9.0, 12.0, 14.29],
                             PI_PERIOD_HINT: [3.3, 4.8, 4.65, 4.025, 4.155]}

# Exercise 3 (a): two spring-dampers called in turn, A (k = 120 N/m, b = 5 N·s/m, 2 ms) and B (k = 80 N/m,
# b = 3 N·s/m, 4 ms), then A again after reset(): (controller, leg_length, expected u).
IMPEDANCE_EXAMPLE = [("A", -0.05, 6.0), ("B", 0.01, -0.8), ("A", -0.051, 8.62), ("B", 0.012, -2.46),
                     ("A", -0.051, 6.12), ("reset A", -0.04, 4.8), ("A", -0.041, 7.42)]
IMPEDANCE_PARAMETERS = {"A": (120.0, 5.0, 0.002), "B": (80.0, 3.0, 0.004)}


def _table(entries):
    """A law known only at the examples' inputs: `entries` [(inputs, value)] -> law(*inputs)."""
    known = dict(entries)
    return lambda *inputs: known[inputs]


@exercise.check
def check_hop_phase(hop_phase):
    """`hop_phase(in_contact, leg_velocity)` names the phase as the table does, in the table's own cases
    (flight both ways, compression, thrust, and leg_velocity = 0 counts as thrust); wrong ones fail
    (printed only under autograde)."""
    return judges.judge_hop_phase(hop_phase, [s for s, _ in PHASE_EXAMPLES], _table(PHASE_EXAMPLES), COURSE_CODE)


@exercise.check
def check_passive_leg_force(passive_leg_force):
    """`passive_leg_force(state, k, thrust)` is the law u = -k (leg_length - neutral) in each phase."""
    law = _table([((*state, k, thrust), u) for state, k, thrust, u in PASSIVE_EXAMPLES])
    judges.judge_passive_leg_force(passive_leg_force, [case[:3] for case in PASSIVE_EXAMPLES], law, COURSE_CODE)


@exercise.check
def check_thrust_for_apex(thrust_for_apex):
    """The course's hopper with `thrust_for_apex(0.45, 120)` reaches 0.45 m within 1 cm."""
    judges.judge_thrust_for_apex(thrust_for_apex, [(120.0, 0.45)])


@exercise.check
def check_soft_hop(soft_hop):
    """The course's hopper with `soft_hop(30)` = (k, thrust) still hops and lands with at most 30 N."""
    judges.judge_soft_hop(soft_hop, 30.0)


def _example_loop(steps, outputs, mistakes):
    """The cases and the law of a PI loop's self-check: PI_EXAMPLE's model and parameters with `steps`,
    twice (twins: the same numbers are expected), and 6 N at 1 kHz."""
    p = PI_EXAMPLE
    first = ((p["f_d"], p["K_p"], p["K_i"], p["k"], p["period"]), steps)
    law = pi_law(lambda steps, params, update_first: np.asarray(outputs[0 if update_first else 1]),
                       lambda steps, params: [(np.asarray(forces), hint) for hint, forces in mistakes.items()])
    return (p["foot_mass"], first, first, [(6.0, 1000.0)]), law


@exercise.check
def check_ground_force_pi(GroundForcePI):
    """The PI loop of exercise 2 (a), called directly with PI_EXAMPLE_LENGTHS (NaN velocities and force
    readings), a model whose foot mass is not the robot's and a period of 2 ms: alone, in turn with a
    second controller and after reset(), against the law (either order of the integral's update). Then
    on the clamped leg: the steady ground force within 2 % of 6 N at 1 kHz."""
    cases, law = _example_loop([(x, NAN) for x in PI_EXAMPLE_LENGTHS],
                               (PI_EXAMPLE_FORCES, PI_EXAMPLE_FORCES_LATE), PI_EXAMPLE_MISTAKES)
    judges.judge_force_pi(GroundForcePI, "GroundForcePI", cases, law, COURSE_CODE)


@exercise.check
def check_measured_force_pi(MeasuredForcePI):
    """The PI loop of exercise 2 (b), closed on the measured `state.ground_force`: called directly as in
    (a) with the ground forces MEASURED_EXAMPLE_GROUND_FORCES (F = -ground_force), then on the clamped
    leg at 6 N, and with the foot pulled up by LIFT = 8 N back on the ground with 6 N."""
    cases, law = _example_loop(list(zip(PI_EXAMPLE_LENGTHS, MEASURED_EXAMPLE_GROUND_FORCES)),
                               (MEASURED_EXAMPLE_FORCES, MEASURED_EXAMPLE_FORCES_LATE), MEASURED_EXAMPLE_MISTAKES)
    judges.judge_force_pi(MeasuredForcePI, "MeasuredForcePI", cases, law, COURSE_CODE)


@exercise.check
def check_tuned_pi_gains(tuned_pi_gains, loop=None):
    """Gains {"K_p", "K_i"} in range, and (printed only) how `loop`, the student's own GroundForcePI,
    does with them for f_d = 6 N on the clamped leg with the heavier foot (HEAVY_FOOT_MASS); the hidden
    test runs the course's reference loop there."""
    judges.judge_tuned_pi_gains(tuned_pi_gains, loop=loop)


@exercise.check
def check_leg_impedance(LegImpedance):
    """(a) Two controllers A and B called in turn, A reset half-way (IMPEDANCE_EXAMPLE), against the
    spring-damper u = -k leg_length - b v with v by backward difference."""
    history, known = {"A": [], "B": []}, {}
    for step, leg_length, u in IMPEDANCE_EXAMPLE:
        name = step.split()[-1]
        history[name] = [] if step.startswith("reset") else history[name]
        history[name].append(leg_length)
        known[(tuple(history[name]), *IMPEDANCE_PARAMETERS[name])] = u
    judges.judge_leg_impedance(LegImpedance, IMPEDANCE_PARAMETERS, [step[:2] for step in IMPEDANCE_EXAMPLE],
                               lambda lengths, k, b, period: known[(tuple(lengths), k, b, period)], COURSE_CODE)


@exercise.check
def check_leg_stiffness(LegImpedance):
    """(b) At 500 Hz with k = 120 N/m, b = 0, the leg shows k within 5 %."""
    judges.judge_leg_stiffness(LegImpedance, 120.0, COURSE_CODE)


@exercise.check
def check_leg_damping(LegImpedance):
    """(c) At 500 Hz with k = 120 N/m, b = 5 N·s/m, the leg shows b within 15 %."""
    judges.judge_leg_damping(LegImpedance, 120.0, 5.0, COURSE_CODE)
