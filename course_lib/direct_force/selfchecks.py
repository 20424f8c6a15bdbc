"""Assignment 05's judges and self-checks of Exercises 1 and 2: the law x_e and the outer law.

A judge takes the answer, the cases to try, the law to compare with and what to refuse; the
self-check (`check_<exercise>(answer)`) calls it with the lesson's fixed inputs and the law as
`course_lib.recorded` holds it at those inputs. The hidden tests (`course_lib.keys.direct_force`)
call the same judges with random cases and the law itself.

    judge_force_to_position(force_to_position, cases, law, refused)
    judge_direct_force_law(law_class, calls, runs, law, refused, offset=None, duration=0.6)
    check_force_to_position(force_to_position)                 the lesson's numbers, one more case
    check_direct_force_law(law_class, offset=None, cases=2)    two objects called directly, then runs
"""

from __future__ import annotations

import math

import numpy as np

from .. import checks, exercise, recorded
from .scenes import CONTROL_PERIOD, F_D, GROUND_STIFFNESS, K_P, K_V, CommandPI, demo_law, force, run

#: Exercise 1's self-check: the lesson's numbers, and one case at dt = 2 ms
OFFSET_CASES = [(6.0, 4.0, 3.5, 2e-5, 2e-7, 0.001), (8.0, 9.0, 7.0, 3e-5, 1e-7, 0.002)]
#: Exercise 2's self-check: two objects' (f_d, K_p, K_v, dt), their start commands and measured forces
CALL_SEQUENCES = [((6.0, 2e-5, 2e-7, 0.001), 0.004, [1.0, 2.5, 4.0, 5.5, 6.5, 6.2]),
                  ((8.0, 3e-5, 1e-7, 0.002), 0.003, [2.0, 5.0, 7.0, 9.0, 8.5, 8.0])]
#: the course's worked-example law, which DirectForceLaw must not be, make or run
DEMO_LAW = {"the course's demo law (df.CommandPI)": CommandPI, "the course's demo law (df.demo_law)": demo_law}
OFFSET_HINT = ("x_e = K_p f_e + K_v (f_e - f_e_previous) / dt, with f_e = f_d - f and f_e_previous = f_d - "
               "f_previous; one number, in m.")


def _same(got, expected, rtol=1e-6, atol=1e-12):   # offsets are micrometres: a tight atol
    return checks.agrees(got, expected, rtol, atol)


def _first_number(got):
    """The first number of what came back, for a message (nan if it is no number)."""
    try:
        return float(np.asarray(got, dtype=float).reshape(-1)[0])
    except (TypeError, ValueError, IndexError):
        return math.nan


def offset_variants(got, expected, f_d, f, f_previous, K_p, K_v, dt):
    """(value, message, diagnosis code) of the usual wrong laws x_e at these inputs, for `exercise.expect`."""
    e, e_previous = f_d - f, f_d - f_previous
    proportional, derivative = K_p * e, K_v * (e - e_previous) / dt
    said = f"returned {_first_number(got):.6g} m, expected {expected:.6g} m: "
    return [(value, said + why, code) for value, why, code in [
        (-expected, "the force error has the wrong sign. It is f_e = f_d - f, positive while the robot "
                    "presses less than desired, so x_e pushes it further in.", "force-error-sign"),
        (proportional - derivative, "the derivative has the wrong sign. The backward difference of the "
                                    "error is (f_e - f_e_previous) / dt with f_e_previous = f_d - f_previous.",
         "derivative-sign"),
        (proportional, "the derivative term K_v (f_e - f_e_previous) / dt is missing (or next to nothing: "
                       "the difference is divided by dt, not multiplied).", "derivative-missing"),
        (derivative, "the proportional term K_p f_e is missing.", "proportional-missing"),
        (proportional + K_v * (e - e_previous) / 0.001, f"the derivative was divided by 0.001 s, not by "
                                                       f"dt = {dt!r} s. Use the control period you are given.",
         "derivative-over-1-ms"),
    ]]


