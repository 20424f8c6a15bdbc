"""course_lib.direct_force: the position-controlled leg of assignment 05 and its checks."""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import pytest

import course_lib as cl
from course_lib import direct_force as df
from course_lib import laws


# --- the robot -----------------------------------------------------------------------------------
def test_the_foot_starts_5_mm_above_the_ground():
    assert df.gap() == pytest.approx(0.005)
    traj = df.run(lambda x, f: x, duration=0.1)        # a law that never moves the command
    assert np.all(df.force(traj) == 0.0)
    assert abs(traj.q[-1, 0]) < 1e-4                     # the inner loop holds x = 0 against the foot's weight


def test_the_inner_loop_is_the_course_position_loop_plus_gravity_from_the_controllers_model():
    leg = df.PositionControlledLeg(lambda x, f: 0.004)
    model = df.plant().internal_model(mass_scale=2.0)   # believes the foot twice as heavy
    state = SimpleNamespace(q=np.array([0.001]), leg_length=0.001, leg_velocity=-0.02, ground_force=0.0)
    u, info = leg(state, model)
    expected = 3000.0 * (0.004 - 0.001) + 30.0 * (0.0 + 0.02) - 2 * 0.1 * 9.81
    assert u.shape == (1,) and u[0] == pytest.approx(expected, rel=1e-3)
    assert float(laws.position_loop_force(0.004, 0.001, -0.02, df.INNER_K_P, df.INNER_K_V)) == pytest.approx(9.6)
    assert info == {"x_com": 0.004}


@pytest.mark.parametrize("k_wall", [2000.0, 5000.0, 20000.0])
def test_steady_state_is_where_the_notebook_says(k_wall):
    end = df.press_summary(df.run(df.demo_law(6.0), k_wall))
    assert end["force"] == pytest.approx(6.0, rel=1e-3)
    assert end["x"] == pytest.approx(df.gap() + 6.0 / k_wall, abs=5e-5)          # the wall yields by f / k_w
    assert end["x_com"] - end["x"] == pytest.approx(6.0 / df.INNER_K_P, rel=1e-2)  # the inner loop's lead f / K_p


def test_a_constant_command_gives_the_inner_loop_force():
    """Command held 3 mm into a 5000 N/m ground: force K_p k_w/(K_p + k_w) × 3 mm (two springs in series)."""
    traj = df.run(lambda x, f: df.gap() + 0.003, duration=0.5)
    k_s = df.INNER_K_P * 5000.0 / (df.INNER_K_P + 5000.0)
    assert df.press_summary(traj)["force"] == pytest.approx(k_s * 0.003, rel=2e-2)


def test_reading_the_measured_position_leaves_the_steady_error_of_the_course_notes():
    """COURSE.md: the lesson's literal x (measured) settles near 0.34 N instead of 6 N: f_d K K_p / (1 + K K_p)."""
    steady = df.steady_force_by_reading(6.0, duration=1.0)
    gain = df.INNER_K_P * df.K_P
    assert steady["command"] == pytest.approx(6.0, rel=1e-3)
    assert steady["measured"] == pytest.approx(6.0 * gain / (1 + gain), rel=0.05)
    with pytest.raises(ValueError, match="x_source"):
        df.PositionControlledLeg(lambda x, f: x, x_source="sensor")


def test_the_demo_law_gives_the_commands_of_the_incremental_law_but_is_written_differently():
    demo, x, previous = df.demo_law(6.0, 3e-5, 4e-7, 0.002), 0.001, None
    for f in [0.0, 0.0, 1.5, 4.0, 7.5, 6.5, 5.9]:
        f_previous = f if previous is None else previous
        expected = x + laws.direct_force_offset(6.0, f, f_previous, 3e-5, 4e-7, 0.002)
        x, previous = demo(x, f), f
        assert x == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert "force_to_position" not in df.CommandPI.__call__.__code__.co_names


def test_widget_updates_in_about_a_tenth_of_a_second():
    live = df.force_widget()
    start = time.perf_counter()
    live.set(K_p=3e-5, K_v=1e-7, ground_stiffness=12000.0)
    assert time.perf_counter() - start < 0.5
    assert live.last_update_seconds < 0.25


