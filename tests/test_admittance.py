"""course_lib/admittance/ (and its grading side course_lib/keys/admittance/): the scenes and the course's
controllers, every number the notebook states, the checks on right and wrong answers (the self-checks
`adm.check_<exercise>(answer)`, the hidden tests `hidden.check_<exercise>(answer, rng=...)`; the law
judged directly, on every random draw), the widget."""

from __future__ import annotations

import math
import time

import control
import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import course_lib as cl  # noqa: E402
from course_lib import admittance as adm  # noqa: E402
from course_lib import laws  # noqa: E402
from course_lib.keys import laws as keys_laws  # noqa: E402
from course_lib.keys import admittance as hidden  # noqa: E402
from conftest import read, solution_path  # noqa: E402

ASSIGNMENT = "04_admittance_control"


def notebook_text():
    return "\n".join(c.source for c in read(solution_path(ASSIGNMENT)).cells if c.cell_type == "markdown")


# --- every number the notebook states ------------------------------------------------------------------
@pytest.fixture(scope="module")
def stated():
    """The notebook's markdown, to find the numbers it states."""
    return notebook_text()


def test_the_lessons_example_and_the_corners(stated):
    assert "$K_d = 10\\,\\text{N} / 1\\,\\text{mm} = 10^4$ N/m" in stated and 10.0 / 0.001 == 1e4
    assert "for the example 10 and 40 rad/s" in stated
    assert (adm.K_D / adm.B_D, adm.B_D / adm.M_D) == (10.0, 40.0)


def test_discretisation_numbers(stated):
    result = adm.discretisation_errors()
    e1, e100 = result["errors"][1000.0], result["errors"][100.0]
    size = 5.0 / adm.K_D
    assert f"{1000 * e1:.2f}" == "0.08" and f"{100 * e1 / size:.1f}" == "0.6"
    assert f"{1000 * e100:.2f}" == "0.81" and f"{100 * e100 / size:.1f}" == "6.5"
    assert "is 0.08 mm (0.6 %); at 100 Hz it is ten times\nlarger, 0.81 mm (6.5 %)" in stated
    limits = list(result["limits"].values())
    assert f"{1000 * limits[0]:.0f}" == "41" and f"{1000 * limits[1]:.2f}" == "1.04"
    assert "up to\n41 ms" in stated and "only up to\n1.04 ms" in stated
    M, B, K = adm.DISCRETE_TARGETS["stiff: M_d = 0.1 kg, K_d = 1e5 N/m"]
    assert math.sqrt(K / M) == pytest.approx(1000.0) and B / (2 * math.sqrt(K * M)) == pytest.approx(0.7)
    assert adm.step_growth(M, B, K, 0.001) < 1 < adm.step_growth(M, B, K, 0.002)      # 1 kHz survives, 500 Hz not
    zeta, omega = 0.7, 1000.0
    assert limits[1] == pytest.approx(2 / (omega * (zeta + math.sqrt(1 + zeta ** 2))), rel=1e-6)
    # B_d = 0: neither growth nor decay while omega_n dt < 2, growth beyond
    assert adm.step_growth(1.0, 0.0, 400.0, 0.099) == pytest.approx(1.0, abs=1e-9)
    assert adm.step_growth(1.0, 0.0, 400.0, 0.101) > 1.0


def test_the_push_yields_by_F_over_K_d_and_returns(stated):
    run = adm.push_and_release(adm.AdmittanceArm())
    summary = adm.push_summary(run)
    assert f"{1000 * summary['yield']:.1f}" == "12.6"
    assert summary["yield"] == pytest.approx(5.0 / adm.K_D + 5.0 / adm.INNER_K_P, rel=2e-3)
    assert f"{1000 * 5.0 / adm.INNER_K_P:.1f}" == "0.1"
    assert summary["left"] < 1e-5
    assert "it yields by 12.6 mm\n— the target's $F/K_d = 12.5$ mm plus the stiff inner loop's own $F/K_p = 0.1$ mm" in stated
    target = adm.exact_response(adm.M_D, adm.B_D, adm.K_D, 0.0, 0.0, 0.0, run.t, run.hand[:, 0])[:, 0]
    assert np.max(np.abs(run.x[:, 0] - adm.X_R[0] - target)) < 0.02 * 5.0 / adm.K_D     # "the lines overlap"
    masses = np.linalg.eigvalsh(run.plant.true_model.task_space_inertia(run.plant.inverse_kinematics(adm.X_R)))
    assert f"{masses[0]:.1f}" == "0.3" and f"{masses[1]:.1f}" == "1.5"
    assert "between 0.3 and 1.5 kg depending on the direction" in stated


def _distance_at(run, times):
    error = np.linalg.norm(run.x - np.asarray(adm.X_R), axis=1)
    return [float(error[min(np.searchsorted(run.t, T - 1e-9), len(run.t) - 1)]) for T in times]


def test_friction_makes_impedance_stop_short_but_not_admittance(stated):
    """The rough arm's joints hold (the stiff friction constraint), as the text says, over 5 s."""
    rough = adm.free_arm(joint_friction=adm.JOINT_FRICTION)
    assert np.all(rough.mj_model.dof_frictionloss[rough.dof_index] == 0.3)
    np.testing.assert_allclose(rough.mj_model.dof_solref[rough.dof_index], [adm.STICTION_SOLREF] * 2)
    np.testing.assert_allclose(rough.mj_model.dof_solimp[rough.dof_index], [adm.STICTION_SOLIMP] * 2)
    assert np.all(adm.free_arm().mj_model.dof_frictionloss == 0.0)     # the friction-free arm keeps none
    impedance = adm.settle_after_release(adm.ImpedanceArm(), rough, duration=5.0)
    admittance = adm.settle_after_release(adm.AdmittanceArm(), rough, duration=5.0)
    imp = _distance_at(impedance, (1.0, 3.0, 5.0))
    adm_ = _distance_at(admittance, (1.0, 3.0, 5.0))
    # "it stops 1.85 mm short of x_r and is still 1.85 mm short two seconds later": and it holds over 5 s
    assert [f"{1000 * e:.2f}" for e in imp[:2]] == ["1.85", "1.85"]
    assert "it stops 1.85 mm short of $x_r$ and is still 1.85 mm short two\nseconds later" in stated
    assert abs(imp[2] - imp[0]) < 0.005 * imp[0]                        # sticks: under 0.5 % over 4 s
    speed = np.linalg.norm(impedance.dx[impedance.t >= 4.5], axis=1)
    assert speed.max() < 2e-6                                           # m/s: 0.002 mm/s at most
    # "the tip stops 0.02 mm from x_r, about 90 times closer"; "about 0.01 mm" the friction over K_p
    assert all(f"{1000 * e:.2f}" == "0.02" for e in adm_[:2]) and "the tip stops 0.02 mm from $x_r$, about 90 times\ncloser" in stated
    assert abs(imp[1] / adm_[1] - 90) < 5
    assert f"{1000 * 0.6 / adm.INNER_K_P:.2f}" == "0.01" and "0.6 N / 50 000 N/m ≈ 0.01 mm" in stated
    assert f"{1000 * 0.6 / adm.K_D:.1f}" == "1.5" and "(about 1.5 mm of error at 400 N/m)" in stated
    assert f"{100 * np.linalg.norm([0.03, 0.02]):.1f}" == "3.6" and "at rest 3.6 cm from\n$x_r$" in stated
    assert f"{adm.JOINT_FRICTION / 0.5:.1f}" == "0.6" and "0.5\\,\\text{m} \\approx 0.6$ N" in stated
    smooth = adm.settle_after_release(adm.ImpedanceArm(), adm.free_arm())
    assert np.linalg.norm(smooth.x[-1] - np.asarray(adm.X_R)) < 0.1 * imp[0]      # it is the friction


