"""course_lib.direct_force: the position-controlled leg of assignment 05 and its checks."""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import pytest

import course_lib as cl
from course_lib import direct_force as df
from course_lib import laws
from course_lib.keys import laws as keys_laws
from course_lib.keys import direct_force as hidden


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
    assert gain == pytest.approx(0.06)                                           # "the product is only 0.06"
    assert steady["command"]["force"] == pytest.approx(6.0, rel=1e-3)
    assert steady["measured"]["force"] == pytest.approx(6.0 * gain / (1 + gain), rel=1e-3)
    assert df.measured_reading_force(6.0, df.K_P, df.INNER_K_P) == pytest.approx(0.3396, abs=1e-4)   # "0.340 N"
    with pytest.raises(ValueError, match="x_source"):
        df.PositionControlledLeg(lambda x, f: x, x_source="sensor")


@pytest.mark.parametrize("f_d, K_p, K_in, k_wall", [(6.0, 2e-5, 3000.0, 5000.0), (6.0, 2e-5, 3000.0, 15000.0),
                                                    (10.0, 5e-5, 1500.0, 3000.0), (4.0, 1e-4, 6000.0, 8000.0)])
def test_the_measured_reading_settles_where_the_closed_form_says_whatever_the_wall(f_d, K_p, K_in, k_wall):
    """f = f_d K K_p / (1 + K K_p) with K the inner loop's gain, checked against the simulation."""
    traj = df.run(df.proportional_step(f_d, K_p), k_wall, 1.0, x_source="measured", inner_K_p=K_in)
    end = df.press_summary(traj)
    assert end["force"] == pytest.approx(df.measured_reading_force(f_d, K_p, K_in), rel=5e-3)
    assert end["x_com"] - end["x"] == pytest.approx(end["force"] / K_in, rel=2e-2)   # the lead from the error alone


def test_with_the_lessons_pid_inner_loop_both_readings_reach_f_d_and_the_command_ends_at_the_foot():
    """Exercise 4's key: an integral term in the inner loop pushes instead of a lead, so x_com = x at rest."""
    pid = df.steady_force_by_reading(6.0, 2e-5, inner_K_i=3e5, duration=1.5)
    for reading, end in pid.items():
        assert end["force"] == pytest.approx(6.0, abs=2e-3), reading                   # "6.000 N" and "5.999 N"
        assert abs(end["x_com"] - end["x"]) < 5e-7, reading                          # "|x_com - x| = 0.000 mm"
        assert end["x_com"] - df.gap() == pytest.approx(6.0 / 5000.0, abs=3e-5)      # f_d / k_w beyond the wall
    assert round(pid["command"]["force"], 3) == 6.0 and round(pid["measured"]["force"], 3) == 5.999
    # "Going deeper": the full incremental law inside the PID loop, and a softer PD loop deeper in
    end = df.press_summary(df.run(df.demo_law(6.0), 5000.0, 1.5, inner_K_i=3e5))
    assert end["force"] == pytest.approx(6.0, abs=1e-3) and abs(end["x_com"] - end["x"]) < 1e-7
    end = df.press_summary(df.run(df.demo_law(6.0), 5000.0, 0.6, inner_K_p=1500.0))
    assert end["x_com"] - end["surface"] == pytest.approx(6.0 / 5000.0 + 6.0 / 1500.0, rel=1e-2)


