"""Assignment 05, direct force control: the leg as a position-controlled 1-DOF robot at a "wall".

The robot is the monopod's leg with its hip clamped (`course_lib.boom_leg(hip="clamped")`),
pressing its foot on the ground: the ground plays the lesson's wall. Its one coordinate is
x = leg_length (m, positive when the foot moves down, towards and into the ground).

The "position-controlled robot" is built here, so the student's outer law only has to
produce position commands. The inner loop is a stiff PD position controller on the leg,

    u = K_INNER (x_com - leg_length) - D_INNER leg_velocity - foot weight    (N)

It holds the position setpoint `x_com` it was last given. Every control period the outer
(direct force) law is called with the setpoint the robot currently holds and the measured
ground force, and returns the next setpoint:  x_com = law(x, f).

Numbers: hip clamped at HIP_HEIGHT = 0.38 m, so at leg_length = 0 the foot hangs GAP = 5 mm
above the ground's surface; the wall (ground) stiffness is 5000 N/m unless told otherwise;
K_INNER = 3000 N/m, D_INNER = 30 N·s/m (the 0.1 kg foot on that spring: about 170 rad/s,
damping ratio about 0.9 in free air); the lesson's f_d = 6 N.

    plant(ground_stiffness)                  the clamped leg over that ground (cached)
    PositionControlledLeg(law)               the inner loop around an outer law, logs x_com
    run(law, ground_stiffness, duration)     simulate it from rest with the foot 5 mm up
    press_summary(traj)                      steady force, position, command
    force_widget(law_class)                  sliders K_p, K_d, ground stiffness
    check_force_to_position(fn, rng)         the graded checks of the notebook
    check_force_regulation(law_class, rng)
"""

from __future__ import annotations

import math

import numpy as np

from . import checks as _checks
from .leg import boom_leg
from .monopod import grading  # noqa: F401  (True under nbgrader: the notebook skips its animation)
from .sim import SimulationError, simulate
from .widgets import LivePlot

G = 9.81
HIP_HEIGHT = 0.38        # m: foot 5 mm above the ground at leg_length = 0
GROUND_STIFFNESS = 5000.0  # N/m, the default wall
K_INNER = 3000.0         # N/m, stiffness of the inner position loop
D_INNER = 30.0           # N·s/m, its damping
F_D = 6.0                # N, the lesson's desired force
K_P = 2e-5               # m/N, a good outer proportional gain at 1 kHz
K_D = 2e-7               # m·s/N, a good outer derivative gain
CONTROL_PERIOD = 0.001   # s
_plants = {}


def plant(ground_stiffness=GROUND_STIFFNESS):
    """The clamped leg over a ground of `ground_stiffness` N/m (built once per stiffness)."""
    key = float(ground_stiffness)
    if key not in _plants:
        _plants[key] = boom_leg(hip="clamped", hip_height=HIP_HEIGHT, ground_stiffness=key)
    return _plants[key]


def gap():
    """Distance from the foot (at leg_length = 0) down to the unloaded ground surface, m."""
    p = plant().params
    return p.hip_height - p.touchdown_height


class PositionControlledLeg:
    """The inner PD position loop around an outer law `law(x, f) -> x_com` (see the module's docstring)."""

    def __init__(self, law, K=K_INNER, D=D_INNER):
        self.law, self.K, self.D = law, K, D
        self.x_com = None

    def reset(self):
        self.x_com = None
        if callable(getattr(self.law, "reset", None)):
            self.law.reset()

    def __call__(self, state, model):
        if self.x_com is None:   # the robot starts holding the position it is at
            self.x_com = float(state.leg_length)
        self.x_com = float(np.asarray(self.law(self.x_com, float(state.ground_force)), dtype=float).reshape(()))
        foot_weight = model.params.foot_mass * G
        u = self.K * (self.x_com - state.leg_length) - self.D * state.leg_velocity - foot_weight
        return np.array([u]), {"x_com": self.x_com}


def run(law, ground_stiffness=GROUND_STIFFNESS, duration=0.6, control_rate=1000.0):
    """Simulate the outer `law` inside the inner position loop, from rest with the foot 5 mm up."""
    return simulate(plant(ground_stiffness), PositionControlledLeg(law), duration, q0=[0.0],
                    control_rate=control_rate, progress=False)


