"""Assignment 07, the monopod on a boom: its hopper, hop metrics, scenarios and grading checks.

The leg is `course_lib.boom_leg()` (see leg.py). For hopping, the leg is given a
little passive friction (`HOPPING_LEG`, 2 N·s/m): without any loss the virtual
spring's thrust feeds energy in on every hop until the leg slams into the end of
its travel, and the hop height would be set by that end stop instead of by `k`
and `thrust`.

Phases of a hop, as exercise 1 defines them (from the current measurements):

    flight       foot off the ground (the lesson's `b_y == 0`): neutral = 0
    compression  foot on the ground, leg shortening (leg_velocity < 0): neutral = 0
    thrust       foot on the ground, leg lengthening: neutral = thrust

    leg force u = -k (leg_length - neutral)        (positive pushes the hip up)

The course's hopper (`passive_controller`) keeps its phase from one call to the next
instead (touchdown starts compression, the leg's turning point starts thrust, lift-off
ends it): in a steady hop that gives the same phases. The reference answers of the
exercises live in `course_lib.keys.monopod`, which only the hidden tests read.

Exercise 2's two force loops: (a) the lesson's, on the estimate k (neutral - leg_length) + foot weight,
which is the previous command plus the foot's weight and never senses the ground (with the foot pulled
off the ground it reads 6.000 N while the ground carries 0.000 N); (b) the same PI law on the measured
`state.ground_force`, which finds the ground again.

    hopping_leg()                          the free monopod with its friction
    passive_controller(k, thrust)          the course's hopper (a phase state machine), logs "phase"
    hop_metrics(traj)                      apex height, landing force, flight share
    run_hop(k, thrust, controller=None)    simulate and measure, in one call
    hop_sweep(ks, thrusts)                 those metrics for a grid of k and thrust
    clamped_leg()                          the held-hip leg of exercise 2
    run_force_control(controller)          run a force controller on the clamped leg
    run_lifted(controller, lift=LIFT)      the same with the foot pulled up by a hand (8 N): no ground under it
    standing_leg(), standing_start(k)      the free leg without friction (exercise 3)
    sensor_spring_damper(k, b)             a spring-damper on the leg's velocity sensor (a demo)
    run_impedance(controller, k)           run a leg controller on it, standing on its foot
    damping_shown(k, b, rate, ground)      the damping that spring-damper shows (where the k T / 2 goes)
    apparent_impedance(traj)               stiffness and damping a run shows
    settling_report(traj, f_d)             one line on a force run

Grading checks, one per graded cell (`rng=None`: the visible self-check with fixed
numbers; `rng=<generator>`: the hidden test with random inputs):

    check_hop_phase, check_passive_leg_force, check_thrust_for_apex, check_soft_hop    exercise 1
    check_ground_force_pi, check_measured_force_pi, check_tuned_pi_gains             exercise 2
    check_leg_impedance, check_leg_stiffness, check_leg_damping                      exercise 3
"""

from __future__ import annotations

import math
from types import FunctionType, MethodType, ModuleType, SimpleNamespace

import numpy as np

from . import checks as _checks
from .leg import boom_leg
from .sim import SimulationError, simulate

G = 9.81
K = 120.0           # N/m, the lesson's virtual leg spring
B = 5.0             # N·s/m, the lesson's leg damping (exercise 3)
F_D = 6.0           # N, the lesson's desired ground force (exercise 2)
THRUST = 0.04       # m, the default thrust (neutral offset during the thrust phase)
HOPPING_LEG = dict(leg_damping=2.0)
PHASES = ("flight", "compression", "thrust")  # logged as 0, 1, 2
DROP_HEIGHT = 0.45  # m, hip height the hops start from (foot 7.5 cm above the ground)


def hopping_leg():
    """The free monopod on its boom, with the small leg friction the hopping exercises use."""
    return boom_leg(**HOPPING_LEG)


def clamped_leg():
    """The leg with its hip held at the height where the rest-length leg touches the ground."""
    return boom_leg(hip="clamped")


def standing_leg():
    """The free monopod with no leg friction: the damping a run shows is the controller's."""
    return boom_leg()


class PassiveHopper:
    """The course's passive hopper: a virtual spring whose neutral is `thrust` in the thrust phase.

    Its phase is a state machine with memory: touchdown (foot on the ground after a flight)
    starts compression, the first call with the leg no longer shortening starts thrust, and
    thrust lasts until the foot leaves the ground. `reset()` (called by `simulate`) starts in
    flight. Logs "phase" as the index into PHASES.
    """

    def __init__(self, k=K, thrust=THRUST):
        self.k, self.thrust = k, thrust
        self.reset()

    def reset(self):
        self.phase = 0

    def __call__(self, state, model):
        if not state.in_contact:
            self.phase = 0
        elif self.phase == 0:
            self.phase = 1
        elif self.phase == 1 and state.leg_velocity >= 0:
            self.phase = 2
        neutral = self.thrust if self.phase == 2 else 0.0
        return np.array([-self.k * (state.leg_length - neutral)]), {"phase": self.phase}


def passive_controller(k=K, thrust=THRUST):
    """The course's hopper with stiffness k (N/m) and thrust (m), a fresh `PassiveHopper`."""
    return PassiveHopper(k, thrust)


def hop_metrics(traj, window=1.5):
    """Measure the steady hops over the last `window` seconds of a free-hip run.

    Returns a dict: `apex` (mean hip height at the tops of the hops, m), `apex_spread`
    (their standard deviation, m), `landing_force` (peak force the leg puts on the hip,
    N: hip mass × (hip acceleration + g), so the end stop's blow counts too),
    `flight_share` (fraction of the time the foot is off the ground), `lowest_leg_length` (m).
    """
    p = traj.plant.params
    if p.hip != "free":
        raise ValueError("hop_metrics needs a run of the free monopod (hip='free')")
    last = traj.t >= traj.t[-1] - window
    hip = traj.q[:, 0]
    inner = np.arange(1, len(hip) - 1)
    tops = inner[(hip[inner - 1] < hip[inner]) & (hip[inner] >= hip[inner + 1]) & last[inner]]
    apex = float(hip[tops].mean()) if len(tops) else float(hip[last].max())
    spread = float(hip[tops].std()) if len(tops) else 0.0
    period = 1.0 / traj.control_rate
    acceleration = np.diff(traj.dq[:, 0]) / period
    landing = float(np.max(p.hip_mass * (acceleration[last[1:]] + G)))
    return dict(apex=apex, apex_spread=spread, landing_force=landing,
                flight_share=float(np.mean(~traj.in_contact[last])),
                lowest_leg_length=float(traj.q[last, 1].min()))


def run_hop(k=K, thrust=THRUST, controller=None, duration=3.0, plant=None):
    """Simulate the hopper (the reference one unless `controller` is given); return (traj, metrics)."""
    plant = hopping_leg() if plant is None else plant
    controller = passive_controller(k, thrust) if controller is None else controller
    traj = simulate(plant, controller, duration, q0=[DROP_HEIGHT, 0.0], progress=False)
    return traj, hop_metrics(traj)


