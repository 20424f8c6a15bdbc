"""course_lib/impedance/ and course_lib/keys/impedance.py: the promised model against MuJoCo, the step metrics against
theory, every graded cell's check on right, wrong and alternative-correct answers, the
random draws of the hidden tests, the delay demo, the widget."""

from __future__ import annotations

import math
import time

import control
import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import course_lib as cl  # noqa: E402
from course_lib import impedance as imp, laws  # noqa: E402
from course_lib.keys import laws as keys_laws  # noqa: E402
from course_lib.keys import impedance as keys  # noqa: E402
from course_lib.keys import impedance as hidden  # noqa: E402

K_D = np.array([[500.0, 60.0], [60.0, 350.0]])
B_D = np.diag([15.0, 20.0])
X_R = np.array([0.6, 0.1])


def rng(seed=0):
    return np.random.default_rng(seed)


class _Checks:
    """`chk.check_x(answer)` is the self-check chk.check_x(answer); `chk.check_x(answer, rng=...)`
    the hidden test course_lib.keys.impedance.check_x(answer, rng=...)."""

    def __getattr__(self, name):
        def either(answer, rng=None):
            return getattr(imp, name)(answer) if rng is None else getattr(hidden, name)(answer, rng=rng)
        return either


chk = _Checks()


# --- controllers: right, wrong, and right in other forms -----------------------------------------------
def impedance_controller(K_d, B_d, x_r):
    """Form 1, from the course's law: tau = g + J^T keys_laws.impedance_force(...)."""
    def controller(state, model):
        force = keys_laws.impedance_force(state.x, state.dx, x_r, B_d, K_d)
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ force

    return controller


def law_with(force=None, torques=None):
    """A factory of a controller whose force or torques are computed by the given functions."""
    def factory(K_d, B_d, x_r):
        x_r = np.asarray(x_r, dtype=float)

        def controller(state, model):
            F = force(state, K_d, B_d, x_r) if force else -B_d @ state.dx - K_d @ (state.x - x_r)
            J, g = model.jacobian(state.q), model.gravity_torques(state.q)
            return torques(state, model, J, g, F) if torques else g + J.T @ F

        return controller

    return factory


TRUE_ARM = imp.free_arm().true_model
WRONG = {
    "flipped spring": law_with(force=lambda s, K, B, x_r: -B @ s.dx + K @ (s.x - x_r)),
    "no gravity": law_with(torques=lambda s, m, J, g, F: J.T @ F),
    "gravity subtracted": law_with(torques=lambda s, m, J, g, F: J.T @ F - g),
    "true plant": law_with(torques=lambda s, m, J, g, F: cl.planar_gravity_torques(s.q) + keys_laws.planar_jacobian(s.q).T @ F),
    "true plant's model": law_with(torques=lambda s, m, J, g, F: TRUE_ARM.gravity_torques(s.q) + J.T @ F),
    "diagonal K_d": law_with(force=lambda s, K, B, x_r: -B @ s.dx - np.diag(np.diag(K)) @ (s.x - x_r)),
    "constant K_d": law_with(force=lambda s, K, B, x_r: -B @ s.dx - np.diag([500.0, 300.0]) @ (s.x - x_r)),
}
NO_DAMPING = law_with(force=lambda s, K, B, x_r: -K @ (s.x - x_r))
WRONG_DYNAMICS = {   # right at rest, wrong when the tip moves
    "constant damping": law_with(force=lambda s, K, B, x_r: -20.0 * s.dx - K @ (s.x - x_r)),
    "diagonal B_d": law_with(force=lambda s, K, B, x_r: -np.diag(np.diag(B)) @ s.dx - K @ (s.x - x_r)),
}
MESSAGE = {
    "flipped spring": "pull the tip back towards x_r", "no gravity": "left out the gravity torques",
    "gravity subtracted": "it subtracts the gravity torques",
    "true plant": "not with the internal model", "true plant's model": "not with the internal model",
    "diagonal K_d": "only the diagonal of K_d", "constant K_d": "ignores the K_d it is given",
    "constant damping": "ignores the B_d it is given",
    "diagonal B_d": "only the diagonal of K_d or B_d",
}
#: the diagnosis code each failure carries (what instructor/stats.py counts)
CODE = {"flipped spring": "spring-sign", "no gravity": "no-gravity", "gravity subtracted": "gravity-subtracted",
        "true plant": "real-arm-model", "true plant's model": "real-arm-model", "diagonal K_d": "diagonal-only",
        "constant K_d": "ignores-k-d", "constant damping": "ignores-b-d", "diagonal B_d": "diagonal-only"}


def impedance_force(x, dx, x_r, B_d, K_d):
    """A student's own helper that happens to share its name with course_lib.keys.laws.impedance_force."""
    return -B_d @ dx - K_d @ (x - x_r)