@exercise.check
def judge_force_to_position(force_to_position, cases, law, refused):
    """`force_to_position(f_d, f, f_previous, K_p, K_v, dt)` is `law` (x_e = K_p f_e + K_v (f_e -
    f_e,previous) / dt) at every case of `cases` (given as plain floats); a usual mistake is named.
    Refused ({label: object}) if it is, or runs, one of `refused`."""
    exercise.refuse("force_to_position", force_to_position, refused,
                    "Write the law yourself, from f_e = f_d - f and its backward difference.")
    for case in cases:
        f_d, f, f_previous, K_p, K_v, dt = (float(v) for v in case)
        where = (f"force_to_position(f_d={f_d!r}, f={f!r}, f_previous={f_previous!r}, K_p={K_p!r}, "
                 f"K_v={K_v!r}, dt={dt!r})")
        got = checks.call(force_to_position, f_d, f, f_previous, K_p, K_v, dt, name="force_to_position")
        expected = law(f_d, f, f_previous, K_p, K_v, dt)
        exercise.expect(where, got, expected, offset_variants(got, expected, f_d, f, f_previous, K_p, K_v, dt),
                        rtol=1e-6, atol=1e-12, hint=OFFSET_HINT)


@exercise.check
def check_force_to_position(force_to_position):
    """Exercise 1's self-check: the lesson's numbers and one case at dt = 2 ms, against the recording
    of `laws.direct_force_offset` there (no answer key needed)."""
    return judge_force_to_position(force_to_position, OFFSET_CASES, recorded.law("direct_force_offset"), {})


def _one_number(got, name):
    try:
        value = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        value = None
    if value is None or value.size != 1:
        exercise.fail(f"{name} returned {type(got).__name__} {got!r}: expected one number, the new command "
                      "x_com in m.")
    return float(value.reshape(()))


def _make(law_class, calls, refused):
    """The objects of `calls` (reset once), refused if they are the course's."""
    made, names = [], []
    for (f_d, K_p, K_v, dt), _, _ in calls:
        name = f"DirectForceLaw(f_d={f_d!r}, K_p={K_p!r}, K_v={K_v!r}, dt={dt!r})"
        made.append(exercise.construct(name, law_class, f_d, K_p, K_v, dt, refused=refused,
                                       task="Write the law yourself.", usage="law(x_com_previous, f)"))
        names.append(name)
    return made, names


# (object, index into its forces, reset() before this call): interleaved, object 0 reset before its 5th call
CALL_ORDER = [(0, 0, False), (1, 0, False), (0, 1, False), (1, 1, False), (0, 2, False), (1, 2, False),
              (0, 3, False), (1, 3, False), (0, 4, True), (0, 5, False), (1, 4, False), (1, 5, False)]


def _judge_calls(law_class, calls, offset_law, refused, offset):
    """Call two of the student's objects directly, interleaved as CALL_ORDER says, and compare every
    command with x_com_previous + offset_law(...) (or with x_com_previous + the student's own `offset`,
    their force_to_position)."""
    made, names = _make(law_class, calls, refused)
    x = [plan[1] for plan in calls]
    previous = [None, None]
    history = [[], []]
    last_any = None
    for which, k, reset_first in CALL_ORDER:
        (f_d, K_p, K_v, dt), _, forces = calls[which]
        law, name, f = made[which], names[which], forces[k]
        if reset_first and callable(getattr(law, "reset", None)):   # (a closure without reset() skips it)
            checks.call(law.reset, name=f"{name}.reset")
            history[which].append("reset()")
            before_reset, previous[which] = previous[which], None
        else:
            before_reset = None
        f_previous = f if previous[which] is None else previous[which]
        history[which].append(f"law(x_com_previous={x[which]!r}, f={f!r})")
        got = _one_number(checks.call(law, x[which], f, name=f"{name}(x_com_previous, f)"),
                          f"{name}(x_com_previous, f)")

        def command(f_previous=f_previous, K_p=K_p, K_v=K_v, dt=dt, at=x[which]):
            return at + offset_law(f_d, f, f_previous, K_p, K_v, dt)
        expected = command()
        accepted = [expected]
        if offset is not None:
            try:
                own = x[which] + float(np.asarray(offset(f_d, f, f_previous, K_p, K_v, dt), dtype=float).reshape(()))
                accepted.append(own)
            except Exception:
                pass
        if not any(_same(got, a, rtol=1e-9, atol=1e-13) for a in accepted):
            x_e = expected - x[which]
            first = previous[which] is None
            variants = [
                (x_e, "x_com = x_e alone forgets the command the robot holds: return x_com_previous + x_e."),
                (x[which], "the command did not move: return x_com_previous + x_e, the previous command plus the offset."),
                (command(dt=CONTROL_PERIOD) if dt != CONTROL_PERIOD else None,
                 f"the offset used dt = 0.001 s instead of this object's dt = {dt!r} s (self.dt)."),
                (command(K_p=K_P, K_v=K_V, dt=CONTROL_PERIOD), "the offset used the default gains, not this "
                                                               "object's own self.K_p, self.K_v and self.dt."),
                (command(f_previous=before_reset) if before_reset is not None else None,
                 "after reset() the law still used the force from before the reset: reset() must forget it."),
                (command(f_previous=0.0) if first else None,
                 "at the first call (and after reset()) there is no previous force: use f itself, so the "
                 "derivative starts at 0."),
                (command(f_previous=last_any) if last_any is not None and last_any != f_previous else None,
                 "the previous force came from the other DirectForceLaw object: keep it on the object "
                 "(self.f_previous), not in a global or class variable, so that two laws do not mix."),
                (command(f_previous=f) if not first else None,
                 "the derivative term is missing (or self.f_previous was set to f before it was used)."),
                (command(f_previous=forces[0]) if not first else None,
                 "self.f_previous is never updated: store f in it after computing the offset."),
            ]
            why = exercise.diagnose(got, [(value, text) for value, text in variants if value is not None],
                                    rtol=1e-9, atol=1e-13)
            exercise.fail(
                f"{name}: the calls {', '.join(history[which])} (interleaved with a second object's calls) "
                f"returned {got:.9g} m at the last one, expected x_com_previous + x_e = {expected:.9g} m "
                f"(f_previous = {f_previous!r}). "
                + (why or "x_com = x_com_previous + x_e, with x_e from force_to_position(self.f_d, f, f_previous, "
                          "self.K_p, self.K_v, self.dt) and f_previous the force of the previous call (f itself at "
                          "the first)."))
        x[which], previous[which], last_any = got, f, f


