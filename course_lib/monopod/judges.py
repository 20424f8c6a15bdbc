"""Assignment 07's judges: each takes an answer, the cases to try, the law to compare with and the
course's code to refuse, and does the judging and the messages.

The visible self-checks (selfchecks.py) call them with the lesson's fixed inputs and the law's values
there; the hidden tests (`course_lib.keys.monopod`) with random cases and the reference law.

    judge_hop_phase(hop_phase, situations, law, refused, points=None)
    judge_passive_leg_force(passive_leg_force, cases, law, refused, hop=None)
    judge_thrust_for_apex(thrust_for_apex, cases), judge_soft_hop(soft_hop, bound)
    judge_force_pi(answer, loop, cases, law, refused)           both force loops of exercise 2 (LOOPS)
    judge_tuned_pi_gains(tuned_pi_gains, f_d=6.0, reference=None, loop=None, foot_mass=HEAVY_FOOT_MASS)
    judge_leg_impedance(LegImpedance, parameters, script, law, refused)
    judge_leg_stiffness(LegImpedance, k, refused), judge_leg_damping(LegImpedance, k, b, refused)
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from .. import checks, exercise
from .scenes import (HEAVY_FOOT_MASS, LIFT, PHASES, TUNE_SETTLE_BY, apparent_impedance, clamped_leg, run_force_control, run_hop, run_impedance,
                     run_lifted, settling_report, standing_leg, LEG_FOOT_MASS)
from .calls import LOOPS, leg_state, pi_direct_calls, scalar

TASK = "This exercise asks you to write it yourself."


def between(name, value, low, high, unit="", hint=""):
    """`value` is one finite number with low <= value <= high (returned as a float); else the check
    fails naming both."""
    unit, hint = (f" {unit}" if unit else ""), (f" Hint: {hint}" if hint else "")
    try:
        array = None if value is None or isinstance(value, (str, bytes, dict)) else np.asarray(value, dtype=float)
        number = float(array.reshape(())) if array is not None and array.size == 1 else None
    except (TypeError, ValueError):
        number = None
    if number is None:
        exercise.fail(f"{name}: expected one number between {low:g} and {high:g}{unit}, got "
                      f"{checks._a(type(value).__name__)} ({value!r:.60}).{hint}")
    if not (math.isfinite(number) and low <= number <= high):
        exercise.fail(f"{name}: expected a value between {low:g} and {high:g}{unit}, got {number:.6g}.{hint}")
    return number


def situation(in_contact, leg_velocity):
    """How a message names a call of hop_phase."""
    return f"hop_phase(in_contact={in_contact}, leg_velocity={leg_velocity:+.3f})"


# Exercise 1 ------------------------------------------------------------------------------------
@exercise.check
def judge_hop_phase(hop_phase, situations, law, refused, points=None):
    """`hop_phase(*situation)` against `law(*situation)` for each of `situations` ((in_contact, leg_velocity)).
    Without `points` (the self-check) wrong ones fail (printed only under autograde); with `points` the
    share labelled right earns them. Labels compare with `checks.normalize` ("Flight" is "flight")."""
    exercise.refuse("hop_phase", hop_phase, refused, TASK)
    if points is None:
        problems = []
        for args in situations:
            got, label = checks.call(hop_phase, *args, name="hop_phase"), law(*args)
            if not isinstance(got, str) or checks.normalize(got) not in PHASES:
                problems.append(f"{situation(*args)} gave {got!r:.40}, not one of {', '.join(map(repr, PHASES))}")
            elif checks.normalize(got) != label:
                problems.append(f"{situation(*args)} gave {got!r}, the table says {label!r}")
        if problems:
            exercise.complain("; ".join(problems) + ". Hint: flight whenever the foot is off the ground; on the "
                              "ground, compression while leg_velocity < 0 and thrust while leg_velocity >= 0.")
        else:
            print(f"The {len(situations)} situations the table states get their phases; the hidden test "
                  "asks for 15 random ones.")
        return None
    names = []
    for number, s in enumerate(situations, 1):   # one item per call, also when two random velocities
        name = situation(*s)                     # print alike (3 decimals): else they would count once
        names.append(name if name not in names else f"{name} (call {number})")
    key = {name: law(*s) for name, s in zip(names, situations)}
    answers = {name: checks.call(hop_phase, *s, name="hop_phase") for name, s in zip(names, situations)}
    return checks.check_labels(answers, key, PHASES, points=points, what="situation")


@exercise.check
def judge_passive_leg_force(passive_leg_force, cases, law, refused, hop=None):
    """`passive_leg_force(state, k, thrust)` for each case ((in_contact, leg_length, leg_velocity), k, thrust)
    against `law(in_contact, leg_length, leg_velocity, k, thrust)`; with `hop` = (k, thrust, reference
    controller) also a hopper built from it hops as high as the reference one."""
    exercise.refuse("passive_leg_force", passive_leg_force, refused, TASK)
    for (in_contact, leg_length, leg_velocity), k, thrust in cases:
        state = SimpleNamespace(t=0.0, in_contact=in_contact, leg_length=leg_length, leg_velocity=leg_velocity)
        got = checks.call(passive_leg_force, state, k, thrust, name="passive_leg_force")
        checks.check_array(
            f"passive_leg_force(state with in_contact={in_contact}, leg_length={leg_length:.4f} m, "
            f"leg_velocity={leg_velocity:+.3f} m/s; k={k:.2f} N/m, thrust={thrust:.4f} m)", got,
            law(in_contact, leg_length, leg_velocity, k, thrust),
            rtol=1e-6, atol=1e-9, hint="u = -k (leg_length - neutral); neutral is thrust only in the thrust "
                                       "phase (foot on the ground, leg lengthening), else 0.")
    if hop is None:
        return
    k, thrust, reference = hop

    def mine(state, model):
        return np.array([float(passive_leg_force(state, k, thrust))])
    label = f"your hopper (k = {k:.2f} N/m, thrust = {thrust:.4f} m)"
    apex = exercise.simulated(label, run_hop, controller=mine)[1]["apex"]
    checks.check_array(f"apex hip height of {label}, m", apex, run_hop(controller=reference)[1]["apex"],
                       rtol=0.0, atol=0.01, hint="it should hop like the reference hopper of section 2.")


@exercise.check
def judge_thrust_for_apex(thrust_for_apex, cases):
    """The course's hopper with `thrust_for_apex(apex, k)` reaches `apex` within 1 cm, for each (k, apex)."""
    for k, apex in cases:
        where = f"thrust_for_apex({apex:.3f}, {k:.1f})"
        thrust = between(where, checks.call(thrust_for_apex, apex, k, name="thrust_for_apex"), 0.0, 0.2, "m",
                         hint="a thrust is a few centimetres, and the leg's stroke is 0.2 m.")
        reached = run_hop(k, thrust)[1]["apex"]
        checks.check_array(f"apex with k = {k:.1f} N/m and your thrust of {thrust:.4f} m (wanted {apex:.3f} m), m",
                           reached, apex, rtol=0.0, atol=0.01,
                           hint="search the thrust with monopod.run_hop until the apex is within 1 cm.")
        print(f"{where} = {thrust:.4f} m: the hopper reaches {reached:.3f} m")


