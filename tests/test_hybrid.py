"""course_lib.hybrid: the table stroke of assignment 06, the numbers its notebook states, and its checks
(the self-checks `hyb.check_*`, the hidden tests `hidden.check_*` of course_lib.keys.hybrid).

The demos before exercise 3 run the course's demo controllers (motion only; the force along z open
loop); the course's closed-loop hybrid controller, exercise 3's law, is course_lib.keys.hybrid's
(instructor only): the numbers the notebook quotes of it are computed here with the keys."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

import course_lib as cl
from course_lib import hybrid as hyb
from course_lib import laws
from course_lib.keys import laws as keys_laws
from course_lib.checks import CheckFailed
from conftest import read, release_path
from course_lib.keys import hybrid as keys
from course_lib.keys import hybrid as hidden   # the hidden tests: the grading package's checks

STATED = hyb.STATED


# --- the scene -------------------------------------------------------------------------------------
@pytest.mark.parametrize("tilt", [0.0, 0.04, -0.04])
def test_the_tip_starts_resting_on_the_table_at_the_strokes_start(tilt):
    plant = hyb.table_arm(tilt)
    q0 = hyb.start_pose(plant)
    x = plant.true_model.tip_position(q0)
    assert x[0] == pytest.approx(hyb.X_START)
    s, c = math.sin(tilt), math.cos(tilt)
    assert -s * x[0] + c * (x[1] - plant.params.table_z) == pytest.approx(hyb.TIP_RADIUS, abs=1e-9)
    assert hyb.surface_height(hyb.X_START, tilt) == pytest.approx(hyb.TABLE_Z)  # the tilt turns about the start
    assert float(plant.mj_model.geom("tip").size[0]) == hyb.TIP_RADIUS


def test_pressing_down_reads_a_negative_F_z_and_the_reference_is_the_stroke():
    traj = hyb.run_stroke(keys.hybrid_controller(), duration=hyb.HOLD)
    assert traj.F[-1, 1] == pytest.approx(-10.0, abs=0.3)       # the force the tip applies on the table
    assert hyb.normal_force(traj)[-1] == pytest.approx(-traj.F[-1, 1])
    x_d, dx_d = hyb.stroke_reference(0.0)
    assert x_d.tolist() == [hyb.X_START, hyb.TABLE_Z + hyb.TIP_RADIUS] and dx_d.tolist() == [0.0, 0.0]
    assert hyb.stroke_reference(10.0)[0][0] == pytest.approx(hyb.X_END)
    t = np.linspace(0, hyb.DURATION, 50)
    assert np.allclose(hyb.desired_x(t), [hyb.stroke_reference(v)[0][0] for v in t])
    middle = hyb.HOLD + hyb.STROKE_TIME / 2     # the velocity is the derivative of the position
    numeric = (hyb.stroke_reference(middle + 1e-6)[0][0] - hyb.stroke_reference(middle - 1e-6)[0][0]) / 2e-6
    assert hyb.stroke_reference(middle)[1][0] == pytest.approx(numeric, rel=1e-6)


def test_bad_input_names_the_parameter():
    with pytest.raises(ValueError, match="tilt"):
        hyb.table_arm(tilt="steep")
    with pytest.raises(ValueError, match="friction"):
        hyb.table_arm(friction=-0.1)
    with pytest.raises(ValueError, match="reference"):
        hyb.OpenLoopForceController(None)
    with pytest.raises(ValueError, match="F_d"):
        hyb.OpenLoopForceController(hyb.stroke_reference, F_d=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="K_v"):
        hyb.MotionOnlyController(hyb.stroke_reference, K_p=2000.0, K_v=-1.0)
    with pytest.raises(ValueError, match="reference"):
        keys.HybridController(None)
    with pytest.raises(ValueError, match="s must hold 0"):
        keys.HybridController(hyb.stroke_reference, s=(0.5, 1))
    with pytest.raises(ValueError, match="dt"):
        keys.HybridController(hyb.stroke_reference, dt=0.0)


def test_the_course_controller_is_the_law():
    """keys.HybridController (fast MuJoCo calls) gives the torques of keys.reference_torques, built from
    course_lib.laws (position loop, force error, gains)."""
    rng = np.random.default_rng(0)
    model = hyb.table_arm().internal_model(mass_scale=1.3)
    for s in ((0, 1), (1, 0), (0, 0)):
        controller = keys.HybridController(hyb.stroke_reference, (0.0, -8.0), s, 1800.0, 50.0, 0.6, 25.0, 0.002)
        integral = np.zeros(2)
        for state in hidden.law_states(rng, 4):
            expected, integral = keys.reference_torques(state, model, hyb.stroke_reference, (0.0, -8.0), s,
                                                        1800.0, 50.0, 0.6, 25.0, 0.002, integral)
            assert np.allclose(controller(state, model), expected, rtol=1e-9, atol=1e-9)
            x_d, dx_d = hyb.stroke_reference(state.t)
            motion = laws.position_loop_force(x_d, state.x, state.dx, 1800.0, 50.0, dx_d)
            force = np.array([0.0, -8.0]) + 0.6 * (np.array([0.0, -8.0]) - state.F) + 25.0 * integral
            S = np.asarray(s, dtype=float)
            by_hand = model.gravity_torques(state.q) + model.jacobian(state.q).T @ ((1 - S) * motion + S * force)
            assert np.allclose(expected, by_hand, rtol=1e-9, atol=1e-9)


def test_the_demo_controllers_are_the_laws_they_say_and_not_exercise_3s():
    """The open-loop-force demo is the hybrid law without force feedback (K_f = K_i = 0), the
    motion-only one the law with s = [0, 0] (and its pressing reference); neither is exercise 3's law."""
    rng = np.random.default_rng(1)
    model = hyb.table_arm().internal_model(mass_scale=1.2)
    open_loop, motion = hyb.open_loop_force_controller(), hyb.motion_only_controller()
    depth = hyb.F_PRESS / hyb.series_stiffness()
    for state in hidden.law_states(rng, 4):
        zero = np.zeros(2)
        expected, _ = keys.stroke_torques(state, model, hyb.stroke_reference, hyb.F_D, (0, 1), hyb.K_P, hyb.K_V,
                                          0.0, 0.0, hyb.DT, zero)
        assert np.allclose(open_loop(state, model), expected, rtol=1e-9, atol=1e-9)
        right, _ = keys.reference_torques(state, model, hyb.stroke_reference, hyb.F_D, (0, 1), hyb.K_P, hyb.K_V,
                                          hyb.K_F, hyb.K_I, hyb.DT, zero)
        assert not np.allclose(open_loop(state, model), right, rtol=1e-3)   # the measured force matters
        expected, _ = keys.stroke_torques(state, model, hyb.pressing_reference(depth), hyb.F_D, (0, 0), hyb.K_P,
                                          hyb.K_V, 0.0, 0.0, hyb.DT, zero)
        assert np.allclose(motion(state, model), expected, rtol=1e-9, atol=1e-9)
    def demo_as_answer(reference, F_d, K_p, K_v, K_f, K_i, dt):   # exercise 3's signature
        return hyb.OpenLoopForceController(reference, F_d, K_p, K_v)
    with pytest.raises(CheckFailed, match="ignores the measured force"):
        hyb.check_stroke_controller(demo_as_answer)
    with pytest.raises(CheckFailed, match="ignores the measured force"):
        hidden.check_stroke_controller(demo_as_answer, rng=np.random.default_rng(3))


