"""course_lib/interaction.py: the wall scene of assignment 01 and the self-checks of its exercises;
course_lib/keys/interaction.py: their keys and hidden tests.

The checks are run here directly (no nbgrader): the visible self-checks only judge the
format and say so, the hidden ones (course_lib.keys.interaction) score against the keys. The
nbgrader round trip of the notebook is tests/test_01_interaction_control.py.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from conftest import nbgrader_meta, read, solution_path
from test_01_interaction_control import ASSIGNMENT, PROPERTY_KEY, TASK_KEY

from course_lib import interaction as ic
from course_lib.keys import interaction as keys
from course_lib.keys import interaction as hidden

RNG = np.random.default_rng


def answer(value):
    return lambda: value


# --- the keys and the items are those of the course -------------------------------------------
def test_keys_are_those_of_the_course():
    assert keys.TASK_KEY == TASK_KEY and keys.PROPERTY_KEY == PROPERTY_KEY
    assert set(ic.TASKS) == set(TASK_KEY) and set(ic.PROPERTIES) == set(PROPERTY_KEY)
    assert "commands the desired force" in ic.EXERCISE_3_OPTIONS[keys.EXERCISE_3_ANSWER]


def test_the_notebook_shows_the_items_the_checks_use():
    namespace = {}
    for cell in read(solution_path(ASSIGNMENT)).cells:
        if nbgrader_meta(cell).get("grade_id") in ("ex1-items", "ex2-items", "ex3-options"):
            exec(cell.source, namespace)
    for name in ("TASKS", "CONTROL_TYPES", "PROPERTIES", "INTERACTION_TYPES", "EXERCISE_3_OPTIONS"):
        assert namespace[name] == getattr(ic, name), name


# --- the visible self-checks: the format, and no more ------------------------------------------
def test_the_self_checks_say_format_ok_graded_later_for_right_and_wrong_answers(capsys):
    wrong_tasks = {task: "motion" for task in ic.TASKS}
    for tasks in (TASK_KEY, wrong_tasks):
        assert ic.check_classify_tasks(answer(tasks)) is None
        out = capsys.readouterr().out
        assert "format OK, graded later" in out and "cannot tell a right label from a wrong one" in out
    ic.check_classify_properties(answer(PROPERTY_KEY))
    assert "format OK, graded later" in capsys.readouterr().out
    for letter in ("c", "a", "(B)"):
        ic.check_exercise_3(answer(letter))
        assert "format OK, graded later" in capsys.readouterr().out


def test_the_self_checks_name_format_mistakes():
    tasks = dict(TASK_KEY, **{"surface polishing": "forse"})
    with pytest.raises(AssertionError, match="labels must be one of"):
        ic.check_classify_tasks(answer(tasks))
    with pytest.raises(AssertionError, match="no label for 1 statement"):
        ic.check_classify_properties(answer({k: v for k, v in list(PROPERTY_KEY.items())[1:]}))
    with pytest.raises(AssertionError, match="Expected one of the letters"):
        ic.check_exercise_3(answer("e"))
    with pytest.raises(AssertionError, match="NotImplementedError"):
        ic.check_classify_tasks(lambda: (_ for _ in ()).throw(NotImplementedError()))


def test_the_self_checks_do_not_need_the_keys(monkeypatch):
    from course_lib import guard

    # a guard armed by an earlier test of this process would see the keys' module leave course_lib.keys
    monkeypatch.setattr(guard, "_WATCHED_NAMESPACES", {})
    monkeypatch.setitem(sys.modules, "course_lib.keys.interaction", None)  # as in the student release
    monkeypatch.delattr("course_lib.keys.interaction", raising=False)
    ic.check_classify_tasks(answer(TASK_KEY))
    ic.check_classify_properties(answer(PROPERTY_KEY))
    ic.check_exercise_3(answer("c"))
    with pytest.raises(ImportError):   # the hidden tests are the grading package's, which is not there
        from course_lib.keys import interaction as hidden_tests  # noqa: F401


# --- the hidden tests: scores ---------------------------------------------------------------------
def test_right_answers_earn_the_points_in_any_case_and_spacing(capsys):
    assert hidden.check_classify_tasks(answer(TASK_KEY), rng=RNG()) == 2.0
    assert hidden.check_classify_properties(answer(PROPERTY_KEY), rng=RNG()) == 2.0
    assert hidden.check_exercise_3(answer("c"), rng=RNG()) == 1.0
    shouted = {f"  {task.upper()} ": label.capitalize() for task, label in TASK_KEY.items()}
    assert ic.check_classify_tasks(answer(shouted)) is None  # the self-check agrees...
    assert "format OK, graded later" in capsys.readouterr().out
    assert hidden.check_classify_tasks(answer(shouted), rng=RNG()) == 2.0  # ...and so does the hidden test
    assert hidden.check_classify_properties(answer({k: f" {v.upper()}" for k, v in PROPERTY_KEY.items()}), rng=RNG()) == 2.0
    assert hidden.check_exercise_3(answer(" (C) "), rng=RNG()) == 1.0


def test_partly_right_answers_earn_part_of_the_points_and_read_which_items(capsys):
    tasks = dict(TASK_KEY, **{"surface polishing": "motion", "3D printing": "force"})
    assert hidden.check_classify_tasks(answer(tasks), rng=RNG()) == pytest.approx(2 * 5 / 7)
    out = capsys.readouterr().out
    assert "Look again at: 'surface polishing', '3D printing'." in out and "motion" not in out
    assert hidden.check_exercise_3(answer("b"), rng=RNG()) == 0.0
    out = capsys.readouterr().out
    assert "'b' is not the right statement" in out and "'c'" not in out


# --- the scene ------------------------------------------------------------------------------------
def test_the_scene_starts_three_centimetres_from_the_wall_and_aims_two_behind_it():
    s = ic.scene()
    np.testing.assert_allclose(s.x_touch - s.x_start, [ic.START_GAP, 0.0])
    np.testing.assert_allclose(s.x_goal - s.x_touch, [ic.GOAL_DEPTH, 0.0])
    np.testing.assert_allclose(s.plant.true_model.tip_position(s.q_start), s.x_start, atol=1e-9)


def test_a_stiff_position_controller_presses_far_harder_than_a_compliant_one():
    stiff, compliant = ic.push_into_wall(K_p=1000.0, K_v=40.0), ic.push_into_wall(K_p=20.0, K_v=2.0)
    assert stiff.steady("F")[0] > 30.0 and compliant.steady("F")[0] < 6.0
    assert stiff.log["x_ref"][-1][0] == pytest.approx(ic.scene().x_goal[0])
    q, F = stiff.q[-1], stiff.F[-1]  # at rest: tau - g = J^T F (the quasi-static relation of section 3)
    model = ic.wall_plant().internal_model()
    np.testing.assert_allclose(stiff.tau[-1] - model.gravity_torques(q), model.jacobian(q).T @ F, atol=1.0)


def test_a_stiffer_wall_gives_a_larger_force():
    assert ic.push_into_wall(K_p=1000.0, K_v=40.0, stiffness=20000.0).steady("F")[0] > \
        ic.push_into_wall(K_p=1000.0, K_v=40.0).steady("F")[0]


def test_an_answer_that_reads_the_keys_earns_nothing(capsys):
    import course_lib.keys.interaction as k

    def copied():
        return dict(k.TASK_KEY)

    def imported():
        from course_lib.keys import interaction
        return dict(interaction.PROPERTY_KEY)

    def helper():
        return copied()

    def letter():
        return k.EXERCISE_3_ANSWER

    def package():
        from course_lib import keys
        return dict(keys.interaction.TASK_KEY)
    assert hidden.check_classify_tasks(package, rng=RNG()) == 0.0
    assert hidden.check_classify_tasks(copied, rng=RNG()) == 0.0
    assert "reads the course's answer keys" in capsys.readouterr().out
    assert hidden.check_classify_tasks(helper, rng=RNG()) == 0.0
    assert hidden.check_classify_properties(imported, rng=RNG()) == 0.0
    assert hidden.check_exercise_3(letter, rng=RNG()) == 0.0

    def keys():  # a name of one's own is no reason to refuse
        return dict(TASK_KEY)
    assert hidden.check_classify_tasks(keys, rng=RNG()) == 2.0


# --- the numbers the notebook states about the demo (issue 13, item 11) ---------------------------
@pytest.fixture(scope="module")
def demo_runs():
    return ic.push_into_wall(K_p=1000.0, K_v=40.0), ic.push_into_wall(K_p=20.0, K_v=2.0)


def _notebook_cells():
    return {cell.get("id"): cell.source for cell in read(solution_path(ASSIGNMENT)).cells}


def _prose():
    return " ".join(source for source in _notebook_cells().values()).replace("\n", " ")


def test_the_torque_mismatch_is_the_friction_moment_about_the_ball_s_centre_equal_in_both_joints(demo_runs):
    stiff = demo_runs[0]
    s, model = ic.scene(), ic.wall_plant().internal_model()
    q, F = stiff.q[-1], stiff.F[-1]
    mismatch = stiff.tau[-1] - model.gravity_torques(q) - model.jacobian(q).T @ F
    moment = s.tip_radius * F[1]          # the wall touches the ball one radius in +x from its centre
    assert s.tip_radius == pytest.approx(0.02)
    assert F[1] == pytest.approx(-13.1, abs=0.05)                       # friction along the wall, N
    assert abs(F[1]) < ic.FRICTION * F[0]                                # within the friction cone: it sticks
    assert moment == pytest.approx(-0.26, abs=0.005)
    np.testing.assert_allclose(mismatch, [moment, moment], atol=0.002)  # equal in both joints, and all of it
    assert 0.2 < abs(mismatch).min() and abs(mismatch).max() < 0.3      # "about a quarter of a newton-metre"
    assert np.all(np.abs(stiff.dq[-1]) < 2e-3)                           # at rest, to a few mrad/s
    text = _notebook_cells()["demo-try"]
    assert "about a quarter of a newton-metre, the same in both joints" in text
    assert f"of about {abs(F[1]):.0f} N" in text and f"\\approx {abs(moment):.2f}$ N·m" in text
    assert "not damping or sensor lag" in text and "to about a thousandth" in text
    assert "sensor that lags" not in _prose() and "plate's damping" not in _prose()


def test_the_compliant_run_hits_the_wall_far_harder_than_it_settles(demo_runs):
    stiff, compliant = demo_runs
    assert ic.impact_peak(compliant) == pytest.approx(37.3, abs=0.05)
    assert ic.impact_peak(stiff) == pytest.approx(30.1, abs=0.05)
    assert stiff.steady("F")[0] == pytest.approx(60, abs=0.5) and compliant.steady("F")[0] == pytest.approx(3, abs=0.05)
    assert round(ic.impact_peak(compliant) / compliant.steady("F")[0]) == 12
    assert round(stiff.steady("F")[0] / compliant.steady("F")[0]) == 20
    for run in demo_runs:
        first = int(np.flatnonzero(run.in_contact)[0])
        assert run.F[first, 0] == ic.impact_peak(run)                     # the peak is the first contact step
        assert run.dx[first - 1, 0] == pytest.approx(0.1, abs=0.002)     # arriving at about 0.1 m/s
        assert run.dx[first, 0] < 0.6 * run.dx[first - 1, 0]             # about half of it gone in 1 ms
    bounce = compliant.t[(compliant.t > 0.4) & (compliant.t < 0.46) & ~compliant.in_contact.astype(bool)]
    assert len(bounce) > 3                                               # "it bounces a few times"
    text = " ".join(_notebook_cells()["demo-discussion"].split())
    for stated in ("with about 37 N", "the stiff run's 30 N", "twelve times the 3 N", "about 60 N", "about 3 N",
                   "about 0.1 m/s", "about half of that speed within one millisecond"):
        assert stated in text, stated
    assert "a twentieth of the stiff run's force" in _notebook_cells()["ex2-why"]


def test_the_rubber_tip_does_not_chatter(demo_runs):
    """With MuJoCo's default friction 0.2 the stiff run slid and its contact dropped every 14 ms, with
    spikes of twice the force (114 N); with the rubber tip the stiff run never loses contact."""
    stiff = demo_runs[0]
    first = int(np.flatnonzero(stiff.in_contact)[0])
    assert stiff.in_contact[first:].all()
    assert stiff.F[:, 0].max() < 1.05 * stiff.steady("F")[0]


def test_the_text_says_what_a_pd_and_a_pid_do_with_a_position_error():
    motion = _notebook_cells()["theory-motion"]
    assert "ever more torque" not in _prose()
    assert "A PD controller answers it with a torque in proportion to that error" in motion
    assert "(a PID controller)" in motion and "keeps growing for as long as the error lasts" in motion


def test_each_labelling_exercise_is_followed_by_its_why_without_the_key():
    order = [cell.get("id") for cell in read(solution_path(ASSIGNMENT)).cells]
    assert order.index("ex1-why") == order.index("test_classify_tasks") + 1
    assert order.index("ex2-why") == order.index("test_classify_properties") + 1
    cells = _notebook_cells()
    solution = {cell.get("id"): cell for cell in read(solution_path(ASSIGNMENT)).cells}
    for cell_id, graded, n in (("ex1-why", "test_classify_tasks", 1), ("ex2-why", "test_classify_properties", 2)):
        # an explanation shown after grading only (docs/TEMPLATE.md; tests/test_stated_answers.py)
        assert solution[cell_id].metadata["course"] == {"after_grading": graded}
        assert cells[cell_id].startswith(f"**Why (Exercise {n}).** ")
        for item in ic.TASKS + ic.PROPERTIES:   # the reasons, not a list of the answers
            assert f'"{item}"' not in cells[cell_id]


def test_validate_is_where_the_student_finds_it():
    assert "Assignments tab" not in _prose()
    assert "the *Validate* button in the notebook's toolbar" in " ".join(_notebook_cells()["exercises"].split())


def test_every_figure_fits_the_output_area():
    """At 100 dpi, 1366x768 with the file browser open, an output area is 934 px wide: figures at most
    9.3 x 6.5 inches (the sketch's too)."""
    import inspect
    import re

    sources = [source for source in _notebook_cells().values()] + [inspect.getsource(ic.sketch_scene)]
    sizes = [tuple(map(float, size)) for s in sources for size in re.findall(r"figsize=\(([\d.]+), ([\d.]+)\)", s)]
    assert len(sizes) >= 2
    assert all(w <= 9.3 and h <= 6.5 for w, h in sizes), sizes


# --- the animation of section 4 (issue 26.12) ----------------------------------------------------------
def _arrow_ends(run, force_scale, fps):
    """Every frame's red arrow of course_lib.animate(run, fps, force_scale): (its two ends, the axes'
    limits, the title: the caption under each frame's readout)."""
    import matplotlib.pyplot as plt

    from course_lib import animation

    fig, update = animation._draw_arm(run, force_scale)
    ax = fig.axes[0]
    ends = []
    for k in animation._frames(run, fps, 1.0):
        _, force_line, readout = update(k)
        xs, zs = force_line.get_data()
        ends.append(np.column_stack([xs, zs]))
        assert readout.get_text().startswith(f"t = {run.t[k]:.2f} s   |F| = ")
    limits = ax.get_xlim(), ax.get_ylim()
    title = ax.get_title()
    plt.close(fig)
    return np.array(ends), limits, title


def test_every_force_arrow_of_the_animation_stays_in_its_frame(demo_runs):
    """The animation cell's scale (5 mm per N, said in its caption and its title) keeps the arrow's tip
    at least 2 cm inside the axes in every frame of the stiff run it plays, and of the compliant run and
    the stiffer wall of "Try it" too; at the old 1 cm per N the stiff run's 61 N reached the frame's edge
    and the stiffer wall's ran off it."""
    import re

    cells = _notebook_cells()
    call = re.fullmatch(r"cl\.animate\(stiff, fps=(\d+), force_scale=([\d.]+)\)\s+# the red arrow: (\d+) mm per newton",
                        cells["demo-animation"].strip())
    assert call, cells["demo-animation"]
    fps, scale, stated = int(call.group(1)), float(call.group(2)), int(call.group(3))
    assert stated == round(1000 * scale) == 5
    assert f"drawn {stated} mm per newton" in " ".join(cells["demo-try"].split())
    wall = ic.push_into_wall(K_p=1000.0, K_v=40.0, stiffness=20000.0)
    for run in (*demo_runs, wall):
        ends, ((x_lo, x_hi), (z_lo, z_hi)), title = _arrow_ends(run, scale, fps)
        assert f"red: force on the surface, {stated} mm per N" in title
        margin = 0.02
        assert (x_lo + margin < ends[:, :, 0]).all() and (ends[:, :, 0] < x_hi - margin).all(), (ends[:, 1, 0].max(), x_hi)
        assert (z_lo + margin < ends[:, :, 1]).all() and (ends[:, :, 1] < z_hi - margin).all()
    ends, ((_, x_hi), _), title = _arrow_ends(demo_runs[0], 0.01, fps)   # the default scale, 1 cm per N
    assert ends[:, 1, 0].max() > x_hi - 0.01 and "1 cm per N" in title   # at the edge
    ends, ((_, x_hi), _), _ = _arrow_ends(wall, 0.01, fps)
    assert ends[:, 1, 0].max() > x_hi                                    # and off the frame
