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
    run(law, ground_stiffness, duration, ...)    simulate it from rest with the foot 5 mm up
    press_summary(traj)                          steady force, position, command
    settling_time(traj, f_d)                     when the force enters f_d ± 2 % for good
    proportional_step(f_d, K_p)                  the outer law without its derivative term
    steady_force_by_reading(f_d, K_p, ...)       the steady state when x is the command or the measurement
    measured_reading_force(f_d, K_p, K_in)       that force in closed form, f_d K K_p / (1 + K K_p)
    settling_by_rate(f_d, K_p, K_v, rates)       the same gains at other control rates
    demo_law(f_d, K_p, K_v, dt)                  the worked example's law (CommandPI)
    force_widget()                               sliders K_p, K_v, ground stiffness
    check_force_to_position(fn, rng)             the graded checks of the notebook
    check_direct_force_law(law_class, rng, offset)
    check_command_beyond_wall(fn, rng)
    check_inner_loop_question(answer, rng)
"""

from __future__ import annotations

import math

import numpy as np

from .. import checks as _checks
from ..identity import reaches as _reaches
from .. import laws as _laws
from .. import recorded as _recorded
from ..leg import boom_leg
from ..sim import SimulationError, simulate
from ..widgets import LivePlot

HIP_HEIGHT = 0.38          # m: foot 5 mm above the ground at leg_length = 0
GROUND_STIFFNESS = 5000.0  # N/m, the default wall
INNER_K_P = 3000.0         # N/m, proportional gain (stiffness) of the inner position loop
INNER_K_V = 30.0           # N·s/m, its derivative (velocity) gain
F_D = 6.0                  # N, the lesson's desired force
K_P = 2e-5                 # m/N, a good outer proportional gain at 1 kHz
K_V = 2e-7                 # m·s/N, a good outer derivative gain (the lesson's K_d)
CONTROL_PERIOD = 0.001     # s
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
        inner_K_p=INNER_K_P, inner_K_i=0.0):
    """Simulate the outer `law` inside the inner position loop, from rest with the foot 5 mm up.

    `inner_K_p` is the inner loop's proportional gain (N/m), `inner_K_i` its integral gain
    (N/(m·s); 0, the default, is the notebook's PD inner loop)."""
    leg = PositionControlledLeg(law, K_p=inner_K_p, x_source=x_source, K_i=inner_K_i, dt=1.0 / control_rate)
    return simulate(plant(ground_stiffness), leg, duration, q0=[0.0], control_rate=control_rate, progress=False)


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


def force_widget(f_d=F_D, duration=0.5):
    """Sliders K_p (m/N), K_v (m·s/N) and the wall stiffness (N/m): force, x and x_com against time."""
    def compute(K_p, K_v, ground_stiffness):
        traj = run(demo_law(f_d, K_p, K_v), ground_stiffness, duration)
        return {"force": {"ground force f": (traj.t, force(traj)), "hlines": {"f_d": f_d}},
                "position": {"x (leg_length)": (traj.t, 1000 * traj.q[:, 0]),
                             "x_com": (traj.t, 1000 * traj.log["x_com"]),
                             "hlines": {"wall surface (unloaded)": 1000 * gap()}}}
    return LivePlot(compute, sliders={"K_p": (0.0, 4e-4, 5e-6, K_P), "K_v": (0.0, 1e-6, 2e-8, K_V),
                                      "ground_stiffness": (1000.0, 20000.0, 500.0, GROUND_STIFFNESS)},
                    panels={"force": dict(xlabel="time (s)", ylabel="ground force (N)"),
                            "position": dict(xlabel="time (s)", ylabel="leg position (mm)")},
                    title="Direct force control: drag K_p (m/N), K_v (m·s/N), wall stiffness (N/m)")


# -- checks of the exercises -------------------------------------------------------------

def _same(got, expected, rtol=1e-6, atol=1e-12):   # offsets are micrometres: a tight atol
    return _checks.agrees(got, expected, rtol, atol)


def check_force_to_position(force_to_position, rng=None, cases=8):
    """`force_to_position(f_d, f, f_previous, K_p, K_v, dt)` is K_p f_e + K_v (f_e - f_e,previous) / dt.

    Compared with `laws.direct_force_offset`. Without `rng` the lesson's numbers and one more fixed
    case; with `rng`, `cases` random draws (plain floats) where both terms matter: f_previous is
    1 to 4 N away from f, K_v is 1 to 10 times K_p dt, dt is never 1 ms, and the two terms never
    nearly cancel, so a missing or wrong-signed derivative, or a hard-coded period, fails every draw.
    """
    _checks._finish()
    if _reaches(force_to_position, tuple(getattr(_laws, name) for name in ("direct_force_offset",) if hasattr(_laws, name))):
        raise _checks.CheckFailed("force_to_position is (or calls) the course's own course_lib.laws.direct_force_offset, "
                             "not yours: write the law yourself, from f_e = f_d - f and its backward difference.")
    if rng is None:
        inputs = [(6.0, 4.0, 3.5, 2e-5, 2e-7, 0.001), (8.0, 9.0, 7.0, 3e-5, 1e-7, 0.002)]
    else:
        inputs = [_offset_inputs(rng) for _ in range(cases)]
    for f_d, f, f_previous, K_p, K_v, dt in inputs:
        f_d, f, f_previous, K_p, K_v, dt = (float(v) for v in (f_d, f, f_previous, K_p, K_v, dt))
        where = (f"force_to_position(f_d={f_d!r}, f={f!r}, f_previous={f_previous!r}, K_p={K_p!r}, "
                 f"K_v={K_v!r}, dt={dt!r})")
        got = _checks.call(force_to_position, f_d, f, f_previous, K_p, K_v, dt, name="force_to_position")
        expected = _recorded.law("direct_force_offset", rng)(f_d, f, f_previous, K_p, K_v, dt)
        if not _same(got, expected):
            e, e_previous = f_d - f, f_d - f_previous
            proportional, derivative = K_p * e, K_v * (e - e_previous) / dt
            diagnoses = [
                (-expected, "the force error has the wrong sign. It is f_e = f_d - f, positive while the robot "
                            "presses less than desired, so x_e pushes it further in."),
                (proportional - derivative, "the derivative has the wrong sign. The backward difference of the "
                                            "error is (f_e - f_e_previous) / dt with f_e_previous = f_d - f_previous."),
                (proportional, "the derivative term K_v (f_e - f_e_previous) / dt is missing (or next to nothing: "
                               "the difference is divided by dt, not multiplied)."),
                (derivative, "the proportional term K_p f_e is missing."),
                (proportional + K_v * (e - e_previous) / 0.001, f"the derivative was divided by 0.001 s, not by "
                                                               f"dt = {dt!r} s. Use the control period you are given."),
            ]
            for wrong, why in diagnoses:
                if _same(got, wrong):
                    raise _checks.CheckFailed(f"{where} returned {float(np.asarray(got, dtype=float).reshape(-1)[0]):.6g} m, "
                                         f"expected {expected:.6g} m: {why}")
        _checks.check_array(where, got, expected, rtol=1e-6, atol=1e-12,
                            hint="x_e = K_p f_e + K_v (f_e - f_e_previous) / dt, with f_e = f_d - f and "
                                 "f_e_previous = f_d - f_previous; one number, in m.")


def _offset_inputs(rng):
    """One random case of the law where both of its terms matter (see check_force_to_position)."""
    while True:
        f_d, f = rng.uniform(2.0, 20.0), rng.uniform(0.0, 25.0)
        step = rng.uniform(1.0, 4.0) * rng.choice([-1.0, 1.0])
        f_previous = f + step if f + step >= 0 else f - step
        dt = float(rng.choice([0.0005, 0.002, 0.0025, 0.005]))
        K_p = 10 ** rng.uniform(-5.3, -3.3)
        K_v = K_p * dt * rng.uniform(1.0, 10.0)
        e, e_previous = f_d - f, f_d - f_previous
        proportional, derivative = K_p * e, K_v * (e - e_previous) / dt
        if abs(e) >= 1.0 and abs(proportional + derivative) >= 0.2 * max(abs(proportional), abs(derivative)):
            return f_d, f, f_previous, K_p, K_v, dt


def _is_demo(law):
    """The course's worked-example law (its class, its factory or an object they made)."""
    return _reaches(law, (CommandPI, demo_law))


def _one_number(got, name):
    try:
        value = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        value = None
    _checks._finish()
    if value is None or value.size != 1:
        raise _checks.CheckFailed(f"{name} returned {type(got).__name__} {got!r}: expected one number, the new command "
                             "x_com in m.")
    return float(value.reshape(()))


def _call_sequences(rng):
    """Two objects' parameters (f_d, K_p, K_v, dt), their start positions and measured forces."""
    if rng is None:
        return [((6.0, 2e-5, 2e-7, 0.001), 0.004, [1.0, 2.5, 4.0, 5.5, 6.5, 6.2]),
                ((8.0, 3e-5, 1e-7, 0.002), 0.003, [2.0, 5.0, 7.0, 9.0, 8.5, 8.0])]
    out = []
    for dt in rng.permutation([0.0005, 0.002, 0.005])[:2]:
        K_p = rng.uniform(1e-5, 5e-5)
        forces = [rng.uniform(1.0, 10.0)]
        for _ in range(5):
            step = rng.uniform(0.5, 3.0) * rng.choice([-1.0, 1.0])
            forces.append(forces[-1] + step if forces[-1] + step >= 0 else forces[-1] - step)
        out.append(((rng.uniform(3.0, 12.0), K_p, K_p * float(dt) * rng.uniform(2.0, 10.0), float(dt)),
                    rng.uniform(0.0, 0.008), forces))
    return [((*(float(v) for v in p),), float(x0), [float(f) for f in fs]) for p, x0, fs in out]


def _check_calls(law_class, rng, offset):
    """Call two of the student's objects directly, interleaved, with a reset() of one of them in
    between, and compare every command with x_com_previous + laws.direct_force_offset (or with x_com_previous + the
    student's own `offset`, their force_to_position)."""
    plans = _call_sequences(rng)
    offset_law = _recorded.law("direct_force_offset", rng)
    laws_, names = [], []
    for (f_d, K_p, K_v, dt), _, _ in plans:
        name = f"DirectForceLaw(f_d={f_d!r}, K_p={K_p!r}, K_v={K_v!r}, dt={dt!r})"
        law = _checks.call(law_class, f_d, K_p, K_v, dt, name=name)
        if _is_demo(law):
            raise _checks.CheckFailed("DirectForceLaw makes the course's demo law, not yours: write the law yourself.")
        if not callable(law):
            raise _checks.CheckFailed(f"{name} should make an object you can call as law(x_com_previous, f), got a "
                                 f"{type(law).__name__}.")
        if callable(getattr(law, "reset", None)):
            _checks.call(law.reset, name=f"{name}.reset")
        laws_.append(law)
        names.append(name)
    # (object, index into its forces, reset() before this call): interleaved, object 0 reset before its 5th call
    order = [(0, 0, False), (1, 0, False), (0, 1, False), (1, 1, False), (0, 2, False), (1, 2, False),
             (0, 3, False), (1, 3, False), (0, 4, True), (0, 5, False), (1, 4, False), (1, 5, False)]
    x = [plan[1] for plan in plans]
    previous = [None, None]
    history = [[], []]
    last_any = None
    for which, k, reset_first in order:
        (f_d, K_p, K_v, dt), _, forces = plans[which]
        law, name, f = laws_[which], names[which], forces[k]
        if reset_first and callable(getattr(law, "reset", None)):   # (a closure without reset() skips it)
            _checks.call(law.reset, name=f"{name}.reset")
            history[which].append("reset()")
            before_reset, previous[which] = previous[which], None
        else:
            before_reset = None
        f_previous = f if previous[which] is None else previous[which]
        history[which].append(f"law(x_com_previous={x[which]!r}, f={f!r})")
        got = _one_number(_checks.call(law, x[which], f, name=f"{name}(x_com_previous, f)"), f"{name}(x_com_previous, f)")

        def command(f_previous=f_previous, K_p=K_p, K_v=K_v, dt=dt, at=x[which]):
            return at + offset_law(f_d, f, f_previous, K_p, K_v, dt)
        expected = command()
        accepted = [expected]
        if offset is not None:
            try:
                own = x[which] + float(np.asarray(offset(f_d, f, f_previous, K_p, K_v, dt), dtype=float).reshape(()))
                accepted.append(own)
            except Exception:
                pass
            _checks._finish()
        if not any(_same(got, a, rtol=1e-9, atol=1e-13) for a in accepted):
            x_e = expected - x[which]
            first = previous[which] is None
            diagnoses = [
                (x_e, "x_com = x_e alone forgets the command the robot holds: return x_com_previous + x_e."),
                (x[which], "the command did not move: return x_com_previous + x_e, the previous command plus the offset."),
                (command(dt=CONTROL_PERIOD) if dt != CONTROL_PERIOD else None,
                 f"the offset used dt = 0.001 s instead of this object's dt = {dt!r} s (self.dt)."),
                (command(K_p=K_P, K_v=K_V, dt=CONTROL_PERIOD), "the offset used the default gains, not this "
                                                               "object's own self.K_p, self.K_v and self.dt."),
                (command(f_previous=before_reset) if before_reset is not None else None,
                 "after reset() the law still used the force from before the reset: reset() must forget it."),
                (command(f_previous=0.0) if first else None,
                 "at the first call (and after reset()) there is no previous force: use f itself, so the "
                 "derivative starts at 0."),
                (command(f_previous=last_any) if last_any is not None and last_any != f_previous else None,
                 "the previous force came from the other DirectForceLaw object: keep it on the object "
                 "(self.f_previous), not in a global or class variable, so that two laws do not mix."),
                (command(f_previous=f) if not first else None,
                 "the derivative term is missing (or self.f_previous was set to f before it was used)."),
                (command(f_previous=forces[0]) if not first else None,
                 "self.f_previous is never updated: store f in it after computing the offset."),
            ]
            why = next((text for wrong, text in diagnoses if wrong is not None and _same(got, wrong, 1e-9, 1e-13)),
                       "x_com = x_com_previous + x_e, with x_e from force_to_position(self.f_d, f, f_previous, self.K_p, "
                       "self.K_v, self.dt) and f_previous the force of the previous call (f itself at the first).")
            raise _checks.CheckFailed(
                f"{name}: the calls {', '.join(history[which])} (interleaved with a second object's calls) "
                f"returned {got:.9g} m at the last one, expected x_com_previous + x_e = {expected:.9g} m "
                f"(f_previous = {f_previous!r}). {why}")
        x[which], previous[which], last_any = got, f, f


def check_direct_force_law(law_class, rng=None, offset=None, cases=2, duration=0.6):
    """`law_class(f_d, K_p, K_v, dt)` makes the outer law x_com = law(x_com_previous, f) = x_com_previous + x_e.

    First called directly: two objects, their calls interleaved and one reset() in between,
    every command compared with x_com_previous + laws.direct_force_offset(...) (or, when `offset`
    is the student's force_to_position, with x_com_previous + offset(...)), with dt never 1 ms under `rng`. Then
    simulated (`cases` runs, random f_d, wall stiffness and gains under `rng`): over the last
    0.1 s the force holds f_d within 1 % on average and 3 % at every instant.
    """
    _checks._finish()
    if _is_demo(law_class):
        raise _checks.CheckFailed("DirectForceLaw is the course's demo law, not yours: write the law yourself.")
    _check_calls(law_class, rng, offset)
    for k in range(cases):
        if rng is None:
            f_d, k_wall, K_p, K_v = F_D, GROUND_STIFFNESS, K_P, K_V
        else:
            f_d, k_wall = float(rng.uniform(3.0, 12.0)), float(rng.uniform(2000.0, 20000.0))
            K_p, K_v = float(rng.uniform(2e-5, 3.5e-5)), float(rng.uniform(1e-7, 3e-7))
        label = (f"run {k + 1} of {cases} (f_d = {f_d!r} N, wall stiffness {k_wall!r} N/m, K_p = {K_p!r} m/N, "
                 f"K_v = {K_v!r} m·s/N, dt = {CONTROL_PERIOD} s)")
        law = _checks.call(law_class, f_d, K_p, K_v, CONTROL_PERIOD, name="DirectForceLaw")
        try:
            traj = run(law, k_wall, duration)
        except SimulationError as error:
            _checks._finish()
            if isinstance(error.__cause__, NotImplementedError):
                raise _checks.CheckFailed(f"{label}: your law still raises NotImplementedError. Hint: replace "
                                     "`raise NotImplementedError()` with your code.") from None
            raise _checks.CheckFailed(f"{label}: the simulation stopped. {error} Hint: with these moderate gains a "
                                 "run-away usually means the force error has the wrong sign (f_e = f_d - f).") from None
        _checks._finish()
        f = force(traj)
        last = f[traj.t >= traj.t[-1] - 0.1]
        mean, swing = float(last.mean()), float(np.abs(last - f_d).max())
        if not (math.isfinite(mean) and abs(mean - f_d) <= 0.01 * f_d and swing <= 0.03 * f_d):
            raise _checks.CheckFailed(
                f"{label}: over the last 0.1 s of {duration} s the ground force was {mean:.3f} N on average, "
                f"{100 * (mean / f_d - 1):+.1f} % from f_d (at most 1 % allowed), and up to {swing:.3f} N away at "
                f"times (at most 3 %). Hint: the command is x_com[n] = x_com[n-1] + x_e[n], the previous command "
                f"plus the offset; x_com = x_e alone forgets the command the robot holds, and a steady offset remains. A force "
                f"that stays near 0 while the leg pulls back means positive feedback: f_e = f_d - f.")


def _is_simulation(fn):
    """The course's simulation of this robot (or what runs it): a prediction must be worked out."""
    return _reaches(fn, (run, press_summary, PositionControlledLeg, steady_force_by_reading, settling_by_rate,
                         CommandPI, demo_law, simulate))


def _prediction_inputs(rng):
    """One random case of Exercise 3: the wall and the inner loop at least 1.3 times apart in stiffness, so
    that "only the wall" and "only the inner loop" never give the same number."""
    while True:
        f_d, k_w, K_in = rng.uniform(2.0, 15.0), rng.uniform(1500.0, 25000.0), rng.uniform(1000.0, 8000.0)
        if max(k_w, K_in) >= 1.3 * min(k_w, K_in):
            return float(f_d), float(k_w), float(K_in)


def check_command_beyond_wall(command_beyond_wall, rng=None, cases=8):
    """Exercise 3: `command_beyond_wall(f_d, k_w, K_in)` predicts how far beyond the unloaded wall
    surface the command x_com settles (m), on this notebook's robot (PD inner loop of gain K_in).

    Without `rng` two cases, compared with the simulation of the worked example's law within 2 %
    (no answer key needed); with `rng`, `cases` random draws (plain floats) compared with the
    closed form of the answer key within 0.5 % (the wall and the inner loop at least 1.3 times apart
    in stiffness, so that each usual mistake fails every draw). Running the course's simulation is refused: the
    exercise is to predict it.
    """
    _checks._finish()
    if _is_simulation(command_beyond_wall):
        raise _checks.CheckFailed("command_beyond_wall runs the course's simulation (df.run, df.press_summary, "
                             "cl.simulate, ...): predict the position from the steady state instead.")
    if rng is None:
        inputs = [(6.0, 5000.0, 3000.0), (8.0, 12000.0, 1500.0)]
    else:
        inputs = [_prediction_inputs(rng) for _ in range(cases)]
    for f_d, k_w, K_in in inputs:
        where = f"command_beyond_wall(f_d={f_d!r}, k_w={k_w!r}, K_in={K_in!r})"
        got = _checks.call(command_beyond_wall, f_d, k_w, K_in, name="command_beyond_wall")
        try:
            value = float(np.asarray(got, dtype=float).reshape(()))
        except (TypeError, ValueError):
            value = None
        _checks._finish()
        if value is None or not math.isfinite(value):
            raise _checks.CheckFailed(f"{where} returned {got!r}: expected one finite number, a distance in m.")
        if rng is None:
            end = press_summary(run(demo_law(f_d), k_w, 0.6, inner_K_p=K_in))
            foot, lead = end["x"] - gap(), end["x_com"] - end["x"]
            expected = foot + lead
            if not abs(value - expected) <= 0.02 * abs(expected):
                diagnoses = [   # read off the simulation, so this check needs no answer key
                    (foot, "that is only how far the yielding wall lets the foot in (the simulated x - x_wall); the "
                           "command is further still, by the lead the inner loop needs to push with f_d."),
                    (lead, "that is only the inner loop's lead x_com - x (simulated); the foot itself is already "
                           "beyond the unloaded surface."),
                    (foot - lead, "the command is beyond the foot, not short of it: the inner loop pushes down only "
                                  "while x_com > x."),
                    (expected + gap(), "that is measured from the leg's zero, x = 0; measure from the unloaded "
                                       "wall surface (5 mm further down)."),
                    (1000 * expected, "that is in mm: return metres."),
                ]
                why = next((text for wrong, text in diagnoses if abs(value - wrong) <= 0.02 * abs(wrong)),
                           "split it as (x - x_wall) + (x_com - x) and ask, for each part, what holds it at the "
                           "steady state, where the force is f_d and nothing moves.")
                raise _checks.CheckFailed(
                    f"{where} returned {value:.6g} m; the simulation of the worked example's law with these numbers "
                    f"ends with x_com {expected:.6g} m beyond the unloaded surface (2 % allowed): {why}")
            continue
        from ..keys import direct_force as _keys
        expected = _keys.command_beyond_wall(f_d, k_w, K_in)
        if not abs(value - expected) <= 5e-3 * abs(expected):
            why = next((text for wrong, text in _keys.command_beyond_wall_mistakes(f_d, k_w, K_in)
                        if abs(value - wrong) <= 5e-3 * abs(wrong)),
                       "split it as (x - x_wall) + (x_com - x): what holds each part at the steady state?")
            raise _checks.CheckFailed(f"{where} returned {value:.6g} m, expected {expected:.6g} m: {why}")


EXERCISE_4_OPTIONS = {
    "a": "the force sensor is slow, so the command overshoots the wall and has not come back yet",
    "b": "this robot's inner loop is PD: it pushes only through its position error, so holding f_d takes "
         "x_com - x = f_d / K_p^in; with integral action in the inner loop (the lesson's PID) the integral "
         "would supply the push and x_com would end at the foot, x_com = x",
    "c": "the derivative term K_v keeps adding to the command as long as the force is constant",
    "d": "the outer law starts from the previous command; with the lesson's reading x_com = x + x_e (x measured) "
         "the same robot would push with f_d and hold x_com = x",
    "e": "every position-controlled robot, also one with the lesson's PID inner loop, has to hold "
         "x_com - x = f_d / K_p^in while it pushes with f_d",
}


def check_inner_loop_question(answer, rng=None):
    """Exercise 4: without `rng` only the form (one of the letters of EXERCISE_4_OPTIONS); with
    `rng` (the hidden test) the points, 1 or 0, from the answer key."""
    if rng is None:
        return _checks.check_choice_format(answer, EXERCISE_4_OPTIONS)
    from ..keys import direct_force as _keys
    return _checks.check_choice(answer, _keys.INNER_LOOP_QUESTION, EXERCISE_4_OPTIONS, points=1,
                                hint="at the steady state nothing moves: which term of the inner loop produces "
                                     "the push, and what does it need for that?")