class ImpedanceController:
    """A class instead of a closure, with the velocity terms compensated too (model.bias_torques)."""

    def __init__(self, K_d, B_d, x_r):
        self.K_d, self.B_d, self.x_r = K_d, B_d, np.asarray(x_r)

    def reset(self):
        self.calls = 0

    def __call__(self, state, model):
        tau = model.bias_torques(state.q, state.dq) + model.jacobian(state.q).T @ impedance_force(
            state.x, state.dx, self.x_r, self.B_d, self.K_d)
        return tau, {"tau": tau}   # simulate's form with logged values


def from_positions(K_d, B_d, x_r):
    """The tip position and velocity computed from the model instead of read from the state."""
    def controller(state, model):
        J = model.jacobian(state.q)
        force = -B_d @ (J @ state.dq) - K_d @ (model.tip_position(state.q) - x_r)
        return model.gravity_torques(state.q) + J.T @ force

    return controller


ALTERNATIVES = {"class, bias torques, helper named like the library's": ImpedanceController,
                "positions from the model": from_positions}


# --- the model a controller promises ----------------------------------------------------------
def test_promised_model_is_the_mass_spring_damper():
    model = imp.promised_model(2.0, 10.0, 800.0)
    assert control.dcgain(model) == pytest.approx(1 / 800.0)
    poles = np.sort_complex(control.poles(model))
    expected = np.sort_complex(np.roots([2.0, 10.0, 800.0]))
    np.testing.assert_allclose(poles, expected)


def test_step_metrics_agree_with_second_order_theory():
    zeta, omega_n = 0.3, 20.0
    system = control.tf([omega_n ** 2], [1.0, 2 * zeta * omega_n, omega_n ** 2])
    t = np.linspace(0, 3, 3001)
    y = control.step_response(system, t).outputs
    metrics = imp.step_metrics(t, y)
    assert metrics["overshoot"] == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2)), abs=0.1)
    assert metrics["final"] == pytest.approx(1.0, abs=1e-3)
    assert 3.0 / (zeta * omega_n) < metrics["settling_time"] < 5.0 / (zeta * omega_n)


def test_the_arm_keeps_the_promise_of_form_1():
    """Simulated deflection after a force step = python-control's prediction with Λ(q_r)."""
    force = np.array([4.0, -2.0])
    plant = imp.free_arm()
    traj, deflection = imp.force_step(plant, impedance_controller(K_D, B_D, X_R), X_R, force)
    Lambda = plant.true_model.task_space_inertia(plant.inverse_kinematics(X_R))
    predicted = imp.predicted_deflection(imp.promised_model(Lambda, B_D, K_D), force, traj.t)
    peak = np.max(np.abs(predicted))
    assert np.max(np.abs(deflection - predicted)) < 0.02 * peak
    np.testing.assert_allclose(traj.steady("x") - X_R, np.linalg.solve(K_D, force), rtol=1e-3, atol=1e-6)


def test_force_step_can_start_later():
    traj, deflection = imp.force_step(imp.free_arm(), impedance_controller(K_D, B_D, X_R), X_R,
                                      [5.0, 0.0], duration=0.5, start=0.2)
    assert np.max(np.abs(deflection[traj.t < 0.2])) < 1e-6     # held still before the push
    assert deflection[-1, 0] > 0.005


# --- Exercise 4: the controller checks ----------------------------------------------------------------
def own_controller(K_d, B_d, x_r):
    """The instructor's answer (written out, not through course_lib.laws)."""
    K_d, B_d, x_r = (np.asarray(a, dtype=float) for a in (K_d, B_d, x_r))

    def controller(state, model):
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ (-B_d @ state.dx - K_d @ (state.x - x_r))

    return controller


@pytest.mark.parametrize("seed", [None, 0, 1])
def test_controller_checks_pass_a_right_controller_quickly(seed):
    started = time.process_time()
    chk.check_stiffness(own_controller, rng=None if seed is None else rng(seed))
    chk.check_force_step(own_controller, rng=None if seed is None else rng(seed))
    assert time.process_time() - started < 4.0   # hidden tests must take seconds, not minutes


@pytest.mark.parametrize("name", list(ALTERNATIVES))
def test_controller_checks_accept_every_form_the_text_allows(name):
    for random in (None, rng(3)):
        chk.check_stiffness(ALTERNATIVES[name], rng=random)
        chk.check_force_step(ALTERNATIVES[name], rng=random)


@pytest.mark.parametrize("name", list(WRONG))
@pytest.mark.parametrize("seed", [None, 0, 1, 2])
def test_wrong_laws_fail_both_controller_checks_and_are_named(name, seed):
    for check in (chk.check_stiffness, chk.check_force_step):
        with pytest.raises(AssertionError, match=MESSAGE[name]) as failure:
            check(WRONG[name], rng=None if seed is None else rng(seed))
        assert failure.value.diagnosis == CODE[name], str(failure.value)


@pytest.mark.parametrize("name", list(WRONG_DYNAMICS))
@pytest.mark.parametrize("seed", [None, 0, 1, 2])
def test_wrong_damping_fails_only_the_dynamics(name, seed):
    chk.check_stiffness(WRONG_DYNAMICS[name], rng=None if seed is None else rng(seed))
    with pytest.raises(AssertionError, match=MESSAGE[name]) as failure:
        chk.check_force_step(WRONG_DYNAMICS[name], rng=None if seed is None else rng(seed))
    assert failure.value.diagnosis == CODE[name], str(failure.value)