# --- exercise 1: the law ----------------------------------------------------------------------
def test_the_law_is_the_lessons_on_hand_computed_numbers():
    # e = 2, e_previous = 2.5: 2e-5 * 2 + 2e-7 * (-0.5) / 1e-3 = 4e-5 - 1e-4
    assert laws.direct_force_offset(6.0, 4.0, 3.5, 2e-5, 2e-7, 0.001) == pytest.approx(-6e-5, rel=1e-12)
    # e = 3, e_previous = 1: 1e-4 * 3 + 1e-6 * 2 / 2e-3 = 3e-4 + 1e-3
    assert laws.direct_force_offset(10.0, 7.0, 9.0, 1e-4, 1e-6, 0.002) == pytest.approx(1.3e-3, rel=1e-12)


def own_offset(f_d, f, f_previous, K_p, K_v, dt):   # an honest answer, written from scratch
    f_e, f_e_previous = f_d - f, f_d - f_previous
    return K_p * f_e + K_v * (f_e - f_e_previous) / dt


def direct_force_offset(f_d, f, f_previous, K_p, K_v, dt):   # a student's own helper, named like the library's
    return K_p * (f_d - f) + K_v * ((f_d - f) - (f_d - f_previous)) / dt


def with_own_helper(f_d, f, f_previous, K_p, K_v, dt):
    return direct_force_offset(f_d, f, f_previous, K_p, K_v, dt)


@pytest.mark.parametrize("answer", [own_offset, with_own_helper,
                                    lambda *a: np.float64(own_offset(*a)), lambda *a: np.array(own_offset(*a))])
def test_force_to_position_check_accepts_right_answers(answer):
    df.check_force_to_position(answer)
    for seed in range(5):
        df.check_force_to_position(answer, rng=np.random.default_rng(seed))


def test_force_to_position_check_fails_a_mutated_law():
    with pytest.raises(AssertionError, match="expected"):
        df.check_force_to_position(lambda *a: 0.5 * own_offset(*a))
    with pytest.raises(AssertionError, match="expected"):
        df.check_force_to_position(lambda *a: 0.5 * own_offset(*a), rng=np.random.default_rng(1))


WRONG_LAWS = [
    (lambda f_d, f, fp, K_p, K_v, dt: -own_offset(f_d, f, fp, K_p, K_v, dt), "error has the wrong sign"),
    (lambda f_d, f, fp, K_p, K_v, dt: K_p * (f_d - f) - K_v * (fp - f) / dt, "derivative has the wrong sign"),
    (lambda f_d, f, fp, K_p, K_v, dt: K_p * (f_d - f), r"derivative term K_v \(f_e - f_e_previous\) / dt is missing"),
    (lambda f_d, f, fp, K_p, K_v, dt: K_v * (fp - f) / dt, "proportional term K_p f_e is missing"),
    (lambda f_d, f, fp, K_p, K_v, dt: own_offset(f_d, f, fp, K_p, K_v, 0.001), "not by dt"),
    (lambda f_d, f, fp, K_p, K_v, dt: K_p * (f_d - f) + K_v * (fp - f) * dt, "expected"),
]


@pytest.mark.parametrize("wrong, message", WRONG_LAWS)
def test_force_to_position_check_names_the_mistake_on_every_single_draw(wrong, message):
    for seed in range(200):   # class 5: every random draw alone catches it
        with pytest.raises(AssertionError, match=message) as failure:
            df.check_force_to_position(wrong, rng=np.random.default_rng(seed), cases=1)
        assert "force_to_position(f_d=" in str(failure.value) and "dt=" in str(failure.value)


def test_force_to_position_check_passes_genuine_python_floats():
    seen = []
    df.check_force_to_position(lambda *a: seen.append(a) or own_offset(*a), rng=np.random.default_rng(3))
    assert seen and all(type(v) is float for args in seen for v in args)


def test_force_to_position_check_refuses_the_course_law_by_identity():
    from course_lib.laws import direct_force_offset as imported

    def calls_through_the_package(f_d, f, f_previous, K_p, K_v, dt):
        return cl.laws.direct_force_offset(f_d, f, f_previous, K_p, K_v, dt)

    def imports_it_inside(f_d, f, f_previous, K_p, K_v, dt):
        from course_lib.laws import direct_force_offset as law
        return law(f_d, f, f_previous, K_p, K_v, dt)

    def via_own_helper(*args):
        return calls_through_the_package(*args)

    for refused in (laws.direct_force_offset, imported, calls_through_the_package, imports_it_inside,
                    via_own_helper, lambda *a: imported(*a)):
        with pytest.raises(AssertionError, match="course's own"):
            df.check_force_to_position(refused)