# --- every number the notebook states ----------------------------------------------------------------
@pytest.fixture(scope="module")
def tilts():
    """Section 5.1: the open-loop-force demo against the motion-only controller."""
    return {tilt: hyb.tilt_comparison(tilt) for tilt in (0.0, hyb.DEMO_TILT, -hyb.DEMO_TILT)}


@pytest.fixture(scope="module")
def closed_tilts():
    """The same with the course's closed-loop controller in the place of the student's (section 7)."""
    return {tilt: hyb.tilt_comparison(tilt, keys.stroke_controller) for tilt in (0.0, hyb.DEMO_TILT, -hyb.DEMO_TILT)}


def test_on_a_flat_table_both_controllers_press_with_10_N(tilts, closed_tilts):
    for runs in (tilts, closed_tilts):
        assert runs[0.0]["hybrid"] == pytest.approx(STATED["hybrid_force_flat"], abs=0.1)
        assert runs[0.0]["motion_only"] == pytest.approx(STATED["motion_only_force_flat"], abs=0.1)


def test_the_tilt_the_controllers_were_not_told_about(tilts, closed_tilts):
    """Issue 15: the motion-only controller's normal force against the hybrid's, with the notebook's numbers.

    Up the slope, position control along x drives the tip into the rising surface: the motion-only
    force grows by the series stiffness times the rise; force control along z absorbs it, open loop
    (the demo) and closed loop (exercise 3's law, the course's controller)."""
    rise = (hyb.X_END - hyb.X_START) * math.tan(hyb.DEMO_TILT)
    assert 1000 * rise == pytest.approx(STATED["surface_rise"], abs=0.05)
    assert hyb.series_stiffness() == pytest.approx(STATED["series_stiffness"], abs=1.0)
    for runs in (tilts, closed_tilts):
        up, down = runs[hyb.DEMO_TILT], runs[-hyb.DEMO_TILT]
        assert up["hybrid"] == pytest.approx(STATED["hybrid_force_tilted"], abs=0.1)
        assert up["motion_only"] == pytest.approx(STATED["motion_only_force_tilted"], abs=0.5)
        assert up["motion_only"] == pytest.approx(hyb.F_PRESS + hyb.series_stiffness() * rise, rel=0.03)
        assert down["hybrid"] == pytest.approx(STATED["hybrid_force_tilted"], abs=0.1)
        assert down["motion_only"] == STATED["motion_only_force_tilted_down"]      # lifted off
        motion = down["runs"][1]
        assert not motion.in_contact[-1] and motion.in_contact[int(0.2 * hyb.CONTROL_RATE)]


@pytest.mark.parametrize("tilt", [0.04, -0.03])
def test_the_measured_force_and_the_contact_point_agree_with_the_tilt(tilt):
    """At rest at the stroke's end (no friction), the force is along the tilted normal,
    F_x / F_z = -tan(tilt), and the tip's ball sits on the tilted top, pushed in by f_n / k."""
    traj = hyb.run_stroke(keys.hybrid_controller(), tilt=tilt, duration=hyb.DURATION + 0.3)
    F = traj.F[-1]
    assert F[0] / F[1] == pytest.approx(-math.tan(tilt), rel=0.02)
    f_n = hyb.normal_force(traj)[-1]
    assert f_n == pytest.approx(hyb.F_PRESS / math.cos(tilt), rel=0.01)       # F_z is regulated to -10 N
    assert hyb.compliance_sink(traj) == pytest.approx(f_n / hyb.TABLE_STIFFNESS, abs=5e-5)
    x, z = traj.x[-1]
    assert z == pytest.approx(hyb.surface_height(x, tilt) + hyb.TIP_RADIUS / math.cos(tilt)
                              - f_n / hyb.TABLE_STIFFNESS / math.cos(tilt), abs=1e-4)


def test_compliance_and_the_worked_example():
    """Section 4: the open-loop force along z is right with the exact model and short by the gravity-model
    error with the 20 % heavy one; the closed loop (the course's controller, exercise 3's law) is not."""
    exact = hyb.run_stroke(hyb.open_loop_force_controller(), mass_scale=1.0)
    heavy = hyb.run_stroke(hyb.open_loop_force_controller(), mass_scale=hyb.MASS_SCALE)
    assert 1000 * hyb.compliance_sink(exact) == pytest.approx(STATED["compliance_sink"], abs=0.05)
    assert 1000 * hyb.stroke_metrics(exact)["x_rms"] == pytest.approx(STATED["x_rms_flat"], abs=0.005)   # "0.10 mm"
    assert 1000 * hyb.stroke_metrics(heavy)["x_rms"] == pytest.approx(STATED["x_rms_heavy"], abs=0.005)  # "0.26 mm"
    assert hyb.pressing_force(exact) == pytest.approx(STATED["open_loop_force_exact"], abs=0.05)
    assert hyb.pressing_force(heavy) == pytest.approx(STATED["open_loop_force_heavy"], abs=0.05)
    closed = hyb.run_stroke(keys.hybrid_controller(), mass_scale=hyb.MASS_SCALE)
    assert hyb.pressing_force(closed) == pytest.approx(STATED["hybrid_force_heavy"], abs=0.05)
    m = hyb.stroke_metrics(closed)
    assert m["force_mean_error"] < 0.1 and m["force_peak_error"] < 1.0
    assert 1000 * m["x_rms"] == pytest.approx(STATED["x_rms_heavy"], abs=0.05)