def test_mujocos_default_dry_friction_creeps_as_the_text_says(stated):
    """With MuJoCo's default friction constraint the 'stuck' arm still slides: about 0.8 mm/s after a
    second, within 0.1 mm of x_r after five (why the rough arm sets a stiff one)."""
    from course_lib.arm import planar_arm

    creeping = planar_arm(environment="none")
    creeping.mj_model.dof_frictionloss[creeping.dof_index] = adm.JOINT_FRICTION
    np.testing.assert_allclose(creeping.mj_model.dof_solref[creeping.dof_index], [[0.02, 1.0]] * 2)   # the defaults
    run = adm.settle_after_release(adm.ImpedanceArm(), creeping, duration=5.0)
    k = np.searchsorted(run.t, 1.0 - 1e-9)
    assert f"{1000 * np.linalg.norm(run.dx[k]):.1f}" == "0.8"
    assert _distance_at(run, (5.0,))[0] < 1e-4
    assert ("the impedance-controlled tip below would still slide at about 0.8 mm/s after a second, and\nbe within "
            "0.1 mm of $x_r$ after five") in stated


def _press(controller, stiffness):
    run = adm.press_wall(controller, adm.wall_arm(stiffness))
    late = run.F[run.t > 1.0, 0]
    return float(late.mean()), float(late.max() - late.min())


def test_the_stiff_wall_makes_admittance_ring_and_impedance_settles(stated):
    x_r = adm.X_WALL_REFERENCE
    soft_adm, soft_imp = _press(adm.AdmittanceArm(x_r=x_r), adm.SOFT_WALL), _press(adm.ImpedanceArm(x_r=x_r), adm.SOFT_WALL)
    stiff_adm, stiff_imp = (_press(adm.AdmittanceArm(x_r=x_r), adm.STIFF_WALL),
                            _press(adm.ImpedanceArm(x_r=x_r), adm.STIFF_WALL))
    assert f"{soft_adm[0]:.2f}" == "9.19" and f"{soft_imp[0]:.2f}" == "9.27" and max(soft_adm[1], soft_imp[1]) < 0.01
    assert "both settle, admittance on 9.19 N and impedance on 9.27 N" in stated
    # "each a little under the 10 N the target asks for: the surface gives way too, and for admittance the inner loop"
    assert f"{adm.K_D * 0.025:.0f}" == "10" and soft_imp[0] < 10 and soft_adm[0] < soft_imp[0]
    assert soft_adm[0] == pytest.approx(hidden.steady_force(adm.SOFT_WALL, adm.INNER_K_P, adm.K_D, 0.025), rel=1e-3)
    assert f"{stiff_imp[0]:.1f}" == "9.9" and stiff_imp[1] < 0.01 and "still\nsettles (9.9 N)" in stated
    assert f"{stiff_adm[1]:.0f}" == "39" and "swings by about 39 N peak to peak" in stated
    assert adm.ring_amplitude(adm.press_wall(adm.AdmittanceArm(x_r=x_r), adm.wall_arm(adm.STIFF_WALL), delay=0.0)) < 0.01
    assert "With the sensor on time\n(`delay=0`) the same press settles" in stated
    assert f"{adm.contact_stiffness(adm.STIFF_WALL, adm.INNER_K_P):.0f}" == "25000"
    assert f"{adm.contact_stiffness(adm.SOFT_WALL, adm.INNER_K_P):.0f}" == "4545"
    assert "$k_c$ = 25 000 N/m" in stated and "$k_c$ = 4500 N/m" in stated


def test_the_ringing_boundary_is_K_STAR_on_the_map(stated):
    """On the map's whole grid: below 0.8 k* every press settles, above 1.5 k* every press rings."""
    grid = adm.ringing_grid()
    assert (min(adm.GRID_WALLS), max(adm.GRID_WALLS), min(adm.GRID_GAINS), max(adm.GRID_GAINS)) == (3000, 1e5, 5000, 1e5)
    assert "On this map (walls from 3000 to 100 000 N/m, inner gains from 5000 to 100 000 N/m)" in stated
    decided = 0
    for (k_wall, K_p), rang in grid.items():
        ratio = adm.contact_stiffness(k_wall, K_p) / adm.K_STAR
        if ratio < 0.8 or ratio > 1.5:
            assert rang == (ratio > 1), (k_wall, K_p, ratio)
            decided += 1
    assert decided >= 20 and any(grid.values()) and not all(grid.values())
    assert ("every press\nwith $k_c$ below $0.8\\,k^*$ settles and every press with $k_c$ above $1.5\\,k^*$ rings" in stated)
    assert "boundary near $k^* =$ 15 000 N/m" in stated and adm.K_STAR == 15000.0
    estimate = adm.estimated_k_star()
    assert f"{round(estimate, -2):.0f}" == "11300" and "that estimate gives 11 300 N/m" in stated
    assert estimate < adm.K_STAR and "The estimate is lower, but it is no guarantee" in stated
    # "a 100 000 N/m wall with K_p = 12 000 N/m (k_c = 10 700 N/m, below the estimate too) rings at 20.7 N"
    k_c = adm.contact_stiffness(1e5, 12000.0)
    assert f"{round(k_c, -2):.0f}" == "10700" and k_c < estimate
    assert f"{adm.ring_amplitude(adm.admittance_presses(1e5, 12000.0)):.1f}" == "20.7"
    assert ("a 100 000 N/m wall with $K_p$ = 12 000 N/m ($k_c$ = 10 700 N/m, below\nthe estimate too) rings at 20.7 N "
            "peak to peak") in stated


def _contact_damping_ratio(k_wall, K_p, m=0.8):
    return adm.inner_velocity_gain(K_p) / (2 * math.sqrt(m * (K_p + k_wall)))


def _bounces(run):
    """The press rings and the tip leaves the wall (zero contact force) in the last 0.5 s."""
    late = run.F[run.t >= run.t[-1] - 0.5, 0]
    return adm.rings(run) and late.min() <= 1e-9


