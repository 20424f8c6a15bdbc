"""Assignment 03 (impedance control): the judges of Exercises 1, 2, 3 and 5, and their data.

A judge takes the student's answer, the cases to try, the law to compare with (where there is
one) and `refused` ({label: object}, the course's own code that the answer must not run), and
fails with the message a student reads. The self-checks (`selfchecks.py`) call them with the
notebook's numbers; the hidden tests (`course_lib.keys.impedance`) with random cases and the laws.

    judge_cosine_impedance(cosine_impedance, cases, refused)                  Exercise 2 (b)
    judge_cosine_phase(cosine_impedance_for_phase, cases, refused, law=None)  Exercise 2 (c)
    judge_task_space_inertia(task_space_inertia, cases, law, refused)        Exercise 3
    judge_impedance_tf(impedance_tf, cases, refused)                          Exercise 5 (a)
    judge_damping_for_band(damping_for_band, cases, law, refused, hint)       Exercise 5 (b)
"""

from __future__ import annotations

import math

import numpy as np

from .. import checks, exercise


#: What a refusal asks for instead.
WRITE_IT = "This exercise asks you to write that computation yourself, with NumPy: replace the call by your own code."

EXERCISE_1_OPTIONS = {
    "a": "the stiffness K_d",
    "b": "the damping B_d",
    "c": "the virtual inertia M_d",
    "d": "none: decrease the virtual inertia M_d instead",
}
EXERCISE_1_HINT = "solve the target behaviour for the acceleration: which parameter divides the force?"


def rounded(a, digits=3):
    """Numbers as a message shows them: rounded to `digits`, as (nested) lists."""
    return np.round(np.asarray(a, dtype=float), digits).tolist()


# --- Exercise 2 -------------------------------------------------------------------------------------
def as_numbers(answer, count, name):
    """A student's tuple of `count` numbers as plain floats, or a failed check that says why not."""
    if not isinstance(answer, (tuple, list, np.ndarray)) or len(answer) != count:
        shown = f"{len(answer)} values" if isinstance(answer, (tuple, list, np.ndarray)) else \
            f"a {type(answer).__name__}"
        exercise.fail(f"{name}: expected a tuple of {count} numbers, got {shown}. Hint: `return a, b, c`.")
    try:
        return [float(v) for v in answer]
    except (TypeError, ValueError):
        exercise.fail(f"{name}: expected {count} numbers, got {answer!r}.")


COSINE_TOLERANCE = 1e-6   # N per N of A: the largest gap between the two sides of the equation
ROUNDED_TOLERANCE = 1e-3  # ... and up to which a message calls an answer with rounded numbers "satisfying" it
PASSIVE_TOLERANCE = 1e-9  # a b_d or k_d of -1e-12 is rounding, not a negative damper or spring


def cosine_force(t, omega, phi, m_d, b_d, k_d):
    """What the impedance answers to the motion x(t) = cos(omega t + phi) (m): m_d ẍ + b_d ẋ + k_d x,
    in N, with ẋ and ẍ of that motion (x_r = 0). The checks of Exercise 2 substitute answers into it."""
    t = np.asarray(t, dtype=float)
    x = np.cos(omega * t + phi)
    dx = -omega * np.sin(omega * t + phi)
    ddx = -omega * omega * np.cos(omega * t + phi)
    return m_d * ddx + b_d * dx + k_d * x


def cosine_work_per_period(omega, phi, m_d, b_d, k_d, samples=2001):
    """Energy (J) that the force F_e = m_d ẍ + b_d ẋ + k_d x puts into the robot over one period of
    x(t) = cos(omega t + phi): the integral of F_e ẋ (trapezoids). Only the damper keeps any: π ω b_d."""
    t = np.linspace(0.0, 2 * np.pi / omega, samples)
    power = cosine_force(t, omega, phi, m_d, b_d, k_d) * (-omega * np.sin(omega * t + phi))
    return float(np.sum((power[1:] + power[:-1]) * np.diff(t)) / 2)


def _cosine_gap(A, omega, m_d, k_d, b_d, phi):
    """Largest |m_d ẍ + b_d ẋ + k_d x - A cos(omega t)| over one period (N), and the t where it is."""
    t = np.linspace(0.0, 2 * np.pi / omega, 97)
    gap = np.abs(cosine_force(t, omega, phi, m_d, b_d, k_d) - A * np.cos(omega * t))
    worst = int(np.argmax(gap))
    return float(gap[worst]), float(t[worst])


def _cosine_numbers(function, name, args, count):
    out = checks.call(function, *args, name=name)
    shown = f"{name}({', '.join(f'{a:.4g}' for a in args)})"
    values = as_numbers(out, count, shown)
    if not all(math.isfinite(v) for v in values):
        exercise.fail(f"{shown} returned {rounded(values, 4)}: expected finite numbers.")
    return values, shown