@pytest.fixture(scope="module")
def friction_runs():
    return hyb.friction_comparison(hyb.DEMO_FRICTION)


def test_friction_along_the_stroke(friction_runs):
    """Section 5.2 (issue 26.4): while the tip slides faster than SLIDING_SPEED, the table feels mu f_n = 3 N
    along x and the motion loop lags by about 3 N / K_p; the contact holds in every sample of the stroke,
    the normal force stays in its stated band (no hops, no spikes)."""
    traj, m = friction_runs[hyb.DEMO_FRICTION]
    window, sliding = hyb.stroke_window(traj), hyb.sliding_window(traj)
    assert sliding.sum() > 0.75 * window.sum()          # "most of the stroke"
    assert m["force_x_sliding"] == pytest.approx(STATED["friction_force_x"], abs=0.1)
    normal = hyb.normal_force(traj)
    assert m["force_x_sliding"] == pytest.approx(hyb.DEMO_FRICTION * normal[sliding].mean(), rel=0.02)   # mu f_n
    assert np.all(np.abs(traj.F[sliding, 0] - hyb.DEMO_FRICTION * normal[sliding]) < 0.15)   # at every sample
    assert 1000 * m["lag_sliding"] == pytest.approx(STATED["friction_lag"], abs=0.05)
    assert 1000 * STATED["friction_force_x"] / hyb.K_P == pytest.approx(STATED["friction_lag_estimate"])
    assert normal[window].mean() == pytest.approx(STATED["friction_force_mean"], abs=0.1)
    assert traj.in_contact[window].mean() >= 0.95 and traj.in_contact[window].all()   # "in every sample"
    low, high = STATED["friction_normal_band"]
    assert low <= normal[window].min() and normal[window].max() <= high
    assert 1000 * m["x_rms"] == pytest.approx(STATED["x_rms_friction"], abs=0.1)
    assert friction_runs[0.0][1]["force_x_mean"] == 0.0
    assert 1000 * friction_runs[0.0][1]["x_rms"] == pytest.approx(STATED["x_rms_flat"], abs=0.05)
    smooth = hyb.normal_force(friction_runs[0.0][0])[window]
    assert np.all(np.abs(smooth - hyb.F_PRESS) < 1.0)


def test_the_sliding_contact_is_no_artifact_of_the_step():
    """The same friction stroke at a 4x finer physics step: the same friction force and lag, the contact kept in
    more than 99 % of the samples (section 5.2 says so)."""
    traj = hyb.run_stroke(hyb.open_loop_force_controller(), friction=hyb.DEMO_FRICTION, timestep=0.00025)
    m, window = hyb.stroke_metrics(traj), hyb.stroke_window(traj)
    assert m["force_x_sliding"] == pytest.approx(STATED["friction_force_x"], abs=0.1)
    assert 1000 * m["lag_sliding"] == pytest.approx(STATED["friction_lag"], abs=0.05)
    assert traj.in_contact[window].mean() > 0.99


def test_the_course_contact_of_01_05_hops_where_the_sliding_contact_holds():
    """Why 06's table has its own contact (arm.SLIDING_CONTACT): with 01-05's contact the same stroke loses
    contact in most samples, with spikes several times the pressing force."""
    plant = cl.planar_arm(environment="table", table_z=hyb.TABLE_Z, friction=hyb.DEMO_FRICTION)
    traj = cl.simulate(plant, hyb.open_loop_force_controller(), hyb.DURATION, q0=hyb.start_pose(plant),
                       model=plant.internal_model(), progress=False)
    window = hyb.stroke_window(traj)
    assert traj.in_contact[window].mean() < 0.5 and hyb.normal_force(traj)[window].max() > 3 * hyb.F_PRESS


def test_widget_redraws_in_a_quarter_of_a_second():
    """Each drag simulates the student's controller and the motion-only stroke (two 2 s runs at 500 Hz)."""
    live = hyb.stroke_widget(StrokeController)
    times = []
    for tilt in (0.0, -0.02, 0.04):
        tries = []
        for _ in range(3):          # the least of three drags to this tilt: its cost, not another process's noise
            live.set(tilt=0.01)
            live.set(tilt=tilt)
            assert live.error.value == "", live.error.value
            tries.append(live.last_update_cpu_seconds)
        times.append(min(tries))
    assert np.median(times) < 0.3, times
    _, force = live.line_data("force", "your hybrid")
    assert abs(force[-1] - 10.0) < 0.3


def test_widget_shows_an_unfinished_controller_as_a_message():
    class Stub(StrokeController):
        def __call__(self, state, model):
            raise NotImplementedError()
    live = hyb.stroke_widget(Stub)
    assert "NotImplementedError" in live.error.value and "Exercise 3" in live.error.value


def test_the_contact_frame_sketch_fits_the_page():
    fig = hyb.sketch_contact_frames()
    width, height = fig.get_size_inches() * fig.dpi
    assert width <= 1000 and height <= 650 and len(fig.axes) == 3
    fig = hyb.plot_stroke({"hybrid": hyb.run_stroke(hyb.open_loop_force_controller(), duration=0.5)})
    assert all(ax.get_xlabel() and ax.get_ylabel() and ax.get_title() for ax in fig.axes)


