"""course_lib/force_feedback/: the wall scene, the widget, and the checks of assignment 02.

The checks are run here directly (no nbgrader) on a correct answer and on typical
wrong ones, so every teaching message is tested in well under a second each: the
self-checks as `ff.check_x(answer)`, the hidden tests as `hidden.check_x(answer, rng=...)`
(`course_lib.keys.force_feedback`). The nbgrader round trip of the notebook is
tests/test_02_jacobian_transpose.py.
"""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

import course_lib as cl
from course_lib import force_feedback as ff
from course_lib.keys import force_feedback as hidden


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


def fails_with(check, *args, match=None, code=None, **kwargs):
    """The failure's text, which `match` must match; with `code`, also the diagnosis code it carries (what
    instructor/stats.py counts)."""
    with pytest.raises(AssertionError, match=match) as failure:
        check(*args, **kwargs)
    if code is not None:
        assert failure.value.diagnosis == code, str(failure.value)
    return str(failure.value)


def check(name, answer, rng=None):
    """The self-check `ff.<name>(answer)` without `rng`, the hidden test `hidden.<name>(answer, rng=rng)` with it."""
    return getattr(ff, name)(answer) if rng is None else getattr(hidden, name)(answer, rng=rng)


# --- typical slips of the PI step, and the diagnosis code each carries (what instructor/stats.py counts) ---------
def flipped_step(*args):
    """F_e = F_tip - F_d: positive feedback."""
    return pi_force_step(*args, sign=-1.0)


def elementwise_step(F_d, F_tip, integral, dt, K_p, K_i):
    """Gain matrices multiplied elementwise (their diagonals), not with @."""
    F_e = F_d - F_tip
    integral = integral + F_e * dt
    return F_d + np.diag(np.atleast_2d(K_p)) * F_e + np.diag(np.atleast_2d(K_i)) * integral, integral


def step_without_dt(F_d, F_tip, integral, dt, K_p, K_i):
    """The integral grown by F_e, not by F_e * dt."""
    return pi_force_step(F_d, F_tip, integral, 1.0, K_p, K_i)


STEP_SLIPS = {"force-error-sign": flipped_step, "elementwise-gains": elementwise_step,
              "integral-without-dt": step_without_dt, "not-two-arrays": lambda *args: pi_force_step(*args)[0]}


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
    started = time.process_time()
    ff.check_tip_jacobian(tip_jacobian)
    hidden.check_tip_jacobian(tip_jacobian, rng=rng)
    ff.check_joint_torques(joint_torques)
    hidden.check_joint_torques(joint_torques, rng=rng)
    ff.check_pi_step(pi_force_step)
    hidden.check_pi_step(pi_force_step, rng=rng)
    ff.check_pi_controller(PIForceController)
    hidden.check_pi_controller(PIForceController, rng=rng)
    ff.check_pi_reset(PIForceController)
    hidden.check_pi_reset(PIForceController, rng=rng)
    assert time.process_time() - started < 3.0


def test_the_hidden_simulation_test_is_not_flaky():
    """Sixteen random cases (eight hidden tests of two runs each): the reference controller always lands
    within 2 %."""
    rng = np.random.default_rng(7)
    for _ in range(8):
        hidden.check_pi_controller(PIForceController, rng=rng)


# --- and explain the typical mistakes --------------------------------------------------------
def test_transposed_jacobian_is_named():
    fails_with(hidden.check_tip_jacobian, lambda q, l1, l2: tip_jacobian(q, l1, l2).T, trials=3,
               rng=np.random.default_rng(), match="returned the transpose of J")