def _substitute(shown, A, omega, m_d, k_d, b_d, phi, returned):
    """Fail unless (k_d, b_d, phi) turns x = cos(omega t + phi) into A cos(omega t), naming the slip."""
    gap, where = _cosine_gap(A, omega, m_d, k_d, b_d, phi)
    if gap <= COSINE_TOLERANCE * A:
        return
    what = (f"{shown} returned {returned}; substituted into F_e = m_d ẍ + b_d ẋ + k_d x with x = cos(ωt + φ), "
            f"they give a force that differs from A cos(ωt) by up to {gap:.4g} N (at t = {where:.4g} s)")
    if _cosine_gap(A, omega, m_d, k_d + 2 * omega * omega * m_d, b_d, phi)[0] <= COSINE_TOLERANCE * A:
        exercise.fail(f"{what}: the mass term has the wrong sign. Hint: ẍ = -ω² cos(ωt + φ), so m_d enters as "
                      "-m_d ω².")
    if _cosine_gap(A, omega, m_d, k_d, -b_d, phi)[0] <= COSINE_TOLERANCE * A:
        exercise.fail(f"{what}: the damping has the wrong sign. Hint: ẋ = -ω sin(ωt + φ).")
    if b_d == 0.0 and abs(math.sin(phi)) > 1e-9:
        exercise.fail(f"{what}: with b_d = 0 the force is k_d - m_d ω² times cos(ωt + φ), a cosine shifted by φ, "
                      "so φ ≠ 0 needs damping. Hint: expand cos(ωt + φ) and sin(ωt + φ); the cos(ωt) parts must "
                      "add up to A and the sin(ωt) parts to 0.")
    exercise.fail(f"{what}. Hint: expand cos(ωt + φ) and sin(ωt + φ) into cos(ωt) and sin(ωt) parts; the cos(ωt) "
                  "parts must add up to A and the sin(ωt) parts to 0: two equations.")


def _no_negative_damper(shown, A, omega, m_d, k_d, b_d, phi, returned):
    """Fail if b_d < 0, saying why a negative damper matters (the issue's φ = π/6, b_d = -0.1 lands here)."""
    if b_d >= -PASSIVE_TOLERANCE:
        return
    gap = _cosine_gap(A, omega, m_d, k_d, b_d, phi)[0]
    equation = "It does satisfy F_e = A cos(ωt), but" if gap <= ROUNDED_TOLERANCE * A else \
        "(It does not satisfy F_e = A cos(ωt) either.) Whatever the phase,"
    exercise.fail(
        f"{shown} returned {returned}: b_d = {b_d:.4g} N·s/m is a negative damper. {equation} a damper with "
        "b_d < 0 pushes along the motion instead of against it: over each period it gives "
        f"π ω |b_d| = {math.pi * omega * abs(b_d):.4g} J back to the environment instead of absorbing it. Such a "
        "robot is not passive, and a robot that is not passive can go unstable against a perfectly ordinary "
        "(passive) environment (section 6). Hint: with b_d >= 0 the motion lags the force: look for φ between "
        "-π and 0.")


def _no_negative_spring(shown, k_d, returned):
    if k_d < -PASSIVE_TOLERANCE:
        exercise.fail(f"{shown} returned {returned}: k_d = {k_d:.4g} N/m is a negative spring: it pushes the tip "
                      "away from x_r, so the robot is not passive (it can release energy it was never given). "
                      "Hint: choose another φ, one for which k_d >= 0; φ = 0 always gives one.")


@exercise.check
def judge_cosine_impedance(cosine_impedance, cases, refused):
    """Exercise 2 (b): `cosine_impedance(A, omega, m_d) -> (k_d, b_d, phi)`, any passive answer, at the
    cases (A, omega, m_d). The answer is a family (one free phase), so the judge substitutes the
    student's numbers into F_e = m_d ẍ + b_d ẋ + k_d x with x = cos(omega t + phi) over a period and
    compares with A cos(omega t), then requires b_d >= 0 and k_d >= 0."""
    exercise.refuse("cosine_impedance", cosine_impedance, refused, WRITE_IT)
    for A, omega, m_d in cases:
        (k_d, b_d, phi), shown = _cosine_numbers(cosine_impedance, "cosine_impedance", (A, omega, m_d), 3)
        returned = f"k_d = {k_d:.6g} N/m, b_d = {b_d:.6g} N·s/m, φ = {phi:.6g} rad"
        _no_negative_damper(shown, A, omega, m_d, k_d, b_d, phi, returned)
        _substitute(shown, A, omega, m_d, k_d, b_d, phi, returned)
        _no_negative_spring(shown, k_d, returned)


@exercise.check
def judge_cosine_phase(cosine_impedance_for_phase, cases, refused, law=None):
    """Exercise 2 (c): `cosine_impedance_for_phase(A, omega, m_d, phi) -> (k_d, b_d)`, the one pair for a
    given phase, at the cases (A, omega, m_d, phi), judged by substitution. `law(A, omega, m_d, phi)`,
    if given, is the expected pair that a failure shows."""
    exercise.refuse("cosine_impedance_for_phase", cosine_impedance_for_phase, refused, WRITE_IT)
    for A, omega, m_d, phi in cases:
        (k_d, b_d), shown = _cosine_numbers(cosine_impedance_for_phase, "cosine_impedance_for_phase",
                                            (A, omega, m_d, phi), 2)
        returned = f"k_d = {k_d:.6g} N/m, b_d = {b_d:.6g} N·s/m"
        if law is not None:
            expected = law(A, omega, m_d, phi)
            returned += f" (expected k_d = {expected[0]:.6g} N/m, b_d = {expected[1]:.6g} N·s/m)"
        _substitute(shown, A, omega, m_d, k_d, b_d, phi, returned)