# --- exercise 1: constraints -------------------------------------------------------------------------
def right_constraints():
    return {task: dict(labels) for task, labels in keys.CONSTRAINT_KEY.items()}


def test_the_constraint_key_is_that_of_course_md():
    assert set(keys.CONSTRAINT_KEY) == set(hyb.TASKS)
    for task, labels in keys.CONSTRAINT_KEY.items():
        assert set(labels) == set(hyb.COMPONENTS) and list(labels.values()).count("natural") == 6
        for motion, force in (("v", "f"), ("w", "m")):
            for axis in "xyz":   # every direction splits into one natural and one artificial constraint
                assert labels[motion + axis] != labels[force + axis], (task, axis)
    assert keys.CONSTRAINT_KEY["crank rotation"]["vy"] == "artificial"
    assert keys.CONSTRAINT_KEY["peg in a hole"]["fz"] == "natural"


def test_constraints_partial_credit_per_item(capsys):
    answer = right_constraints()
    assert hidden.check_constraints(lambda: answer, rng=np.random.default_rng()) == 3.0
    answer["crank rotation"]["vy"] = "natural"
    answer["peg in a hole"]["fz"] = "NATURAL "            # case and spaces do not matter
    del answer["sliding on a flat surface"]["mz"]
    assert hidden.check_constraints(lambda: answer, rng=np.random.default_rng()) == pytest.approx(3 * 34 / 36)
    out = capsys.readouterr().out
    assert "'crank rotation: vy'" in out and "'sliding on a flat surface: mz'" in out


def test_constraints_self_check_says_format_and_notes_a_direction_with_two_equal_labels(capsys):
    answer = right_constraints()
    answer["crank rotation"]["vy"] = "natural"
    hyb.check_constraints(lambda: answer)
    assert "vy and fy are both 'natural'" in capsys.readouterr().out
    answer["crank rotation"]["vy"] = "fixed"
    with pytest.raises(CheckFailed, match="labels must be one of"):
        hyb.check_constraints(lambda: answer)
    with pytest.raises(CheckFailed, match="should return a dict"):
        hyb.check_constraints(lambda: ["natural"])


# --- exercise 2: selection vector and per-axis errors ------------------------------------------------
def selection_vector(force_axes, axes=("x", "y", "z")):
    return np.array([1 if axis in force_axes else 0 for axis in axes])


def hybrid_errors(x, x_d, f, f_d, s, R_c):
    s, R = np.asarray(s, dtype=float), np.asarray(R_c, dtype=float)
    return s * (R.T @ (np.asarray(f, float) - np.asarray(f_d, float))) + (1 - s) * (R.T @ (np.asarray(x, float) - np.asarray(x_d, float)))


def errors_with_where(x, x_d, f, f_d, s, R_c):
    return np.where(np.asarray(s) == 1, np.subtract(f, f_d) @ np.asarray(R_c), np.subtract(x, x_d) @ np.asarray(R_c))


def errors_in_a_loop(x, x_d, f, f_d, s, R_c):
    n = len(s)
    column = lambda j, v: sum(R_c[i][j] * v[i] for i in range(n))         # noqa: E731, contact axis j . v
    return [float(column(j, [f[i] - f_d[i] for i in range(n)])) if s[j] else
            float(column(j, [x[i] - x_d[i] for i in range(n)])) for j in range(n)]


def errors_with_solve(x, x_d, f, f_d, s, R_c):
    """R_c^T v written as the solution of R_c y = v (R_c is a rotation)."""
    R = np.asarray(R_c, dtype=float)
    s = np.asarray(s, dtype=float)
    return s * np.linalg.solve(R, np.subtract(f, f_d)) + (1 - s) * np.linalg.solve(R, np.subtract(x, x_d))


def selection_as_list(force_axes, axes=("x", "y", "z")):
    return [float(axis in force_axes) for axis in axes]


@pytest.mark.parametrize("selection, errors", [(selection_vector, hybrid_errors), (selection_as_list, errors_with_where),
                                               (selection_vector, errors_in_a_loop), (selection_vector, errors_with_solve)])
def test_hybrid_errors_check_accepts_right_answers(selection, errors):
    hyb.check_hybrid_errors(selection, errors)
    for seed in range(20):
        hidden.check_hybrid_errors(selection, errors, rng=np.random.default_rng(seed))


def _world(x, x_d, f, f_d, s, R_c):
    s = np.asarray(s, dtype=float)
    return s * np.subtract(f, f_d) + (1 - s) * np.subtract(x, x_d)


WRONG_ERRORS = {
    "frame ignored": (_world, "the errors are taken along the world axes"),
    "not transposed": (lambda x, x_d, f, f_d, s, R_c: hybrid_errors(x, x_d, f, f_d, s, np.asarray(R_c).T),
                       "rotated with R_c: world to contact frame is R_c\\^T"),
    "rotated after selecting": (lambda x, x_d, f, f_d, s, R_c: np.asarray(R_c, float).T @ _world(x, x_d, f, f_d, s, R_c),
                                "the selection is applied before the rotation"),
    "wrong sign": (lambda *a: -hybrid_errors(*a), "the errors have the wrong sign"),
    "s inverted": (lambda x, x_d, f, f_d, s, R_c: hybrid_errors(x, x_d, f, f_d, 1 - np.asarray(s), R_c), "s is inverted"),
    "force sign": (lambda x, x_d, f, f_d, s, R_c: hybrid_errors(x, x_d, f_d, f, s, R_c), "force errors have the wrong sign"),
    "both terms": (lambda x, x_d, f, f_d, s, R_c: np.asarray(R_c, float).T @ (np.subtract(f, f_d) + np.subtract(x, x_d)),
                   "mixes both errors"),
    "course law": (keys.contact_errors, "course's own course_lib.keys.hybrid.contact_errors"),
    "calls the course law": (lambda *a: keys.contact_errors(*a), "course's own"),
}


#: mistakes only the hidden test can tell: the course's own code lives in the grading package, which
#: the self-check (shipped to students) does not import; the hidden test refuses it with its seeded draw too
REFUSED_BY_THE_KEYS = {"course law", "calls the course law", "course subclass", "course wrapper", "course factory"}


