"""Assignment 05, direct force control: the leg as a position-controlled 1-DOF robot at a "wall".

The robot is the monopod's leg with its hip clamped (`course_lib.boom_leg(hip="clamped")`),
pressing its foot on the ground: the ground plays the lesson's wall. Its one coordinate is
x = leg_length (m, positive when the foot moves down, towards and into the ground): in this
module and in the notebook, x always means this measured position of the foot.

The "position-controlled robot" is built here, so the student's outer law only has to
produce position commands. The inner loop is the course's position loop
(`laws.position_loop_force`) in the leg's own coordinate, plus the foot's weight taken
from the controller's model (`model.gravity_torques`):

    u = INNER_K_P (x_com - x) - INNER_K_V dx + g(x)          (N; g = -m_foot g0 for the exact model)

a PD loop. (`inner_K_i` adds the integral term of the lesson's PID inner loop,
+ K_i sum (x_com - x) dt, for the comparison the notebook makes.) It holds the command
`x_com` it was last given. Every control period the outer (direct force) law is called with
the command of the previous period and the measured ground force and returns the new one:

    x_com[n] = law(x_com[n-1], f[n])        the notebook's incremental form, graded

With x_source="measured" it is called with the measured position instead,
x_com[n] = law(x[n], f[n]): the lesson's literal x_com = x + x_e. Around the PD inner loop
that reading settles at f = f_d K K_p / (1 + K K_p) (K = INNER_K_P), 0.340 N for the
lesson's 6 N; with integral action in the inner loop both readings reach f_d, with x_com = x.

Numbers: hip clamped at HIP_HEIGHT = 0.38 m, so at leg_length = 0 the foot hangs GAP = 5 mm
above the ground's surface; the wall (ground) stiffness is 5000 N/m unless told otherwise;
INNER_K_P = 3000 N/m, INNER_K_V = 30 N·s/m (the 0.1 kg foot on that spring: about 170 rad/s,
damping ratio about 0.9 in free air); the lesson's f_d = 6 N; the outer gains K_P = 2e-5 m/N
and K_V = 2e-7 m·s/N (the lesson writes this derivative gain K_d; in this course K_d is a
desired stiffness, so the derivative gain is K_v).

    plant(ground_stiffness)                      the clamped leg over that ground (cached)
    PositionControlledLeg(law, K_p, K_v, ...)    the inner loop around an outer law, logs x_com
    run(law, ground_stiffness, duration, ...)    simulate it from rest with the foot 5 mm up (model_foot_mass:
                                                 the inner loop's gravity term believes another foot)
    press_summary(traj)                          steady force, position, command
    settling_time(traj, f_d)                     when the force enters f_d ± 2 % for good
    proportional_step(f_d, K_p)                  the outer law without its derivative term
    steady_force_by_reading(f_d, K_p, ...)       the steady state when x is the command or the measurement
    measured_reading_force(f_d, K_p, K_in)       that force in closed form, f_d K K_p / (1 + K K_p)
    settling_by_rate(f_d, K_p, K_v, rates)       the same gains at other control rates
    demo_law(f_d, K_p, K_v, dt)                  the worked example's law (CommandPI)

The widget is in `widgets.py`, the judges and self-checks of the exercises in `selfchecks.py`
and `prediction.py`; the hidden tests in `course_lib.keys.direct_force`.
"""

from __future__ import annotations

import math

import numpy as np

from .. import laws as _laws
from ..leg import boom_leg
from ..sim import simulate

HIP_HEIGHT = 0.38          # m: foot 5 mm above the ground at leg_length = 0
GROUND_STIFFNESS = 5000.0  # N/m, the default wall
INNER_K_P = 3000.0         # N/m, proportional gain (stiffness) of the inner position loop
INNER_K_V = 30.0           # N·s/m, its derivative (velocity) gain
F_D = 6.0                  # N, the lesson's desired force
K_P = 2e-5                 # m/N, a good outer proportional gain at 1 kHz
K_V = 2e-7                 # m·s/N, a good outer derivative gain (the lesson's K_d)
CONTROL_PERIOD = 0.001     # s
FOOT_MASS = 0.1            # kg, the leg's foot (course_lib.leg.LegParameters.foot_mass)
G0 = 9.81                  # m/s², gravity in the course's MuJoCo models
X_SOURCES = ("command", "measured")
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
    """The inner position loop around an outer law `law(x_com_previous, f) -> x_com` (see the module's docstring).

    `x_source="command"` (the graded form) calls the law with the command of the previous
    period; "measured" with the measured leg position (the lesson's literal reading).
    `K_i` (N/(m·s), default 0: the PD loop of the notebook) adds an integral term over the
    control period `dt`, the lesson's PID inner loop.
    """

    def __init__(self, law, K_p=INNER_K_P, K_v=INNER_K_V, x_source="command", K_i=0.0, dt=CONTROL_PERIOD):
        if x_source not in X_SOURCES:
            raise ValueError(f"x_source should be one of {X_SOURCES}, got {x_source!r}")
        self.law, self.K_p, self.K_v, self.x_source = law, K_p, K_v, x_source
        self.K_i, self.dt = K_i, dt
        self.x_com, self.integral = None, 0.0

    def reset(self):
        self.x_com, self.integral = None, 0.0
        if callable(getattr(self.law, "reset", None)):
            self.law.reset()

    def __call__(self, state, model):
        x, dx = float(state.leg_length), float(state.leg_velocity)
        if self.x_com is None:   # the robot starts holding the position it is at
            self.x_com = x
        given = self.x_com if self.x_source == "command" else x
        self.x_com = float(np.asarray(self.law(given, float(state.ground_force)), dtype=float).reshape(()))
        push = float(_laws.position_loop_force(self.x_com, x, dx, self.K_p, self.K_v))
        if self.K_i:
            self.integral += (self.x_com - x) * self.dt
            push += self.K_i * self.integral
        return np.array([push + float(model.gravity_torques(state.q)[0])]), {"x_com": self.x_com}


