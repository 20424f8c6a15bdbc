"""The lesson's laws, course_lib/laws.py, and the exercises' laws, course_lib/keys/laws.py (instructor
only): every docstring example runs, and each law agrees with the physics it promises."""

from __future__ import annotations

import doctest

import numpy as np
import pytest

import course_lib as cl
from course_lib import laws
from course_lib.keys import laws as keys_laws


def test_docstring_examples():
    for module in (laws, keys_laws):
        result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert result.attempted >= len(module.__all__) and result.failed == 0, module.__name__


def test_the_exercises_laws_are_in_the_keys_only():
    """The public modules never reach the grading package: on every machine `laws.<exercise>` and
    `cl.planar_jacobian` say they are exercises, with what to do instead."""
    for name in laws.EXERCISES:
        assert name not in vars(laws) and name in keys_laws.__all__
        with pytest.raises(AttributeError, match=f"course_lib.laws has no {name}: it is an exercise of the course"):
            getattr(laws, name)
    for where in (cl, cl.arm):
        with pytest.raises(AttributeError, match="no planar_jacobian: the arm's Jacobian is an exercise.*model.jacobian"):
            where.planar_jacobian
    assert callable(keys_laws.planar_jacobian)


def test_analytic_jacobian_matches_mujoco_at_random_configurations():
    rng = np.random.default_rng(20261216)
    for _ in range(25):
        l1, l2 = rng.uniform(0.2, 1.0, 2)
        q = rng.uniform(-np.pi, np.pi, 2)
        np.testing.assert_allclose(cl.planar_arm(l1=l1, l2=l2).true_model.jacobian(q),
                                   keys_laws.planar_jacobian(q, l1, l2), atol=1e-12)


@pytest.mark.parametrize("K", [2.0, np.float32(2.0), np.array(2.0), [2.0, 2.0], np.diag([2.0, 2.0])])
def test_a_gain_may_be_a_number_a_diagonal_or_a_matrix(K):
    np.testing.assert_array_equal(laws.gain(K, 2), 2 * np.eye(2))


def test_a_gain_of_the_wrong_size_is_refused_by_name():
    with pytest.raises(ValueError, match="K_p should be a plain number or a 2x2 matrix"):
        laws.gain(np.ones((3, 3)), 2, "K_p")
    with pytest.raises(TypeError, match="K_i should be numbers"):
        laws.gain("stiff", 2, "K_i")


def test_pi_step_with_matrices_equals_the_scalar_form_on_a_diagonal():
    args = ([10.0, 0.0], [9.0, 0.5], [0.1, -0.2], 0.001)
    scalar = keys_laws.pi_force_step(*args, 0.5, 20.0)
    matrix = keys_laws.pi_force_step(*args, 0.5 * np.eye(2), np.diag([20.0, 20.0]))
    for a, b in zip(scalar, matrix):
        np.testing.assert_allclose(a, b)


def test_task_space_inertia_of_a_square_jacobian_is_J_inverse_transposed_M_J_inverse():
    rng = np.random.default_rng(1)
    J, R = rng.normal(size=(2, 2)) + 2 * np.eye(2), rng.normal(size=(2, 2))
    M = R @ R.T + np.eye(2)
    Jinv = np.linalg.inv(J)
    np.testing.assert_allclose(keys_laws.task_space_inertia(J, M), Jinv.T @ M @ Jinv, rtol=1e-10)


def test_form_1_is_the_full_law_when_the_target_inertia_is_the_robots():
    rng = np.random.default_rng(2)
    J, Lambda = rng.normal(size=(2, 2)), np.diag([2.0, 3.0])
    x, dx, ddx, x_r, eta = (rng.normal(size=2) for _ in range(5))
    K_d, B_d = np.array([[500.0, 60.0], [60.0, 350.0]]), np.diag([15.0, 20.0])
    full = laws.impedance_torques(J, Lambda, eta, x, dx, ddx, x_r, Lambda, B_d, K_d)
    np.testing.assert_allclose(full, J.T @ (eta + keys_laws.impedance_force(x, dx, x_r, B_d, K_d)))


def test_form_2_feeds_the_force_back_with_the_gain_one_minus_lambda_over_m_d():
    Lambda, M_d = np.diag([2.0, 2.0]), np.diag([1.0, 1.0])
    at_rest = dict(Lambda=Lambda, x=[0.6, 0.0], dx=[0.0, 0.0], x_r=[0.6, 0.0], M_d=M_d, B_d=10.0, K_d=100.0)
    F = np.array([5.0, -2.0])
    np.testing.assert_allclose(laws.force_feedback_impedance_force(F, **at_rest),
                               (np.eye(2) - Lambda @ np.linalg.inv(M_d)) @ F)


def test_admittance_steps_follow_the_exact_mass_spring_damper():
    M_d, B_d, K_d, f, dt = 1.5, 20.0, 400.0, 8.0, 1e-4
    x_c, dx_c, t = 0.0, 0.0, 0.0
    for _ in range(5000):
        x_c, dx_c = keys_laws.admittance_step(x_c, dx_c, f, 0.0, M_d, B_d, K_d, dt)
        t += dt
    wn, zeta = np.sqrt(K_d / M_d), B_d / (2 * np.sqrt(K_d * M_d))
    wd = wn * np.sqrt(1 - zeta ** 2)
    exact = f / K_d * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t)))
    assert abs(float(x_c) - exact) < 1e-3 * f / K_d


def test_admittance_step_with_matrices_keeps_the_axes_apart_on_a_diagonal_target():
    x_c, dx_c = keys_laws.admittance_step([0.0, 0.0], [0.0, 0.0], [10.0, 0.0], [0.0, 0.0],
                                     np.eye(2), np.diag([20.0, 20.0]), np.diag([100.0, 100.0]), 0.001)
    np.testing.assert_allclose(x_c, [1e-5, 0.0])
    np.testing.assert_allclose(dx_c, [0.01, 0.0])


def test_position_loop_and_direct_force_offset_have_the_signs_of_the_lesson():
    assert laws.position_loop_force(0.01, 0.0, 0.0, 3000.0, 30.0) > 0     # pulled towards the command
    assert laws.position_loop_force(0.0, 0.0, 1.0, 3000.0, 30.0) < 0      # moving away is braked
    assert keys_laws.direct_force_offset(6.0, 0.0, 0.0, 2e-5, 0.0, 1e-3) > 0   # too little force: move in


def test_hybrid_errors_select_force_or_motion_per_axis():
    x, x_d, F, F_d = [0.3, 0.5, 0.1], [0.35, 0.55, 0.0], [0.0, 1.0, 8.0], [0.0, 0.0, 10.0]
    np.testing.assert_allclose(keys_laws.hybrid_errors(x, x_d, F, F_d, [1, 1, 1]), [0.0, 1.0, -2.0])
    np.testing.assert_allclose(keys_laws.hybrid_errors(x, x_d, F, F_d, [0, 0, 0]), [-0.05, -0.05, 0.1])


def test_jacobian_transpose_torques_add_the_gravity_torques_for_any_shape():
    rng = np.random.default_rng(3)
    for n, m in ((2, 2), (3, 2), (2, 4)):
        J, F, g = rng.normal(size=(n, m)), rng.normal(size=n), rng.normal(size=m)
        np.testing.assert_allclose(keys_laws.jacobian_transpose_torques(J, F, g), J.T @ F + g)
        np.testing.assert_allclose(keys_laws.jacobian_transpose_torques(J, F), J.T @ F)