def hop_sweep(ks, thrusts, duration=3.0):
    """`hop_metrics` for a grid of k and thrust: a dict of arrays of shape (len(ks), len(thrusts))."""
    plant = hopping_leg()
    runs = [[run_hop(k, thrust, duration=duration, plant=plant)[1] for thrust in thrusts] for k in ks]
    return {name: np.array([[m[name] for m in row] for row in runs]) for name in runs[0][0]}


def run_force_control(controller, duration=1.0, control_rate=1000.0, plant=None, model=None):
    """Run a ground-force controller on the clamped leg (foot resting on the ground)."""
    plant = clamped_leg() if plant is None else plant
    return simulate(plant, controller, duration, model=model, control_rate=control_rate, progress=False)


def standing_start(k):
    """q0 of the free leg standing on its foot, 4 cm less compressed than its sag under a spring k."""
    p = standing_leg().params
    leg_length = -p.hip_mass * G / k + 0.04
    return [p.touchdown_height + leg_length, leg_length]


def apparent_impedance(traj, settle=0.05):
    """Stiffness and damping the leg shows while the hip bounces on it, from the motion alone.

    Fits the recorded leg length after `settle` seconds with a discrete second-order model
    x[n+1] = a1 x[n] + a2 x[n-1] + c, and reads a mass-spring-damper carrying the hip's mass
    from it. Returns a dict: `rest` (leg length it settles at, m), `static_stiffness` (hip
    weight / sag, N/m), `dynamic_stiffness` (hip mass × natural frequency², N/m), `damping`
    (N·s/m). Needs a run of the free monopod standing on its foot.
    """
    p = traj.plant.params
    x = traj.q[traj.t >= settle, -1]
    period = 1.0 / traj.control_rate
    A = np.column_stack([x[1:-1], x[:-2], np.ones(len(x) - 2)])
    (a1, a2, c), *_ = np.linalg.lstsq(A, x[2:], rcond=None)
    s1, s2 = np.log(np.roots([1.0, -a1, -a2]).astype(complex)) / period  # z = exp(s T)
    rest = c / (1.0 - a1 - a2)
    return dict(rest=float(rest),
                static_stiffness=float(p.hip_mass * G / -rest) if rest < 0 else float("nan"),
                dynamic_stiffness=float(p.hip_mass * (s1 * s2).real),   # omega_n^2 = s1 s2
                damping=float(-p.hip_mass * (s1 + s2).real))            # 2 zeta omega_n = -(s1 + s2)


def sensor_spring_damper(k, b):
    """A leg spring-damper on the leg's velocity *sensor*: u = -k leg_length - b leg_velocity (a demo;
    exercise 3 estimates the velocity from the lengths instead)."""
    return lambda state, model: np.array([-k * state.leg_length - b * state.leg_velocity])


def run_impedance(controller, k, control_rate=500.0, duration=1.5, ground_stiffness=None):
    """Run a leg controller on the frictionless standing leg, from `standing_start(k)` (on a ground
    of `ground_stiffness` N/m instead of the leg's 10 000 N/m, if given)."""
    plant = standing_leg() if ground_stiffness is None else boom_leg(ground_stiffness=ground_stiffness)
    return simulate(plant, controller, duration, q0=standing_start(k), control_rate=control_rate, progress=False)


def damping_shown(k=K, b=B, control_rate=500.0, ground_stiffness=None):
    """The damping (N·s/m) the standing leg shows under `sensor_spring_damper(k, b)`."""
    run = run_impedance(sensor_spring_damper(k, b), k, control_rate, ground_stiffness=ground_stiffness)
    return apparent_impedance(run)["damping"]


def settling_report(traj, f_d, band=0.02):
    """One line on a force run: when the ground force stays within ±band of f_d, and its peak."""
    force = -traj.F[:, 0]
    outside = np.flatnonzero(np.abs(force - f_d) > band * f_d)
    if len(outside) == 0:
        settled = "is within the band from the start"
    elif outside[-1] == len(force) - 1:
        settled = f"is still outside ±{100 * band:g} % at the end of the run"
    else:
        settled = f"stays within ±{100 * band:g} % of f_d from t = {traj.t[outside[-1] + 1]:.3f} s on"
    peak = force[traj.t >= 0.01].max()  # after the foot has settled onto the ground
    return (f"f_d = {f_d:.2f} N: the ground force {settled}; peak after 10 ms {peak:.2f} N "
            f"({100 * (peak / f_d - 1):+.1f} % of f_d)")


# --- grading checks ------------------------------------------------------------------------------
# Each graded cell calls one of these: without `rng` the visible self-check (fixed numbers, no
# answer keys), with `rng` the hidden test (random inputs, reference answers from course_lib.keys).
NAN = float("nan")
REFUSED = ("is (or calls) the course's own implementation ({what}): this exercise asks you to write "
           "it yourself, so it earns no points.")


def _keys():
    """The reference answers (course_lib.keys.monopod); only the hidden tests need them."""
    from .keys import monopod as keys
    return keys


def _references():
    """The course's implementations that must not be handed in as answers."""
    found = [PassiveHopper, passive_controller, sensor_spring_damper]
    try:
        keys = _keys()
    except ImportError:   # the student release has no keys: nothing there to borrow
        return found
    return found + [keys.hop_phase, keys.passive_leg_force, keys.hopper, keys.GroundForcePI, keys.MeasuredForcePI,
                    keys.LegImpedance, keys.ground_force_pi_outputs, keys.measured_force_pi_outputs,
                    keys.leg_impedance_outputs]


def _code_names(code):
    names, stack = set(), [code]
    while stack:
        c = stack.pop()
        names.update(c.co_names)
        names.update(c.co_freevars)
        stack.extend(x for x in c.co_consts if hasattr(x, "co_names"))
    return names