# --- exercise 2: the law in the loop -----------------------------------------------------------
class Own:   # an honest law written from scratch (not the course's demo class)
    def __init__(self, f_d, K_p=2e-5, K_v=2e-7, dt=0.001):
        self.f_d, self.K_p, self.K_v, self.dt = f_d, K_p, K_v, dt
        self.reset()

    def reset(self):
        self.f_previous = None

    def offset(self, f, f_previous):
        return own_offset(self.f_d, f, f_previous, self.K_p, self.K_v, self.dt)

    def __call__(self, x, f):
        f_previous = f if self.f_previous is None else self.f_previous
        self.f_previous = f
        return x + self.offset(f, f_previous)


class OwnPI:   # right too: the PI-on-the-command form, own code, keeping its own running sum
    def __init__(self, f_d, K_p, K_v, dt):
        self.f_d, self.K_p, self.K_v, self.dt = f_d, K_p, K_v, dt
        self.reset()

    def reset(self):
        self.start = None

    def __call__(self, x, f):
        e = self.f_d - f
        if self.start is None:
            self.start, self.sum, self.e_0 = x, 0.0, e
        self.sum += e
        return self.start + self.K_p * self.sum + self.K_v * (e - self.e_0) / self.dt


def closure_law(f_d, K_p, K_v, dt):   # right too: a closure instead of a class (no reset needed)
    previous = []

    def law(x, f):
        f_previous = previous[-1] if previous else f
        previous.append(f)
        return x + own_offset(f_d, f, f_previous, K_p, K_v, dt)
    return law


@pytest.mark.parametrize("law_class", [Own, OwnPI, closure_law])
def test_direct_force_law_check_accepts_right_laws(law_class):
    df.check_direct_force_law(law_class, cases=1)
    df.check_direct_force_law(law_class, rng=np.random.default_rng(7), cases=1)


class WrongDt(Own):   # its offset divides by 1 ms whatever dt is
    def offset(self, f, f_previous):
        return own_offset(self.f_d, f, f_previous, self.K_p, self.K_v, 0.001)


def wrong_dt_offset(f_d, f, f_previous, K_p, K_v, dt):
    return own_offset(f_d, f, f_previous, K_p, K_v, 0.001)


class UsesOwnOffset(Own):
    def offset(self, f, f_previous):
        return wrong_dt_offset(self.f_d, f, f_previous, self.K_p, self.K_v, self.dt)


def test_direct_force_law_is_judged_with_the_students_own_offset_when_given():
    """A mistake of force_to_position costs Exercise 1, not Exercise 2 again."""
    df.check_direct_force_law(UsesOwnOffset, rng=np.random.default_rng(2), offset=wrong_dt_offset, cases=1)
    with pytest.raises(AssertionError, match="dt = 0.001 s instead"):
        df.check_direct_force_law(UsesOwnOffset, rng=np.random.default_rng(2), cases=1)
    with pytest.raises(AssertionError):   # its own offset is right, the law is not: no excuse
        df.check_direct_force_law(WrongDt, rng=np.random.default_rng(2), offset=own_offset, cases=1)


class Absolute(Own):
    def __call__(self, x, f):
        return Own.__call__(self, x, f) - x


class Constant(Own):
    def __call__(self, x, f):
        return 0.0


class Frozen(Own):
    def __call__(self, x, f):
        return x


class DefaultGains(Own):
    def offset(self, f, f_previous):
        return own_offset(self.f_d, f, f_previous, 2e-5, 2e-7, 0.001)


class SharedPrevious(Own):   # the previous force in a class variable: two laws mix
    last = None

    def reset(self):
        type(self).last = None

    def __call__(self, x, f):
        f_previous = f if SharedPrevious.last is None else SharedPrevious.last
        SharedPrevious.last = f
        return x + self.offset(f, f_previous)


class NoReset(Own):
    def reset(self):
        pass

    def __init__(self, *args):
        super().__init__(*args)
        self.f_previous = None


class ZeroAtStart(Own):
    def __call__(self, x, f):
        f_previous = 0.0 if self.f_previous is None else self.f_previous
        self.f_previous = f
        return x + self.offset(f, f_previous)