# --- Exercise 3 -------------------------------------------------------------------------------------
def inertia_variants(J, M):
    """The typical wrong Λ at (J, M), with what the mistake is."""
    return [(J @ M @ J.T, f"you returned J M J^T = {rounded(J @ M @ J.T)}, expected {{expected}}. Hint: the "
                          "inertia seen from the tip is (J M^-1 J^T)^-1: invert M inside and the product outside.")]


@exercise.check
def judge_task_space_inertia(task_space_inertia, cases, law, refused):
    """Exercise 3: `task_space_inertia(J, M)` against `law(J, M)` at the cases (J, M, where, hint)."""
    exercise.refuse("task_space_inertia", task_space_inertia, refused, WRITE_IT)
    for J, M, where, hint in cases:
        J, M = np.asarray(J, dtype=float), np.asarray(M, dtype=float)
        got = checks.call(task_space_inertia, J.copy(), M.copy(), name="task_space_inertia")
        expected = np.asarray(law(J, M), dtype=float)
        if not checks.agrees(got, expected, 1e-6, 1e-9):
            for value, message in inertia_variants(J, M):
                if checks.agrees(got, value, 1e-6, 1e-9):
                    exercise.fail(f"{where}: {message.format(expected=rounded(expected))}")
        checks.check_array(where, got, expected, rtol=1e-6, atol=1e-9, hint=hint)


# --- Exercise 5 -------------------------------------------------------------------------------------
@exercise.check
def judge_impedance_tf(impedance_tf, cases, refused):
    """Exercise 5 (a): `impedance_tf(m_d, b_d, k_d)` is a continuous-time `control.TransferFunction` with
    `Z(jω) = k_d - m_d ω² + j b_d ω`, at the cases (m_d, b_d, k_d, omega)."""
    exercise.refuse("impedance_tf", impedance_tf, refused, WRITE_IT)
    for m_d, b_d, k_d, omega in cases:
        name = f"impedance_tf({m_d:.4g}, {b_d:.4g}, {k_d:.4g})"
        got = exercise.transfer_function_values(name, impedance_tf, (m_d, b_d, k_d), omega, call_name="impedance_tf")
        expected = [complex(k_d - m_d * w * w, b_d * w) for w in omega.tolist()]
        checks.check_array(f"{name} at ω = {rounded(omega, 2)} rad/s, as [real parts, imaginary parts]",
                           np.concatenate([got.real, got.imag]),
                           [z.real for z in expected] + [z.imag for z in expected], rtol=1e-6, atol=1e-6,
                           hint="Z(j w) = k_d - m_d w^2 + j b_d w: the numerator is [m_d, b_d, k_d], "
                                "the denominator [1].")


@exercise.check
def judge_damping_for_band(damping_for_band, cases, law, refused, hint, mistakes=None):
    """Exercise 5 (b): `damping_for_band(m_d, k_d, decades)` against `law(m_d, k_d, decades)` at the cases
    (m_d, k_d, decades). A wrong b_d is told what band it gives, from the crossovers k_d/b_d and b_d/m_d;
    `mistakes(m_d, k_d, decades)`, the hidden test's ((value, message), ...), names a typical mistake."""
    exercise.refuse("damping_for_band", damping_for_band, refused, WRITE_IT)
    for m_d, k_d, decades in cases:
        got = checks.call(damping_for_band, m_d, k_d, decades, name="damping_for_band")
        name = f"damping_for_band({m_d:.4g}, {k_d:.4g}, {decades:.4g}) (N·s/m)"
        expected = float(law(m_d, k_d, decades))
        checks.check_array(name, got, expected, rtol=1.0, atol=math.inf,    # its form: one finite number
                           hint="return b_d, one number in N·s/m.")
        b_d = float(np.asarray(got, dtype=float))
        if b_d <= 0.0:
            exercise.fail(f"{name}: got {b_d:.4g}: a damper needs b_d > 0 (b_d <= 0 feeds energy in, or is no "
                          "damper at all).")
        if not math.isclose(b_d, expected, rel_tol=1e-6):
            ratio = (b_d / m_d) / (k_d / b_d)
            band = (f"a damper band {math.log10(ratio):.3g} decades wide" if ratio > 1.0 else
                    "no damper band at all: they come in the wrong order")
            mistake = exercise.diagnose(b_d, mistakes(m_d, k_d, decades)) if mistakes else None
            exercise.fail(f"{name}: got {b_d:.4g}. With it the crossovers are k_d/b_d = {k_d / b_d:.4g} rad/s and "
                          f"b_d/m_d = {b_d / m_d:.4g} rad/s, {band}, not {decades:.4g}. "
                          + (mistake or hint))
