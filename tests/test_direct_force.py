"""course_lib.direct_force: the position-controlled leg of assignment 05 and its checks."""

from __future__ import annotations

import time

import numpy as np
import pytest

from course_lib import direct_force as df


def test_the_foot_starts_5_mm_above_the_ground():
    assert df.gap() == pytest.approx(0.005)
    traj = df.run(lambda x, f: x, duration=0.1)        # a law that never moves the command
    assert np.all(df.force(traj) == 0.0)
    assert abs(traj.q[-1, 0]) < 1e-4                     # the inner loop holds x = 0 against the foot's weight


@pytest.mark.parametrize("k_wall", [2000.0, 5000.0, 20000.0])
def test_steady_state_is_where_the_notebook_says(k_wall):
    end = df.press_summary(df.run(df.demo_law(6.0), k_wall))
    assert end["force"] == pytest.approx(6.0, rel=1e-3)
    assert end["x"] == pytest.approx(df.gap() + 6.0 / k_wall, abs=5e-5)        # the wall yields by f / k_w
    assert end["x_com"] - end["x"] == pytest.approx(6.0 / df.K_INNER, rel=1e-2)  # the inner loop's lead f / K


def test_a_constant_command_gives_the_inner_loop_force():
    """Command held 3 mm into a 5000 N/m ground: force K k_w/(K + k_w) × 3 mm (two springs in series)."""
    traj = df.run(lambda x, f: df.gap() + 0.003, duration=0.5)
    k_s = df.K_INNER * 5000.0 / (df.K_INNER + 5000.0)
    assert df.press_summary(traj)["force"] == pytest.approx(k_s * 0.003, rel=2e-2)


def test_reference_offset_and_its_checks():
    df.check_force_to_position(df._expected_offset)
    df.check_force_to_position(df._expected_offset, rng=np.random.default_rng())
    df.check_force_regulation(_Own, cases=1)


class _Own:   # an honest law written from scratch (not the course's demo class)
    def __init__(self, f_d, K_p, K_d, dt):
        self.f_d, self.K_p, self.K_d, self.dt, self.previous = f_d, K_p, K_d, dt, None

    def reset(self):
        self.previous = None

    def __call__(self, x, f):
        previous = f if self.previous is None else self.previous
        self.previous = f
        return x + df._expected_offset(self.f_d, f, previous, self.K_p, self.K_d, self.dt)


def test_regulation_check_passes_random_cases_and_refuses_the_demo():
    df.check_force_regulation(_Own, rng=np.random.default_rng(), cases=3)
    with pytest.raises(AssertionError, match="demo law"):
        df.check_force_regulation(df._Demo)


@pytest.mark.parametrize("wrong, message", [
    (lambda f_d, f, fp, K_p, K_d, dt: -df._expected_offset(f_d, f, fp, K_p, K_d, dt), "wrong sign"),
    (lambda f_d, f, fp, K_p, K_d, dt: K_p * (f_d - f) - K_d * (fp - f) / dt, "derivative has the wrong sign"),
    (lambda f_d, f, fp, K_p, K_d, dt: df._expected_offset(f_d, f, fp, K_p, K_d, 0.001), "not by dt"),
    (lambda f_d, f, fp, K_p, K_d, dt: K_p * (f_d - f), "expected"),
])
def test_force_to_position_check_names_the_mistake(wrong, message):
    with pytest.raises(AssertionError, match=message):
        df.check_force_to_position(wrong, rng=np.random.default_rng(), cases=12)


def test_regulation_check_fails_absolute_offsets_and_positive_feedback():
    class Absolute(_Own):
        def __call__(self, x, f):
            return _Own.__call__(self, x, f) - x
    with pytest.raises(AssertionError, match=r"% from f_d"):
        df.check_force_regulation(Absolute, rng=np.random.default_rng())

    class Flipped(_Own):
        def __call__(self, x, f):
            return 2 * x - _Own.__call__(self, x, f)
    with pytest.raises(AssertionError, match="case 1"):
        df.check_force_regulation(Flipped, rng=np.random.default_rng())


def test_widget_updates_in_about_a_tenth_of_a_second():
    live = df.force_widget()
    start = time.perf_counter()
    live.set(K_p=3e-5, K_d=1e-7, ground_stiffness=12000.0)
    assert time.perf_counter() - start < 0.5
    assert live.last_update_seconds < 0.25


def test_the_demo_law_is_refused_also_from_before_a_reload():
    import importlib
    old_demo, old_factory = df._Demo, df.demo_law
    fresh = importlib.reload(df)
    with pytest.raises(AssertionError, match="demo law"):
        fresh.check_force_regulation(old_demo)
    with pytest.raises(AssertionError, match="demo law"):
        fresh.check_force_regulation(lambda f_d, K_p, K_d, dt: old_factory(f_d, K_p, K_d, dt))