def _borrowed(answer, references=None):
    """The course implementation `answer` is, subclasses or calls (by identity), else None.

    Follows the answer's own code: a class's methods, a function's closure and the global
    names its code uses (attributes of modules it names too), and the student's helpers
    defined next to it. A function of the student's own that merely has a library name
    (`def hop_phase(...)` in the notebook) is not the library's, so it is not refused.
    """
    references = _references() if references is None else references
    ids = {id(r): r for r in references}
    for r in list(references):
        if isinstance(r, type):
            ids.update({id(v): r for v in vars(r).values() if isinstance(v, FunctionType)})
    home = getattr(answer, "__globals__", None)
    if isinstance(answer, type):
        home = next((getattr(v, "__globals__", None) for v in vars(answer).values() if isinstance(v, FunctionType)),
                    None)
    seen, stack = set(), [answer]
    while stack:
        obj = stack.pop()
        if id(obj) in ids:
            return ids[id(obj)]
        if id(obj) in seen:
            continue
        seen.add(id(obj))
        if isinstance(obj, type):
            for cls in obj.__mro__[:-1]:
                if id(cls) in ids:
                    return ids[id(cls)]
                stack.extend(getattr(v, "__func__", v) for v in vars(cls).values())
            continue
        if isinstance(obj, MethodType):
            stack.append(obj.__func__)
            continue
        if hasattr(obj, "func") and callable(getattr(obj, "func")):   # functools.partial
            stack.append(obj.func)
        if not isinstance(obj, FunctionType):
            if callable(obj) and not isinstance(obj, (ModuleType, type)) and type(obj).__module__ == "__main__":
                stack.append(type(obj))   # an instance of a student's class
            continue
        if obj.__globals__ is not home and obj is not answer:
            continue   # a library function: compared by identity above, not followed
        for cell in obj.__closure__ or ():
            try:
                stack.append(cell.cell_contents)
            except ValueError:
                pass
        names = _code_names(obj.__code__)
        for name in names:
            value = obj.__globals__.get(name)
            if isinstance(value, ModuleType):
                stack.extend(getattr(value, attr) for attr in names if hasattr(value, attr))
            elif value is not None:
                stack.append(value)
    return None


def _refuse(answer, name):
    found = _borrowed(answer)
    if found is not None:
        _checks._finish()
        raise _checks.CheckFailed(f"{name} " + REFUSED.format(what=f"{found.__module__}.{found.__qualname__}"))


def _between(name, value, low, high, unit="", hint=""):
    """`value` is one finite number with low <= value <= high; else AssertionError naming both."""
    unit, hint = (f" {unit}" if unit else ""), (f" Hint: {hint}" if hint else "")
    try:
        array = None if value is None or isinstance(value, (str, bytes, dict)) else np.asarray(value, dtype=float)
        number = float(array.reshape(())) if array is not None and array.size == 1 else None
    except (TypeError, ValueError):
        number = None
    _checks._finish()
    if number is None:
        raise _checks.CheckFailed(f"{name}: expected one number between {low:g} and {high:g}{unit}, got "
                             f"{_checks._a(type(value).__name__)} ({value!r:.60}).{hint}")
    if not (math.isfinite(number) and low <= number <= high):
        raise _checks.CheckFailed(f"{name}: expected a value between {low:g} and {high:g}{unit}, got {number:.6g}.{hint}")
    return number


def _scalar(out):
    """The one force a controller (or law) returned: np.array([u]), [u], u or (u, log)."""
    if isinstance(out, tuple) and len(out) == 2 and isinstance(out[1], dict):
        out = out[0]
    try:
        array = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        return out
    return array.reshape(1) if array.size == 1 else array


def _simulated(label, function, *args, name="your code", **kwargs):
    """Run a simulation of the student's controller (`name`); its failures become a failed check,
    an unanswered stub the course's message for it."""
    try:
        return function(*args, **kwargs)
    except SimulationError as error:
        _checks._finish()
        if isinstance(error.__cause__, NotImplementedError):
            raise _checks.CheckFailed(f"{name}() still raises NotImplementedError. Hint: replace the line "
                                 "`raise NotImplementedError()` with your answer.") from None
        raise _checks.CheckFailed(f"{label}: the simulation stopped. {error}") from None


def _complain(message):
    """A wrong answer of the visible self-check of a partly scored cell: an error for the
    student, only a printed note while nbgrader autogrades (the hidden test scores then)."""
    if _checks.nbgrader_mode() == "autograde":
        print("Self-check: " + message)
    else:
        raise _checks.CheckFailed(message)


def _leg_state(t, leg_length, in_contact=None, leg_velocity=NAN, ground_force=NAN):
    """A controller's state for a direct call: what the law may read; the rest NaN. With a
    `ground_force`, F = [-ground_force] (the force on the ground, world frame) and in_contact
    follows it."""
    if in_contact is None:
        in_contact = bool(ground_force > 0) if not math.isnan(ground_force) else True
    return SimpleNamespace(t=t, q=np.array([leg_length]), dq=np.array([NAN]), x=np.array([NAN]), dx=np.array([NAN]),
                           F=np.array([-ground_force]), in_contact=in_contact, leg_length=float(leg_length),
                           leg_velocity=leg_velocity, ground_force=float(ground_force), hip_height=NAN)


# Exercise 1 (a) --------------------------------------------------------------------------------
# The situations the table of section 2 states outright (visible self-check).
PHASE_EXAMPLES = [((False, -0.5), "flight"), ((False, 0.5), "flight"), ((True, -0.5), "compression"),
                  ((True, 0.5), "thrust"), ((True, 0.0), "thrust")]


def _situation(in_contact, leg_velocity):
    return f"hop_phase(in_contact={in_contact}, leg_velocity={leg_velocity:+.3f})"


def check_hop_phase(hop_phase, rng=None, points=1.0):
    """`hop_phase(in_contact, leg_velocity)` names the phase as the table does.

    Without `rng`: the table's own cases (flight both ways, compression, thrust, and
    leg_velocity = 0 counts as thrust); wrong ones fail (printed only under autograde).
    With `rng`: 15 random situations, returns `points` times the share labelled right.
    Labels compare with `checks.normalize` ("Flight" is "flight") in both."""
    _checks._finish()
    _refuse(hop_phase, "hop_phase")
    if rng is None:
        problems = []
        for args, label in PHASE_EXAMPLES:
            got = _checks.call(hop_phase, *args, name="hop_phase")
            if not isinstance(got, str) or _checks.normalize(got) not in PHASES:
                problems.append(f"{_situation(*args)} gave {got!r:.40}, not one of {', '.join(map(repr, PHASES))}")
            elif _checks.normalize(got) != label:
                problems.append(f"{_situation(*args)} gave {got!r}, the table says {label!r}")
        _checks._finish()
        if problems:
            _complain("; ".join(problems) + ". Hint: flight whenever the foot is off the ground; on the ground, "
                      "compression while leg_velocity < 0 and thrust while leg_velocity >= 0.")
        else:
            print(f"The {len(PHASE_EXAMPLES)} situations the table states get their phases; the hidden test "
                  "asks for 15 random ones.")
        return None
    keys = _keys()
    situations = ([(False, float(v)) for v in rng.uniform(-2.0, 2.0, 5)]
                  + [(True, -float(v)) for v in rng.uniform(0.01, 2.0, 5)]
                  + [(True, float(v)) for v in rng.uniform(0.01, 2.0, 4)] + [(True, 0.0)])
    names = [_situation(*s) for s in situations]
    key = {name: keys.hop_phase(*s) for name, s in zip(names, situations)}
    answers = {name: _checks.call(hop_phase, *s, name="hop_phase") for name, s in zip(names, situations)}
    return _checks.check_labels(answers, key, PHASES, points=points, what="situation")