def test_the_incremental_law_is_a_pi_on_the_command_with_gains_per_period():
    """Section 3: integral gain K_p/dt, proportional K_v/dt; 0.184 s at 1 kHz, 0.330 s at 500 Hz (2 % band)."""
    settle = df.settling_by_rate(6.0, 2e-5, 2e-7, rates=(1000.0, 500.0))
    assert settle[1000.0] == pytest.approx(0.184, abs=1.5e-3)   # "0.18 s at 1 kHz"
    assert settle[500.0] == pytest.approx(0.330, abs=2.5e-3)    # "0.33 s at 500 Hz"
    x, f_e, start, total = 0.002, [], None, 0.0                # the PI form, summed by hand
    for n, f in enumerate([0.0, 0.0, 2.0, 5.0, 7.0, 6.5, 6.1]):
        f_previous = f if n == 0 else previous
        x = x + keys_laws.direct_force_offset(6.0, f, f_previous, 2e-5, 2e-7, 0.002)
        previous, e = f, 6.0 - f
        f_e.append(e)
        total += e * 0.002
        assert x == pytest.approx(0.002 + 2e-5 / 0.002 * total + 2e-7 / 0.002 * (e - f_e[0]), rel=1e-12)


def test_the_numbers_the_worked_example_states():
    example = df.run(df.demo_law(6.0, 2e-5, 2e-7), 5000.0, 0.6)
    end, f, t = df.press_summary(example), df.force(example), example.t
    assert end["force"] == pytest.approx(6.0, abs=5e-4)
    assert round(1000 * end["surface"], 2) == 5.00 and round(1000 * end["x"], 2) == 6.21   # "foot x = 6.21 mm"
    assert round(1000 * end["x_com"], 2) == 8.21                                           # "x_com = 8.21 mm"
    assert round(1000 * (end["x_com"] - end["x"]), 1) == 2.0                               # "2.0 mm beyond the foot"
    assert round(1000 * (end["x"] - end["surface"]), 1) == 1.2                             # "1.2 mm into the ground"
    assert 1000 * (end["x"] - end["pushed_surface"]) == pytest.approx(0.01, abs=0.005)     # "a further 0.01 mm"
    assert round(1000 * (end["x_com"] - end["surface"]), 1) == 3.2                         # Exercise 3: 3.2 mm
    assert t[np.argmax(f > 0)] == pytest.approx(0.05, abs=0.005)                           # "the first 50 ms"
    assert round(float(f.max())) == 11                                                     # "a spike to about 11 N"
    assert round(df.settling_time(example, 6.0), 2) == 0.18                                # "from about 0.18 s"
    k_s = df.INNER_K_P * 5000.0 / (df.INNER_K_P + 5000.0)
    assert round(k_s, -2) == 1900 and round(100 * k_s * 2e-5) == 4                        # "1900 N/m", "4 %"
    assert 1e-3 / (k_s * 2e-5) == pytest.approx(25e-3, rel=0.1)                            # "near 25 ms"


@pytest.mark.parametrize("K_p, settles", [(2e-5, True), (2e-4, True), (3e-4, False), (4e-4, False)])
def test_from_about_3e_4_the_foot_keeps_bouncing(K_p, settles):
    traj = df.run(df.demo_law(6.0, K_p, 2e-7), 5000.0, 0.5)
    last = df.force(traj)[traj.t >= 0.4]
    assert (np.ptp(last) < 0.1) == settles


@pytest.mark.parametrize("K_v, chatters", [(0.0, False), (2e-7, False), (3e-7, False), (4e-7, True), (1e-6, True)])
def test_beyond_about_3e_7_the_derivative_makes_the_foot_chatter(K_v, chatters):
    traj = df.run(df.demo_law(6.0, 2e-5, K_v), 5000.0, 0.5)
    f, t = df.force(traj), traj.t
    off_ground = np.mean(f[t > t[np.argmax(f > 0)] + 0.005] == 0.0)
    assert (off_ground > 0.5) == chatters


def test_the_demo_law_gives_the_commands_of_the_incremental_law_but_is_written_differently():
    demo, x, previous = df.demo_law(6.0, 3e-5, 4e-7, 0.002), 0.001, None
    for f in [0.0, 0.0, 1.5, 4.0, 7.5, 6.5, 5.9]:
        f_previous = f if previous is None else previous
        expected = x + keys_laws.direct_force_offset(6.0, f, f_previous, 3e-5, 4e-7, 0.002)
        x, previous = demo(x, f), f
        assert x == pytest.approx(expected, rel=1e-12, abs=1e-15)
    assert "force_to_position" not in df.CommandPI.__call__.__code__.co_names