OVER_DAMPED = law_with(force=lambda s, K, B, x_r: -8.0 * B @ s.dx - K @ (s.x - x_r))   # the right spring


def test_an_over_damped_arm_keeps_the_stiffness_points_whatever_the_draw():
    """Issue 25.5: eight times the asked damping still creeps at 1.5 s (a mean over 1.1-1.5 s was 5.5 % off in
    5 of 12 draws); the stiffness is measured where the arm comes to rest, so its right spring keeps the cell
    in every draw, and the dynamics cell alone charges the damping."""
    chk.check_stiffness(OVER_DAMPED)
    for seed in range(24):
        chk.check_stiffness(OVER_DAMPED, rng=rng(100 + seed))
    for seed in (None, 0):
        with pytest.raises(AssertionError, match="torques"):
            chk.check_force_step(OVER_DAMPED, rng=None if seed is None else rng(seed))


def test_the_measurement_at_rest_still_catches_a_wrong_spring():
    """A controller 10 % too stiff, judged against a law just as wrong (so the direct calls pass): the
    deflections at rest give its stiffness, 1.1 K_d, not K_d, and the cell is lost, over several draws."""
    stiffer = law_with(force=lambda s, K, B, x_r: -B @ s.dx - 1.1 * K @ (s.x - x_r))

    def stiffer_law(x, dx, x_r, B_d, K_d):
        return keys_laws.impedance_force(x, dx, x_r, B_d, 1.1 * np.asarray(K_d))

    for seed in range(4):
        r = rng(200 + seed)
        cases = [(*keys.draw_target(r), float(r.uniform(3.0, 8.0)))]
        imp.judge_stiffness(own_controller, cases, keys_laws.impedance_force, {}, keys.draw_model(r),
                            keys.draw_states(r))
        with pytest.raises(AssertionError, match="expected K_d within 5 % \\(off by 10"):
            imp.judge_stiffness(stiffer, cases, stiffer_law, {}, keys.draw_model(r), keys.draw_states(r))


def test_no_damping_fails_both_and_is_named_in_the_dynamics():
    """Right at rest, but without damping the arm never settles, so no stiffness can be measured either."""
    with pytest.raises(AssertionError, match="steady deflections"):
        chk.check_stiffness(NO_DAMPING)
    with pytest.raises(AssertionError, match="leaves out the damping") as failure:
        chk.check_force_step(NO_DAMPING, rng=rng(1))
    assert failure.value.diagnosis == "no-damping"


def test_failures_state_the_inputs_that_failed():
    with pytest.raises(AssertionError) as failure:
        chk.check_stiffness(WRONG["no gravity"], rng=rng(5))
    text = str(failure.value)
    for what in ("q = [", "dq = [", "K_d = [[", "B_d = [[", "x_r = [", "link masses are", "l1 = ", "returned ["):
        assert what in text, text


def test_the_course_law_is_refused_by_identity_a_namesake_is_not():
    """The hidden tests refuse the exercise's law (course_lib.keys.laws, reached as course_lib.laws.<name>);
    the self-checks, shipped without it, refuse the course's public code (form 2 and its law)."""
    with pytest.raises(AssertionError, match="course_lib.keys.laws.impedance_force"):
        chk.check_stiffness(impedance_controller, rng=rng(0))   # calls course_lib.keys.laws.impedance_force

    def through_a_helper(K_d, B_d, x_r):
        helper = lambda s: keys_laws.impedance_force(s.x, s.dx, x_r, B_d, K_d)  # noqa: E731
        return lambda state, model: model.gravity_torques(state.q) + model.jacobian(state.q).T @ helper(state)

    with pytest.raises(AssertionError, match="course_lib.keys.laws.impedance_force"):
        chk.check_force_step(through_a_helper, rng=rng(0))

    def course_form_2(K_d, B_d, x_r):
        return imp.force_feedback_impedance(np.eye(2), B_d, K_d, x_r)

    for random in (None, rng(0)):
        with pytest.raises(AssertionError, match="runs course_lib.laws.force_feedback_impedance_force, the course's"):
            chk.check_stiffness(course_form_2, rng=random)
        chk.check_stiffness(ImpedanceController, rng=random)    # its own helper impedance_force: fine


def test_the_random_targets_are_clearly_not_diagonal():
    """Every draw: off-diagonal >= 15 % of the largest entry (3x the 5 % tolerance), positive definite."""
    generator = rng(0)
    for _ in range(5000):
        K_d, B_d, x_r = hidden.draw_target(generator)
        for A in (K_d, B_d):
            assert abs(A[0, 1]) >= 0.15 * np.max(np.abs(A))
            assert np.allclose(A, A.T) and np.all(np.linalg.eigvalsh(A) > 0)
        assert 250 <= np.linalg.eigvalsh(K_d)[0] and np.linalg.eigvalsh(K_d)[1] <= 1010
        assert isinstance(x_r, list) and all(type(v) is float for v in x_r)