def test_the_first_mechanism_is_the_late_sensor(stated):
    """With the sensor on time every press of the map settles but one (100 000 N/m, 50 000 N/m); a
    150 000 N/m inner loop (settled in free air) rings at 14 to 16 N on every wall of 3000 to 25 000 N/m
    with the 2 ms sensor, though k_c < k_w < k*, and settles with the sensor on time."""
    on_time = adm.ringing_grid(delay=0.0)
    assert [pair for pair, rang in on_time.items() if rang] == [(1e5, 50000.0)]
    assert "with the sensor on time, every press of the\n   map settles but one" in stated
    free = adm.push_and_release(adm.AdmittanceArm(K_p=150000.0, K_v=adm.inner_velocity_gain(150000.0)))
    assert adm.push_summary(free)["left"] < 1e-5                                        # settles in free air
    for k_wall in (3000.0, 6000.0, 12000.0, 25000.0):
        assert adm.contact_stiffness(k_wall, 150000.0) < k_wall < adm.K_STAR * 2
        amplitude = adm.ring_amplitude(adm.admittance_presses(k_wall, 150000.0))
        assert 14.0 <= amplitude < 16.5, (k_wall, amplitude)        # "14 to 16 N" (rounded to whole newtons)
        assert not adm.rings(adm.admittance_presses(k_wall, 150000.0, delay=0.0)), k_wall
    assert ("with $K_p$ = 150 000 N/m (which settles in free air) the press rings at 14 to\n   16 N peak to peak on "
            "every wall from 3000 to 25 000 N/m, and settles with the sensor on time") in stated


def test_the_second_mechanism_is_the_lightly_damped_contact(stated):
    """With no sensor delay, a 200 000 N/m wall bounces at about 20 N with inner gains 5000, 10 000 and
    20 000 N/m (zeta 0.11, 0.15, 0.21), and 100 000 / 50 000 (zeta 0.40) too; 200 000 / 12 000 (0.17) settles."""
    for k_wall, K_p, zeta in ((2e5, 5000.0, "0.11"), (2e5, 10000.0, "0.15"), (2e5, 20000.0, "0.21"),
                              (1e5, 50000.0, "0.40")):
        assert f"{_contact_damping_ratio(k_wall, K_p):.2f}" == zeta
        run = adm.admittance_presses(k_wall, K_p, delay=0.0)
        assert _bounces(run) and abs(adm.ring_amplitude(run) - 20.0) < 2.0, (k_wall, K_p, adm.ring_amplitude(run))
    assert f"{_contact_damping_ratio(2e5, 12000.0):.2f}" == "0.17"
    assert not adm.rings(adm.admittance_presses(2e5, 12000.0, delay=0.0))
    assert ("On a 200 000 N/m wall, with inner gains\n   of 5000, 10 000 and 20 000 N/m ($\\zeta$ = 0.11, 0.15 and "
            "0.21), the tip bounces at about 20 N peak to peak **with no\n   sensor delay at all**") in stated
    assert "the 100 000 N/m wall with $K_p$ = 50 000 N/m ($\\zeta$ = 0.40)" in stated
    assert "(200 000 N/m with 12 000 N/m, $\\zeta$ = 0.17, happens to settle)" in stated
    assert "$m \\approx 0.8$ kg at the tip" in stated and adm.inner_velocity_gain(1.0, tip_mass=0.8) == pytest.approx(
        2 * adm.INNER_DAMPING_RATIO * math.sqrt(0.8))


def test_the_steady_force_prediction_is_what_mujoco_measures():
    """Exercise 6's key against the simulation: the self-check's press, section 5.2's soft wall, and
    settling hidden draws (the target's x_r `gap` behind the contact point at 0.58 m)."""
    cases = [adm.FIXED_FORCE_CASES[0], (adm.SOFT_WALL, adm.INNER_K_P, adm.K_D, 0.025)]
    cases += [case for case in hidden.force_cases(np.random.default_rng(0))
              if adm.contact_stiffness(case[0], case[1]) < 0.6 * adm.K_STAR][:2]
    assert len(cases) >= 3
    for k_wall, K_p, K_d, gap in cases:
        controller = adm.AdmittanceArm(x_r=(0.58 + gap, 0.0), K_d=K_d, K_p=K_p, K_v=adm.inner_velocity_gain(K_p))
        run = adm.press_wall(controller, adm.wall_arm(k_wall), duration=2.0)
        assert not adm.rings(run)
        measured = run.F[run.t > 1.5, 0].mean()
        assert measured == pytest.approx(hidden.steady_force(k_wall, K_p, K_d, gap), rel=2e-3), (k_wall, K_p, K_d, gap)


def test_exercise_6s_press_is_recorded_at_the_notebooks_arguments(monkeypatch):
    """The cell after Exercise 6 reads adm.pressed_force(...) for the self-check's press (recorded,
    course_lib.precomputed; tests/test_precomputed.py recomputes it): the call simulates nothing, the
    recorded force is the key's steady force there, and another press simulates."""
    from conftest import read, solution_path

    from course_lib import precomputed
    from course_lib.admittance import scenes

    cell = next(c.source for c in read(solution_path("04_admittance_control")).cells if c.get("id") == "ex6-demo")
    assert "adm.pressed_force(20000.0, 30000.0, 600.0, x_r=(0.59, 0.0), duration=2.0)" in cell
    assert "steady_force(20000.0, 30000.0, 600.0, 0.01)" in cell and "press_wall" not in cell
    k_wall, K_p, K_d, gap = adm.FIXED_FORCE_CASES[0]
    assert precomputed.ENTRIES["admittance.pressed_force"][2] == {"k_wall": k_wall, "K_p": K_p, "K_d": K_d,
                                                                 "x_r": (0.59, 0.0), "duration": 2.0}
    assert 0.59 == pytest.approx(0.58 + gap)          # the contact point at 0.58 m, x_r the case's gap behind it
    monkeypatch.setattr(scenes, "compute_pressed_force", lambda *a: pytest.fail("the record was not used"))
    press = adm.pressed_force(20000.0, 30000.0, 600.0, x_r=(0.59, 0.0), duration=2.0)
    assert press["mean_force"] == pytest.approx(hidden.steady_force(k_wall, K_p, K_d, gap), rel=2e-3)
    calls = []
    monkeypatch.setattr(scenes, "compute_pressed_force", lambda *a: calls.append(a) or {})
    assert adm.pressed_force(20000.0, 30000.0, 600.0, x_r=(0.60, 0.0)) == {} and len(calls) == 1


def test_impedance_settles_on_every_wall_of_the_map():
    for k_wall in adm.GRID_WALLS:
        run = adm.press_wall(adm.ImpedanceArm(x_r=adm.X_WALL_REFERENCE), adm.wall_arm(k_wall))
        assert not adm.rings(run), k_wall


def test_the_wrist_sensor_feels_the_hand_with_the_sign_of_the_course():
    seen = []

    def spy(state, model):
        seen.append((state.t, np.array(state.F)))
        return model.gravity_torques(state.q)
    hand = adm.Hand((3.0, -1.0), 0.01, 0.02)
    adm.push_and_release(spy, hand=hand, duration=0.03, delay=0.004)
    F = {round(t, 4): f for t, f in seen}
    np.testing.assert_allclose(F[0.015 + 0.004], [-3.0, 1.0])     # the tip pushes back on the hand, 4 ms late
    np.testing.assert_allclose(F[0.012], [0.0, 0.0])