def test_library_jacobians_are_refused_by_identity():
    """The analytic Jacobian (course_lib.keys.laws.planar_jacobian: the grading machine's only) is refused by the
    hidden test, which alone knows it; MuJoCo's by the self-check too; `cl.planar_jacobian` is not there at all."""
    import mujoco

    from course_lib.keys.laws import planar_jacobian as pj
    fails_with(hidden.check_tip_jacobian, lambda q, l1, l2: pj(q, l1, l2), rng=np.random.default_rng(2),
               match="runs course_lib.planar_jacobian")
    fails_with(hidden.check_tip_jacobian, pj, rng=np.random.default_rng(3), match="runs course_lib.planar_jacobian")
    fails_with(hidden.check_tip_jacobian, lambda q, l1, l2: cl.planar_jacobian(q, l1, l2), rng=np.random.default_rng(1),
               match="no planar_jacobian: the arm's Jacobian is an exercise")

    def with_mujoco(q, l1=0.5, l2=0.5):
        plant = cl.planar_arm(l1=l1, l2=l2)
        plant.mj_data.qpos[:2] = q
        mujoco.mj_forward(plant.mj_model, plant.mj_data)
        jac = np.zeros((3, plant.mj_model.nv))
        mujoco.mj_jacSite(plant.mj_model, plant.mj_data, jac, None, plant.site)
        return jac[[0, 2]][:, :2]
    fails_with(ff.check_tip_jacobian, with_mujoco, match="mujoco.mj_jacSite")
    fails_with(hidden.check_tip_jacobian, with_mujoco, rng=np.random.default_rng(4), match="mujoco.mj_jacSite")


def test_the_jacobian_of_a_plant_built_inside_the_answer_is_refused():
    """What the answer's code names does not show it (cl.planar_arm(...).true_model.jacobian): what runs does."""
    answer = lambda q, l1, l2: cl.planar_arm(l1=l1, l2=l2).true_model.jacobian(q)  # noqa: E731
    fails_with(hidden.check_tip_jacobian, answer, rng=np.random.default_rng(), match="RobotModel.jacobian")
    fails_with(ff.check_tip_jacobian, answer, match="RobotModel.jacobian")


def test_a_helper_of_ones_own_named_like_a_library_function_is_fine():
    def planar_jacobian(q, l1=0.5, l2=0.5):
        return tip_jacobian(q, l1, l2)

    def jacobian(q, l1, l2):
        return planar_jacobian(q, l1, l2)
    hidden.check_tip_jacobian(jacobian, rng=np.random.default_rng())


def test_hard_coded_jacobian_fails_on_random_input():
    fixed = tip_jacobian(np.array([0.3, 0.8]))
    ff.check_tip_jacobian(lambda q, l1, l2: fixed)  # the self-check's configuration...
    fails_with(hidden.check_tip_jacobian, lambda q, l1, l2: fixed, trials=5, rng=np.random.default_rng(),
               match="expected")  # ...but not the hidden ones


def test_missing_transpose_is_named_for_square_and_non_square_jacobians():
    def no_transpose(J, F, g=None):
        return np.asarray(J) @ F + (0.0 if g is None else g)
    fails_with(ff.check_joint_torques, no_transpose, match=r"returned J @ F")
    fails_with(hidden.check_joint_torques, no_transpose, rng=np.random.default_rng(), match=r"returned J @ F")
    square_ok = lambda J, F, g=None: no_transpose(J, F, g) if J.shape[0] != J.shape[1] else joint_torques(J, F, g)
    fails_with(hidden.check_joint_torques, square_ok, rng=np.random.default_rng(),
               match=r"did you multiply by J instead of J.T")


def test_column_shaped_torques_and_forgotten_gravity_are_named():
    fails_with(ff.check_joint_torques, lambda J, F, g=None: joint_torques(J, F, g).reshape(-1, 1),
               match=r"expected shape \(2,\), got shape \(2, 1\).*flatten")
    fails_with(hidden.check_joint_torques, lambda J, F, g=None: joint_torques(J, F), rng=np.random.default_rng(),
               match="left out the gravity torques")


def test_lesson_numbers_only_pass_the_visible_check():
    lesson = {(3.0, 1.0): [3.0, 7.0], (2.0, 0.5): [2.0, 4.5]}
    ff.check_joint_torques(lambda J, F, g=None: np.array(lesson[tuple(F)]))
    with pytest.raises(AssertionError):
        hidden.check_joint_torques(lambda J, F, g=None: np.array(lesson.get(tuple(F), [3.0, 7.0])),
                                   rng=np.random.default_rng())