def test_widget_updates_in_about_a_tenth_of_a_second():
    live = df.force_widget()
    start = time.process_time()
    live.set(K_p=3e-5, K_v=1e-7, ground_stiffness=12000.0)
    assert time.process_time() - start < 0.5
    assert live.last_update_cpu_seconds < 0.25


# --- exercise 1: the law ----------------------------------------------------------------------
def test_the_law_is_the_lessons_on_hand_computed_numbers():
    # e = 2, e_previous = 2.5: 2e-5 * 2 + 2e-7 * (-0.5) / 1e-3 = 4e-5 - 1e-4
    assert keys_laws.direct_force_offset(6.0, 4.0, 3.5, 2e-5, 2e-7, 0.001) == pytest.approx(-6e-5, rel=1e-12)
    # e = 3, e_previous = 1: 1e-4 * 3 + 1e-6 * 2 / 2e-3 = 3e-4 + 1e-3
    assert keys_laws.direct_force_offset(10.0, 7.0, 9.0, 1e-4, 1e-6, 0.002) == pytest.approx(1.3e-3, rel=1e-12)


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
        hidden.check_force_to_position(answer, rng=np.random.default_rng(seed))


def test_force_to_position_check_fails_a_mutated_law():
    with pytest.raises(AssertionError, match="expected"):
        df.check_force_to_position(lambda *a: 0.5 * own_offset(*a))
    with pytest.raises(AssertionError, match="expected"):
        hidden.check_force_to_position(lambda *a: 0.5 * own_offset(*a), rng=np.random.default_rng(1))


WRONG_LAWS = [   # (law, what the message says, its diagnosis code: the one instructor/stats.py counts)
    (lambda f_d, f, fp, K_p, K_v, dt: -own_offset(f_d, f, fp, K_p, K_v, dt), "error has the wrong sign",
     "force-error-sign"),
    (lambda f_d, f, fp, K_p, K_v, dt: K_p * (f_d - f) - K_v * (fp - f) / dt, "derivative has the wrong sign",
     "derivative-sign"),
    (lambda f_d, f, fp, K_p, K_v, dt: K_p * (f_d - f), r"derivative term K_v \(f_e - f_e_previous\) / dt is missing",
     "derivative-missing"),
    (lambda f_d, f, fp, K_p, K_v, dt: K_v * (fp - f) / dt, "proportional term K_p f_e is missing",
     "proportional-missing"),
    (lambda f_d, f, fp, K_p, K_v, dt: own_offset(f_d, f, fp, K_p, K_v, 0.001), "not by dt", "derivative-over-1-ms"),
    # multiplied by dt: next to nothing, which some draws tell from a missing term and some do not
    (lambda f_d, f, fp, K_p, K_v, dt: K_p * (f_d - f) + K_v * (fp - f) * dt, "expected",
     ("derivative-missing", "wrong")),
]


@pytest.mark.parametrize("wrong, message, code", WRONG_LAWS)
def test_force_to_position_check_names_the_mistake_on_every_single_draw(wrong, message, code):
    """The message names the mistake and its diagnosis code is the mistake's, whatever numbers the draw printed
    (a code slugged from "returned 6e-05 m" once split one mistake into two codes)."""
    for seed in range(200):   # class 5: every random draw alone catches it
        with pytest.raises(AssertionError, match=message) as failure:
            hidden.check_force_to_position(wrong, rng=np.random.default_rng(seed), cases=1)
        assert failure.value.diagnosis in ((code,) if isinstance(code, str) else code), (seed, str(failure.value))
        assert "force_to_position(f_d=" in str(failure.value) and "dt=" in str(failure.value)


def test_force_to_position_check_passes_genuine_python_floats():
    seen = []
    hidden.check_force_to_position(lambda *a: seen.append(a) or own_offset(*a), rng=np.random.default_rng(3))
    assert seen and all(type(v) is float for args in seen for v in args)