@pytest.mark.parametrize("mistake", list(WRONG_ERRORS))
def test_hybrid_errors_check_names_the_mistake_on_every_draw(mistake):
    wrong, message = WRONG_ERRORS[mistake]
    check = hidden.check_hybrid_errors if mistake in REFUSED_BY_THE_KEYS else hyb.check_hybrid_errors
    with pytest.raises(CheckFailed, match=message):
        check(selection_vector, wrong)
    for seed in range(10):
        with pytest.raises(CheckFailed, match=message):
            hidden.check_hybrid_errors(selection_vector, wrong, rng=np.random.default_rng(seed))


def test_selection_vector_inverted_is_named_and_inputs_are_shown():
    with pytest.raises(CheckFailed, match=r"selection_vector\(\['z'\], \('x', 'y', 'z'\)\) returned \[1, 1, 0\].*s is inverted"):
        hyb.check_hybrid_errors(lambda force_axes, axes=("x", "y", "z"): 1 - selection_vector(force_axes, axes),
                                hybrid_errors)
    with pytest.raises(CheckFailed, match=r"hybrid_errors\(x=\[.*s=\["):
        hidden.check_hybrid_errors(selection_vector, lambda *args: np.zeros(len(args[0])), rng=np.random.default_rng(1))
    with pytest.raises(CheckFailed, match=r"R_c=\[\["):
        hyb.check_hybrid_errors(selection_vector, _world)


def test_hybrid_errors_check_passes_genuine_floats_lists_and_arrays():
    seen = []

    def recording(x, x_d, f, f_d, s, R_c):
        seen.append((type(x), type(x[0]), type(s), type(R_c), len(x)))
        return hybrid_errors(x, x_d, f, f_d, s, R_c)

    hidden.check_hybrid_errors(selection_vector, recording, rng=np.random.default_rng(0))
    assert (list, float, list) in [t[:3] for t in seen] and any(t[0] is np.ndarray for t in seen)
    assert {t[3] for t in seen} >= {list, np.ndarray} and {t[4] for t in seen} >= {2, 3}


def test_the_self_check_cases_are_not_worked_on_the_page():
    """Issue 25.4: exercise 2's self-check needs the contact frame (each case's errors differ from the world
    frame's) and the notebook prints none of its expected errors."""
    text = "\n".join(c.source for c in read(release_path("06_hybrid_control")).cells)
    for case in hyb.ERRORS_CASES[:2]:
        assert not np.allclose(keys.contact_errors(*case), _world(*case))
        for value in keys.contact_errors(*case):
            if abs(abs(value) - 2.0) > 1e-9:     # the -2 N along the untouched z axis is section 2's too
                assert f"{abs(value):.4f}" not in text and f"{abs(value):.3g}" not in text, value


# --- exercise 3: the stroke controller -------------------------------------------------------------------
class StrokeController:
    """The instructor's answer, written as in the notebook."""

    def __init__(self, reference, F_d, K_p, K_v, K_f, K_i, dt):
        self.reference, self.F_d = reference, np.asarray(F_d, dtype=float)
        self.K_p, self.K_v, self.K_f, self.K_i, self.dt = K_p, K_v, K_f, K_i, dt
        self.reset()

    def reset(self):
        self.integral = np.zeros(2)

    def forces(self, state):
        s = np.array([0.0, 1.0])
        x_d, dx_d = self.reference(state.t)
        F_motion = self.K_p * (x_d - state.x) + self.K_v * (dx_d - state.dx)
        F_e = self.F_d - state.F
        self.integral = self.integral + s * F_e * self.dt
        F_force = self.F_d + self.K_f * F_e + self.K_i * self.integral
        return (1 - s) * F_motion + s * F_force

    def __call__(self, state, model):
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ self.forces(state)


class UseThenUpdate(StrokeController):
    """The integral used before this period's error is added: the same law one period later."""

    def forces(self, state):
        S = np.diag([0.0, 1.0])
        x_d, dx_d = self.reference(state.t)
        F_e = self.F_d - state.F
        command = (np.eye(2) - S) @ laws.position_loop_force(x_d, state.x, state.dx, self.K_p, self.K_v, dx_d) \
            + S @ (self.F_d + self.K_f * F_e + self.K_i * self.integral)
        self.integral = self.integral + S @ F_e * self.dt
        return command


def closure_controller(reference, F_d, K_p, K_v, K_f, K_i, dt):
    """A factory of closures with its own PI step and the floor's position loop (course_lib.laws: allowed)."""
    memory = {"integral": np.zeros(2)}

    def controller(state, model):
        x_d, dx_d = reference(state.t)
        F_e = np.asarray(F_d) - state.F
        memory["integral"] = memory["integral"] + F_e * dt
        F_force = F_d + laws.apply_gain(K_f, F_e) + laws.apply_gain(K_i, memory["integral"])
        F_motion = laws.position_loop_force(x_d, state.x, state.dx, K_p, K_v, dx_d)
        F = np.array([F_motion[0], F_force[1]])
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ F

    controller.reset = lambda: memory.update(integral=np.zeros(2))
    return controller


@pytest.mark.parametrize("answer", [StrokeController, UseThenUpdate, closure_controller])
def test_stroke_controller_check_accepts_right_answers(answer, capsys):
    hyb.check_stroke_controller(answer)
    assert "Self-check passed" in capsys.readouterr().out
    started = time.process_time()
    hidden.check_stroke_controller(answer, rng=np.random.default_rng(7))
    assert time.process_time() - started < 5.0      # a hidden test cell takes seconds


def _edited(forces=None, call=None):
    class Wrong(StrokeController):
        pass
    if forces is not None:
        Wrong.forces = forces
    if call is not None:
        Wrong.__call__ = call
    return Wrong


def _swapped(self, state):
    s = np.array([1.0, 0.0])
    x_d, dx_d = self.reference(state.t)
    F_e = self.F_d - state.F
    self.integral = self.integral + s * F_e * self.dt
    return (1 - s) * (self.K_p * (x_d - state.x) + self.K_v * (dx_d - state.dx)) \
        + s * (self.F_d + self.K_f * F_e + self.K_i * self.integral)