class OverwritesFirst(Own):
    def __call__(self, x, f):
        self.f_previous = f
        return x + self.offset(f, self.f_previous)


class NeverUpdates(Own):
    def __call__(self, x, f):
        if self.f_previous is None:
            self.f_previous = f
        return x + self.offset(f, self.f_previous)


@pytest.mark.parametrize("wrong, message", [
    (Absolute, "x_com = x_e alone forgets where the robot is"),
    (Constant, "expected x \\+ x_e"),
    (Frozen, "the command did not move"),
    (WrongDt, "dt = 0.001 s instead of this object's dt"),
    (DefaultGains, "default gains"),
    (SharedPrevious, "other DirectForceLaw object"),
    (NoReset, "after reset\\(\\) the law still used the force from before"),
    (ZeroAtStart, "at the first call"),
    (OverwritesFirst, "derivative term is missing"),
    (NeverUpdates, "never updated"),
])
def test_direct_force_law_check_names_the_mistake(wrong, message):
    for rng in (None, np.random.default_rng(11), np.random.default_rng(12)):
        if wrong is WrongDt and rng is None:
            continue   # the visible check's first object runs at 1 ms; the second one catches it
        with pytest.raises(AssertionError, match=message) as failure:
            df.check_direct_force_law(wrong, rng=rng, offset=own_offset, cases=1)
        assert "DirectForceLaw(f_d=" in str(failure.value) and "law(x=" in str(failure.value)


def test_direct_force_law_check_passes_genuine_python_floats():
    seen = []

    class Spy(Own):
        def __call__(self, x, f):
            seen.append((x, f))
            return Own.__call__(self, x, f)
    df.check_direct_force_law(Spy, rng=np.random.default_rng(5), cases=1)
    assert seen and all(type(x) is float and type(f) is float for x, f in seen)


def test_regulation_check_fails_positive_feedback_in_simulation():
    class Flipped(Own):   # consistent with its own (wrong-signed) offset: only the simulation can tell
        def offset(self, f, f_previous):
            return -own_offset(self.f_d, f, f_previous, self.K_p, self.K_v, self.dt)
    with pytest.raises(AssertionError, match="run 1"):
        df.check_direct_force_law(Flipped, rng=np.random.default_rng(4), offset=lambda *a: -own_offset(*a))


def test_the_demo_law_is_refused_by_identity():
    for refused in (df.CommandPI, df.demo_law, lambda f_d, K_p, K_v, dt: df.demo_law(f_d, K_p, K_v, dt),
                    type("Sub", (df.CommandPI,), {})):
        with pytest.raises(AssertionError, match="demo law"):
            df.check_direct_force_law(refused)

    class CommandPI(OwnPI):   # a student's own class that shares the demo's name
        pass
    df.check_direct_force_law(CommandPI, cases=1)


def test_the_demo_law_is_refused_also_from_before_a_reload():
    import importlib
    old_demo, old_factory = df.CommandPI, df.demo_law
    fresh = importlib.reload(df)
    with pytest.raises(AssertionError, match="demo law"):
        fresh.check_direct_force_law(old_demo)
    with pytest.raises(AssertionError, match="demo law"):
        fresh.check_direct_force_law(lambda f_d, K_p, K_v, dt: old_factory(f_d, K_p, K_v, dt))


# --- exercise 3 ---------------------------------------------------------------------------------------
def test_the_question_accepts_any_spelling_of_the_right_letter(capsys):
    for answer in ("b", "B", " (b) ", "b."):
        df.check_command_beyond_wall(lambda: answer)
        assert df.check_command_beyond_wall(lambda: answer, rng=np.random.default_rng()) == 1.0
    assert df.check_command_beyond_wall(lambda: "a", rng=np.random.default_rng()) == 0.0
    with pytest.raises(AssertionError, match="one of the letters"):
        df.check_command_beyond_wall(lambda: "e")


def test_the_self_check_of_the_question_needs_no_answer_key(monkeypatch):
    import sys
    monkeypatch.setitem(sys.modules, "course_lib.keys.direct_force", None)   # the student release has no keys
    df.check_command_beyond_wall(lambda: "c")
    df.check_force_to_position(own_offset)
    df.check_direct_force_law(Own, cases=1)
