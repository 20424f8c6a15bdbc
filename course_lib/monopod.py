"""Assignment 07, the monopod on a boom: its hopping controller, hop metrics, scenarios.

The leg is `course_lib.boom_leg()` (see leg.py). For hopping, the leg is given a
little passive friction (`HOPPING_LEG`, 2 N·s/m): without any loss the virtual
spring's thrust feeds energy in on every hop until the leg slams into the end of
its travel, and the hop height would be set by that end stop instead of by `k`
and `thrust`.

Phases of a hop, as the course's passive controller uses them:

    flight       foot off the ground (the lesson's `b_y == 0`): neutral = 0
    compression  foot on the ground, leg shortening (leg_velocity < 0): neutral = 0
    thrust       foot on the ground, leg lengthening: neutral = thrust

    leg force u = -k (leg_length - neutral)        (positive pushes the hip up)

Raising the neutral only while the leg extends makes the spring push harder on the
way up than it did on the way down, so every stance adds k * thrust * (stroke of the
extension) of energy to the hop.

    hopping_leg()                          the free monopod with its friction
    grading()                              True under nbgrader: the notebook skips slow demos
    passive_controller(k, thrust)          the reference hopper, logs "phase"
    hop_metrics(traj)                      apex height, landing force, flight share
    run_hop(k, thrust, controller=None)    simulate and measure, in one call
    hop_sweep(ks, thrusts)                 those metrics for a grid of k and thrust
    clamped_leg(), GroundForcePI           the held-hip leg and its force loop (exercise 2)
    run_force_control(controller)          run a force controller on the clamped leg
    standing_leg(), standing_start(k)      the free leg without friction (exercise 3)
    run_impedance(controller, k)           run a leg controller on it, standing on its foot
    apparent_impedance(traj)               stiffness and damping a run shows
    settling_report(traj, f_d), check_between(...)   messages and a check for the notebook's tests
"""

from __future__ import annotations

import os

import numpy as np

from .leg import boom_leg
from .sim import simulate

G = 9.81
K = 120.0           # N/m, the lesson's virtual leg spring
B = 5.0             # N·s/m, the lesson's leg damping (exercise 3)
F_D = 6.0           # N, the lesson's desired ground force (exercise 2)
THRUST = 0.04       # m, the default thrust (neutral offset during the thrust phase)
HOPPING_LEG = dict(leg_damping=2.0)
PHASES = ("flight", "compression", "thrust")  # logged as 0, 1, 2
DROP_HEIGHT = 0.45  # m, hip height the hops start from (foot 7.5 cm above the ground)


def grading():
    """True while nbgrader runs the notebook (autograde, validate): demos may skip their slow parts."""
    return bool(os.environ.get("NBGRADER_EXECUTION"))


def hopping_leg():
    """The free monopod on its boom, with the small leg friction the hopping exercises use."""
    return boom_leg(**HOPPING_LEG)


def clamped_leg():
    """The leg with its hip held at the height where the rest-length leg touches the ground."""
    return boom_leg(hip="clamped")


def standing_leg():
    """The free monopod with no leg friction: the damping a run shows is the controller's."""
    return boom_leg()


def hop_phase(in_contact, leg_velocity):
    """The phase of the hop: "flight", "compression" or "thrust" (see the module's docstring)."""
    if not in_contact:
        return "flight"
    return "compression" if leg_velocity < 0 else "thrust"


def passive_controller(k=K, thrust=THRUST):
    """The passive hopper: a virtual spring whose neutral is `thrust` in the thrust phase only."""
    def controller(state, model):
        phase = hop_phase(state.in_contact, state.leg_velocity)
        neutral = thrust if phase == "thrust" else 0.0
        return np.array([-k * (state.leg_length - neutral)]), {"phase": PHASES.index(phase)}
    return controller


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


class GroundForcePI:
    """PI control of the ground force through the neutral of the virtual leg spring (exercise 2).

    Every control period: estimate the ground force from the spring, f_hat = k (neutral - leg_length)
    + foot weight; error e = f_d - f_hat; neutral = (K_p e + K_i * integral of e) / k; push with
    u = k (neutral - leg_length). K_p is dimensionless, K_i in 1/s. Logs "estimate" (N).
    """

    def __init__(self, f_d=F_D, K_p=0.5, K_i=50.0, k=K, period=0.001):
        self.f_d, self.K_p, self.K_i, self.k, self.period = f_d, K_p, K_i, k, period
        self.reset()

    def reset(self):
        self.neutral, self.integral = 0.0, 0.0

    def __call__(self, state, model):
        foot_weight = model.params.foot_mass * G
        estimate = self.k * (self.neutral - state.leg_length) + foot_weight
        error = self.f_d - estimate
        self.integral += error * self.period
        self.neutral = (self.K_p * error + self.K_i * self.integral) / self.k
        return np.array([self.k * (self.neutral - state.leg_length)]), {"estimate": estimate}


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


def run_impedance(controller, k, control_rate=500.0, duration=1.5):
    """Run a leg controller on the frictionless standing leg, from `standing_start(k)`."""
    return simulate(standing_leg(), controller, duration, q0=standing_start(k),
                    control_rate=control_rate, progress=False)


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


# --- a grading check of the hidden tests: a number within bounds ------------------------------
_AssertionError, _float = AssertionError, float


def check_between(name, value, low, high, unit="", hint=""):
    """Hidden-test check: `value` is one finite number with low <= value <= high.

    Goes through `course_lib.checks.check_array` (plain floats, trusted references) and
    fails with "expected between ..., got ..., hint" for the student.
    """
    from . import checks
    unit = f" {unit}" if unit else ""
    try:
        checks.check_array(name, value, 0.5 * (low + high), rtol=0.0, atol=0.5 * (high - low))
    except _AssertionError as error:
        text = str(error)
        got = text.split("got ", 1)[1].split(" (largest", 1)[0].rstrip(".") if "got " in text else "no number"
        raise _AssertionError(f"{name}: expected a value between {low:g} and {high:g}{unit}, got {got}."
                              + (f" Hint: {hint}" if hint else "")) from None