def run(law, ground_stiffness=GROUND_STIFFNESS, duration=0.6, control_rate=1000.0, x_source="command",
        inner_K_p=INNER_K_P, inner_K_i=0.0, model_foot_mass=None):
    """Simulate the outer `law` inside the inner position loop, from rest with the foot 5 mm up.

    `inner_K_p` is the inner loop's proportional gain (N/m), `inner_K_i` its integral gain
    (N/(m·s); 0, the default, is the notebook's PD inner loop). `model_foot_mass` (kg, default: the
    robot's FOOT_MASS) is the foot mass the inner loop's gravity term g(x) = -model_foot_mass g0 believes."""
    leg = PositionControlledLeg(law, K_p=inner_K_p, x_source=x_source, K_i=inner_K_i, dt=1.0 / control_rate)
    robot = plant(ground_stiffness)
    model = None if model_foot_mass is None else robot.internal_model(foot_mass=float(model_foot_mass))
    return simulate(robot, leg, duration, q0=[0.0], model=model, control_rate=control_rate, progress=False)


def force(traj):
    """The measured ground force of a run, N (positive while the foot pushes)."""
    return -traj.F[:, 0]


def press_summary(traj, window=0.1):
    """Means over the last `window` s: force (N), position x and command x_com (m), wall surface (m)."""
    last = traj.t >= traj.t[-1] - window
    k_wall = traj.plant.params.ground_stiffness
    f = float(force(traj)[last].mean())
    return dict(force=f, x=float(traj.q[last, 0].mean()), x_com=float(traj.log["x_com"][last].mean()),
                surface=gap(), pushed_surface=gap() + f / k_wall, command_lead=f / INNER_K_P)


class CommandPI:
    """The course's law for the worked example and the widget, written as a PI law on the command.

    Adding up the offsets x_e = K_p e + K_v (e - e_previous) / dt of every period since the
    start (e = f_d - f, e_previous = e at the first call) gives the command in one formula:

        x_com = x_start + (K_p / dt) * integral + (K_v / dt) * (e - e_start),   integral = sum of e dt

    an integral gain K_p / dt and a proportional gain K_v / dt on the force error: the same
    commands as the period-by-period law of the exercises, kept as a running integral instead.
    """

    def __init__(self, f_d=F_D, K_p=K_P, K_v=K_V, dt=CONTROL_PERIOD):
        self.f_d, self.K_p, self.K_v, self.dt = f_d, K_p, K_v, dt
        self.reset()

    def reset(self):
        self.x_start, self.e_start, self.integral = None, None, 0.0

    def __call__(self, x, f):
        e = self.f_d - f
        if self.x_start is None:
            self.x_start, self.e_start = x, e
        self.integral += e * self.dt
        return self.x_start + self.K_p / self.dt * self.integral + self.K_v / self.dt * (e - self.e_start)


def demo_law(f_d=F_D, K_p=K_P, K_v=K_V, dt=CONTROL_PERIOD):
    """The worked example's outer law (a `CommandPI`), for `run`."""
    return CommandPI(f_d, K_p, K_v, dt)


def steady_force_by_reading(f_d=F_D, K_p=K_P, ground_stiffness=GROUND_STIFFNESS, duration=0.8, inner_K_i=0.0):
    """Steady state (means of the last 0.1 s) of the proportional step x_com[n] = x' + K_p (f_d - f[n])
    when x' is the previous command ("command") and when it is the measured position x[n]
    ("measured", the lesson's reading): {reading: press_summary}. `inner_K_i` > 0 gives the
    inner loop the integral term of the lesson's PID (give it a longer `duration`)."""
    return {source: press_summary(run(proportional_step(f_d, K_p), ground_stiffness, duration, x_source=source,
                                      inner_K_i=inner_K_i))
            for source in X_SOURCES}


def proportional_step(f_d=F_D, K_p=K_P):
    """The outer law with its proportional term only, x_com[n] = x' + K_p (f_d - f[n]), for comparing
    the two readings of x' (the previous command, or the measured position)."""
    def step(x, f):
        return x + K_p * (f_d - f)
    return step


def measured_reading_force(f_d=F_D, K_p=K_P, inner_K_p=INNER_K_P):
    """The steady force (N) of the lesson's reading x_com = x + x_e around the PD inner loop.

    At rest the inner loop pushes f = K (x_com - x) = K x_e = K K_p (f_d - f), K = inner_K_p,
    so f = f_d K K_p / (1 + K K_p), whatever the wall's stiffness."""
    gain = inner_K_p * K_p
    return f_d * gain / (1.0 + gain)


def settling_time(traj, f_d=F_D, band=0.02):
    """Time (s) after which the force stays within f_d ± band f_d to the end of the run."""
    outside = np.nonzero(np.abs(force(traj) - f_d) > band * f_d)[0]
    if outside.size and outside[-1] == len(traj.t) - 1:
        return math.inf
    return float(traj.t[outside[-1] + 1]) if outside.size else float(traj.t[0])


def settling_by_rate(f_d=F_D, K_p=K_P, K_v=K_V, rates=(1000.0, 500.0), ground_stiffness=GROUND_STIFFNESS,
                     duration=0.8):
    """{control rate (Hz): settling time (s)} of the worked example's law with the same K_p and K_v
    at each rate (its dt = 1 / rate): the per-period gains are the same, the PI gains per second not."""
    return {rate: settling_time(run(demo_law(f_d, K_p, K_v, 1.0 / rate), ground_stiffness, duration,
                                    control_rate=rate), f_d) for rate in rates}