@exercise.check
def judge_direct_force_law(law_class, calls, runs, law, refused, offset=None, duration=0.6):
    """`law_class(f_d, K_p, K_v, dt)` makes the outer law x_com = law(x_com_previous, f) = x_com_previous + x_e.

    First called directly: the two objects of `calls` ((f_d, K_p, K_v, dt), start command, forces),
    their calls interleaved and one reset() in between, every command compared with x_com_previous +
    `law`(...) (or, when `offset` is the student's force_to_position, with x_com_previous + offset(...)).
    Then simulated, one run per (f_d, wall stiffness, K_p, K_v) of `runs`: over the last 0.1 s the force
    holds f_d within 1 % on average and 3 % at every instant. Refused if it is, makes or runs `refused`.
    """
    exercise.refuse("DirectForceLaw", law_class, refused, "Write the law yourself.")
    _judge_calls(law_class, calls, law, refused, offset)
    for k, (f_d, k_wall, K_p, K_v) in enumerate(runs):
        label = (f"run {k + 1} of {len(runs)} (f_d = {f_d!r} N, wall stiffness {k_wall!r} N/m, K_p = {K_p!r} m/N, "
                 f"K_v = {K_v!r} m·s/N, dt = {CONTROL_PERIOD} s)")
        made = checks.call(law_class, f_d, K_p, K_v, CONTROL_PERIOD, name="DirectForceLaw")
        traj = exercise.simulated(label, run, made, k_wall, duration,
                                  hint="with these moderate gains a run-away usually means the force error has "
                                       "the wrong sign (f_e = f_d - f).")
        f = force(traj)
        last = f[traj.t >= traj.t[-1] - 0.1]
        mean, swing = float(last.mean()), float(np.abs(last - f_d).max())
        if not (math.isfinite(mean) and abs(mean - f_d) <= 0.01 * f_d and swing <= 0.03 * f_d):
            exercise.fail(
                f"{label}: over the last 0.1 s of {duration} s the ground force was {mean:.3f} N on average, "
                f"{100 * (mean / f_d - 1):+.1f} % from f_d (at most 1 % allowed), and up to {swing:.3f} N away at "
                f"times (at most 3 %). Hint: the command is x_com[n] = x_com[n-1] + x_e[n], the previous command "
                f"plus the offset; x_com = x_e alone forgets the command the robot holds, and a steady offset "
                f"remains. A force that stays near 0 while the leg pulls back means positive feedback: "
                f"f_e = f_d - f.")


@exercise.check
def check_direct_force_law(law_class, offset=None, cases=2, duration=0.6):
    """Exercise 2's self-check: two objects called directly with the lesson's numbers (CALL_SEQUENCES,
    against the recording of `laws.direct_force_offset`), then `cases` runs with f_d = 6 N on the
    5000 N/m ground and the lesson's gains. `offset`: the student's force_to_position (see the judge)."""
    runs = [(F_D, GROUND_STIFFNESS, K_P, K_V)] * cases
    return judge_direct_force_law(law_class, CALL_SEQUENCES, runs, recorded.law("direct_force_offset"), DEMO_LAW,
                                  offset=offset, duration=duration)