def test_force_to_position_check_refuses_the_course_law_by_identity():
    from course_lib.keys.laws import direct_force_offset as imported

    def calls_through_the_package(f_d, f, f_previous, K_p, K_v, dt):
        return cl.keys.laws.direct_force_offset(f_d, f, f_previous, K_p, K_v, dt)

    def imports_it_inside(f_d, f, f_previous, K_p, K_v, dt):
        from course_lib.keys.laws import direct_force_offset as law
        return law(f_d, f, f_previous, K_p, K_v, dt)

    def via_own_helper(*args):
        return calls_through_the_package(*args)

    for refused in (keys_laws.direct_force_offset, imported, calls_through_the_package, imports_it_inside,
                    via_own_helper, lambda *a: imported(*a)):   # (the hidden test's: the law is in the keys)
        with pytest.raises(AssertionError, match="course's own"):
            hidden.check_force_to_position(refused, rng=np.random.default_rng(0))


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
    hidden.check_direct_force_law(law_class, rng=np.random.default_rng(7), cases=1)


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
    hidden.check_direct_force_law(UsesOwnOffset, rng=np.random.default_rng(2), offset=wrong_dt_offset, cases=1)
    with pytest.raises(AssertionError, match="dt = 0.001 s instead"):
        hidden.check_direct_force_law(UsesOwnOffset, rng=np.random.default_rng(2), cases=1)
    with pytest.raises(AssertionError):   # its own offset is right, the law is not: no excuse
        hidden.check_direct_force_law(WrongDt, rng=np.random.default_rng(2), offset=own_offset, cases=1)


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
    (Absolute, "x_com = x_e alone forgets the command the robot holds"),
    (Constant, "expected x_com_previous \\+ x_e"),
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
            if rng is None:
                df.check_direct_force_law(wrong, offset=own_offset, cases=1)
            else:
                hidden.check_direct_force_law(wrong, rng=rng, offset=own_offset, cases=1)
        assert "DirectForceLaw(f_d=" in str(failure.value) and "law(x_com_previous=" in str(failure.value)


def test_direct_force_law_check_passes_genuine_python_floats():
    seen = []

    class Spy(Own):
        def __call__(self, x, f):
            seen.append((x, f))
            return Own.__call__(self, x, f)
    hidden.check_direct_force_law(Spy, rng=np.random.default_rng(5), cases=1)
    assert seen and all(type(x) is float and type(f) is float for x, f in seen)


def test_regulation_check_fails_positive_feedback_in_simulation():
    class Flipped(Own):   # consistent with its own (wrong-signed) offset: only the simulation can tell
        def offset(self, f, f_previous):
            return -own_offset(self.f_d, f, f_previous, self.K_p, self.K_v, self.dt)
    with pytest.raises(AssertionError, match="run 1"):
        hidden.check_direct_force_law(Flipped, rng=np.random.default_rng(4), offset=lambda *a: -own_offset(*a))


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
    for part in (df.scenes, df.selfchecks, df.prediction, df.widgets):   # the package's files, then itself
        importlib.reload(part)
    fresh = importlib.reload(df)
    assert fresh.CommandPI is not old_demo and fresh.demo_law is not old_factory
    with pytest.raises(AssertionError, match="demo law"):
        fresh.check_direct_force_law(old_demo)
    with pytest.raises(AssertionError, match="demo law"):
        fresh.check_direct_force_law(lambda f_d, K_p, K_v, dt: old_factory(f_d, K_p, K_v, dt))


# --- exercise 3: the prediction ------------------------------------------------------------------
# (issue 25: the exact-model answer f_d / k_w + f_d / K_in was on the page; the exercise now gives the inner loop's
# gravity term a wrong foot mass, and that answer is the typical mistake)
def own_prediction(f_d, k_w, K_in, model_foot_mass):
    return f_d / k_w + (f_d - (0.1 - model_foot_mass) * 9.81) / K_in