def test_sign_error_in_the_force_error_is_named():
    fails_with(hidden.check_pi_step, flipped_step, rng=np.random.default_rng(),
               match="the force error has the wrong sign")

    class Flipped(PIForceController):
        def __call__(self, state, model):
            F_command, self.integral = flipped_step(self.F_d, state.F, self.integral, self.dt, self.K_p, self.K_i)
            return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))
    fails_with(ff.check_pi_controller, Flipped, match=r"wrong way round.*check the sign of F_e")


def test_elementwise_gain_matrices_are_named_on_every_draw():
    fails_with(ff.check_pi_step, elementwise_step, match="multiply with @")  # the self-check has matrices too
    for seed in range(20):
        fails_with(hidden.check_pi_step, elementwise_step, rng=np.random.default_rng(seed), match="multiply with @")


@pytest.mark.parametrize("code", sorted(STEP_SLIPS))
def test_each_slip_of_the_pi_step_carries_its_diagnosis_code_on_every_draw(code):
    for rng in [None, *map(np.random.default_rng, range(20))]:       # None: the self-check
        fails_with(check, "check_pi_step", STEP_SLIPS[code], rng=rng, code=code)


def test_gains_come_as_the_text_promises_plain_floats_and_matrices():
    seen = []

    def typed(F_d, F_tip, integral, dt, K_p, K_i):  # a right answer that relies on the promise
        seen.append((type(K_p), type(K_i)))
        n = len(F_d)
        K_p = K_p * np.eye(n) if isinstance(K_p, (int, float)) else K_p
        K_i = K_i * np.eye(n) if isinstance(K_i, (int, float)) else K_i
        F_e = F_d - F_tip
        integral = integral + F_e * dt
        return F_d + K_p @ F_e + K_i @ integral, integral
    for rng in (None, np.random.default_rng()):
        check("check_pi_step", typed, rng=rng)
    assert set(seen) == {(float, float), (np.ndarray, np.ndarray)}


def test_random_gain_matrices_are_clearly_not_diagonal():
    for seed in range(50):
        K = hidden.gain_matrix(np.random.default_rng(seed), 3, 1.0)
        off = np.abs(K - np.diag(np.diag(K)))
        assert off[~np.eye(3, dtype=bool)].min() >= 0.2


def test_either_order_of_integral_update_is_accepted():
    def integrate_after(F_d, F_tip, integral, dt, K_p, K_i):
        command, _ = pi_force_step(F_d, F_tip, integral, 0.0, K_p, K_i)
        return command, integral + (F_d - F_tip) * dt
    hidden.check_pi_step(integrate_after, rng=np.random.default_rng())


def test_integral_that_survives_reset_is_named():
    class KeptInInit(PIForceController):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.integral = np.zeros(2)

        def reset(self):
            pass
    fails_with(ff.check_pi_reset, KeptInInit, match="reset\\(\\) does not clear the integral",
               code="reset-keeps-integral")
    fails_with(hidden.check_pi_reset, KeptInInit, rng=np.random.default_rng(), match="does not clear the integral",
               code="reset-keeps-integral")
    hidden.check_pi_controller(KeptInInit, rng=np.random.default_rng())  # the law and the steady force alone are fine


def test_a_controller_without_reset_is_named():
    class NoReset:
        def __init__(self, F_d, K_p, K_i, dt=0.001):
            self.inner = PIForceController(F_d, K_p, K_i, dt)

        def __call__(self, state, model):
            return self.inner(state, model)
    for rng in (None, np.random.default_rng()):
        fails_with(check, "check_pi_reset", NoReset, rng=rng, match=r"has no reset\(\) method", code="no-reset-method")


def test_integral_at_module_level_is_named():
    shared = {"integral": np.zeros(2)}

    class ModuleLevel(PIForceController):
        def reset(self):
            shared["integral"] = np.zeros(2)  # cleared for everyone: fine for one run at a time

        def __call__(self, state, model):
            F_command, shared["integral"] = pi_force_step(self.F_d, state.F, shared["integral"], self.dt,
                                                          self.K_p, self.K_i)
            return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))
    ff.check_pi_controller(ModuleLevel)  # one controller at a time cannot see it...
    for rng in (None, np.random.default_rng()):  # ...two controllers called in turn do
        fails_with(check, "check_pi_reset", ModuleLevel, rng=rng, match="the integral is shared between controllers",
                   code="integral-shared-between-controllers")


