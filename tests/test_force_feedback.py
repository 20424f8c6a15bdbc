"""course_lib/force_feedback.py: the wall scene, the widget, and the checks of assignment 02.

The checks are run here directly (no nbgrader) on a correct answer and on typical
wrong ones, so every teaching message is tested in well under a second each; the
nbgrader round trip of the notebook is tests/test_02_jacobian_transpose.py.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

import course_lib as cl
from course_lib import force_feedback as ff


# --- a correct answer, as in the solution notebook ------------------------------------
def tip_jacobian(q, l1=0.5, l2=0.5):
    q1, q2 = q
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q1 + q2), np.cos(q1 + q2)
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def joint_torques(J, F, g=None):
    tau = np.asarray(J, float).T @ np.asarray(F, float)
    return tau if g is None else tau + g


def pi_force_step(F_d, F_tip, integral, dt, K_p, K_i, sign=1.0):
    F_e = sign * (np.asarray(F_d, float) - F_tip)
    integral = integral + F_e * dt
    K_p, K_i = (K * np.eye(len(F_e)) if np.ndim(K) == 0 else np.asarray(K) for K in (K_p, K_i))
    return F_d + K_p @ F_e + K_i @ integral, integral


class PIForceController:
    def __init__(self, F_d, K_p=0.5, K_i=20.0, dt=0.001):
        self.F_d, self.K_p, self.K_i, self.dt = np.asarray(F_d, float), K_p, K_i, dt
        self.reset()

    def reset(self):
        self.integral = np.zeros(len(self.F_d))

    def __call__(self, state, model):
        F_command, self.integral = pi_force_step(self.F_d, state.F, self.integral, self.dt, self.K_p, self.K_i)
        return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))


def fails_with(check, *args, match, **kwargs):
    with pytest.raises(AssertionError, match=match) as failure:
        check(*args, **kwargs)
    return str(failure.value)


# --- the scene ---------------------------------------------------------------------------------
def test_open_loop_error_is_the_gravity_model_error_through_J_inverse_transpose():
    F_d = np.array([10.0, 0.0])
    exact = ff.press(ff.open_loop_controller(F_d), mass_scale=1.0)
    np.testing.assert_allclose(exact.steady("F"), F_d, atol=0.02)
    heavy = ff.press(ff.open_loop_controller(F_d), mass_scale=1.2)
    plant, q = ff.wall_plant(), heavy.q[-1]
    dg = plant.internal_model(mass_scale=1.2).gravity_torques(q) - plant.true_model.gravity_torques(q)
    predicted = F_d + np.linalg.solve(plant.true_model.jacobian(q).T, dg)
    F = heavy.steady("F")
    assert np.linalg.norm(F - F_d) > 0.1 * np.linalg.norm(F_d), "the demo must show a clear open-loop error"
    np.testing.assert_allclose(F, predicted, atol=0.1)  # the rest: the ball's radius as a lever arm


def test_pi_removes_the_error_that_open_loop_leaves():
    traj = ff.press(PIForceController([10.0, 0.0]), mass_scale=1.2)
    np.testing.assert_allclose(traj.steady("F"), [10.0, 0.0], atol=0.02)


# --- checks accept the right answer, fast -------------------------------------------------------
def test_the_right_answers_pass_the_self_checks_and_the_hidden_tests_in_seconds():
    rng = np.random.default_rng()
    started = time.perf_counter()
    ff.check_tip_jacobian(tip_jacobian)
    ff.check_tip_jacobian(tip_jacobian, trials=5, rng=rng)
    ff.check_joint_torques(joint_torques)
    ff.check_joint_torques(joint_torques, rng=rng)
    ff.check_pi_step(pi_force_step)
    ff.check_pi_step(pi_force_step, rng=rng)
    ff.check_pi_controller(PIForceController)
    ff.check_pi_controller(PIForceController, cases=3, rng=rng)
    ff.check_pi_reset(PIForceController)
    ff.check_pi_reset(PIForceController, rng=rng)
    assert time.perf_counter() - started < 3.0


def test_the_hidden_simulation_test_is_not_flaky():
    """Fifteen random cases: the reference controller always lands within 2 %."""
    rng = np.random.default_rng(7)
    for _ in range(5):
        ff.check_pi_controller(PIForceController, cases=3, rng=rng)


# --- and explain the typical mistakes --------------------------------------------------------
def test_transposed_jacobian_is_named():
    fails_with(ff.check_tip_jacobian, lambda q, l1, l2: tip_jacobian(q, l1, l2).T, trials=3,
               rng=np.random.default_rng(), match="returned the transpose of J")


def test_library_jacobian_is_refused():
    fails_with(ff.check_tip_jacobian, lambda q, l1, l2: cl.planar_jacobian(q, l1, l2), match="library Jacobian")


def test_hard_coded_jacobian_fails_on_random_input():
    fixed = tip_jacobian(np.array([0.3, 0.8]))
    ff.check_tip_jacobian(lambda q, l1, l2: fixed)  # the self-check's configuration...
    fails_with(ff.check_tip_jacobian, lambda q, l1, l2: fixed, trials=5, rng=np.random.default_rng(),
               match="expected")  # ...but not the hidden ones


def test_missing_transpose_is_named_for_square_and_non_square_jacobians():
    def no_transpose(J, F, g=None):
        return np.asarray(J) @ F + (0.0 if g is None else g)
    fails_with(ff.check_joint_torques, no_transpose, match=r"returned J @ F")
    fails_with(ff.check_joint_torques, no_transpose, rng=np.random.default_rng(), match=r"returned J @ F")
    square_ok = lambda J, F, g=None: no_transpose(J, F, g) if J.shape[0] != J.shape[1] else joint_torques(J, F, g)
    fails_with(ff.check_joint_torques, square_ok, rng=np.random.default_rng(),
               match=r"did you multiply by J instead of J.T")


def test_column_shaped_torques_and_forgotten_gravity_are_named():
    fails_with(ff.check_joint_torques, lambda J, F, g=None: joint_torques(J, F, g).reshape(-1, 1),
               match=r"expected shape \(2,\), got shape \(2, 1\).*flatten")
    fails_with(ff.check_joint_torques, lambda J, F, g=None: joint_torques(J, F), rng=np.random.default_rng(),
               match="left out the gravity torques")


def test_lesson_numbers_only_pass_the_visible_check():
    lesson = {(3.0, 1.0): [3.0, 7.0], (2.0, 0.5): [2.0, 4.5]}
    ff.check_joint_torques(lambda J, F, g=None: np.array(lesson[tuple(F)]))
    with pytest.raises(AssertionError):
        ff.check_joint_torques(lambda J, F, g=None: np.array(lesson.get(tuple(F), [3.0, 7.0])),
                               rng=np.random.default_rng())


def test_sign_error_in_the_force_error_is_named():
    flipped = lambda *args: pi_force_step(*args, sign=-1.0)
    fails_with(ff.check_pi_step, flipped, rng=np.random.default_rng(), match="the force error has the wrong sign")

    class Flipped(PIForceController):
        def __call__(self, state, model):
            F_command, self.integral = flipped(self.F_d, state.F, self.integral, self.dt, self.K_p, self.K_i)
            return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))
    fails_with(ff.check_pi_controller, Flipped, match=r"unstable.*check the sign of F_e")


def test_elementwise_gain_matrices_are_named():
    def elementwise(F_d, F_tip, integral, dt, K_p, K_i):
        F_e = F_d - F_tip
        integral = integral + F_e * dt
        return F_d + np.diag(np.atleast_2d(K_p)) * F_e + np.diag(np.atleast_2d(K_i)) * integral, integral
    fails_with(ff.check_pi_step, elementwise, rng=np.random.default_rng(), match="multiply with @")


def test_either_order_of_integral_update_is_accepted():
    def integrate_after(F_d, F_tip, integral, dt, K_p, K_i):
        command, _ = pi_force_step(F_d, F_tip, integral, 0.0, K_p, K_i)
        return command, integral + (F_d - F_tip) * dt
    ff.check_pi_step(integrate_after, rng=np.random.default_rng())


def test_integral_that_survives_reset_is_named():
    class KeptInInit(PIForceController):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.integral = np.zeros(2)

        def reset(self):
            pass
    fails_with(ff.check_pi_reset, KeptInInit, match="reset\\(\\) does not clear the integral")
    fails_with(ff.check_pi_reset, KeptInInit, rng=np.random.default_rng(), match="does not clear the integral")
    ff.check_pi_controller(KeptInInit, cases=3, rng=np.random.default_rng())  # the steady force alone is fine


def test_integral_at_module_level_is_named():
    shared = {"integral": np.zeros(2)}

    class ModuleLevel(PIForceController):
        def reset(self):
            integral = np.zeros(2)  # noqa: F841 -- the classic local-variable slip

        def __call__(self, state, model):
            F_command, shared["integral"] = pi_force_step(self.F_d, state.F, shared["integral"], self.dt,
                                                          self.K_p, self.K_i)
            return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))
    fails_with(ff.check_pi_reset, ModuleLevel, match="does not clear the integral")


def test_integral_shared_between_instances_is_named():
    class Shared(PIForceController):
        integral = np.zeros(2)

        def reset(self):
            if not hasattr(self, "started"):
                self.started = True
                self.integral[:] = 0.0  # clears the class's array once per instance: runs still interfere

    fails_with(ff.check_pi_reset, Shared, match="does not clear|shared between controllers")


def test_controller_returning_nan_or_a_column_is_stopped_with_the_simulators_message():
    class NaN(PIForceController):
        def __call__(self, state, model):
            return np.full(2, np.nan)
    message = fails_with(ff.check_pi_controller, NaN, match="torques must be finite numbers")
    assert "case 1 of 1" in message and "F_d = [10.0, 0.0] N" in message
    fails_with(ff.check_pi_reset, NaN, match="non-finite torques")

    class Column(PIForceController):
        def __call__(self, state, model):
            return super().__call__(state, model).reshape(2, 1)
    fails_with(ff.check_pi_controller, Column, match=r"shape \(2, 1\).*np.ravel")


def test_unfinished_answers_say_so():
    def stub(*args, **kwargs):
        raise NotImplementedError()

    class Stub(PIForceController):
        def __call__(self, state, model):
            raise NotImplementedError()
    fails_with(ff.check_tip_jacobian, stub, match="NotImplementedError")
    fails_with(ff.check_joint_torques, stub, match="NotImplementedError")
    fails_with(ff.check_pi_step, stub, match="NotImplementedError")
    fails_with(ff.check_pi_controller, stub, match="still raises NotImplementedError")
    fails_with(ff.check_pi_controller, Stub, match="still raises NotImplementedError")
    fails_with(ff.check_pi_reset, stub, match="NotImplementedError")


# --- the widget --------------------------------------------------------------------------------
def test_widget_redraws_within_about_a_tenth_of_a_second():
    live = ff.force_widget(PIForceController)
    times = []
    for values in (dict(K_p=1.0), dict(K_i=40.0), dict(mass_scale=0.8), dict(K_p=0.2, K_i=5.0)):
        live.set(**values)
        assert live.error.value == "", live.error.value
        times.append(live.last_update_seconds)
    t, F = live.line_data("force", "PI feedback")
    assert t[-1] == pytest.approx(0.999) and abs(F[-1] - 10.0) < 1.0
    print(f"widget update: median {np.median(times) * 1000:.0f} ms, max {max(times) * 1000:.0f} ms")
    assert np.median(times) < 0.25  # about 0.1 s on a laptop; generous for a loaded CI machine


def test_widget_shows_an_unstable_setting_as_a_message():
    live = ff.force_widget(PIForceController)
    live.set(K_p=3.0)
    assert "unstable" in live.error.value
    live.set(K_p=0.5)
    assert live.error.value == ""


def test_widget_shows_an_unfinished_controller_as_a_message():
    class Stub:
        def __init__(self, F_d, K_p=0.5, K_i=20.0, dt=0.001):
            raise NotImplementedError()
    live = ff.force_widget(Stub)
    assert "NotImplementedError" in live.error.value
