"""course_lib/impedance.py: the promised model against MuJoCo, the step metrics against
theory, the hidden-test checks on right and wrong controllers, the delay demo, the widget."""

from __future__ import annotations

import math
import time

import control
import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import course_lib as cl  # noqa: E402
import course_lib.impedance as imp  # noqa: E402

K_D = np.array([[500.0, 60.0], [60.0, 350.0]])
B_D = np.diag([15.0, 20.0])
X_R = np.array([0.6, 0.1])


def impedance_controller(K_d, B_d, x_r, stiffness_sign=-1.0, damping=True, gravity=True):
    """The form-1 law tau = g + J^T (-B_d dx - K_d (x - x_r)), with switches to break it."""
    K_d, B_d, x_r = (np.asarray(a, dtype=float) for a in (K_d, B_d, x_r))

    def controller(state, model):
        force = stiffness_sign * K_d @ (state.x - x_r) - (B_d @ state.dx if damping else 0.0)
        tau = model.jacobian(state.q).T @ force
        return tau + model.gravity_torques(state.q) if gravity else tau

    return controller


def broken(**switches):
    return lambda K_d, B_d, x_r: impedance_controller(K_d, B_d, x_r, **switches)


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


# --- the hidden-test checks ---------------------------------------------------------------------
def test_checks_pass_a_right_controller_quickly():
    started = time.perf_counter()
    imp.check_stiffness(impedance_controller, K_D, B_D, X_R)
    imp.check_force_step(impedance_controller, K_D, B_D, X_R, [3.0, 4.0])
    assert time.perf_counter() - started < 3.0   # hidden tests must take seconds, not minutes


def test_check_stiffness_names_a_flipped_spring():
    with pytest.raises(AssertionError, match="pull the tip back towards x_r"):
        imp.check_stiffness(broken(stiffness_sign=1.0), K_D, B_D, X_R)


def test_check_stiffness_catches_missing_gravity_compensation():
    with pytest.raises(AssertionError, match="gravity compensation"):
        imp.check_stiffness(broken(gravity=False), np.diag([800.0, 800.0]), B_D, X_R)


def test_check_force_step_catches_missing_damping():
    with pytest.raises(AssertionError, match="overshoot"):
        imp.check_force_step(broken(damping=False), K_D, B_D, X_R, [5.0, 0.0])


def test_check_force_step_names_a_flipped_spring():
    with pytest.raises(AssertionError, match="pull the tip back towards x_r"):
        imp.check_force_step(broken(stiffness_sign=1.0), K_D, B_D, X_R, [5.0, 0.0])


def test_checks_report_an_unfinished_or_wrong_factory():
    def unfinished(K_d, B_d, x_r):
        raise NotImplementedError()

    with pytest.raises(AssertionError, match="still raises NotImplementedError"):
        imp.check_stiffness(unfinished, K_D, B_D, X_R)
    with pytest.raises(AssertionError, match="should return a controller function"):
        imp.check_stiffness(lambda K_d, B_d, x_r: np.zeros(2), K_D, B_D, X_R)


def test_check_impedance_tf():
    s = control.tf("s")
    imp.check_impedance_tf(lambda m, b, k: m * s ** 2 + b * s + k, 2.0, 30.0, 500.0, [0.5, 5.0, 50.0])
    with pytest.raises(AssertionError, match="should return a control.TransferFunction"):
        imp.check_impedance_tf(lambda m, b, k: [m, b, k], 2.0, 30.0, 500.0, [1.0])
    with pytest.raises(AssertionError, match="the numerator is"):
        imp.check_impedance_tf(lambda m, b, k: control.tf([k, b, m], [1.0]), 2.0, 30.0, 500.0, [1.0, 10.0])
    with pytest.raises(AssertionError, match="continuous-time"):
        imp.check_impedance_tf(lambda m, b, k: control.tf([m, b, k], [1.0], 0.01), 2.0, 30.0, 500.0, [1.0])


def test_as_numbers_and_the_reference_inertia():
    assert imp.as_numbers((1, np.float64(2.5), 0), 3, "f") == [1.0, 2.5, 0.0]
    with pytest.raises(AssertionError, match="expected a tuple of 3 numbers, got 2 values"):
        imp.as_numbers((1, 2), 3, "f")
    plant = imp.free_arm()
    q = np.array([0.3, 1.1])
    np.testing.assert_allclose(
        imp.reference_task_space_inertia(plant.true_model.jacobian(q), plant.true_model.mass_matrix(q)),
        plant.true_model.task_space_inertia(q))


# --- the delay demo ------------------------------------------------------------------------------
def _press(B_d, delay, wall_stiffness=imp.WALL_STIFFNESS):
    wall = imp.stiff_wall_arm(stiffness=wall_stiffness)
    q0 = wall.inverse_kinematics([0.58, 0.0])
    M_d = 0.5 * wall.true_model.task_space_inertia(q0)
    controller = imp.force_feedback_impedance(M_d, B_d * np.eye(2), 3000.0 * np.eye(2), [0.62, 0.0])
    traj = cl.simulate(wall, controller, 1.5, q0=q0, force_delay=delay, progress=False)
    late = traj.F[traj.t > 1.0, 0]
    return late.mean(), late.std()


def test_a_late_force_sensor_makes_the_stiff_contact_ring_and_damping_cures_it():
    """The notebook's section 6, as numbers: the wall spring sits 2 cm behind, the steady force is
    the series stiffness of K_d and the wall times 2 cm minus the tip radius."""
    mean, ripple = _press(B_d=30.0, delay=0.0)
    assert ripple < 0.01 * mean
    mean_late, ripple_late = _press(B_d=30.0, delay=0.005)
    assert ripple_late > 0.3 * mean_late              # rings: the contact force swings by tens of newtons
    for cured in (_press(B_d=200.0, delay=0.005), _press(B_d=30.0, delay=0.005, wall_stiffness=5000.0)):
        assert cured[1] < 0.01 * cured[0]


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
    assert bode["ω = K_d/B_d"][0] == [10.0, 10.0] and bode["ω = B_d/M_d"][0] == [40.0, 40.0]
    t, step = time_response["1 N step"]
    assert step[-1] == pytest.approx(1000 / 400.0, rel=1e-3)     # mm per newton at rest: 1/K_d


def test_widget_updates_within_a_tenth_of_a_second():
    live = imp.impedance_explorer()
    times = []
    for values in ({"K_d": 2000.0}, {"B_d": 3.0}, {"M_d": 0.2}, {"M_d": 1.0, "B_d": 20.0, "K_d": 400.0}):
        live.set(**values)
        times.append(live.last_update_seconds)
    assert np.median(times) < 0.1, times
    x, y = live.line_data("bode", "spring: K_d")
    assert np.nanmax(y) == pytest.approx(400.0)