def test_integral_shared_between_instances_is_named():
    class Shared(PIForceController):
        integral = np.zeros(2)

        def reset(self):
            self.integral[:] = 0.0  # clears the class's array: every instance adds to the same one

        def __call__(self, state, model):
            F_e = self.F_d - state.F
            self.integral += F_e * self.dt
            F_command = self.F_d + self.K_p * F_e + self.K_i * self.integral
            return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))
    ff.check_pi_controller(Shared)
    fails_with(hidden.check_pi_reset, Shared, rng=np.random.default_rng(), match="shared between controllers",
               code="integral-shared-between-controllers")


def test_part_c_grades_the_state_alone_so_a_slip_of_parts_a_and_b_costs_nothing_there():
    """Issue 25.5: a pi_force_step that grows the integral by F_e (no dt), and other slips of the law
    (a doubled K_i, J instead of J^T, a law that reads the integral twice), lose their points in parts (a)
    and (b) and keep part (c)'s, over many draws: part (c) grades only the integral's state."""
    def wrong_law(step=pi_force_step, scale=1.0, transpose=True, twice=False):
        class Wrong(PIForceController):
            def __call__(self, state, model):
                F_command, self.integral = step(self.F_d, state.F, self.integral, self.dt, self.K_p,
                                                scale * np.asarray(self.K_i))
                if twice:
                    F_command = F_command + self.K_i * self.integral
                J = model.jacobian(state.q)
                return joint_torques(J if transpose else J.T, F_command, model.gravity_torques(state.q))
        return Wrong

    fails_with(ff.check_pi_step, step_without_dt, match="add this step's error times dt to the integral")
    fails_with(hidden.check_pi_step, step_without_dt, rng=np.random.default_rng(0), match="times dt")
    for wrong in (wrong_law(step_without_dt), wrong_law(scale=2.0), wrong_law(transpose=False),
                  wrong_law(twice=True)):
        fails_with(ff.check_pi_controller, wrong, match="PIForceController")
        ff.check_pi_reset(wrong)
        for seed in range(20):
            fails_with(hidden.check_pi_law, wrong, rng=np.random.default_rng(seed), match="PIForceController")
            hidden.check_pi_reset(wrong, rng=np.random.default_rng(seed))


def test_a_controller_without_state_or_output_earns_no_reset_point():
    class Zero(PIForceController):
        def __call__(self, state, model):
            return np.zeros(2)

    class GravityOnly(PIForceController):  # constant torques: no integral at all
        def __call__(self, state, model):
            return model.gravity_torques(state.q)

    class NoIntegral(PIForceController):
        def __call__(self, state, model):
            F_command, _ = pi_force_step(self.F_d, state.F, np.zeros(2), self.dt, self.K_p, self.K_i)
            return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))
    for wrong in (Zero, GravityOnly, NoIntegral):
        for rng in (None, np.random.default_rng()):
            message = fails_with(check, "check_pi_reset", wrong, rng=rng, match="its torques should change",
                                 code="keeps-no-integral")
            assert "F_d = [" in message and "K_i = 20" in message  # the inputs, to rerun the case


# --- the controller's law, called directly (integral action hides these in simulation) ---------
def _controller(**changes):
    """The correct controller with one thing changed: the typical mistakes of part (b)."""
    plant = ff.wall_plant()

    class Wrong(PIForceController):
        def __call__(self, state, model):
            K_p, K_i = changes.get("gains", (self.K_p, self.K_i))
            F_command, self.integral = pi_force_step(self.F_d, state.F, self.integral, changes.get("dt", self.dt),
                                                     K_p, K_i, sign=-1.0 if changes.get("sign") else 1.0)
            if changes.get("no_feedforward"):
                F_command = F_command - self.F_d
            J = (plant.true_model.jacobian(state.q) if changes.get("true_J")
                 else tip_jacobian(state.q) if changes.get("own_J") else model.jacobian(state.q))
            g = plant.true_model.gravity_torques(state.q) if changes.get("true_g") else model.gravity_torques(state.q)
            if changes.get("J_not_transposed"):
                J = J.T
            return joint_torques(J, F_command, None if changes.get("no_gravity") else g)
    return Wrong