def _open_loop(self, state):
    x_d, dx_d = self.reference(state.t)
    return np.array([self.K_p * (x_d[0] - state.x[0]) + self.K_v * (dx_d[0] - state.dx[0]), self.F_d[1]])


def _force_sign(self, state):
    s = np.array([0.0, 1.0])
    x_d, dx_d = self.reference(state.t)
    F_e = state.F - self.F_d                                   # measured minus desired: positive feedback
    self.integral = self.integral + s * F_e * self.dt
    return (1 - s) * (self.K_p * (x_d - state.x) + self.K_v * (dx_d - state.dx)) \
        + s * (self.F_d + self.K_f * F_e + self.K_i * self.integral)


def _fixed_dt(self, state):
    self.dt, dt = 0.001, self.dt
    try:
        return StrokeController.forces(self, state)
    finally:
        self.dt = dt


def _no_gravity(self, state, model):
    return model.jacobian(state.q).T @ self.forces(state)


def _fixed_gains(self, state):
    self.K_p, K_p = 2000.0, self.K_p
    try:
        return StrokeController.forces(self, state)
    finally:
        self.K_p = K_p


class Subclass(keys.HybridController):
    def __init__(self, reference, F_d, K_p, K_v, K_f, K_i, dt):
        super().__init__(reference, F_d, (0, 1), K_p, K_v, K_f, K_i, dt)


def wrapper(reference, F_d, K_p, K_v, K_f, K_i, dt):
    return keys.HybridController(reference, F_d, (0, 1), K_p, K_v, K_f, K_i, dt)


WRONG_CONTROLLERS = {
    "force along the stroke": (_edited(forces=_swapped), "s is inverted"),
    "ignores the measured force": (_edited(forces=_open_loop), "ignores the measured force"),
    "force error sign": (_edited(forces=_force_sign), "force error has the wrong sign"),
    "hard-coded dt": (_edited(forces=_fixed_dt), "dt = 0.001 s instead"),
    "no gravity": (_edited(call=_no_gravity), "gravity compensation is missing"),
    "ignores K_p": (_edited(forces=_fixed_gains), "expected"),
    "course subclass": (Subclass, "course's own hybrid controller"),
    "course wrapper": (wrapper, "course's own hybrid controller"),
    "course factory": (keys.stroke_controller, "course's own hybrid controller"),
}


@pytest.mark.parametrize("mistake", list(WRONG_CONTROLLERS))
def test_stroke_controller_check_names_the_mistake(mistake):
    wrong, message = WRONG_CONTROLLERS[mistake]
    check = hidden.check_stroke_controller if mistake in REFUSED_BY_THE_KEYS else hyb.check_stroke_controller
    with pytest.raises(CheckFailed, match=message):
        check(wrong)
    for seed in range(3):
        with pytest.raises(CheckFailed, match=message):
            hidden.check_stroke_controller(wrong, rng=np.random.default_rng(seed))


def test_the_failure_states_the_inputs():
    with pytest.raises(CheckFailed) as failure:
        hidden.check_stroke_controller(WRONG_CONTROLLERS["ignores the measured force"][0], rng=np.random.default_rng(4))
    text = str(failure.value)
    for part in ("StrokeController(stroke_reference, F_d=", "K_i=", "dt=", "t = ", "q = ", "F = ", "internal model"):
        assert part in text, text


def test_the_open_loop_controller_also_fails_in_simulation():
    """Judged by the law, and by the outcome: a model 20 % off leaves a steady force error open loop."""
    open_loop = WRONG_CONTROLLERS["ignores the measured force"][0]
    traj = hyb.run_stroke(open_loop(hyb.stroke_reference, np.array(hyb.F_D), hyb.K_P, hyb.K_V, hyb.K_F, hyb.K_I, hyb.DT),
                          mass_scale=1.2)
    assert hyb.stroke_metrics(traj)["force_mean_error"] > hyb.FORCE_MEAN_BOUND * hyb.F_PRESS * 3


def test_a_broken_controller_fails_with_the_simulations_message():
    broken = _edited(call=lambda self, state, model: np.zeros(3))
    with pytest.raises(CheckFailed):
        hyb.check_stroke_controller(broken)


# --- exercise 4: the summary table -------------------------------------------------------------------
def _first(label):
    return label[0] if isinstance(label, tuple) else label


def right_summary():
    """The instructor's table: the first right label of every cell."""
    return {scheme: {column: _first(label) for column, label in row.items()} for scheme, row in keys.SUMMARY_KEY.items()}


def test_the_summary_key_is_that_of_course_md():
    assert set(keys.SUMMARY_KEY) == set(hyb.SCHEMES)
    for scheme, row in keys.SUMMARY_KEY.items():
        assert set(row) == set(hyb.COLUMNS)
        for column, label in row.items():
            for one in (label if isinstance(label, tuple) else (label,)):
                assert one in hyb.COLUMNS[column], (scheme, column)
    assert keys.SUMMARY_KEY["hybrid"]["work space"] == "position subspace, force subspace"


def test_the_two_forms_the_course_taught_both_count():
    """Issue 26.7: 01's joint-space PD is position control as much as 04/05's task-space loop, and 03's first form
    of impedance control measures the position only (the sensor comes in with a shaped inertia): either label
    keeps the cell's points; a label of neither form loses it."""
    for scheme, column, other in (("position", "work space", "joint space"),
                                  ("impedance", "measured variables", "position")):
        answer = right_summary()
        assert hidden.check_summary_table(lambda: answer, rng=np.random.default_rng()) == 2.0
        answer[scheme][column] = other
        assert hidden.check_summary_table(lambda: answer, rng=np.random.default_rng()) == 2.0
        answer[scheme][column] = {"work space": "position subspace, force subspace",
                                  "measured variables": "contact force"}[column]
        assert hidden.check_summary_table(lambda: answer, rng=np.random.default_rng()) == pytest.approx(2 * 15 / 16)
    answer = right_summary()
    answer["position"]["work space"], answer["impedance"]["measured variables"] = "joint space", "position"
    assert hidden.check_summary_table(lambda: answer, rng=np.random.default_rng()) == 2.0