def force(traj):
    """The measured ground force of a run, N (positive while the foot pushes)."""
    return -traj.F[:, 0]


def press_summary(traj, window=0.1):
    """Means over the last `window` s: force (N), position x and command x_com (m), wall surface (m)."""
    last = traj.t >= traj.t[-1] - window
    k_wall = traj.plant.params.ground_stiffness
    f = float(force(traj)[last].mean())
    return dict(force=f, x=float(traj.q[last, 0].mean()), x_com=float(traj.log["x_com"][last].mean()),
                surface=gap(), pushed_surface=gap() + f / k_wall, command_lead=f / K_INNER)


class _Demo:
    """The course's own outer law, for the worked example and the widget (the notebook's exercise is yours)."""

    def __init__(self, f_d=F_D, K_p=K_P, K_d=K_D, dt=CONTROL_PERIOD):
        self.f_d, self.K_p, self.K_d, self.dt = f_d, K_p, K_d, dt
        self.reset()

    def reset(self):
        self.previous = None

    def __call__(self, x, f):
        previous = f if self.previous is None else self.previous
        self.previous = f
        e, e_previous = self.f_d - f, self.f_d - previous
        return x + self.K_p * e + self.K_d * (e - e_previous) / self.dt


def demo_law(f_d=F_D, K_p=K_P, K_d=K_D, dt=CONTROL_PERIOD):
    return _Demo(f_d, K_p, K_d, dt)


def force_widget(f_d=F_D, duration=0.5):
    """Sliders K_p (m/N), K_d (m·s/N) and the wall stiffness (N/m): force, x and x_com against time."""
    def compute(K_p, K_d, ground_stiffness):
        traj = run(demo_law(f_d, K_p, K_d), ground_stiffness, duration)
        return {"force": {"ground force f": (traj.t, force(traj)), "hlines": {"f_d": f_d}},
                "position": {"x (leg_length)": (traj.t, 1000 * traj.q[:, 0]),
                             "x_com": (traj.t, 1000 * traj.log["x_com"]),
                             "hlines": {"wall surface (unloaded)": 1000 * gap()}}}
    return LivePlot(compute, sliders={"K_p": (0.0, 4e-4, 5e-6, K_P), "K_d": (0.0, 1e-6, 2e-8, K_D),
                                      "ground_stiffness": (1000.0, 20000.0, 500.0, GROUND_STIFFNESS)},
                    panels={"force": dict(xlabel="time (s)", ylabel="ground force (N)"),
                            "position": dict(xlabel="time (s)", ylabel="leg position (mm)")},
                    title="Direct force control: drag K_p (m/N), K_d (m·s/N), wall stiffness (N/m)")


# -- checks of the exercises -------------------------------------------------------------

def _expected_offset(f_d, f, f_previous, K_p, K_d, dt):
    e, e_previous = f_d - f, f_d - f_previous
    return K_p * e + K_d * (e - e_previous) / dt


def _same(got, expected):
    try:
        _checks.check_array("", got, expected, rtol=1e-6, atol=1e-12)
    except AssertionError:
        return False
    return True