def test_checks_report_an_unfinished_or_wrong_factory():
    def unfinished(K_d, B_d, x_r):
        raise NotImplementedError()

    with pytest.raises(AssertionError, match="still raises NotImplementedError"):
        chk.check_stiffness(unfinished)
    with pytest.raises(AssertionError, match="should return a controller function"):
        chk.check_stiffness(lambda K_d, B_d, x_r: np.zeros(2))
    with pytest.raises(AssertionError, match="array of shape \\(2,\\)"):
        chk.check_force_step(lambda K_d, B_d, x_r: (lambda state, model: 0.0))


def test_the_controller_gets_the_promised_input_forms():
    seen = []

    def spy(K_d, B_d, x_r):
        seen.append((type(K_d), np.shape(K_d), type(B_d), np.shape(B_d), type(x_r), [type(v) for v in x_r]))
        return own_controller(K_d, B_d, x_r)

    chk.check_stiffness(spy, rng=rng(2))
    assert seen and all(s == (np.ndarray, (2, 2), np.ndarray, (2, 2), list, [float, float]) for s in seen), seen


# --- Exercises 1, 2, 3 and 5 ---------------------------------------------------------------------------------
def test_check_exercise_1():
    chk.check_exercise_1(lambda: "c")                       # the self-check: format only
    chk.check_exercise_1(lambda: "b")
    with pytest.raises(AssertionError):
        chk.check_exercise_1(lambda: "e")
    for answer in ("c", "C", " (c) "):
        assert chk.check_exercise_1(lambda: answer, rng=rng()) == 1.0
    assert chk.check_exercise_1(lambda: "b", rng=rng()) == 0.0


def undamped_cosine(A, omega, m_d):
    return A + omega ** 2 * m_d, 0.0, 0.0


def cosine_at(phi):
    """The member of the family with phase phi (any phi): k_d = m_d w^2 + A cos phi, b_d = -A sin phi / w."""
    return lambda A, omega, m_d: (m_d * omega ** 2 + A * math.cos(phi), -A * math.sin(phi) / omega, phi)


def for_phase(A, omega, m_d, phi):
    return m_d * omega ** 2 + A * np.cos(phi), -A * np.sin(phi) / omega


def test_the_cosine_family_solves_the_equation():
    """Every member k_d = m_d w^2 + A cos phi, b_d = -A sin phi / w gives F_e = A cos(w t) exactly."""
    t = np.linspace(0.0, 2.0, 500)
    for phi in np.linspace(-np.pi, np.pi, 13):
        k_d, b_d, _ = cosine_at(phi)(2.0, 10.0, 0.01)
        np.testing.assert_allclose(imp.cosine_force(t, 10.0, phi, 0.01, b_d, k_d), 2.0 * np.cos(10.0 * t), atol=1e-12)
        # only the damper keeps energy: pi w b_d per period
        assert imp.cosine_work_per_period(10.0, phi, 0.01, b_d, k_d) == pytest.approx(math.pi * 10.0 * b_d, abs=1e-6)
    assert cosine_at(-math.pi / 6)(2.0, 10.0, 0.01)[:2] == pytest.approx((2.732, 0.1), abs=1e-3)


@pytest.mark.parametrize("random", [None, 1, 2])
def test_check_cosine_impedance_accepts_every_passive_member(random):
    """The undamped answer, damped ones (motion lagging by up to pi), lists, arrays, NumPy scalars."""
    answers = [undamped_cosine, lambda A, omega, m_d: [A + m_d * omega ** 2, 0, 0],
               lambda A, omega, m_d: np.array(cosine_at(-0.4)(A, omega, m_d))]
    answers += [cosine_at(phi) for phi in (-math.pi / 6, -math.pi / 2, -1e-3, -0.1 - 2 * math.pi)]
    for answer in answers:
        chk.check_cosine_impedance(answer, rng=None if random is None else rng(random))


def passive_for_large_lags(A, omega, m_d):
    """The member with phi = -2.5 where its spring is not negative, the undamped one elsewhere."""
    member = cosine_at(-2.5)(A, omega, m_d)
    return member if member[0] >= 0 else undamped_cosine(A, omega, m_d)


def test_check_cosine_impedance_accepts_large_lags_and_antiphase_when_the_spring_stays_positive():
    chk.check_cosine_impedance(passive_for_large_lags)
    chk.check_cosine_impedance(passive_for_large_lags, rng=rng(4))


def test_the_issue_s_negative_damper_is_refused_for_that_reason():
    """k_d = 2.732, b_d = -0.1, phi = pi/6 satisfies the lesson's equation (to rounding): refused as a negative damper."""
    issue = lambda A, omega, m_d: (2.732, -0.1, math.pi / 6)  # noqa: E731
    with pytest.raises(AssertionError) as failure:
        chk.check_cosine_impedance(issue)
    text = str(failure.value)
    for what in ("b_d = -0.1 N·s/m is a negative damper", "It does satisfy F_e = A cos(ωt)", "not passive",
                 "3.142 J", "cosine_impedance(2, 10, 0.01)", "between -π and 0"):
        assert what in text, text
    for random in (None, rng(1)):   # the exact family member with phi = +pi/6 too
        with pytest.raises(AssertionError, match="negative damper. It does satisfy"):
            chk.check_cosine_impedance(cosine_at(math.pi / 6), rng=random)
    with pytest.raises(AssertionError, match=r"does not satisfy F_e = A cos\(ωt\) either"):
        chk.check_cosine_impedance(issue, rng=rng(1))