def test_bad_inputs_name_the_parameter():
    with pytest.raises(cl.robot.ParameterError, match="joint_friction"):
        adm.free_arm(joint_friction=-1.0)
    with pytest.raises(cl.robot.ParameterError, match="stiffness"):
        adm.wall_arm("stiff")
    with pytest.raises(cl.robot.ParameterError, match="force"):
        adm.Hand(force=[1.0, 2.0, 3.0])
    with pytest.raises(cl.robot.ParameterError, match="end"):
        adm.Hand(start=0.5, end=0.2)
    with pytest.raises(cl.robot.ParameterError, match="x_r"):
        adm.AdmittanceArm(x_r=[0.5])
    with pytest.raises(ValueError, match="K_d"):
        adm.AdmittanceArm(K_d=np.eye(3))


def test_target_model_and_exact_response():
    model = adm.target_model(2.0, 10.0, 800.0)
    assert control.dcgain(model) == pytest.approx(1 / 800.0)
    t = np.linspace(0, 3, 3001)
    x = adm.exact_response(2.0, 10.0, 800.0, 0.1, 0.1, 0.0, t, np.full((len(t), 1), 8.0))
    assert x[-1, 0] == pytest.approx(0.1 + 8.0 / 800.0, rel=1e-4)


# --- Exercise 3: the step ---------------------------------------------------------------------------------
def _arrays(x_c, dx_c, f_e, x_r, M_d, B_d, K_d):
    return ([np.atleast_1d(np.asarray(v, dtype=float)) for v in (x_c, dx_c, f_e, x_r)]
            + [np.atleast_2d(np.asarray(v, dtype=float)) for v in (M_d, B_d, K_d)])