def check_force_to_position(force_to_position, rng=None, cases=8):
    """`force_to_position(f_d, f, f_previous, K_p, K_d, dt)` is K_p f_e + K_d (f_e - f_e,previous) / dt."""
    _checks._finish()
    if rng is None:
        inputs = [(6.0, 4.0, 3.5, 2e-5, 2e-7, 0.001)]
    else:
        inputs = [(rng.uniform(1.0, 20.0), rng.uniform(0.0, 25.0), rng.uniform(0.0, 25.0), rng.uniform(1e-6, 1e-3),
                   rng.uniform(1e-8, 1e-5) * (k > 0), rng.choice([0.0005, 0.001, 0.002, 0.005]))
                  for k in range(cases)]
    for f_d, f, f_previous, K_p, K_d, dt in inputs:
        f_d, f, f_previous, K_p, K_d, dt = (float(v) for v in (f_d, f, f_previous, K_p, K_d, dt))
        where = (f"force_to_position(f_d={f_d:.4g}, f={f:.4g}, f_previous={f_previous:.4g}, K_p={K_p:.4g}, "
                 f"K_d={K_d:.4g}, dt={dt:g})")
        got = _checks.call(force_to_position, f_d, f, f_previous, K_p, K_d, dt, name="force_to_position")
        expected = _expected_offset(f_d, f, f_previous, K_p, K_d, dt)
        if not _same(got, expected):
            if _same(got, -expected):
                raise AssertionError(f"{where}: the force error has the wrong sign. It is f_e = f_d - f, positive "
                                     "while the robot presses less than desired, so x_e pushes it further in.")
            if K_d > 0 and _same(got, K_p * (f_d - f) - K_d * ((f_d - f) - (f_d - f_previous)) / dt):
                raise AssertionError(f"{where}: the derivative has the wrong sign. The backward difference of "
                                     "the error is (f_e - f_e_previous) / dt with f_e_previous = f_d - f_previous.")
            if K_d > 0 and dt != 0.001 and _same(got, _expected_offset(f_d, f, f_previous, K_p, K_d, 0.001)):
                raise AssertionError(f"{where}: the derivative was divided by 0.001 s, not by dt = {dt:g} s. "
                                     "Use the control period you are given.")
        _checks.check_array(where, got, expected, rtol=1e-6, atol=1e-12,
                            hint="x_e = K_p f_e + K_d (f_e - f_e_previous) / dt, with f_e = f_d - f and "
                                 "f_e_previous = f_d - f_previous; one number, in m.")


def _is_demo(cls):
    """True for the demo class or a subclass, also one from before an importlib.reload of this module."""
    return any(getattr(c, "__module__", None) == __name__ and getattr(c, "__qualname__", None) == "_Demo"
               for c in getattr(cls, "__mro__", ()))


def check_force_regulation(law_class, rng=None, cases=2, duration=0.6):
    """In simulation the law holds f_d within 1 % (mean of the last 0.1 s), without oscillation."""
    _checks._finish()
    if _is_demo(law_class):
        raise AssertionError("DirectForceLaw is the course's demo law, not yours: write the law yourself.")
    for k in range(cases):
        if rng is None:
            f_d, k_wall, K_p, K_d = F_D, GROUND_STIFFNESS, K_P, K_D
        else:
            f_d, k_wall = float(rng.uniform(3.0, 12.0)), float(rng.uniform(2000.0, 20000.0))
            K_p, K_d = float(rng.uniform(2e-5, 3.5e-5)), float(rng.uniform(1e-7, 3e-7))
        label = (f"case {k + 1} of {cases} (f_d = {f_d:.3f} N, wall stiffness {k_wall:.0f} N/m, K_p = {K_p:.3g} m/N, "
                 f"K_d = {K_d:.3g} m·s/N)")
        law = _checks.call(law_class, f_d, K_p, K_d, CONTROL_PERIOD, name="DirectForceLaw")
        if _is_demo(type(law)):
            raise AssertionError("DirectForceLaw makes the course's demo law, not yours: write the law yourself.")
        try:
            traj = run(law, k_wall, duration)
        except SimulationError as error:
            _checks._finish()
            if isinstance(error.__cause__, NotImplementedError):
                raise AssertionError(f"{label}: your law still raises NotImplementedError. Hint: replace "
                                     "`raise NotImplementedError()` with your code.") from None
            raise AssertionError(f"{label}: the simulation stopped. {error} Hint: with these moderate gains a "
                                 "run-away usually means the force error has the wrong sign (f_e = f_d - f).") from None
        _checks._finish()
        f = force(traj)
        last = f[traj.t >= traj.t[-1] - 0.1]
        mean, swing = float(last.mean()), float(np.abs(last - f_d).max())
        if not (math.isfinite(mean) and abs(mean - f_d) <= 0.01 * f_d and swing <= 0.03 * f_d):
            raise AssertionError(
                f"{label}: over the last 0.1 s of {duration} s the ground force was {mean:.3f} N on average, "
                f"{100 * (mean / f_d - 1):+.1f} % from f_d (at most 1 % allowed), and up to {swing:.3f} N away at "
                f"times (at most 3 %). Hint: the command is x_com = x + x_e, the setpoint the robot holds plus "
                f"the offset; x_com = x_e alone forgets where the robot is, and a steady offset remains. A force "
                f"that stays near 0 while the leg pulls back means positive feedback: f_e = f_d - f.")