def test_check_cosine_impedance_names_the_other_mistakes():
    minus = lambda A, omega, m_d: (A - omega ** 2 * m_d, 0.0, 0.0)  # noqa: E731
    for random in (None, rng(1)):
        with pytest.raises(AssertionError, match="the mass term has the wrong sign"):
            chk.check_cosine_impedance(minus, rng=random)
        with pytest.raises(AssertionError, match="φ ≠ 0 needs damping"):   # the lesson's shortcut with a phase
            chk.check_cosine_impedance(lambda A, omega, m_d: (A + omega ** 2 * m_d, 0.0, -0.5), rng=random)
        # the damper's sign slipped (ẋ = +ω sin): a negative damper that does not solve the equation either
        with pytest.raises(AssertionError, match="negative damper. \\(It does not satisfy"):
            chk.check_cosine_impedance(lambda A, omega, m_d: (cosine_at(-0.5)(A, omega, m_d)[0],
                                                              cosine_at(0.5)(A, omega, m_d)[1], -0.5), rng=random)
    with pytest.raises(AssertionError, match="k_d = -1 N/m is a negative spring"):   # phi = pi, m_d w^2 < A
        chk.check_cosine_impedance(cosine_at(math.pi))
    with pytest.raises(AssertionError, match="expected a tuple of 3 numbers, got 2 values"):
        chk.check_cosine_impedance(lambda A, omega, m_d: (A, 0.0))
    with pytest.raises(AssertionError, match="expected finite numbers"):
        chk.check_cosine_impedance(lambda A, omega, m_d: (math.nan, 0.0, 0.0))
    with pytest.raises(AssertionError, match=r"by up to 3 N \(at t = 0 s\)"):    # failures state where the force is off
        chk.check_cosine_impedance(lambda A, omega, m_d: (0.0, 0.0, 0.0))
    with pytest.raises(AssertionError, match="course_lib.keys.impedance.cosine_impedance"):
        chk.check_cosine_impedance(keys.cosine_impedance, rng=rng(1))


def test_check_cosine_phase():
    for random in (None, rng(1), rng(2)):
        chk.check_cosine_phase(for_phase, rng=random)
        chk.check_cosine_phase(keys_free_phase_as_list, rng=random)
        with pytest.raises(AssertionError, match="the damping has the wrong sign"):
            chk.check_cosine_phase(lambda A, omega, m_d, phi: (for_phase(A, omega, m_d, phi)[0],
                                                               -for_phase(A, omega, m_d, phi)[1]), rng=random)
        with pytest.raises(AssertionError, match="φ ≠ 0 needs damping"):    # "the sine term has to vanish"
            chk.check_cosine_phase(lambda A, omega, m_d, phi: (A + m_d * omega ** 2, 0.0), rng=random)
        with pytest.raises(AssertionError, match="the mass term has the wrong sign"):
            chk.check_cosine_phase(lambda A, omega, m_d, phi: (A * np.cos(phi) - m_d * omega ** 2,
                                                               -A * np.sin(phi) / omega), rng=random)
    with pytest.raises(AssertionError, match="expected k_d = 2.73205 N/m, b_d = 0.1 N·s/m"):
        chk.check_cosine_phase(lambda A, omega, m_d, phi: (3.0, 0.0))
    with pytest.raises(AssertionError, match="course_lib.keys.impedance.cosine_impedance_for_phase"):
        chk.check_cosine_phase(keys.cosine_impedance_for_phase, rng=rng(1))
    generator = rng(0)   # the hidden phases: a quarter period of lag at most, never exactly 0
    assert all(-math.pi / 2 <= case[3] < 0 for _ in range(200) for case in hidden.phase_cases(generator))


def keys_free_phase_as_list(A, omega, m_d, phi):
    k_d, b_d = for_phase(A, omega, m_d, phi)
    return [float(k_d), float(b_d)]


def inertia_with_solve(J, M):
    return np.linalg.solve(J @ np.linalg.solve(M, J.T), np.eye(len(J)))


def inertia_with_inv(J, M):
    return np.linalg.inv(J @ np.linalg.inv(M) @ J.T)


def test_check_task_space_inertia_accepts_solve_or_inv():
    for answer in (inertia_with_solve, inertia_with_inv):
        for random in (None, rng(2)):
            chk.check_task_space_inertia_square(answer, rng=random)
            chk.check_task_space_inertia_redundant(answer, rng=random)