# Exercise 1 (b) --------------------------------------------------------------------------------
# (state, k, thrust, expected u): the lesson's spring in each phase (visible self-check)
PASSIVE_EXAMPLES = [((False, 0.03, 0.2), 120.0, 0.04, -3.6), ((True, -0.1, -0.3), 120.0, 0.04, 12.0),
                    ((True, -0.1, 0.3), 120.0, 0.04, 16.8)]


def check_passive_leg_force(passive_leg_force, rng=None):
    """`passive_leg_force(state, k, thrust)` is the law u = -k (leg_length - neutral), called directly
    in each phase; with `rng` also a hopper built from it hops as high as the reference one."""
    _checks._finish()
    _refuse(passive_leg_force, "passive_leg_force")
    if rng is None:
        cases = PASSIVE_EXAMPLES
    else:
        keys = _keys()
        k, thrust = float(rng.uniform(100.0, 170.0)), float(rng.uniform(0.02, 0.05))
        cases = []
        for n in range(12):   # every phase, both signs in flight, touchdown while lengthening
            in_contact, sign = (False, True, True)[n % 3], (-1.0) ** (n // 3)
            leg = (in_contact, float(rng.uniform(-0.15, 0.05)), sign * float(rng.uniform(0.05, 1.5)))
            cases.append((leg, k, thrust, keys.passive_leg_force(SimpleNamespace(
                in_contact=leg[0], leg_length=leg[1], leg_velocity=leg[2]), k, thrust)))
    for (in_contact, leg_length, leg_velocity), k, thrust, expected in cases:
        state = SimpleNamespace(t=0.0, in_contact=in_contact, leg_length=leg_length, leg_velocity=leg_velocity)
        got = _checks.call(passive_leg_force, state, k, thrust, name="passive_leg_force")
        _checks.check_array(
            f"passive_leg_force(state with in_contact={in_contact}, leg_length={leg_length:.4f} m, "
            f"leg_velocity={leg_velocity:+.3f} m/s; k={k:.2f} N/m, thrust={thrust:.4f} m)", got, expected,
            rtol=1e-6, atol=1e-9, hint="u = -k (leg_length - neutral); neutral is thrust only in the thrust "
                                       "phase (foot on the ground, leg lengthening), else 0.")
    if rng is None:
        return
    def mine(state, model):
        return np.array([float(passive_leg_force(state, k, thrust))])
    label = f"your hopper (k = {k:.2f} N/m, thrust = {thrust:.4f} m)"
    apex = _simulated(label, run_hop, controller=mine, name="passive_leg_force")[1]["apex"]
    reference = run_hop(controller=keys.hopper(k, thrust))[1]["apex"]
    _checks.check_array(f"apex hip height of {label}, m", apex, reference, rtol=0.0, atol=0.01,
                        hint="it should hop like the reference hopper of section 2.")


# Exercise 1 (c) and (d) ------------------------------------------------------------------------
def check_thrust_for_apex(thrust_for_apex, rng=None):
    """The course's hopper with `thrust_for_apex(apex, k)` reaches `apex` within 1 cm
    (apex 0.45 m, k = 120 N/m; with `rng` two random k in 120-180 N/m, apex in 0.42-0.50 m)."""
    _checks._finish()
    cases = [(120.0, 0.45)] if rng is None else \
        [(float(rng.uniform(120.0, 180.0)), float(rng.uniform(0.42, 0.50))) for _ in range(2)]
    for k, apex in cases:
        where = f"thrust_for_apex({apex:.3f}, {k:.1f})"
        thrust = _between(where, _checks.call(thrust_for_apex, apex, k, name="thrust_for_apex"), 0.0, 0.2, "m",
                          hint="a thrust is a few centimetres, and the leg's stroke is 0.2 m.")
        reached = run_hop(k, thrust)[1]["apex"]
        _checks.check_array(f"apex with k = {k:.1f} N/m and your thrust of {thrust:.4f} m (wanted {apex:.3f} m), m",
                            reached, apex, rtol=0.0, atol=0.01,
                            hint="search the thrust with monopod.run_hop until the apex is within 1 cm.")
        print(f"{where} = {thrust:.4f} m: the hopper reaches {reached:.3f} m")


def check_soft_hop(soft_hop, rng=None):
    """The course's hopper with `soft_hop(bound)` = (k, thrust) still hops (flight share >= 0.05)
    and lands with at most `bound` N (30 N; with `rng` a random bound in 26-34 N)."""
    _checks._finish()
    bound = 30.0 if rng is None else float(rng.uniform(26.0, 34.0))
    answer = _checks.call(soft_hop, bound, name="soft_hop")
    if not (isinstance(answer, (tuple, list, np.ndarray)) and len(answer) == 2):
        _checks._finish()
        raise _checks.CheckFailed(f"soft_hop({bound:.2f}) should return two numbers (k, thrust), got "
                             f"{_checks._a(type(answer).__name__)}.")
    k = _between(f"the k of soft_hop({bound:.2f})", answer[0], 20.0, 400.0, "N/m")
    thrust = _between(f"the thrust of soft_hop({bound:.2f})", answer[1], 0.0, 0.2, "m")
    metrics = run_hop(k, thrust)[1]
    where = f"with k = {k:.1f} N/m, thrust = {thrust:.4f} m (bound {bound:.2f} N)"
    _between(f"flight share {where}", metrics["flight_share"], 0.05, 1.0,
             hint="the robot must still leave the ground: a little more thrust.")
    _between(f"peak landing force {where}", metrics["landing_force"], 0.0, bound, "N",
             hint="soft landings need a soft leg and just enough thrust to leave the ground.")
    print(f"hops with a landing force of {metrics['landing_force']:.1f} N (bound {bound:.1f} N), "
          f"flight share {metrics['flight_share']:.2f}")


# Exercise 2 (a) --------------------------------------------------------------------------------
# The visible direct call: f_d = 6 N, K_p = 0.5, K_i = 50 1/s, k = 120 N/m, period 2 ms, a model
# whose foot is 0.12 kg (the robot's is 0.1 kg), and these leg lengths (m) -> leg forces (N).
PI_EXAMPLE = dict(f_d=6.0, K_p=0.5, K_i=50.0, k=120.0, period=0.002, foot_mass=0.12)
PI_EXAMPLE_LENGTHS = [0.0, -0.01, -0.02, -0.025, -0.03]
PI_EXAMPLE_FORCES = [2.89368, 2.119752, 3.8570208, 3.92496432, 4.52077613]
PI_EXAMPLE_FORCES_LATE = [2.4114, 2.28798, 3.67083, 4.012887, 4.4970555]   # the integral updated after its use
PI_FOOT_HINT = "the foot weight is the model's: model.params.foot_mass * G, not the real robot's"
PI_PERIOD_HINT = "the integral grows by e * self.period, not by e * 1 ms"
PI_SIGN_HINT = "the error is e = f_d - estimate (f_d minus the estimate)"
PI_EXAMPLE_MISTAKES = {PI_FOOT_HINT: [3.0114, 2.18646, 3.962184, 4.0200036, 4.6309934],   # what they give
                       PI_PERIOD_HINT: [2.65254, 1.974783, 3.5960623, 3.7167596, 4.281713],
                       PI_SIGN_HINT: [-2.89368, -3.192168, -2.8229088, -3.0428501, -3.2793857]}


def _pi_label(name, f_d, K_p, K_i, k, period, foot_mass):
    return (f"{name}(f_d={f_d:.4g}, K_p={K_p:.4g}, K_i={K_i:.4g}, k={k:.4g}, period={period:g}) "
            f"with a model foot mass of {foot_mass:.4g} kg")


def _pi_mistake(got, lengths, keys, params, foot_mass):
    """A hint naming a typical mistake whose outputs these are, else ''."""
    f_d, K_p, K_i, k, period = params
    variants = [
        ((f_d, K_p, K_i, k, period, LEG_FOOT_MASS), PI_FOOT_HINT),
        ((f_d, K_p, K_i, k, 0.001, foot_mass), PI_PERIOD_HINT),
        ((f_d, 0.5, 50.0, k, period, foot_mass), "use the gains self.K_p and self.K_i"),
        ((f_d, K_p, K_i, 120.0, period, foot_mass), "use the spring constant self.k"),
    ]
    for (a, b, c, d, e, m), hint in variants:
        for order in (True, False):
            if np.allclose(got, keys.ground_force_pi_outputs(lengths, m, a, b, c, d, e, order), rtol=1e-6, atol=1e-9):
                return hint
    flipped = [keys.ground_force_pi_outputs(lengths, foot_mass, f_d, -K_p, -K_i, k, period, o) for o in (True, False)]
    if any(np.allclose(got, f, rtol=1e-6, atol=1e-9) for f in flipped):
        return PI_SIGN_HINT
    return ""


LEG_FOOT_MASS = boom_leg().params.foot_mass


def check_ground_force_pi(GroundForcePI, rng=None):
    """The PI loop of exercise 2 (a). Called directly with a sequence of leg lengths (NaN velocities and
    force readings), a model whose foot mass is not the robot's and a period other than 1 ms: alone,
    then in turn with a second controller, then after reset(), against the law (either order of the
    integral's update). With `rng` the gains, k, f_d, period, model and lengths are random. Then run on
    the clamped leg: the steady ground force within 2 % of f_d (6 N at 1 kHz; with `rng` random f_d at
    1 kHz and 500 Hz)."""
    _checks._finish()
    _refuse(GroundForcePI, "GroundForcePI")
    first, second, foot_mass, keys, closed = _pi_cases(
        rng, [(x, NAN) for x in PI_EXAMPLE_LENGTHS], (PI_EXAMPLE_FORCES, PI_EXAMPLE_FORCES_LATE),
        lambda rng: [(float(x), NAN) for x in rng.uniform(-0.06, 0.01, 10)],
        lambda keys, steps, foot_mass, params, update_first: keys.ground_force_pi_outputs(
            [x for x, _ in steps], foot_mass, *params, update_first=update_first))
    model = clamped_leg().internal_model(foot_mass=foot_mass)
    law = SimpleNamespace(name="GroundForcePI", foot_mass=foot_mass,
                          mistake=lambda values, steps, params: (
                              _pi_mistake(values, [x for x, _ in steps], keys, params, foot_mass) if keys is not None
                              else _listed_mistake(values, PI_EXAMPLE_MISTAKES)),
                          hint="estimate = k (neutral - leg_length) + model.params.foot_mass * G with the neutral of "
                               "the previous call, e = f_d - estimate, I += e * period, neutral = (K_p e + K_i I) / k, "
                               "u = k (neutral - leg_length)",
                          shape_hint="return np.array([u]); state.leg_velocity, state.F and state.ground_force are NaN "
                                     "in this test: the law reads state.leg_length only.")
    _pi_direct_calls(GroundForcePI, law, model, first, second)
    _pi_closed_loops(GroundForcePI, "GroundForcePI", closed,
                     hint="e = f_d - estimate, estimate = k (neutral - leg_length) + foot weight, and the "
                          "integral grows by e * period.")


def _pi_closed_loops(controller_class, name, closed, hint):
    """The class's loop on the clamped leg, f_d and control rate as in `closed`: steady force within 2 %."""
    for f_d, rate in closed:
        label = (f"{name}(f_d={f_d:.3f}, K_p=0.5, K_i=50, k=120, period={1 / rate:g}) on the clamped leg "
                 f"at {rate:.0f} Hz")
        controller = _checks.call(controller_class, f_d, 0.5, 50.0, 120.0, 1.0 / rate, name=name)
        run = _simulated(label, run_force_control, controller, 1.0, rate, name=name)
        _checks.check_array(f"steady ground force of {label}, N", -run.steady("F")[0], f_d, rtol=0.02, hint=hint)


def _pi_cases(rng, example_steps, example_outputs, draw_steps, law_outputs):
    """The cases of a PI loop's check: (first, second, foot_mass, keys, closed).

    `first` and `second` are the direct calls' (params, steps [(leg_length, ground_force)], outputs of
    the law, the integral updated before and after its use), `closed` the closed loops' (f_d, rate).
    Without `rng` (the visible self-check, no keys): PI_EXAMPLE's parameters and model with
    `example_steps` and `example_outputs`, twice (twins, so the same numbers are expected), and 6 N at
    1 kHz. With `rng`: a model 25-60 % heavier in the foot than the robot, two random direct calls
    (`draw_steps(rng)` their steps, `law_outputs(keys, steps, foot_mass, params, update_first)` what
    the law commands) and random f_d at 1 kHz and 500 Hz."""
    if rng is None:
        p = PI_EXAMPLE
        first = ((p["f_d"], p["K_p"], p["K_i"], p["k"], p["period"]), example_steps,
                 [np.asarray(outputs) for outputs in example_outputs])
        return first, first, p["foot_mass"], None, [(6.0, 1000.0)]
    keys = _keys()
    foot_mass = LEG_FOOT_MASS * float(rng.uniform(1.25, 1.6))
    runs = []
    for _ in range(2):
        params = _pi_parameters(rng)
        steps = draw_steps(rng)
        runs.append((params, steps, [law_outputs(keys, steps, foot_mass, params, o) for o in (True, False)]))
    closed = [(float(rng.uniform(3.0, 9.0)), 1000.0), (float(rng.uniform(3.0, 9.0)), 500.0)]
    return runs[0], runs[1], foot_mass, keys, closed


def _pi_parameters(rng):
    """Random (f_d, K_p, K_i, k, period) of a direct call: periods other than 1 ms."""
    return (float(rng.uniform(3.0, 9.0)), float(rng.uniform(0.2, 0.9)), float(rng.uniform(20.0, 300.0)),
            float(rng.uniform(80.0, 200.0)), float(rng.choice([0.002, 0.004, 0.005])))


def _listed_mistake(values, mistakes):
    """The hint of the visible example's typical mistake these outputs are, else ''."""
    return next((h for h, forces in mistakes.items() if np.allclose(values, forces[:len(values)], rtol=1e-6)), "")


def _pi_direct_calls(cls, law, model, first, second):
    """A PI class called directly: alone, in turn with a second controller, and after reset().
    `first`, `second`: (params, steps [(leg_length, ground_force)], candidate outputs)."""
    _pi_feed(cls, law, model, [(None, *first)], "")
    one, two = _pi_new(cls, law.name, first[0]), _pi_new(cls, law.name, second[0])
    _pi_feed(cls, law, model, [(one, *first), (two, *second)], "interleaved")
    _checks.call(one.reset, name=f"{law.name}.reset")
    _pi_feed(cls, law, model, [(one, *first)], "reset")


def _pi_new(cls, name, params):
    controller = _checks.call(cls, *params, name=name)
    if not callable(getattr(controller, "reset", None)):
        _checks._finish()
        raise _checks.CheckFailed(f"{name} has no reset() method: simulate() calls it before every run.")
    _checks.call(controller.reset, name=f"{name}.reset")
    return controller


def _pi_feed(cls, law, model, runs, how):
    """Feed each (controller, params, steps, candidate outputs) its steps, the controllers taking
    turns; compare every output with the law. `how`: "" (alone), "interleaved" or "reset"."""
    runs = [(_pi_new(cls, law.name, params) if c is None else c, params, steps, candidates)
            for c, params, steps, candidates in runs]
    outputs = [[] for _ in runs]
    for n in range(max(len(steps) for _, _, steps, _ in runs)):
        for out, (controller, params, steps, _) in zip(outputs, runs):
            if n < len(steps):
                state = _leg_state(n * params[4], steps[n][0], ground_force=steps[n][1])
                out.append(_scalar(_checks.call(controller, state, model, name=f"your {law.name}")))
    for out, (_, params, steps, candidates) in zip(outputs, runs):
        _pi_compare(out, candidates, steps, params, law, how)


def _pi_compare(got, candidates, steps, params, law, how):
    label = _pi_label(law.name, *params, law.foot_mass) + {
        "": "", "interleaved": ", called in turn with a second controller", "reset": ", after reset()"}[how]
    for n, value in enumerate(got):   # numbers of the right shape first
        _checks.check_array(f"{label}: call {n + 1}", value, [candidates[0][n]], rtol=1e9, atol=1e9,
                            hint=law.shape_hint)
    values = np.array([float(np.ravel(v)[0]) for v in got])
    if any(np.allclose(values, c, rtol=1e-6, atol=1e-9) for c in candidates):
        return
    n = next(n for n in range(len(values))
             if not any(np.isclose(values[n], c[n], rtol=1e-6, atol=1e-9) for c in candidates))
    if how == "interleaved":
        hint = ("alone it gave the law's forces, but not in turn with a second controller: keep the neutral and "
                "the integral on the instance (self.neutral, self.integral), not in the class or the module")
    elif how == "reset":
        hint = "reset() must set the neutral and the integral back to 0"
    else:
        hint = law.mistake(values, steps, params) or law.hint
    measured = not math.isnan(steps[0][1])
    now = f"leg_length = {steps[n][0]:.5f} m" + (f", ground_force = {steps[n][1]:.4f} N" if measured else "")
    history = f"the leg lengths from reset: {[round(x, 5) for x, _ in steps[:n + 1]]}" + (
        f" m, the ground forces {[round(f, 4) for _, f in steps[:n + 1]]} N" if measured else "")
    _checks._finish()
    raise _checks.CheckFailed(f"{label}: call {n + 1} with {now} ({history}) returned u = {values[n]:.6g} N, expected "
                         f"{candidates[0][n]:.6g} N. Hint: {hint}.")


# Exercise 2 (b) --------------------------------------------------------------------------------
# The same law closed on the measured ground force. The visible direct call: PI_EXAMPLE's gains,
# period and model, PI_EXAMPLE_LENGTHS, and these ground forces (N): the foot landing, then pressing.
MEASURED_EXAMPLE_GROUND_FORCES = [0.0, 0.0, 3.0, 5.5, 6.4]
MEASURED_EXAMPLE_FORCES = [3.6, 5.4, 5.4, 4.8, 4.91]
MEASURED_EXAMPLE_FORCES_LATE = [3.0, 4.8, 5.1, 4.75, 4.95]   # the integral updated after its use
MEASURED_ESTIMATE_HINT = ("this is the estimate loop of (a): here the error is e = f_d - state.ground_force, the "
                          "force the sensor measures, not k (neutral - leg_length) + foot weight")
MEASURED_FOOT_HINT = ("the sensor measures the whole ground force, the foot's weight included: e = f_d - "
                      "state.ground_force, with no foot weight added")
MEASURED_SIGN_HINT = ("state.F[0] is the force on the ground in the world frame, negative while the foot presses: "
                      "use state.ground_force (= -state.F[0])")
MEASURED_EXAMPLE_MISTAKES = {MEASURED_ESTIMATE_HINT: PI_EXAMPLE_FORCES,   # what they give
                             MEASURED_FOOT_HINT: [2.89368, 4.57596, 4.45824, 3.74052, 3.7328],
                             MEASURED_SIGN_HINT: [3.6, 5.4, 9.0, 12.0, 14.29],
                             PI_PERIOD_HINT: [3.3, 4.8, 4.65, 4.025, 4.155]}
LIFT = 8.0   # N, the upward pull on the foot that takes the ground away (more than the 6 N pressing it down)


def run_lifted(controller, lift=LIFT, duration=1.0, control_rate=1000.0):
    """A ground-force controller on the clamped leg while a hand pulls its foot up with `lift` N."""
    return simulate(clamped_leg(), controller, duration, control_rate=control_rate, external_force=[lift],
                    progress=False)


def _measured_mistake(values, steps, keys, params, foot_mass):
    """A hint naming a typical mistake of the measured-force loop whose outputs these are, else ''."""
    f_d, K_p, K_i, k, period = params
    lengths, forces = [x for x, _ in steps], np.array([f for _, f in steps])
    variants = [(keys.ground_force_pi_outputs, (lengths, foot_mass, *params), MEASURED_ESTIMATE_HINT),
                (keys.ground_force_pi_outputs, (lengths, LEG_FOOT_MASS, *params), MEASURED_ESTIMATE_HINT)]
    variants += [(keys.measured_force_pi_outputs, (lengths, forces + m * G, *params), MEASURED_FOOT_HINT)
                 for m in (foot_mass, LEG_FOOT_MASS)]
    variants += [(keys.measured_force_pi_outputs, (lengths, -forces, *params), MEASURED_SIGN_HINT),
                 (keys.measured_force_pi_outputs, (lengths, forces, f_d, -K_p, -K_i, k, period),
                  "the error is e = f_d - state.ground_force (f_d minus the measurement)"),
                 (keys.measured_force_pi_outputs, (lengths, forces, f_d, K_p, K_i, k, 0.001), PI_PERIOD_HINT),
                 (keys.measured_force_pi_outputs, (lengths, forces, f_d, 0.5, 50.0, k, period),
                  "use the gains self.K_p and self.K_i"),
                 (keys.measured_force_pi_outputs, (lengths, forces, f_d, K_p, K_i, 120.0, period),
                  "use the spring constant self.k")]
    for outputs, args, hint in variants:
        for order in (True, False):
            if np.allclose(values, outputs(*args, update_first=order), rtol=1e-6, atol=1e-9):
                return hint
    return ""


def _measured_steps(rng):
    """Random (leg_length, ground_force) calls: the foot in the air (0 N) for a few, then on the ground,
    with forces the estimate never gives."""
    forces = np.concatenate([np.zeros(int(rng.integers(2, 4))), rng.uniform(1.0, 12.0, 7)])
    return [(float(x), float(f)) for x, f in zip(rng.uniform(-0.06, 0.01, len(forces)), forces)]


def check_measured_force_pi(MeasuredForcePI, rng=None):
    """The PI loop of exercise 2 (b), closed on the measured `state.ground_force`. Called directly with a
    recorded sequence of leg lengths and ground forces (NaN velocities; F = -ground_force), a model whose
    foot mass is not the robot's and a period other than 1 ms: alone, in turn with a second controller and
    after reset(), against the law (either order of the integral's update). With `rng` the gains, k, f_d,
    period, model and the sequence are random. Then on the clamped leg: the steady ground force within 2 %
    of f_d (6 N at 1 kHz; with `rng` random f_d at 1 kHz and 500 Hz), and with the foot pulled up by
    LIFT = 8 N (f_d = 6 N, 1 kHz) back on the ground with f_d, where the estimate loop of (a) lets go."""
    _checks._finish()
    _refuse(MeasuredForcePI, "MeasuredForcePI")
    first, second, foot_mass, keys, closed = _pi_cases(
        rng, list(zip(PI_EXAMPLE_LENGTHS, MEASURED_EXAMPLE_GROUND_FORCES)),
        (MEASURED_EXAMPLE_FORCES, MEASURED_EXAMPLE_FORCES_LATE), _measured_steps,
        lambda keys, steps, foot_mass, params, update_first: keys.measured_force_pi_outputs(
            [x for x, _ in steps], [f for _, f in steps], *params, update_first=update_first))
    model = clamped_leg().internal_model(foot_mass=foot_mass)
    law = SimpleNamespace(name="MeasuredForcePI", foot_mass=foot_mass,
                          mistake=lambda values, steps, params: (
                              _measured_mistake(values, steps, keys, params, foot_mass) if keys is not None
                              else _listed_mistake(values, MEASURED_EXAMPLE_MISTAKES)),
                          hint="e = f_d - state.ground_force, I += e * period, neutral = (K_p e + K_i I) / k, "
                               "u = k (neutral - leg_length)",
                          shape_hint="return np.array([u]); state.leg_velocity is NaN in this test: the law reads "
                                     "state.ground_force and state.leg_length.")
    _pi_direct_calls(MeasuredForcePI, law, model, first, second)
    _pi_closed_loops(MeasuredForcePI, "MeasuredForcePI", closed,
                     hint="e = f_d - state.ground_force, and the integral grows by e * period.")
    label = (f"MeasuredForcePI(f_d=6, K_p=0.5, K_i=50, k=120, period=0.001) on the clamped leg with its foot "
             f"pulled up by {LIFT:g} N")
    controller = _checks.call(MeasuredForcePI, 6.0, 0.5, 50.0, 120.0, 0.001, name="MeasuredForcePI")
    run = _simulated(label, run_lifted, controller, name="MeasuredForcePI")
    _checks.check_array(f"steady ground force of {label}, N", -run.steady("F")[0], 6.0, rtol=0.02,
                        hint="the loop must read the measured force: an estimate from the spring says 6 N while "
                             "the foot hangs in the air.")
    print(f"{label}: back on the ground with {-run.steady('F')[0]:.3f} N")


# Exercise 2 (c) --------------------------------------------------------------------------------
def _settling(run, f_d):
    force, late, settled = -run.F[:, 0], run.t >= 0.05, run.t >= 0.01
    return float(force[late].min()), float(force[late].max()), float(force[settled].max())


def check_tuned_pi_gains(tuned_pi_gains, rng=None, loop=None):
    """Gains {"K_p", "K_i"} with which the loop settles within ±2 % of f_d by 0.05 s and overshoots at
    most 3 % after 10 ms. With `rng`: the course's reference loop, a random f_d in 3-9 N. Without:
    the form, and (printed only) how `loop`, the student's own GroundForcePI, does for f_d = 6 N."""
    _checks._finish()
    gains = _checks.call(tuned_pi_gains, name="tuned_pi_gains")
    if not isinstance(gains, dict) or not {"K_p", "K_i"} <= set(gains):
        _checks._finish()
        raise _checks.CheckFailed(f"tuned_pi_gains() should return a dict {{'K_p': ..., 'K_i': ...}}, got "
                             f"{gains!r:.80}.")
    K_p = _between("K_p", gains["K_p"], 0.0, 5.0)
    K_i = _between("K_i", gains["K_i"], 0.0, 5000.0, "1/s")
    if rng is None:
        if loop is not None:
            try:
                run = _simulated("your GroundForcePI", run_force_control, _checks.call(
                    loop, 6.0, K_p, K_i, name="GroundForcePI"), 0.5, name="GroundForcePI")
                print(f"your GroundForcePI with these gains: {settling_report(run, 6.0)}")
            except AssertionError as error:
                print(f"(your GroundForcePI could not be run with these gains: {error})")
        print("The hidden test runs the course's reference loop with your gains for a random f_d.")
        return
    f_d = float(rng.uniform(3.0, 9.0))
    run = _simulated(f"the reference loop with K_p = {K_p:g}, K_i = {K_i:g}", run_force_control,
                     _keys().GroundForcePI(f_d, K_p, K_i), 0.5)
    low, high, peak = _settling(run, f_d)
    where = f"for f_d = {f_d:.3f} N with K_p = {K_p:g}, K_i = {K_i:g} 1/s"
    _between(f"lowest ground force after 0.05 s {where}", low, 0.98 * f_d, 1.02 * f_d, "N", hint="too slow: more K_i.")
    _between(f"highest ground force after 0.05 s {where}", high, 0.98 * f_d, 1.02 * f_d, "N",
             hint="still ringing: less K_i, or K_p further below 1.")
    _between(f"peak ground force after 10 ms {where}", peak, 0.0, 1.03 * f_d, "N", hint="it overshoots: less K_i.")
    print(settling_report(run, f_d))


# Exercise 3 ------------------------------------------------------------------------------------
# The visible direct call: two spring-dampers called in turn, A (k = 120 N/m, b = 5 N·s/m, 2 ms) and
# B (k = 80 N/m, b = 3 N·s/m, 4 ms), then A again after reset(): (controller, leg_length, expected u).
IMPEDANCE_EXAMPLE = [("A", -0.05, 6.0), ("B", 0.01, -0.8), ("A", -0.051, 8.62), ("B", 0.012, -2.46),
                     ("A", -0.051, 6.12), ("reset A", -0.04, 4.8), ("A", -0.041, 7.42)]
IMPEDANCE_PARAMETERS = {"A": (120.0, 5.0, 0.002), "B": (80.0, 3.0, 0.004)}


def _impedance_controller(LegImpedance, k, b, period):
    controller = _checks.call(LegImpedance, k, b, period, name="LegImpedance")
    if not callable(getattr(controller, "reset", None)):
        _checks._finish()
        raise _checks.CheckFailed("LegImpedance has no reset() method: simulate() calls it before every run.")
    _checks.call(controller.reset, name="LegImpedance.reset")
    return controller


def check_leg_impedance(LegImpedance, rng=None):
    """(a) The law, called directly: two controllers called in turn on their own leg lengths (velocities
    NaN), one of them reset half-way, against u = -k leg_length - b (backward difference) at periods
    other than 1 ms, with the model of a robot whose foot mass differs."""
    _checks._finish()
    _refuse(LegImpedance, "LegImpedance")
    model = standing_leg().internal_model(foot_mass=1.3 * LEG_FOOT_MASS)
    if rng is None:
        parameters, script = IMPEDANCE_PARAMETERS, IMPEDANCE_EXAMPLE
    else:
        keys = _keys()
        parameters = {name: (float(rng.uniform(60.0, 200.0)), float(rng.uniform(1.0, 10.0)),
                             float(rng.choice([0.002, 0.004, 0.005]))) for name in "AB"}
        first, second, again = ([float(x) for x in rng.uniform(-0.15, 0.05, 6)] for _ in range(3))
        script = [step for pair in zip(first, second) for step in (("A", pair[0], None), ("B", pair[1], None))]
        script += [("reset A", again[0], None)] + [("A", x, None) for x in again[1:]]
    controllers = {name: _impedance_controller(LegImpedance, *p) for name, p in parameters.items()}
    history, was_reset = {"A": [], "B": []}, set()
    for n, (step, leg_length, expected) in enumerate(script):
        name = step.split()[-1]
        if step.startswith("reset"):
            _checks.call(controllers[name].reset, name="LegImpedance.reset")
            history[name] = []
            was_reset.add(name)
        history[name].append(leg_length)
        k, b, period = parameters[name]
        if expected is None:
            expected = float(keys.leg_impedance_outputs(history[name], k, b, period)[-1])
        got = _scalar(_checks.call(controllers[name], _leg_state(n * period, leg_length), model,
                                   name="your LegImpedance"))
        label = (f"LegImpedance(k={k:.4g}, b={b:.4g}, period={period:g}), called in turn with a second one"
                 + (", after reset()" if name in was_reset else "")
                 + f": u for the leg lengths {[round(x, 5) for x in history[name]]} m")
        _checks.check_array(label, got, [expected], rtol=1e-6, atol=1e-9,
                            hint=_impedance_hint(got, history[name], k, b, period))
    print("the direct calls give the spring-damper's forces")


def _impedance_hint(got, lengths, k, b, period):
    """What a wrong force most likely comes from (for the failure message)."""
    try:
        value = float(np.ravel(np.asarray(got, dtype=float))[0])
    except (TypeError, ValueError, IndexError):
        return "return np.array([u])."
    if not math.isfinite(value):
        return "state.leg_velocity is NaN in this test: estimate v from the leg lengths."
    L = lengths[-1]
    previous = lengths[-2] if len(lengths) > 1 else None
    v = 0.0 if previous is None else (L - previous) / period
    if previous is not None and math.isclose(value, -k * L - b * (L - previous) / 0.001, rel_tol=1e-6):
        return "divide by the controller's period (self.period), not by MuJoCo's 1 ms time step."
    if previous is not None and math.isclose(value, -k * L + b * v, rel_tol=1e-6):
        return "v = (leg_length - previous leg_length) / period: the current minus the previous one."
    if previous is not None and math.isclose(value, -k * L, rel_tol=1e-6, abs_tol=1e-9):
        return ("the damping term is missing: is the previous leg length overwritten before the difference, or "
                "is it shared between controllers (keep it on the instance)?")
    if previous is None:
        return "v = 0 at the first call (and after reset()), so u = -k leg_length."
    return ("v = (leg_length - previous leg_length) / period, 0 at the first call; each controller keeps its own "
            "previous leg length (self.), and reset() forgets it.")


def _impedance_run(LegImpedance, k, b, label):
    controller = _checks.call(LegImpedance, k, b, 1 / 500, name="LegImpedance")
    return apparent_impedance(_simulated(label, run_impedance, controller, k, 500.0, name="LegImpedance"))


def check_leg_stiffness(LegImpedance, rng=None):
    """(b) In simulation at 500 Hz with b = 0, the leg shows the commanded k within 5 %
    (k = 120 N/m; with `rng` random in 80-200 N/m)."""
    _checks._finish()
    _refuse(LegImpedance, "LegImpedance")
    k = 120.0 if rng is None else float(rng.uniform(80.0, 200.0))
    label = f"LegImpedance(k={k:.2f}, b=0, period=0.002) standing at 500 Hz"
    shown = _impedance_run(LegImpedance, k, 0.0, label)
    _checks.check_array(f"stiffness the leg of {label} shows, N/m", shown["static_stiffness"], k, rtol=0.05,
                        hint="u = -k * leg_length: the hip should sag by m g / k.")
    print(f"{label}: shows {shown['static_stiffness']:.1f} N/m")


def check_leg_damping(LegImpedance, rng=None):
    """(c) In simulation at 500 Hz, the leg shows the commanded b within 15 %
    (k = 120 N/m, b = 5 N·s/m; with `rng` k in 80-200 N/m, b in 3-8 N·s/m)."""
    _checks._finish()
    _refuse(LegImpedance, "LegImpedance")
    k, b = (120.0, 5.0) if rng is None else (float(rng.uniform(80.0, 200.0)), float(rng.uniform(3.0, 8.0)))
    label = f"LegImpedance(k={k:.2f}, b={b:.3f}, period=0.002) standing at 500 Hz"
    shown = _impedance_run(LegImpedance, k, b, label)
    _checks.check_array(f"damping the leg of {label} shows, N·s/m", shown["damping"], b, rtol=0.15,
                        hint="v by backward difference over the control period (here 2 ms), with the right sign.")
    print(f"{label}: shows {shown['damping']:.2f} N·s/m")