@exercise.check
def judge_soft_hop(soft_hop, bound):
    """The course's hopper with `soft_hop(bound)` = (k, thrust) still hops (flight share >= 0.05) and
    lands with at most `bound` N."""
    answer = checks.call(soft_hop, bound, name="soft_hop")
    if not (isinstance(answer, (tuple, list, np.ndarray)) and len(answer) == 2):
        exercise.fail(f"soft_hop({bound:.2f}) should return two numbers (k, thrust), got "
                      f"{checks._a(type(answer).__name__)}.")
    k = between(f"the k of soft_hop({bound:.2f})", answer[0], 20.0, 400.0, "N/m")
    thrust = between(f"the thrust of soft_hop({bound:.2f})", answer[1], 0.0, 0.2, "m")
    metrics = run_hop(k, thrust)[1]
    where = f"with k = {k:.1f} N/m, thrust = {thrust:.4f} m (bound {bound:.2f} N)"
    between(f"flight share {where}", metrics["flight_share"], 0.05, 1.0,
            hint="the robot must still leave the ground: a little more thrust.")
    between(f"peak landing force {where}", metrics["landing_force"], 0.0, bound, "N",
            hint="soft landings need a soft leg and just enough thrust to leave the ground.")
    print(f"hops with a landing force of {metrics['landing_force']:.1f} N (bound {bound:.1f} N), "
          f"flight share {metrics['flight_share']:.2f}")