def test_check_task_space_inertia_names_the_typical_mistakes():
    for random in (None, rng(2)):
        with pytest.raises(AssertionError, match="J M J\\^T"):
            chk.check_task_space_inertia_square(lambda J, M: J @ M @ J.T, rng=random)
        with pytest.raises(AssertionError, match="task_space_inertia\\(J, M\\) for a"):
            chk.check_task_space_inertia_redundant(lambda J, M: J @ M @ J.T, rng=random)
        square_only = lambda J, M: np.linalg.inv(J).T @ M @ np.linalg.inv(J)  # noqa: E731
        chk.check_task_space_inertia_square(square_only, rng=random)
        with pytest.raises(AssertionError, match="task_space_inertia raised LinAlgError"):
            chk.check_task_space_inertia_redundant(square_only, rng=random)


def inertia_imported_inside(J, M):
    from course_lib.keys.laws import task_space_inertia as inertia
    return inertia(J, M)


def test_check_task_space_inertia_refuses_the_course_implementation():
    for answer in (keys_laws.task_space_inertia, lambda J, M: cl.keys.laws.task_space_inertia(J, M), inertia_imported_inside):
        for check in (chk.check_task_space_inertia_square, chk.check_task_space_inertia_redundant):
            with pytest.raises(AssertionError, match="course_lib.keys.laws.task_space_inertia"):
                check(answer, rng=rng(0))


def test_check_impedance_tf():
    s = control.tf("s")
    for random in (None, rng(4)):
        chk.check_impedance_tf(lambda m, b, k: m * s ** 2 + b * s + k, rng=random)
        chk.check_impedance_tf(lambda m, b, k: control.tf([m, b, k], [1.0]), rng=random)
        with pytest.raises(AssertionError, match="should return a control.TransferFunction"):
            chk.check_impedance_tf(lambda m, b, k: [m, b, k], rng=random)
        with pytest.raises(AssertionError, match="the numerator is"):
            chk.check_impedance_tf(lambda m, b, k: control.tf([k, b, m], [1.0]), rng=random)
        with pytest.raises(AssertionError, match="continuous-time"):
            chk.check_impedance_tf(lambda m, b, k: control.tf([m, b, k], [1.0], 0.01), rng=random)


def test_check_damping_for_band():
    right = lambda m, k, n: math.sqrt(10 ** n * m * k)                                    # noqa: E731
    for random in (None, rng(4)):
        chk.check_damping_for_band(right, rng=random)
        chk.check_damping_for_band(lambda m, k, n: np.array([right(m, k, n)]).reshape(()), rng=random)
        with pytest.raises(AssertionError, match=r"b_d/m_d = .* rad/s, a damper band .* decades wide, not"):
            chk.check_damping_for_band(lambda m, k, n: 10 ** n * math.sqrt(m * k), rng=random)
        with pytest.raises(AssertionError, match="no damper band at all"):
            chk.check_damping_for_band(lambda m, k, n: 0.5 * math.sqrt(m * k), rng=random)
        with pytest.raises(AssertionError, match="b_d > 0"):
            chk.check_damping_for_band(lambda m, k, n: -right(m, k, n), rng=random)
        with pytest.raises(AssertionError, match="one number"):
            chk.check_damping_for_band(lambda m, k, n: (right(m, k, n), 1.0), rng=random)


def test_the_hidden_check_names_the_typical_mistakes():
    """The grading package's diagnoses (never in the release): b_d grows by sqrt(10) per decade, not 10;
    a width of n decades is a ratio of 10^n."""
    with pytest.raises(AssertionError, match="grows with b_d squared"):
        hidden.check_damping_for_band(lambda m, k, n: 10 ** n * math.sqrt(m * k), rng=rng(5))
    with pytest.raises(AssertionError, match="ratio of 10\\^n, not n"):
        hidden.check_damping_for_band(lambda m, k, n: math.sqrt(n * m * k), rng=rng(5))
    with pytest.raises(AssertionError, match="just closes"):
        hidden.check_damping_for_band(lambda m, k, n: math.sqrt(m * k), rng=rng(5))


def test_hidden_inputs_come_from_the_generator_passed_in():
    """Same generator state, same inputs: a failure's numbers can be rerun."""
    messages = []
    for _ in range(2):
        with pytest.raises(AssertionError) as failure:
            chk.check_stiffness(WRONG["no gravity"], rng=rng(11))
        messages.append(str(failure.value))
    assert messages[0] == messages[1]


# --- the delay demo ------------------------------------------------------------------------------
def _press(case):
    """The notebook's press_wall for one of imp.DEMO_B_D's cases; the run."""
    B_d, delay, wall_stiffness = imp.DEMO_B_D[case]
    wall = imp.stiff_wall_arm(stiffness=wall_stiffness)
    q0 = wall.inverse_kinematics(imp.DEMO_START)
    M_d = imp.DEMO_INERTIA_FRACTION * wall.true_model.task_space_inertia(q0)
    controller = imp.force_feedback_impedance(M_d, B_d * np.eye(2), imp.DEMO_K_D * np.eye(2), imp.DEMO_X_R)
    return cl.simulate(wall, controller, 1.5, q0=q0, force_delay=delay, progress=False)