def test_summary_table_partial_credit_and_either_order(capsys):
    answer = right_summary()
    answer["hybrid"]["measured variables"] = "contact force, position"      # either order
    assert hidden.check_summary_table(lambda: answer, rng=np.random.default_rng()) == 2.0
    answer["force"]["applied situations"] = "free motion"
    answer["impedance"]["control objectives"] = "desired position"
    assert hidden.check_summary_table(lambda: answer, rng=np.random.default_rng()) == pytest.approx(2 * 14 / 16)
    out = capsys.readouterr().out
    assert "14 of 16 cells" in out and "'force: applied situations'" in out


def test_summary_self_check_is_about_the_format_only(capsys):
    answer = right_summary()
    answer["force"]["applied situations"] = "free motion"
    hyb.check_summary_table(lambda: answer)
    assert "Format OK" in capsys.readouterr().out
    answer["force"]["applied situations"] = "pushing"
    with pytest.raises(CheckFailed, match="is not one of"):
        hyb.check_summary_table(lambda: answer)


def test_the_contact_frame_removes_the_force_on_the_free_axis():
    """Section 5.1 (issue 26.6): on the 0.03 rad table the world-frame hybrid reads f_n sin(tilt) = 0.30 N along its
    free axis x; the one told the tilt (selection in the contact frame) reads 0.00 N along its free axis, the
    tangent, and tracks better (0.17 -> 0.11 mm RMS, near the flat table's 0.10 mm); both press 10 N along the
    normal. On a flat table the contact-frame law is the world-frame one."""
    tilt = hyb.DEMO_TILT
    world = hyb.tilt_comparison(tilt)["runs"][0]
    told = hyb.run_stroke(hyb.contact_frame_controller(tilt), tilt=tilt)
    window = hyb.stroke_window(world)
    assert round(world.F[window, 0].mean(), 2) == STATED["free_axis_force_world"]
    assert world.F[window, 0].mean() == pytest.approx(hyb.normal_force(world)[window].mean() * math.sin(tilt), rel=0.02)
    tangent = hyb.contact_frame_forces(told, tilt)[window, 0]
    assert round(tangent.mean(), 2) + 0.0 == STATED["free_axis_force_frame"] and np.abs(tangent).max() < 0.005
    assert round(1000 * hyb.stroke_metrics(world)["x_rms"], 2) == STATED["x_rms_tilted_world"]
    assert round(1000 * hyb.stroke_metrics(told)["x_rms"], 2) == STATED["x_rms_tilted_frame"]
    for run in (world, told):
        assert hyb.normal_force(run)[window].mean() == pytest.approx(hyb.F_PRESS, abs=0.05)   # "both press with 10 N"
    flat = (hyb.run_stroke(hyb.open_loop_force_controller()), hyb.run_stroke(hyb.contact_frame_controller(0.0)))
    assert np.array_equal(flat[0].tau, flat[1].tau)


def test_the_landings_are_recorded_at_the_notebooks_arguments(monkeypatch):
    """Section 5.4's cell reads hyb.landings(), recorded (course_lib.precomputed; tests/test_precomputed.py
    recomputes the record): its defaults are the recorded arguments and STATED's lift and damping, the call
    simulates nothing, and other arguments simulate with the code the record came from."""
    from conftest import read, solution_path

    from course_lib import precomputed
    from course_lib.hybrid import scenes

    cell = next(c.source for c in read(solution_path("06_hybrid_control")).cells if c.get("id") == "damping-run")
    assert "hyb.landings()" in cell and "run_stroke" not in cell
    assert precomputed.ENTRIES["hybrid.landings"][2] == {"K_ds": hyb.APPROACH_DAMPINGS, "lift": hyb.APPROACH_LIFT}
    assert hyb.APPROACH_LIFT == STATED["approach_lift"] / 1000
    assert hyb.APPROACH_DAMPINGS == (0.0, STATED["approach_damping"])
    compute = scenes.compute_landings
    monkeypatch.setattr(scenes, "compute_landings", lambda *a: pytest.fail("the record was not used"))
    recorded = hyb.landings()
    monkeypatch.setattr(scenes, "compute_landings", compute)
    assert sorted(recorded) == [0.0, 60.0] and recorded[0.0]["bounces"] == 1 and recorded[60.0]["bounces"] == 0
    assert hyb.landings(K_ds=(60.0,)) == {60.0: recorded[60.0]}      # not recorded: simulated now, the same run


def test_the_told_stroke_is_recorded_at_the_notebooks_tilt(monkeypatch):
    """Section 5.1's cell reads hyb.told_stroke(0.03), recorded (tests/test_precomputed.py recomputes the record):
    the call simulates nothing, its numbers are those of the stroke of contact_frame_controller(0.03) as the
    section states them, and another tilt simulates."""
    from conftest import read, solution_path

    from course_lib import precomputed
    from course_lib.hybrid import scenes

    cell = next(c.source for c in read(solution_path("06_hybrid_control")).cells if c.get("id") == "told-tilt-run")
    assert "hyb.told_stroke(0.03)" in cell and "run_stroke" not in cell
    assert precomputed.ENTRIES["hybrid.told_stroke"][2] == {"tilt": hyb.DEMO_TILT} and hyb.DEMO_TILT == 0.03
    monkeypatch.setattr(scenes, "compute_told_stroke", lambda *a: pytest.fail("the record was not used"))
    told = hyb.told_stroke(0.03)
    assert round(told["free_force"], 2) + 0.0 == STATED["free_axis_force_frame"]
    assert round(1000 * told["x_rms"], 2) == STATED["x_rms_tilted_frame"]
    assert told["normal_force"] == pytest.approx(hyb.F_PRESS, abs=0.05)
    calls = []
    monkeypatch.setattr(scenes, "compute_told_stroke", lambda tilt: calls.append(tilt) or {})
    assert hyb.told_stroke(0.02) == {} and calls == [0.02]