def series_spring(f_d, k_w, K_in, model_foot_mass):   # right too: one spring of the two in series, the weight apart
    lead_of_weight = (model_foot_mass - 0.1) * 9.81 / K_in
    return f_d / (k_w * K_in / (k_w + K_in)) + lead_of_weight


def run(f_d, k_w, K_in, model_foot_mass):   # a student's own helper named like df.run: not the simulation
    return own_prediction(f_d, k_w, K_in, model_foot_mass)


def with_own_run(f_d, k_w, K_in, model_foot_mass):
    return run(f_d, k_w, K_in, model_foot_mass)


def exact_model(f_d, k_w, K_in, model_foot_mass):   # the page's worked example: the weight cancelled
    return f_d / k_w + f_d / K_in


@pytest.mark.parametrize("answer", [own_prediction, series_spring, with_own_run,
                                    lambda *a: np.float64(own_prediction(*a)), lambda *a: [own_prediction(*a)]])
def test_command_beyond_wall_check_accepts_right_predictions(answer):
    df.check_command_beyond_wall(answer)
    for seed in range(5):
        hidden.check_command_beyond_wall(answer, rng=np.random.default_rng(seed))


@pytest.mark.parametrize("f_d, k_w, K_in, model_foot_mass", [
    (6.0, 5000.0, 3000.0, 0.1), (6.0, 5000.0, 3000.0, 0.02), (8.0, 12000.0, 1500.0, 0.25),
    (3.0, 20000.0, 2500.0, 0.3), (10.0, 2000.0, 1000.0, 0.02), (2.0, 3000.0, 1000.0, 0.35)])
def test_the_answer_key_of_the_prediction_is_the_simulation(f_d, k_w, K_in, model_foot_mass):
    from course_lib.keys import direct_force as keys
    traj = df.run(df.demo_law(f_d), k_w, 1.5, inner_K_p=K_in, model_foot_mass=model_foot_mass)
    end, last = df.press_summary(traj), traj.t >= traj.t[-1] - 0.1
    # settled, and "the force still ends on f_d whatever the model believes"
    assert np.ptp(df.force(traj)[last]) <= 0.01 * f_d and end["force"] == pytest.approx(f_d, rel=2e-3)
    assert end["x_com"] - df.gap() == pytest.approx(keys.command_beyond_wall(f_d, k_w, K_in, model_foot_mass), rel=1e-2)


def test_the_robots_foot_and_gravity_are_those_the_exercise_states():
    """Exercise 3 states the real foot as 0.1 kg and g0 = 9.81 m/s² (its key and the solution use them)."""
    leg = df.plant()
    assert df.FOOT_MASS == leg.params.foot_mass == 0.1 and df.G0 == 9.81
    assert leg.true_model.gravity_torques([0.0])[0] == pytest.approx(-0.1 * 9.81, rel=1e-9)


WRONG_PREDICTIONS = [
    (exact_model, "cancelled the foot's weight exactly"),
    (lambda f_d, k_w, K_in, m: f_d / k_w + (f_d + (0.1 - m) * 9.81) / K_in, "wrong sign"),
    (lambda f_d, k_w, K_in, m: f_d / k_w, "only how far the yielding wall lets the foot in"),
    (lambda f_d, k_w, K_in, m: (f_d - (0.1 - m) * 9.81) / K_in, "only the inner loop's lead"),
    (lambda f_d, k_w, K_in, m: f_d / (k_w + K_in), "not springs side by side"),
    (lambda f_d, k_w, K_in, m: 0.005 + own_prediction(f_d, k_w, K_in, m), "measured from the leg's zero"),
    (lambda f_d, k_w, K_in, m: 1000 * own_prediction(f_d, k_w, K_in, m), "in mm"),
    (lambda f_d, k_w, K_in, m: 0.0032, "expected"),   # the worked example's number, whatever the inputs
]