def test_the_delay_demo_s_geometry_and_gains():
    """The 2 cm ball starts touching the wall and is asked 4 cm in: K_d and the wall in series give 104 N
    (the pad 75 N); the measured force reaches the motors with the net gain I - Λ M_d⁻¹ = -I."""
    n = imp.delay_demo_numbers()
    assert n["tip_radius"] == pytest.approx(0.02) and n["start_gap"] == pytest.approx(0.0, abs=1e-12)
    assert n["depth"] == pytest.approx(0.04)
    assert n["force_gain"] == 2.0 and n["net_force_gain"] == -1.0
    assert n["perfect sensor"]["steady_force"] == pytest.approx(3000 * 20000 / 23000 * 0.04) == pytest.approx(104.35, abs=0.01)
    assert n["soft pad"]["steady_force"] == pytest.approx(75.0)
    expected = {"perfect sensor": (60, 0, 60), "late sensor": (60, 100, -40), "more damping": (400, 100, 300),
                "soft pad": (60, 25, 35)}
    for case, (law, delay, net) in expected.items():
        got = n[case]
        assert (got["injected_damping"], got["delay_damping"], got["net_damping"]) == pytest.approx((law, delay, net))
    # the net gain is what laws.force_feedback_impedance_force does with a measured force (all else zero)
    wall = imp.stiff_wall_arm()
    Lambda = wall.true_model.task_space_inertia(wall.inverse_kinematics(imp.DEMO_START))
    M_d = imp.DEMO_INERTIA_FRACTION * Lambda
    F = np.array([7.0, -3.0])
    command = laws.force_feedback_impedance_force(F, Lambda, np.zeros(2), np.zeros(2), np.zeros(2), M_d,
                                                  np.zeros((2, 2)), np.zeros((2, 2)))
    np.testing.assert_allclose(command, (np.eye(2) - Lambda @ np.linalg.inv(M_d)) @ F, atol=1e-9)
    np.testing.assert_allclose(command, n["net_force_gain"] * F, atol=1e-9)


def test_a_late_force_sensor_makes_the_stiff_contact_ring_and_damping_cures_it():
    """The notebook's section 6, as numbers: where the small-delay estimate says the net damping on the arm is
    negative the contact rings (0 N to about 3 times the mean, off the wall ~7 % of the time); elsewhere it
    settles on the series-spring force."""
    numbers = imp.delay_demo_numbers()
    for case in imp.DEMO_B_D:
        run = _press(case)
        late = run.F[run.t > 1.0, 0]
        steady = numbers[case]["steady_force"]
        if numbers[case]["net_damping"] > 0:
            assert late.std() < 0.01 * late.mean(), case
            assert late.mean() == pytest.approx(steady, rel=0.005), case
        else:
            assert case == "late sensor"
            assert late.mean() == pytest.approx(steady, rel=0.03)
            assert 50 < late.std() < 80 and late.min() < 1.0 and 2.3 * steady < late.max() < 3.0 * steady
            assert 0.03 < 1 - run.in_contact[run.t > 0.5].mean() < 0.15


def test_force_feedback_impedance_holds_the_target_against_the_wall():
    """Steady state: K_d (x - x_r) = f_ext = -F, so F = K_d (x_r - x)."""
    wall = imp.stiff_wall_arm()
    q0 = wall.inverse_kinematics([0.58, 0.0])
    x_r = np.array([0.62, 0.0])
    controller = imp.force_feedback_impedance(0.8 * np.eye(2), 60.0 * np.eye(2), 1000.0 * np.eye(2), x_r)
    traj = cl.simulate(wall, controller, 1.5, q0=q0, progress=False)
    np.testing.assert_allclose(traj.steady("F"), 1000.0 * (x_r - traj.steady("x")), rtol=0.02, atol=0.2)


# --- the widget ----------------------------------------------------------------------------------
def test_widget_draws_the_three_regimes():
    bode, time_response = imp.impedance_curves(1.0, 40.0, 400.0)
    w, magnitude = bode["|Z(jω)|"]
    np.testing.assert_allclose(magnitude, np.abs(400.0 - w ** 2 + 40j * w), rtol=1e-9)
    assert bode["ω = k_d/b_d"][0] == [10.0, 10.0] and bode["ω = b_d/m_d"][0] == [40.0, 40.0]
    t, step = time_response["1 N step"]
    assert step[-1] == pytest.approx(1000 / 400.0, rel=1e-3)     # mm per newton at rest: 1/k_d


def test_widget_updates_within_a_tenth_of_a_second():
    live = imp.impedance_explorer()
    times = []
    for values in ({"k_d": 2000.0}, {"b_d": 3.0}, {"m_d": 0.2}, {"m_d": 1.0, "b_d": 20.0, "k_d": 400.0}):
        live.set(**values)
        times.append(live.last_update_cpu_seconds)
    assert np.median(times) < 0.25, times   # about 0.04 s unloaded: a guard against gross regressions (benchmarks/bench_widgets.py reports the speed)
    x, y = live.line_data("bode", "spring: k_d")
    assert np.nanmax(y) == pytest.approx(400.0)