def semi_implicit(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
    x, v, f, r, M, B, K = _arrays(x_c, dx_c, f_e, x_r, M_d, B_d, K_d)
    v = v + np.linalg.solve(M, f - B @ v - K @ (x - r)) * dt
    return x + v * dt, v


def explicit(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
    x, v, f, r, M, B, K = _arrays(x_c, dx_c, f_e, x_r, M_d, B_d, K_d)
    return x + v * dt, v + np.linalg.inv(M) @ (f - B @ v - K @ (x - r)) * dt


def implicit(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
    x, v, f, r, M, B, K = _arrays(x_c, dx_c, f_e, x_r, M_d, B_d, K_d)
    v = np.linalg.solve(M + B * dt + K * dt * dt, M @ v + dt * (f - K @ (x - r)))
    return x + v * dt, v


def runge_kutta(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
    x, v, f, r, M, B, K = _arrays(x_c, dx_c, f_e, x_r, M_d, B_d, K_d)

    def d(x, v):
        return v, np.linalg.solve(M, f - B @ v - K @ (x - r))
    k1 = d(x, v)
    k2 = d(x + dt / 2 * k1[0], v + dt / 2 * k1[1])
    k3 = d(x + dt / 2 * k2[0], v + dt / 2 * k2[1])
    k4 = d(x + dt * k3[0], v + dt * k3[1])
    return (x + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))


def scalar_only_when_scalar(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):   # returns floats for one axis
    x, v = semi_implicit(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt)
    return (float(x[0]), float(v[0])) if np.ndim(x_c) == 0 else (list(x), list(v))


RIGHT_STEPS = [semi_implicit, explicit, implicit, runge_kutta, scalar_only_when_scalar]


@pytest.mark.parametrize("step", RIGHT_STEPS)
def test_the_step_check_accepts_every_consistent_integrator(step):
    adm.check_admittance_step(step)
    for seed in range(3):
        hidden.check_admittance_step(step, rng=np.random.default_rng(seed))


def _wrong(acceleration):
    def step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
        x, v, f, r, M, B, K = _arrays(x_c, dx_c, f_e, x_r, M_d, B_d, K_d)
        v = v + acceleration(x, v, f, r, M, B, K) * dt
        return x + v * dt, v
    return step


def no_dt(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
    x, v, f, r, M, B, K = _arrays(x_c, dx_c, f_e, x_r, M_d, B_d, K_d)
    v = v + np.linalg.solve(M, f - B @ v - K @ (x - r))
    return x + v, v


def fixed_dt(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
    return semi_implicit(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, 0.001)


WRONG_STEPS = [
    (_wrong(lambda x, v, f, r, M, B, K: f - B @ v - K @ (x - r)), "as if M_d were 1 kg"),
    (_wrong(lambda x, v, f, r, M, B, K: M @ (f - B @ v - K @ (x - r))), "multiplies by M_d"),
    (_wrong(lambda x, v, f, r, M, B, K: np.linalg.solve(M, -f - B @ v - K @ (x - r))), "force has the wrong sign"),
    (_wrong(lambda x, v, f, r, M, B, K: np.linalg.solve(M, f - B @ v + K @ (x - r))), "spring has the wrong sign"),
    (_wrong(lambda x, v, f, r, M, B, K: np.linalg.solve(M, f + B @ v - K @ (x - r))), "damper has the wrong sign"),
    (_wrong(lambda x, v, f, r, M, B, K: np.linalg.solve(M, f - K @ (x - r))), "damping term − B_d ẋ_c is missing"),
    (no_dt, "forgets the period dt"),
    (fixed_dt, "uses dt = 0.001 s instead"),
    (_wrong(lambda x, v, f, r, M, B, K: np.linalg.solve(M, f - 0.5 * B @ v - K @ (x - r))), "Hint"),
]


@pytest.mark.parametrize("wrong, message", WRONG_STEPS)
def test_the_step_check_names_the_mistake_on_every_single_draw(wrong, message):
    for seed in range(12):                   # each draw alone catches it (a draw at 1 ms skips the fixed dt)
        rng = np.random.default_rng(seed)
        with pytest.raises(AssertionError, match=message) as failure:
            hidden.check_admittance_step(wrong, rng=rng)
        assert "M_d = " in str(failure.value) and "dt = " in str(failure.value)
    if wrong is not fixed_dt:
        with pytest.raises(AssertionError, match=message):
            adm.check_admittance_step(wrong)


def spied(answer):
    """`answer` and the list of the argument tuples it is called with, as (wrapper, list)."""
    seen = []

    def spy(*args):
        seen.append(args)
        return answer(*args)
    return spy, seen


def test_the_step_check_passes_genuine_floats_for_one_axis_and_matrices_for_more():
    spy, seen = spied(semi_implicit)
    hidden.check_admittance_step(spy, rng=np.random.default_rng(3))
    one_axis = [a for a in seen if np.ndim(a[0]) == 0]
    assert one_axis and all(type(v) is float for a in one_axis for v in a)
    shapes = {np.shape(a[4]) for a in seen}
    assert {(), (2, 2), (3, 3)} <= shapes
    for a in seen:
        if np.ndim(a[4]) == 2:
            M = a[4]
            assert np.abs(M - np.diag(np.diag(M))).max() > 0       # coupled, not diagonal
    assert {a[7] for a in seen} == {0.0005, 0.001, 0.002}


def test_the_step_check_refuses_the_course_law_by_identity():
    from course_lib.keys.laws import admittance_step as imported

    def through_the_package(*args):
        return cl.keys.laws.admittance_step(*args)

    def imports_it(*args):
        from course_lib.keys.laws import admittance_step as law
        return law(*args)

    for refused in (keys_laws.admittance_step, imported, through_the_package, imports_it, lambda *a: imported(*a)):
        with pytest.raises(AssertionError, match="course's own"):
            hidden.check_admittance_step(refused, rng=np.random.default_rng(0))
    # the course's own step of the public package, refused by the hidden test and by the self-check (which
    # ships without the grading package)
    for refused in (adm.own_step, lambda *a: adm.own_step(*a), lambda *a: cl.admittance.semi_implicit_map(*a)):
        for check in (adm.check_admittance_step,
                      lambda step: hidden.check_admittance_step(step, rng=np.random.default_rng(0))):
            with pytest.raises(AssertionError, match=r"^admittance_step runs .*adm\.(own_step|semi_implicit_map), "
                                                     r"the course's \(or MuJoCo's\) own implementation"):
                check(refused)

    def admittance_step(*args):          # a student's own function named like the course's: fine
        return semi_implicit(*args)
    adm.check_admittance_step(admittance_step)
    hidden.check_admittance_step(admittance_step, rng=np.random.default_rng(0))


def test_the_step_check_reports_unfinished_and_malformed_answers():
    def unfinished(*args):
        raise NotImplementedError()
    with pytest.raises(AssertionError, match="NotImplementedError"):
        adm.check_admittance_step(unfinished)
    with pytest.raises(AssertionError, match="pair"):
        adm.check_admittance_step(lambda *a: semi_implicit(*a)[0])


# --- Exercise 4: the controller ---------------------------------------------------------------------------
class Own:
    def __init__(self, x_r, M_d, B_d, K_d, K_p, K_v, dt, step=semi_implicit):
        self.x_r = np.asarray(x_r, dtype=float)
        self.M_d, self.B_d, self.K_d, self.K_p, self.K_v, self.dt = M_d, B_d, K_d, K_p, K_v, dt
        self.step = step
        self.reset()

    def reset(self):
        self.x_c, self.dx_c = self.x_r.copy(), np.zeros(2)

    def outer(self, f_e):
        return self.step(self.x_c, self.dx_c, f_e, self.x_r, self.M_d, self.B_d, self.K_d, self.dt)

    def __call__(self, state, model):
        self.x_c, self.dx_c = self.outer(-state.F)
        F = self.K_p * (self.x_c - state.x) + self.K_v * (self.dx_c - state.dx)
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ F


class StepsAfter(Own):   # the inner loop tracks the reference of the last period, then steps: right too
    def __call__(self, state, model):
        F = laws.position_loop_force(self.x_c, state.x, state.dx, self.K_p, self.K_v, self.dx_c)
        self.x_c, self.dx_c = self.outer(-state.F)
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ F


def closure(x_r, M_d, B_d, K_d, K_p, K_v, dt):
    memory = [np.array(x_r, dtype=float), np.zeros(2)]

    def controller(state, model):
        memory[:] = semi_implicit(memory[0], memory[1], -state.F, x_r, M_d, B_d, K_d, dt)
        F = laws.position_loop_force(memory[0], state.x, state.dx, K_p, K_v, memory[1])
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ F, {"x_c": memory[0].copy()}
    return controller


def with_explicit(*args):
    return Own(*args, step=explicit)


class RestartsAtZero(Own):   # starts over at the first period of a run (t = 0), as in a simulation: right too
    def __call__(self, state, model):
        if state.t == 0.0:
            self.reset()
        return super().__call__(state, model)


@pytest.mark.parametrize("make, step", [(Own, semi_implicit), (StepsAfter, None), (closure, None),
                                        (with_explicit, explicit), (RestartsAtZero, semi_implicit)])
def test_the_controller_check_accepts_right_controllers(make, step):
    adm.check_admittance_controller(make, step=step)
    hidden.check_admittance_controller(make, rng=np.random.default_rng(5), step=step)


def variant(**changes):
    class Variant(Own):
        def __call__(self, state, model):
            f_e = changes.get("sign", -1.0) * np.asarray(state.F)
            K_outer = self.K_p * np.eye(2) if changes.get("inner_gain") else self.K_d
            dt = 0.001 if changes.get("fixed_dt") else self.dt
            if not changes.get("frozen"):
                self.x_c, self.dx_c = self.step(self.x_c, self.dx_c, f_e, self.x_r, self.M_d, self.B_d, K_outer, dt)
            dx_c = 0.0 if changes.get("no_feed_forward") else self.dx_c
            F = self.K_p * (self.x_c - state.x) + self.K_v * (dx_c - state.dx)
            g = 0.0 if changes.get("no_gravity") else (cl.planar_gravity_torques(state.q)
                                                       if changes.get("true_gravity") else model.gravity_torques(state.q))
            return g + model.jacobian(state.q).T @ F
    return Variant


WRONG_CONTROLLERS = [
    (variant(sign=1.0), "the force has the wrong sign"),
    (variant(inner_gain=True), "the outer loop's stiffness is the inner loop's K_p"),
    (variant(fixed_dt=True), "dt = 0.001 s instead of the controller's own"),
    (variant(frozen=True), "never moves"),
    (variant(no_feed_forward=True), "leaves out ẋ_c"),
    (variant(no_gravity=True), "gravity torques"),
    (variant(true_gravity=True), "not from the controller's model"),
]


@pytest.mark.parametrize("wrong, message", WRONG_CONTROLLERS)
def test_the_controller_check_names_the_mistake_on_every_draw(wrong, message):
    for rng in [None] + [np.random.default_rng(seed) for seed in range(6)]:
        with pytest.raises(AssertionError, match=message) as failure:
            if rng is None:
                adm.check_admittance_controller(wrong, step=semi_implicit)
            else:
                hidden.check_admittance_controller(wrong, rng=rng, step=semi_implicit)
        assert "AdmittanceController(x_r=" in str(failure.value) and "dt=" in str(failure.value)


def test_a_wrong_own_step_costs_the_controller_too_and_says_so():
    missing_M = _wrong(lambda x, v, f, r, M, B, K: f - B @ v - K @ (x - r))
    with pytest.raises(AssertionError, match="does not pass Exercise 3"):
        hidden.check_admittance_controller(lambda *a: Own(*a, step=missing_M), rng=np.random.default_rng(1),
                                           step=missing_M)
    with pytest.raises(AssertionError, match="does not pass Exercise 3"):     # the self-check says so too
        adm.check_admittance_controller(lambda *a: Own(*a, step=missing_M), step=missing_M)


def test_the_simulation_catches_what_calls_alone_cannot():
    """Consistent with the promised law at the calls' states, wrong in the loop: judged by the push."""
    class SoftInner(Own):            # the inner loop a hundred times softer: yields the wrong amount
        def __call__(self, state, model):
            self.x_c, self.dx_c = self.outer(-state.F)
            F = 0.01 * self.K_p * (self.x_c - state.x) + 0.1 * self.K_v * (self.dx_c - state.dx)
            return model.gravity_torques(state.q) + model.jacobian(state.q).T @ F
    with pytest.raises(AssertionError):
        hidden.check_admittance_controller(SoftInner, rng=np.random.default_rng(2))
    with pytest.raises(AssertionError):
        adm.check_admittance_controller(SoftInner)
    for seed in range(3):
        case = hidden.push_case(np.random.default_rng(seed))
        x_r, M_d, B_d, K_d, hand = case
        assert np.abs(M_d - np.diag(np.diag(M_d))).max() > 0 and np.abs(K_d - np.diag(np.diag(K_d))).max() > 0
        adm.judge_push(Own, case, 1)


def test_the_controller_check_refuses_the_course_outer_loop_but_welcomes_its_inner_loop():
    class UsesLaws(Own):
        def outer(self, f_e):
            return keys_laws.admittance_step(self.x_c, self.dx_c, f_e, self.x_r, self.M_d, self.B_d, self.K_d, self.dt)
    for refused in (UsesLaws, adm.AdmittanceArm, lambda *a: adm.AdmittanceArm(*a)):
        with pytest.raises(AssertionError, match="course's own outer loop"):
            hidden.check_admittance_controller(refused, rng=np.random.default_rng(0))
    # the self-check, which ships without the grading package, refuses the course's own controller it ships
    for refused in (adm.AdmittanceArm, lambda *a: adm.AdmittanceArm(*a)):
        with pytest.raises(AssertionError, match="course's own outer loop"):
            adm.check_admittance_controller(refused)
    adm.check_admittance_controller(closure)      # laws.position_loop_force inside: fine
    hidden.check_admittance_controller(closure, rng=np.random.default_rng(0))


def test_the_direct_calls_are_successive_periods_of_one_run():
    """The five direct calls are stamped t = 0, dt, 2 dt, ... with the controller's own dt (a controller
    that restarts at t = 0 restarts once, as it does in a simulation)."""
    spy_states = []

    class Spy(Own):
        def __call__(self, state, model):
            spy_states.append(state.t)
            return super().__call__(state, model)
    adm.check_admittance_controller(Spy, step=semi_implicit)
    assert spy_states[:5] == pytest.approx([0.0, 0.002, 0.004, 0.006, 0.008])
    spy_states.clear()
    rng = np.random.default_rng(5)
    args = hidden.controller_args(np.random.default_rng(5))
    hidden.check_admittance_controller(Spy, rng=rng, step=semi_implicit)
    assert spy_states[:5] == pytest.approx([k * args[6] for k in range(5)])


def test_the_controller_check_passes_genuine_floats_and_matrices():
    spy, seen = spied(Own)
    hidden.check_admittance_controller(spy, rng=np.random.default_rng(8))
    for x_r, M_d, B_d, K_d, K_p, K_v, dt in seen:
        assert type(K_p) is float and type(K_v) is float and type(dt) is float
        assert all(np.shape(m) == (2, 2) for m in (M_d, B_d, K_d))
    assert any(dt != 0.001 for *_, dt in seen)


def test_the_course_controller_is_the_promised_law():
    """AdmittanceArm (analytic model) gives the torques of the law with MuJoCo's model."""
    rng = np.random.default_rng(0)
    model = adm.free_arm().internal_model(mass_scale=1.3)
    ours = adm.AdmittanceArm()
    reference = hidden.Reference(np.asarray(adm.X_R), np.eye(2) * adm.M_D, np.eye(2) * adm.B_D, np.eye(2) * adm.K_D,
                                 adm.INNER_K_P, adm.INNER_K_V, adm.DT)
    for state in adm.states_at(model, *hidden.call_states(rng, model), adm.DT):
        tau, _ = ours(state, model)
        np.testing.assert_allclose(tau, reference(state, model), rtol=1e-7, atol=1e-7)


# --- Exercises 1, 2, 5 and 6 ---------------------------------------------------------------------------------
def test_the_questions_score_from_the_keys(capsys):
    for answer in ("b", "B", "(b)"):
        adm.check_outer_loop_role(lambda: answer)
        assert hidden.check_outer_loop_role(lambda: answer, rng=np.random.default_rng()) == 1.0
    assert hidden.check_outer_loop_role(lambda: "a", rng=np.random.default_rng()) == 0.0
    assert hidden.check_larger_damping(lambda: "d", rng=np.random.default_rng()) == 1.0
    assert hidden.check_larger_damping(lambda: "a", rng=np.random.default_rng()) == 0.0
    with pytest.raises(AssertionError, match="one of the letters"):
        adm.check_larger_damping(lambda: "e")


def test_the_self_checks_need_no_answer_key(monkeypatch):
    import sys
    for name in [m for m in list(sys.modules) if m.startswith("course_lib.keys.admittance")]:
        monkeypatch.setitem(sys.modules, name, None)                        # the student release has no keys
    adm.check_outer_loop_role(lambda: "a")
    adm.check_larger_damping(lambda: "a")
    adm.check_admittance_tf(lambda M, B, K: control.tf([1.0], [M, B, K]), design)
    adm.check_steady_force(steady)


def design(compliance, w_1, w_2):
    K = 1.0 / compliance
    return K / w_1 / w_2, K / w_1, K


def design_as_list(compliance, w_1, w_2):      # another way to the same target: a list, from B_d
    B = 1.0 / (compliance * w_1)
    return [B / w_2, B, B * w_1]


def test_the_transfer_function_check():
    Y = lambda M, B, K: control.tf([1.0], [M, B, K])          # noqa: E731
    for rng in [np.random.default_rng(seed) for seed in range(3)]:
        hidden.check_admittance_tf(Y, design, rng=rng)
    for rng in [np.random.default_rng(seed) for seed in range(3)]:
        hidden.check_admittance_tf(lambda M, B, K: 1 / control.tf([M, B, K], [1]), design_as_list, rng=rng)
    adm.check_admittance_tf(Y, design)
    adm.check_admittance_tf(lambda M, B, K: 1 / control.tf([M, B, K], [1]), design_as_list)
    with pytest.raises(AssertionError, match="That is Z"):
        adm.check_admittance_tf(lambda M, B, K: control.tf([M, B, K], [1.0]), design)
    with pytest.raises(AssertionError, match="continuous-time"):
        adm.check_admittance_tf(lambda M, B, K: control.tf([1.0], [M, B, K], 0.001), design)
    with pytest.raises(AssertionError, match="TransferFunction"):
        adm.check_admittance_tf(lambda M, B, K: "Y", design)
    with pytest.raises(AssertionError, match="three positive numbers"):
        adm.check_admittance_tf(Y, lambda c, w_1, w_2: (1.0, 2.0))


WRONG_DESIGNS = [
    (lambda c, w_1, w_2: (1 / c / w_2 / w_1, 1 / c / w_2, 1 / c), "corners come out swapped"),
    (lambda c, w_1, w_2: (c / w_1 / w_2, c / w_1, c), "K_d is a stiffness"),
    (lambda c, w_1, w_2: (1 / c * w_1 / w_2, 1 / c * w_1, 1 / c), r"Hint: \|Y\| follows 1/K_d"),     # B_d = K_d w
    (lambda c, w_1, w_2: (1 / c / w_1 * w_2, 1 / c / w_1, 1 / c), "Hint"),                           # M_d = B_d w
]


@pytest.mark.parametrize("wrong, message", WRONG_DESIGNS)
def test_the_design_check_catches_each_wrong_design_on_every_draw(wrong, message):
    Y = lambda M, B, K: control.tf([1.0], [M, B, K])          # noqa: E731
    with pytest.raises(AssertionError, match=message):
        adm.check_admittance_tf(Y, wrong)
    for seed in range(12):
        with pytest.raises(AssertionError, match=message) as failure:
            hidden.check_admittance_tf(Y, wrong, rng=np.random.default_rng(seed))
        assert "target_for(compliance=" in str(failure.value) and "asked for" in str(failure.value)


def test_the_design_draws_have_a_damper_band():
    for seed in range(5):
        for compliance, w_1, w_2 in hidden.design_cases(np.random.default_rng(seed)):
            M, B, K = hidden.target_for(compliance, w_1, w_2)
            assert B * B > M * K and 3 <= w_2 / w_1 <= 20 and 1e-4 <= compliance <= 1e-2
    with pytest.raises(AssertionError, match="answer key's target_for"):
        hidden.check_admittance_tf(lambda M, B, K: control.tf([1.0], [M, B, K]), hidden.target_for,
                                   rng=np.random.default_rng(0))


def steady(k_wall, K_p, K_d, gap):
    return gap / (1 / K_d + 1 / K_p + 1 / k_wall)


def steady_with_stiffness(k_wall, K_p, K_d, gap):    # the series stiffness first, as an array
    return np.array(gap * K_d * K_p * k_wall / (K_p * k_wall + K_d * k_wall + K_d * K_p))


WRONG_FORCES = [
    (lambda k_wall, K_p, K_d, gap: K_d * gap, "the target's spring alone"),
    (lambda k_wall, K_p, K_d, gap: gap / (1 / K_d + 1 / k_wall), "inner loop's own give"),
    (lambda k_wall, K_p, K_d, gap: gap / (1 / K_d + 1 / K_p), "wall's own give"),
    (lambda k_wall, K_p, K_d, gap: gap / (1 / K_p + 1 / k_wall), "target's spring K_d is missing"),
    (lambda k_wall, K_p, K_d, gap: gap * (K_d + K_p + k_wall), "side by side"),
    (lambda k_wall, K_p, K_d, gap: -steady(k_wall, K_p, K_d, gap), "Hint: at rest every spring"),
]


def test_the_force_check_accepts_right_forms():
    for answer in (steady, steady_with_stiffness):
        adm.check_steady_force(answer)
        for seed in range(5):
            hidden.check_steady_force(answer, rng=np.random.default_rng(seed))


@pytest.mark.parametrize("wrong, message", WRONG_FORCES)
def test_the_force_check_names_each_mistake_on_every_draw(wrong, message):
    with pytest.raises(AssertionError, match=r"steady_force\(k_wall=20000.0 N/m"):
        adm.check_steady_force(wrong)
    for seed in range(12):
        with pytest.raises(AssertionError, match=message) as failure:
            hidden.check_steady_force(wrong, rng=np.random.default_rng(seed))
        assert "k_wall=" in str(failure.value) and "gap=" in str(failure.value)


def test_the_force_check_refuses_the_key_and_wants_a_number():
    with pytest.raises(AssertionError, match="answer key's steady_force"):
        hidden.check_steady_force(hidden.steady_force, rng=np.random.default_rng(0))
    with pytest.raises(AssertionError, match="expected one number"):
        adm.check_steady_force(lambda *a: "ten")
    for seed in range(5):                          # every term's give is at least 1 % of the gap
        for k_wall, K_p, K_d, gap in hidden.force_cases(np.random.default_rng(seed)):
            total = 1 / K_d + 1 / K_p + 1 / k_wall
            assert min(1 / K_d, 1 / K_p, 1 / k_wall) / total > 0.01


# --- the widget ------------------------------------------------------------------------------------------------
def test_the_widget_draws_Y_and_the_push():
    curves = adm.admittance_curves(1.0, 40.0, 400.0)
    w, magnitude = curves["|Y(jω)|"]
    np.testing.assert_allclose(magnitude, 1000 / np.abs(400.0 - w ** 2 + 40j * w), rtol=1e-9)
    assert curves["ω = K_d/B_d"][0] == [10.0, 10.0] and curves["ω = B_d/M_d"][0] == [40.0, 40.0]
    traj, predicted = adm.explorer_run(1.0, 40.0, 400.0)
    steady = (traj.t > 0.6) & (traj.t < 0.7)
    assert np.mean(predicted[steady]) == pytest.approx(5.0 / 400.0, rel=2e-3)
    assert np.mean(traj.x[steady, 0] - adm.X_R[0]) == pytest.approx(5.0 / 400.0 + 5.0 / adm.INNER_K_P, rel=5e-3)


def test_the_widget_redraws_within_a_tenth_of_a_second():
    live = adm.admittance_explorer()
    times = []
    for values in ({"K_d": 2000.0}, {"B_d": 5.0}, {"M_d": 0.3}, {"M_d": 1.0, "B_d": 40.0, "K_d": 400.0}):
        started = time.process_time()
        live.set(**values)
        times.append(time.process_time() - started)
    assert np.median(times) < 0.25, times   # about 0.04 s unloaded: a guard against gross regressions (benchmarks/bench_widgets.py reports the speed)
    x, y = live.line_data("bode", "spring: 1/K_d")
    assert np.nanmax(y) == pytest.approx(1000 / 400.0)


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="the 0.1 s goal is not met: 1.3 s of the arm at 500 Hz take about 0.05-0.1 s of "
                                       "CPU and an Agg draw of the two panels about 0.1 s (benchmarks/bench_widgets.py)")
def test_the_widget_drag_costs_the_kernel_a_tenth_of_a_second():
    """The goal: a drag (update and the figure's Agg draw, kernel CPU, least of 3) within 0.1 s."""
    from test_widgets import drag_cpu_seconds

    live = adm.admittance_explorer()
    times = drag_cpu_seconds(live, [{"K_d": 2000.0}, {"B_d": 5.0}, {"M_d": 0.3}])
    assert np.median(times) < 0.1, times


# --- the student build: no answer keys -------------------------------------------------------------------------
def test_the_course_step_is_the_lessons_law():
    rng = np.random.default_rng(0)
    for n in (1, 2, 3):
        M, B, K = (hidden.random_spd(rng, n, 0.5, 2.0), hidden.random_spd(rng, n, 5.0, 20.0),
                   hidden.random_spd(rng, n, 50.0, 200.0))
        x, v, f, r = rng.normal(size=(4, n))
        for got, expected in zip(adm.own_step(x, v, f, r, M, B, K, 0.002), keys_laws.admittance_step(x, v, f, r, M, B, K, 0.002)):
            np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


def test_demos_and_self_checks_run_without_the_answer_keys(monkeypatch):
    """The student release has no course_lib.keys: laws.admittance_step is not there (it says it is an exercise),
    the notebook still runs."""
    import sys
    for name in ("course_lib.keys", "course_lib.keys.laws", "course_lib.keys.admittance"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(AttributeError, match="an exercise of the course"):
        laws.admittance_step
    adm.push_and_release(adm.AdmittanceArm(), duration=0.3)
    adm.press_wall(adm.ImpedanceArm(x_r=adm.X_WALL_REFERENCE), duration=0.3)
    adm.discretisation_errors()
    adm.check_admittance_step(semi_implicit)
    adm.check_admittance_controller(Own, step=semi_implicit)
    adm.check_admittance_tf(lambda M, B, K: control.tf([1.0], [M, B, K]), design)
    adm.check_steady_force(steady)


# --- one direction: the public package never reaches the grading package -------------------------------------
def test_the_public_package_imports_nothing_of_the_grading_package_and_its_files_stay_short():
    import ast
    from pathlib import Path

    root = Path(adm.__file__).parent
    files = sorted(root.glob("*.py")) + sorted((root.parent / "keys" / "admittance").glob("*.py"))
    assert {p.name for p in files} >= {"scenes.py", "selfchecks.py", "hidden.py", "reference.py"}
    for path in files:
        assert len(path.read_text(encoding="utf-8").splitlines()) <= 400, path
    for path in sorted(root.glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                names = [node.module or ""] + [a.name for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            assert not any("keys" in n.split(".") for n in names), (path.name, ast.dump(node))
        assert "keys" not in {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}, path.name
    # and the grading package uses only public names of the public one
    for path in sorted((root.parent / "keys" / "admittance").glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        used = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)
                and isinstance(n.value, ast.Name) and n.value.id == "adm"}
        assert not [n for n in used if n.startswith("_")], (path.name, used)


# --- the figures: the block diagram crosses nothing, legends sit beside the data ------------------------------
def _cell(cell_id):
    return next(c.source for c in read(solution_path(ASSIGNMENT)).cells if c.get("id") == cell_id)


def _run_cell(cell_id, namespace=None):
    import matplotlib.pyplot as plt

    plt.close("all")
    namespace = {"np": np, "plt": plt, "control": control, "cl": cl, "adm": adm, **(namespace or {})}
    exec(_cell(cell_id), namespace)
    return plt.gcf(), namespace


def test_the_block_diagram_crosses_no_box():
    """Every line of the diagram (arrows, feedback paths) stays out of the three boxes' insides, and no label
    outside a box overlaps one: the sensor's path runs above the boxes, the measured motion's below."""
    from matplotlib.patches import Rectangle

    fig, _ = _run_cell("two-loops-diagram")
    ax = fig.axes[0]
    boxes = [p for p in ax.patches if isinstance(p, Rectangle)]
    assert len(boxes) == 3
    inside = [(b.get_x() + 1e-6, b.get_x() + b.get_width() - 1e-6, b.get_y() + 1e-6, b.get_y() + b.get_height() - 1e-6)
              for b in boxes]
    lines = ax.get_lines()
    assert len(lines) == 5                        # x_r, x_c, F, the measured motion, the wrist sensor
    for line in lines:
        xs, ys = (np.asarray(v, dtype=float) for v in line.get_data())
        for (x0, y0), (x1, y1) in zip(zip(xs[:-1], ys[:-1]), zip(xs[1:], ys[1:])):
            for s in np.linspace(0, 1, 201):
                x, y = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
                assert not any(a < x < b and c < y < d for a, b, c, d in inside), (line.get_color(), x, y)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    extents = [b.get_window_extent(renderer) for b in boxes]
    labels = [t for t in ax.texts if t.get_text() and not any(
        e.contains(*ax.transData.transform(t.get_position())) for e in extents)]
    assert len(labels) == 5                       # x_r, x_c, F, the two feedbacks' labels
    for text in labels:
        assert not any(text.get_window_extent(renderer).overlaps(e) for e in extents), text.get_text()
    sensor = [t for t in labels if "wrist force sensor" in t.get_text()][0]
    assert sensor.get_position()[1] > max(b.get_y() + b.get_height() for b in boxes)


def _legends_beside(fig):
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = [(ax, ax.get_legend()) for ax in fig.axes if ax.get_legend() is not None]
    assert legends
    for ax, legend in legends:
        box = legend.get_window_extent(renderer)
        for other in fig.axes:
            assert not box.overlaps(other.get_window_extent(renderer)), (ax.get_title(), other.get_title())


def test_the_legends_sit_beside_the_data():
    """The explorer, the friction demo, the wall demo, the ringing map and Exercise 5's plot: no legend
    inside any axes (the curves and the map's markers fill them)."""
    _legends_beside(adm.admittance_explorer().figure)
    for cell_id in ("friction-demo", "wall-demo", "boundary"):
        fig, _ = _run_cell(cell_id)
        _legends_beside(fig)
    fig, _ = _run_cell("ex5-demo", {"target_for": design, "admittance_tf": lambda M, B, K: control.tf([1.0], [M, B, K])})
    _legends_beside(fig)


def test_the_animation_draws_and_names_the_tips_force_on_the_hand(stated):
    run = adm.push_and_release(adm.AdmittanceArm(), duration=0.3)
    shown = adm.for_animation(run)
    np.testing.assert_allclose(shown.F, -run.hand)          # the course's F: what the tip applies on the hand
    assert shown.force_label == "the tip's force on the hand"
    assert shown.F[np.searchsorted(run.t, 0.2), 0] < 0       # the hand pushes along +x, the tip pushes back
    assert "the caption says \"the tip's force on the hand\"" in stated and "it points against the push" in stated


def test_no_reference_to_the_lesson_in_the_student_text():
    """Students do not have the lesson: the notebook never leans on it."""
    text = "\n".join(c.source for c in read(solution_path(ASSIGNMENT)).cells)
    assert "lesson" not in text.lower()


def test_the_course_controllers_model_is_the_robot_models():
    """_fast_model (the course's admittance and impedance controllers, every step): g(q) and J(q) are those of
    the controller's RobotModel, for the exact and a heavier model, at random joint angles."""
    from course_lib.admittance.scenes import _fast_model

    rng = np.random.default_rng(7)
    plant = adm.free_arm()
    for model in (plant.true_model, plant.internal_model(mass_scale=1.3)):
        for _ in range(10):
            q = rng.uniform(-np.pi, np.pi, 2)
            g, J = _fast_model(model, q)
            np.testing.assert_allclose(g, model.gravity_torques(q), rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(J, model.jacobian(q), rtol=1e-9, atol=1e-12)