# Exercise 2 ------------------------------------------------------------------------------------
@exercise.check
def judge_force_pi(answer, loop, cases, law, refused):
    """A PI force loop of exercise 2, `loop` "GroundForcePI" (a) or "MeasuredForcePI" (b) (see LOOPS).

    `cases`: (foot_mass, first, second, closed): a model with that foot mass, two direct calls
    (params (f_d, K_p, K_i, k, period), steps [(leg_length, ground_force)]) made alone, in turn and after
    reset(), and the closed loops' [(f_d, rate)] on the clamped leg (steady force within 2 %). `law`:
    `outputs(steps, params, update_first)` (the forces it commands, the integral updated before or
    after its use: both accepted) and `variants(steps, params)` ([(forces, message)] of typical
    mistakes, see `exercise.diagnose`). Loop (b) is also run with the foot pulled up by LIFT."""
    spec = LOOPS[loop]
    exercise.refuse(loop, answer, refused, TASK)
    foot_mass, first, second, closed = cases
    model = clamped_leg().internal_model(foot_mass=foot_mass)
    pi_direct_calls(answer, loop, spec, law, model, foot_mass, first, second)
    for f_d, rate in closed:
        label = (f"{loop}(f_d={f_d:.3f}, K_p=0.5, K_i=50, k=120, period={1 / rate:g}) on the clamped leg "
                 f"at {rate:.0f} Hz")
        controller = checks.call(answer, f_d, 0.5, 50.0, 120.0, 1.0 / rate, name=loop)
        run = exercise.simulated(label, run_force_control, controller, 1.0, rate)
        checks.check_array(f"steady ground force of {label}, N", -run.steady("F")[0], f_d, rtol=0.02,
                           hint=spec.closed_hint)
    if not spec.lifted:
        return
    label = (f"{loop}(f_d=6, K_p=0.5, K_i=50, k=120, period=0.001) on the clamped leg with its foot "
             f"pulled up by {LIFT:g} N")
    run = exercise.simulated(label, run_lifted, checks.call(answer, 6.0, 0.5, 50.0, 120.0, 0.001, name=loop))
    checks.check_array(f"steady ground force of {label}, N", -run.steady("F")[0], 6.0, rtol=0.02,
                       hint="the loop must read the measured force: an estimate from the spring says 6 N while "
                            "the foot hangs in the air.")
    print(f"{label}: back on the ground with {-run.steady('F')[0]:.3f} N")


def settling(run, settle_by=TUNE_SETTLE_BY):
    """(lowest and highest ground force after `settle_by` s, peak after 10 ms) of a force run, N."""
    force, late, settled = -run.F[:, 0], run.t >= settle_by, run.t >= 0.01
    return float(force[late].min()), float(force[late].max()), float(force[settled].max())


@exercise.check
def judge_tuned_pi_gains(tuned_pi_gains, f_d=6.0, reference=None, loop=None, foot_mass=HEAVY_FOOT_MASS):
    """Exercise 2 (c): gains {"K_p", "K_i"} in range for the clamped leg with a foot of `foot_mass` kg (the
    controller's model knows it). With `reference` (a PI class, the hidden test) its loop settles for `f_d`
    within ±2 % by TUNE_SETTLE_BY s and overshoots at most 3 % after 10 ms; without, only (printed) how
    `loop`, the student's own GroundForcePI, does for f_d = 6 N on that leg."""
    gains = checks.call(tuned_pi_gains, name="tuned_pi_gains")
    if not isinstance(gains, dict) or not {"K_p", "K_i"} <= set(gains):
        exercise.fail(f"tuned_pi_gains() should return a dict {{'K_p': ..., 'K_i': ...}}, got {gains!r:.80}.")
    K_p = between("K_p", gains["K_p"], 0.0, 5.0)
    K_i = between("K_i", gains["K_i"], 0.0, 5000.0, "1/s")
    leg = f"the clamped leg with a {foot_mass:g} kg foot"
    if reference is None:
        if loop is not None:
            try:
                run = exercise.simulated(f"your GroundForcePI on {leg}", run_force_control, checks.call(
                    loop, 6.0, K_p, K_i, name="GroundForcePI"), 0.5, foot_mass=foot_mass)
                print(f"your GroundForcePI with these gains on {leg}: {settling_report(run, 6.0)}")
            except AssertionError as error:
                print(f"(your GroundForcePI could not be run with these gains: {error})")
        print(f"The hidden test runs the course's reference loop with your gains on {leg}, for a random f_d.")
        return
    run = exercise.simulated(f"the reference loop with K_p = {K_p:g}, K_i = {K_i:g} on {leg}", run_force_control,
                             reference(f_d, K_p, K_i), 0.5, foot_mass=foot_mass)
    low, high, peak = settling(run)
    where = f"for f_d = {f_d:.3f} N with K_p = {K_p:g}, K_i = {K_i:g} 1/s on {leg}"
    after = f"after {TUNE_SETTLE_BY:g} s"
    between(f"lowest ground force {after} {where}", low, 0.98 * f_d, 1.02 * f_d, "N", hint="too slow: more K_i.")
    between(f"highest ground force {after} {where}", high, 0.98 * f_d, 1.02 * f_d, "N",
            hint="still ringing: less K_i, or K_p further below 1.")
    between(f"peak ground force after 10 ms {where}", peak, 0.0, 1.03 * f_d, "N", hint="it overshoots: less K_i.")
    print(settling_report(run, f_d))


# Exercise 3 ------------------------------------------------------------------------------------
def _impedance_controller(LegImpedance, k, b, period):
    controller = checks.call(LegImpedance, k, b, period, name="LegImpedance")
    if not callable(getattr(controller, "reset", None)):
        exercise.fail("LegImpedance has no reset() method: simulate() calls it before every run.")
    checks.call(controller.reset, name="LegImpedance.reset")
    return controller