def test_the_self_checks_data_and_virtual_force_are_the_exercises_laws():
    """The student build has no answers: the self-checks carry Λ as data and build form 1's force from
    the lesson's target behaviour; both must agree with course_lib.keys.laws."""
    from course_lib.keys import laws as keys_laws

    for J, M, expected in imp.SELF_CHECK_REDUNDANT:
        np.testing.assert_allclose(keys_laws.task_space_inertia(np.array(J), np.array(M)), expected, rtol=1e-12)
    rng = np.random.default_rng(7)
    for _ in range(5):
        x, dx, x_r = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        np.testing.assert_allclose(imp.virtual_force(x, dx, x_r, B_D, K_D),
                                   keys_laws.impedance_force(x, dx, x_r, B_D, K_D), rtol=1e-12)


def test_the_self_checks_run_without_the_grading_package():
    """The student release has no course_lib.keys: course_lib.impedance imports none of it, and every
    self-check judges the instructor's answers there (a fresh interpreter where keys cannot be imported)."""
    import subprocess
    import sys
    import textwrap

    script = textwrap.dedent('''
        import importlib.abc, math, sys
        class NoKeys(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path, target=None):
                if name.startswith("course_lib.keys"):
                    raise ModuleNotFoundError(name, name=name)
        sys.meta_path.insert(0, NoKeys())
        import control, numpy as np
        from course_lib import impedance as imp
        imp.check_exercise_1(lambda: "c")
        imp.check_cosine_impedance(lambda A, w, m: (A + w * w * m, 0.0, 0.0))
        imp.check_cosine_phase(lambda A, w, m, phi: (m * w * w + A * math.cos(phi), -A * math.sin(phi) / w))
        inertia = lambda J, M: np.linalg.inv(J @ np.linalg.solve(M, J.T))
        imp.check_task_space_inertia_square(inertia)
        imp.check_task_space_inertia_redundant(inertia)
        def controller(K, B, x_r):
            x_r = np.asarray(x_r)
            return lambda s, m: m.gravity_torques(s.q) + m.jacobian(s.q).T @ (-B @ s.dx - K @ (s.x - x_r))
        imp.check_stiffness(controller)
        imp.check_force_step(controller)
        imp.check_impedance_tf(lambda m, b, k: control.tf([m, b, k], [1.0]))
        imp.check_damping_for_band(lambda m, k, n: (10 ** n * m * k) ** 0.5)
        assert not [n for n in sys.modules if n.startswith("course_lib.keys")]
        print("all self-checks passed")
    ''')
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and "all self-checks passed" in run.stdout, run.stdout + run.stderr


def test_the_explorer_names_coinciding_crossovers_once_and_keeps_its_legends_off_the_data(tmp_path):
    """Issue 26.11: at the starting values both crossovers are 20 rad/s (as section 5 says): one dotted line,
    one legend entry; apart, two of each. Both legends sit beside their panels, clear of the axes (the
    curves fill them), in a figure that fits an output area at 1366x768 (880 x 560 px at 100 dpi)."""
    import matplotlib.pyplot as plt

    from conftest import read, solution_path

    live = imp.impedance_explorer()
    defaults = live.values
    assert defaults == {"m_d": 1.0, "b_d": 20.0, "k_d": 400.0}
    w1, w2 = defaults["k_d"] / defaults["b_d"], defaults["b_d"] / defaults["m_d"]
    assert w1 == w2 == 20.0
    laplace = next(c.source for c in read(solution_path("03_impedance_control")).cells if c.get("id") == "laplace")
    assert ("one line when they coincide, as at the\nstarting values $m_d = 1$ kg, $b_d = 20$ N·s/m, $k_d = 400$ N/m, "
            "where both are 20 rad/s" in laplace)

    def crossover_entries():
        names = [t.get_text() for t in live.axes["bode"].get_legend().get_texts()]
        return [name for name in names if name.startswith("ω =")]

    assert crossover_entries() == ["ω = k_d/b_d = b_d/m_d"]
    assert live.line_data("bode", "ω = b_d/m_d")[0].size == 0          # one line drawn, not two on top
    live.set(b_d=5.0)                                                  # 80 and 5 rad/s: two lines, two names
    assert crossover_entries() == ["ω = k_d/b_d", "ω = b_d/m_d"]
    assert live.line_data("bode", "ω = b_d/m_d")[0].tolist() == [5.0, 5.0]
    live.set(b_d=20.0)
    assert crossover_entries() == ["ω = k_d/b_d = b_d/m_d"]

    figure = live.figure
    width, height = figure.get_size_inches() * 100
    assert width <= 934 and height <= 650
    figure.savefig(tmp_path / "explorer.png", dpi=100)                # draws it: the extents below are real
    renderer = figure.canvas.get_renderer()
    for ax in live.axes.values():
        box, legend = ax.get_window_extent(renderer), ax.get_legend().get_window_extent(renderer)
        assert legend.x0 > box.x1 and legend.x1 <= width, (legend, box)  # beside the axes, inside the figure
    plt.close(figure)