LAW_MISTAKES = {  # mistake -> what the student reads
    "no_gravity": "left out the gravity torques",
    "true_J": "computed J from the real arm",
    "own_J": "computed J from the real arm (or from link lengths of its own)",
    "true_g": "computed g~ from the real arm",
    "dt": "used a control period of 1 ms instead of the dt given to the constructor",
    "gains": "ignored the gains K_p, K_i given to the constructor",
    "no_feedforward": "left out the feedforward term",
    "J_not_transposed": "with J instead of its transpose",
    "sign": "check the sign of F_e",
}


@pytest.mark.parametrize("mistake", list(LAW_MISTAKES))
def test_a_wrong_law_that_still_settles_is_caught_by_calling_it_directly(mistake):
    value = {"dt": 0.001, "gains": (0.5, 20.0)}.get(mistake, True)
    wrong = _controller(**{mistake: value})
    if mistake not in ("no_feedforward", "sign"):  # the integral hides it: the steady force alone is fine
        traj = ff.press(wrong([10.0, 0.0]), mass_scale=1.2)
        np.testing.assert_allclose(traj.steady("F"), [10.0, 0.0], atol=0.2)
    for seed in range(20):  # every random draw catches it
        rng = np.random.default_rng(seed)
        message = fails_with(hidden.check_pi_law, wrong, rng=rng, match=re.escape(LAW_MISTAKES[mistake]))
        assert "PIForceController(F_d=[" in message and "dt=" in message
    fails_with(ff.check_pi_controller, wrong, match=re.escape(LAW_MISTAKES[mistake]))  # the self-check too
    ff.check_pi_reset(wrong)  # and part (c), which grades the state, does not charge for it again
    hidden.check_pi_reset(wrong, rng=np.random.default_rng())


def test_the_law_is_named_with_the_inputs_when_no_typical_mistake_fits():
    class Doubled(PIForceController):
        def __call__(self, state, model):
            return 2 * super().__call__(state, model)
    message = fails_with(hidden.check_pi_controller, Doubled, rng=np.random.default_rng(), match="call 1")
    assert "q = [" in message and "measured so far" in message and "masses are x" in message


def test_alternative_correct_controllers_keep_their_points():
    def closure(F_d, K_p=0.5, K_i=20.0, dt=0.001):  # a factory of closures instead of a class
        memory = {}

        def controller(state, model):
            F_e = np.asarray(F_d) - state.F
            command = np.asarray(F_d) + K_p * F_e + K_i * memory["integral"]  # use, then update
            memory["integral"] = memory["integral"] + F_e * dt
            return model.gravity_torques(state.q) + model.jacobian(state.q).T @ command
        controller.reset = lambda: memory.update(integral=np.zeros(2))
        controller.reset()
        return controller

    class FromTime(PIForceController):  # the period from the state's clock, dt only for the first call
        def reset(self):
            super().reset()
            self.last_t = None

        def __call__(self, state, model):
            dt = self.dt if self.last_t is None else state.t - self.last_t
            self.last_t = state.t
            F_command, self.integral = pi_force_step(self.F_d, state.F, self.integral, dt, self.K_p, self.K_i)
            return joint_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q)), {"F": F_command}
    for right in (closure, FromTime):
        for rng in (None, np.random.default_rng()):
            check("check_pi_controller", right, rng=rng)
            check("check_pi_reset", right, rng=rng)