def test_damping_on_the_force_axis_keeps_a_landing_tip_on_the_table():
    """Section 5.4 (issue 26.6, Modern Robotics 11.5): from 3 cm above, the undamped open-loop force lands at
    about 270 N and bounces off once; with K_d = 60 N·s/m it lands later, never leaves, peaks near 80 N; both
    press 10 N over the stroke."""
    lift, K_d = STATED["approach_lift"] / 1000, STATED["approach_damping"]
    undamped = hyb.run_stroke(hyb.open_loop_force_controller(), lift=lift)
    damped = hyb.run_stroke(hyb.open_loop_force_controller(K_d=K_d), lift=lift)
    bare, braked = hyb.touchdown(undamped), hyb.touchdown(damped)
    assert bare["bounces"] == 1 and braked["bounces"] == 0
    assert round(bare["peak_force"], -1) == STATED["approach_peak_undamped"]
    assert round(braked["peak_force"], -1) == STATED["approach_peak_damped"]
    assert round(bare["peak_force"] / hyb.F_PRESS) == 27
    assert braked["first_contact"] > bare["first_contact"]
    for run in (undamped, damped):
        assert hyb.pressing_force(run) == pytest.approx(hyb.F_PRESS, abs=0.1)   # "about 10 N"
    first = int(np.argmax(undamped.in_contact))
    assert not undamped.in_contact[first:].all() and damped.in_contact[int(np.argmax(damped.in_contact)):].all()


def test_the_stroke_end_where_the_simulated_friction_is_not_coulombs(friction_runs):
    """Section 5.2's caveat, as stated: in the last 0.2 s the table's F_x changes sign while the tip still moves
    forward, and the tip ends about 1 mm past its target (not 1.5 mm short, where Coulomb friction would hold it)."""
    traj, _ = friction_runs[hyb.DEMO_FRICTION]
    end = traj.t >= hyb.DURATION - 0.2 - 1e-9
    forward = end & (traj.dx[:, 0] > 0.005)
    assert np.any(traj.F[forward, 0] < -0.5)
    past = 1000 * (traj.x[end, 0] - hyb.desired_x(traj.t[end]))
    assert 0.8 < past.max() < 1.3
    sliding = hyb.sliding_window(traj)
    assert np.all(traj.F[sliding, 0] > 0)                    # while it slides, friction opposes the motion


def test_the_sliding_contact_is_opt_in_and_checked():
    """arm.py's sliding_contact: off by default (01-05's contact unchanged: no explicit pair, pyramidal cone), on for
    06's table, refused unless True or False."""
    import mujoco
    default = cl.planar_arm(environment="wall", friction=0.2)
    assert default.mj_model.npair == 0 and default.mj_model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    table = hyb.table_arm(friction=hyb.DEMO_FRICTION)
    assert table.mj_model.npair == 1 and table.mj_model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert table.mj_model.pair_friction[0][0] == pytest.approx(hyb.DEMO_FRICTION)
    with pytest.raises(cl.ParameterError, match="sliding_contact must be True or False"):
        cl.planar_arm(environment="table", sliding_contact="yes")


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="the 0.1 s goal is not met: the student's controller at 500 Hz and the motion-only "
                                       "stroke take about 0.1-0.2 s of CPU, an Agg draw of the figure 0.1 s more "
                                       "(benchmarks/bench_widgets.py); a coarser control rate changes the force "
                                       "transients by up to 4 N, so the widget keeps 500 Hz")
def test_widget_drag_costs_the_kernel_a_tenth_of_a_second():
    """The goal: a drag (update and the figure's Agg draw, kernel CPU, least of 3) within 0.1 s, for a tilt
    not run before (the motion-only run not reused) and for K_f (the motion-only run reused, as in use)."""
    from course_lib.hybrid import widgets as hyb_widgets
    from test_widgets import drag_cpu_seconds

    live = hyb.stroke_widget(StrokeController)
    tilts = drag_cpu_seconds(live, [{"tilt": t} for t in (0.0, -0.02, 0.04)], before=hyb_widgets._motion_only_run.cache_clear)
    gains = drag_cpu_seconds(live, [{"K_f": k} for k in (0.3, 0.8, 1.2)])
    assert max(np.median(tilts), np.median(gains)) < 0.1, (tilts, gains)


def test_a_demo_run_is_simulated_once_and_is_the_fresh_run():
    """tilt_comparison and friction_comparison reuse the demo controllers' strokes (hyb.demo_run): the reused run
    is, array for array, what simulating the controller afresh gives, and the student's class is simulated anew."""
    from course_lib.hybrid import scenes

    scenes._demo_stroke.cache_clear()
    first = hyb.tilt_comparison(hyb.DEMO_TILT)
    again = hyb.tilt_comparison(hyb.DEMO_TILT)
    assert again["runs"][0] is first["runs"][0] and again["runs"][1] is first["runs"][1]
    fresh = (hyb.run_stroke(hyb.open_loop_force_controller(), tilt=hyb.DEMO_TILT),
             hyb.run_stroke(hyb.motion_only_controller(), tilt=hyb.DEMO_TILT))
    for reused, new in zip(first["runs"], fresh):
        for name in ("t", "q", "dq", "x", "dx", "F", "tau", "in_contact"):
            np.testing.assert_array_equal(getattr(reused, name), getattr(new, name), err_msg=name)
    flat = hyb.friction_comparison(hyb.DEMO_FRICTION)[0.0][0]
    assert flat is hyb.demo_run("open loop") and flat is hyb.tilt_comparison(0.0)["runs"][0]
    yours = hyb.tilt_comparison(hyb.DEMO_TILT, StrokeController)
    assert yours["runs"][1] is first["runs"][1] and yours["runs"][0] is not hyb.tilt_comparison(
        hyb.DEMO_TILT, StrokeController)["runs"][0]
    with pytest.raises(cl.ParameterError, match="kind must be one of"):
        hyb.demo_run("hybrid")