@exercise.check
def judge_leg_impedance(LegImpedance, parameters, script, law, refused):
    """(a) The law, called directly: a controller per name of `parameters` ({name: (k, b, period)}), called
    as `script` says ([(step, leg_length)], step "A" or "reset A": reset first), with NaN velocities and the
    model of a robot whose foot mass differs, against `law(leg lengths since reset, k, b, period)`, the
    force of the last call."""
    exercise.refuse("LegImpedance", LegImpedance, refused, TASK)
    model = standing_leg().internal_model(foot_mass=1.3 * LEG_FOOT_MASS)
    controllers = {name: _impedance_controller(LegImpedance, *p) for name, p in parameters.items()}
    history, was_reset = {name: [] for name in parameters}, set()
    for n, (step, leg_length) in enumerate(script):
        name = step.split()[-1]
        if step.startswith("reset"):
            checks.call(controllers[name].reset, name="LegImpedance.reset")
            history[name] = []
            was_reset.add(name)
        history[name].append(leg_length)
        k, b, period = parameters[name]
        got = scalar(checks.call(controllers[name], leg_state(n * period, leg_length), model,
                                 name="your LegImpedance"))
        label = (f"LegImpedance(k={k:.4g}, b={b:.4g}, period={period:g}), called in turn with a second one"
                 + (", after reset()" if name in was_reset else "")
                 + f": u for the leg lengths {[round(x, 5) for x in history[name]]} m")
        checks.check_array(label, got, [law(history[name], k, b, period)], rtol=1e-6, atol=1e-9,
                           hint=impedance_hint(got, history[name], k, b, period))
    print("the direct calls give the spring-damper's forces")


def impedance_hint(got, lengths, k, b, period):
    """What a wrong force of LegImpedance most likely comes from (for the failure message)."""
    try:
        value = float(np.ravel(np.asarray(got, dtype=float))[0])
    except (TypeError, ValueError, IndexError):
        return "return np.array([u])."
    if not math.isfinite(value):
        return "state.leg_velocity is NaN in this test: estimate v from the leg lengths."
    L = lengths[-1]
    previous = lengths[-2] if len(lengths) > 1 else None
    v = 0.0 if previous is None else (L - previous) / period
    if previous is not None and math.isclose(value, -k * L - b * (L - previous) / 0.001, rel_tol=1e-6):
        return "divide by the controller's period (self.period), not by MuJoCo's 1 ms time step."
    if previous is not None and math.isclose(value, -k * L + b * v, rel_tol=1e-6):
        return "v = (leg_length - previous leg_length) / period: the current minus the previous one."
    if previous is not None and math.isclose(value, -k * L, rel_tol=1e-6, abs_tol=1e-9):
        return ("the damping term is missing: is the previous leg length overwritten before the difference, or "
                "is it shared between controllers (keep it on the instance)?")
    if previous is None:
        return "v = 0 at the first call (and after reset()), so u = -k leg_length."
    return ("v = (leg_length - previous leg_length) / period, 0 at the first call; each controller keeps its own "
            "previous leg length (self.), and reset() forgets it.")


def _impedance_run(LegImpedance, k, b, label):
    controller = checks.call(LegImpedance, k, b, 1 / 500, name="LegImpedance")
    return apparent_impedance(exercise.simulated(label, run_impedance, controller, k, 500.0))


@exercise.check
def judge_leg_stiffness(LegImpedance, k, refused):
    """(b) In simulation at 500 Hz with b = 0, the leg shows the commanded k within 5 %."""
    exercise.refuse("LegImpedance", LegImpedance, refused, TASK)
    label = f"LegImpedance(k={k:.2f}, b=0, period=0.002) standing at 500 Hz"
    shown = _impedance_run(LegImpedance, k, 0.0, label)
    checks.check_array(f"stiffness the leg of {label} shows, N/m", shown["static_stiffness"], k, rtol=0.05,
                       hint="u = -k * leg_length: the hip should sag by m g / k.")
    print(f"{label}: shows {shown['static_stiffness']:.1f} N/m")


@exercise.check
def judge_leg_damping(LegImpedance, k, b, refused):
    """(c) In simulation at 500 Hz, the leg shows the commanded b within 15 %."""
    exercise.refuse("LegImpedance", LegImpedance, refused, TASK)
    label = f"LegImpedance(k={k:.2f}, b={b:.3f}, period=0.002) standing at 500 Hz"
    shown = _impedance_run(LegImpedance, k, b, label)
    checks.check_array(f"damping the leg of {label} shows, N·s/m", shown["damping"], b, rtol=0.15,
                       hint="v by backward difference over the control period (here 2 ms), with the right sign.")
    print(f"{label}: shows {shown['damping']:.2f} N·s/m")