def test_the_course_s_own_laws_are_refused_by_identity():
    from course_lib.keys import laws

    class Library(PIForceController):
        def __call__(self, state, model):
            F_command, self.integral = laws.pi_force_step(self.F_d, state.F, self.integral, self.dt,
                                                          self.K_p, self.K_i)
            return laws.jacobian_transpose_torques(model.jacobian(state.q), F_command, model.gravity_torques(state.q))
    # the laws are the keys' (the grading machine's only): the hidden tests refuse them
    fails_with(hidden.check_pi_controller, Library, rng=np.random.default_rng(1),
               match="runs course_lib.keys.laws.pi_force_step")
    fails_with(hidden.check_pi_step, laws.pi_force_step, rng=np.random.default_rng(2),
               match="runs course_lib.keys.laws.pi_force_step")
    fails_with(hidden.check_joint_torques, lambda J, F, g=None: laws.jacobian_transpose_torques(J, F, g),
               rng=np.random.default_rng(3), match="course_lib.keys.laws.jacobian_transpose_torques")

    def pi_force_step(F_d, F_tip, integral, dt, K_p, K_i):  # a student's own, of the same name: fine
        return globals()["pi_force_step"](F_d, F_tip, integral, dt, K_p, K_i)
    hidden.check_pi_step(pi_force_step, rng=np.random.default_rng())


def test_the_reference_controller_of_the_keys_is_refused_and_is_the_law():
    """course_lib.keys.force_feedback.PIController (the grading machine's only) passes the law, so
    handing it in, or running it, is refused by identity."""
    from course_lib.keys import force_feedback as keys

    class Borrowed(keys.PIController):
        pass
    fails_with(hidden.check_pi_controller, Borrowed, rng=np.random.default_rng(1),
               match="runs course_lib's reference PI controller")
    fails_with(hidden.check_pi_controller, Borrowed, rng=np.random.default_rng(), match="reference PI controller")
    traj = ff.press(keys.PIController([10.0, 0.0]), mass_scale=1.2)
    np.testing.assert_allclose(traj.steady("F"), [10.0, 0.0], atol=0.02)


def test_the_law_table_is_the_tests_own_controller():
    """The expected torques of part (b), computed by the keys, are those of this file's controller."""
    from course_lib.keys import force_feedback as keys

    case = hidden.direct_case(np.random.default_rng(5))
    table = keys.pi_law_table(np.array([s.q for s in case.states]), np.array([s.F for s in case.states]), case.F_d,
                              case.K_p, case.K_i, case.dt, case.mass_scale, np.array(case.lengths))
    controller = PIForceController(case.F_d, case.K_p, case.K_i, case.dt)
    got = np.array([controller(state, case.model) for state in case.states])
    np.testing.assert_allclose(table["right"][0], got, rtol=1e-9, atol=1e-9)
    assert set(table) == {"right", *ff.LAW_MISTAKES}
    assert not np.allclose(table["right"][1], got)      # the other order of the integral's update


def test_controller_returning_nan_or_a_column_is_named_with_its_inputs():
    class NaN(PIForceController):
        def __call__(self, state, model):
            return np.full(2, np.nan)
    message = fails_with(ff.check_pi_controller, NaN, match="returned non-finite torques")
    assert "F = [3.0, 0.4] N" in message
    fails_with(ff.check_pi_reset, NaN, match="non-finite torques")

    class Column(PIForceController):
        def __call__(self, state, model):
            return super().__call__(state, model).reshape(2, 1)
    fails_with(ff.check_pi_controller, Column, match=r"shape \(2, 1\).*np.ravel")
    for wrong, match, code in ((NaN, "non-finite torques", "non-finite-torques"),
                               (Column, r"shape \(2, 1\)", "torques-not-shape-2")):
        fails_with(ff.check_pi_controller, wrong, match=match, code=code)
        for seed in (0, 1):
            fails_with(hidden.check_pi_law, wrong, rng=np.random.default_rng(seed), match=match, code=code)


def test_an_unstable_controller_is_stopped_with_the_simulators_message():
    class TooStiff(PIForceController):
        def __init__(self, F_d, K_p=0.5, K_i=20.0, dt=0.001):
            super().__init__(F_d, K_p=K_p, K_i=K_i, dt=dt)
            self.K_p *= 8.0 if dt == 0.001 else 1.0  # the law is right when called directly, wild in simulation
    fails_with(ff.check_pi_controller, TooStiff, match=r"case 1 of 1 \(F_d = \[10.0, 0.0\] N.*the simulation stopped")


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
        times.append(live.last_update_cpu_seconds)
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