@pytest.mark.parametrize("wrong, message", WRONG_PREDICTIONS)
def test_command_beyond_wall_check_names_the_mistake_on_every_single_draw(wrong, message):
    cases = 8 if message == "expected" else 1   # a constant can be right at one draw, never at the hidden test's 8
    for seed in range(200):
        with pytest.raises(AssertionError, match=message) as failure:
            hidden.check_command_beyond_wall(wrong, rng=np.random.default_rng(seed), cases=cases)
        assert "command_beyond_wall(f_d=" in str(failure.value) and "model_foot_mass=" in str(failure.value)


@pytest.mark.parametrize("wrong, message", WRONG_PREDICTIONS)
def test_the_self_check_of_the_prediction_fails_them_against_the_simulation(wrong, message):
    """Without the answer key: the visible check names the same mistakes from the simulated x and x_com
    (the sideways springs and the sign of the weight excepted, which need the formula)."""
    if "side by side" in message or "wrong sign" in message:
        message = "split it as"
    if message == "expected":   # the worked example's 3.2 mm is the exact model's answer at the first case
        message = "gravity term cancelled the foot's weight exactly"
    with pytest.raises(AssertionError, match=f"the simulation.*{message}"):
        df.check_command_beyond_wall(wrong)


def test_command_beyond_wall_check_passes_genuine_python_floats():
    seen = []
    hidden.check_command_beyond_wall(lambda *a: seen.append(a) or own_prediction(*a), rng=np.random.default_rng(3))
    assert seen and all(type(v) is float and len(args) == 4 for args in seen for v in args)


def test_the_hidden_draws_make_the_weight_matter_and_cover_both_sides():
    from course_lib.keys import direct_force as keys
    rng = np.random.default_rng(0)
    draws = [keys.prediction_inputs(rng) for _ in range(300)]
    assert any(m < 0.1 for *_, m in draws) and any(m > 0.1 for *_, m in draws)
    for f_d, k_w, K_in, m in draws:
        right = keys.command_beyond_wall(f_d, k_w, K_in, m)
        assert abs(exact_model(f_d, k_w, K_in, m) - right) >= 0.02 * right > 0


def test_command_beyond_wall_check_refuses_the_simulation_by_identity():
    def simulated(f_d, k_w, K_in, model_foot_mass):
        end = df.press_summary(df.run(df.demo_law(f_d), k_w, 0.6, inner_K_p=K_in, model_foot_mass=model_foot_mass))
        return end["x_com"] - df.gap()

    def through_cl(f_d, k_w, K_in, model_foot_mass):
        leg = df.PositionControlledLeg(df.demo_law(f_d), K_p=K_in)
        robot = df.plant(k_w)
        traj = cl.simulate(robot, leg, 0.6, q0=[0.0], model=robot.internal_model(foot_mass=model_foot_mass),
                           progress=False)
        return float(traj.log["x_com"][-1]) - df.gap()

    for refused in (simulated, through_cl, lambda *a: simulated(*a)):
        with pytest.raises(AssertionError, match="runs the course's simulation"):
            df.check_command_beyond_wall(refused)


# --- exercise 4 ---------------------------------------------------------------------------------------
def test_the_question_accepts_any_spelling_of_the_right_letter(capsys):
    for answer in ("b", "B", " (b) ", "b."):
        df.check_inner_loop_question(lambda: answer)
        assert hidden.check_inner_loop_question(lambda: answer, rng=np.random.default_rng()) == 1.0
    for wrong in "acde":
        assert hidden.check_inner_loop_question(lambda: wrong, rng=np.random.default_rng()) == 0.0
    with pytest.raises(AssertionError, match="one of the letters"):
        df.check_inner_loop_question(lambda: "f")


def test_the_self_checks_need_no_answer_key(monkeypatch):
    import sys
    monkeypatch.setitem(sys.modules, "course_lib.keys.direct_force", None)   # the student release has no keys
    df.check_inner_loop_question(lambda: "c")
    df.check_force_to_position(own_offset)
    df.check_direct_force_law(Own, cases=1)
    df.check_command_beyond_wall(own_prediction)
