"""Assignment 07, the monopod on a boom: its plants, the course's hopper, the runs and what they measure.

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
ends it): in a steady hop that gives the same phases.

Exercise 2's two force loops: (a) the lesson's, on the estimate k (neutral - leg_length) + foot weight,
which is the previous command plus the foot's weight and never senses the ground (with the foot pulled
off the ground it reads 6.000 N while the ground carries 0.000 N); (b) the same PI law on the measured
`state.ground_force`, which finds the ground again.

    hopping_leg()                          the free monopod with its friction
    passive_controller(k, thrust)          the course's hopper (a phase state machine), logs "phase"
    hop_metrics(traj)                      apex height, landing force, flight share
    run_hop(k, thrust, controller=None)    simulate and measure, in one call
    hop_sweep(ks, thrusts)                 those metrics for a grid of k and thrust
    clamped_leg(foot_mass=None)            the held-hip leg of exercise 2 (another foot for 2 (c))
    run_force_control(controller)          run a force controller on the clamped leg
    run_lifted(controller, lift=LIFT)      the same with the foot pulled up by a hand (8 N): no ground under it
    standing_leg(), standing_start(k)      the free leg without friction (exercise 3)
    sensor_spring_damper(k, b)             a spring-damper on the leg's velocity sensor (a demo)
    run_impedance(controller, k)           run a leg controller on it, standing on its foot
    damping_shown(k, b, rate, ground)      the damping that spring-damper shows (where the k T / 2 goes)
    apparent_impedance(traj)               stiffness and damping a run shows
    settling_report(traj, f_d)             one line on a force run
    legends_beside(live)                   a LivePlot's legends beside its panels, not on the data
"""

from __future__ import annotations

import numpy as np

from ..leg import boom_leg
from ..sim import simulate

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


HEAVY_FOOT_MASS = 0.2   # kg, the foot of exercise 2 (c): twice the robot's
TUNE_SETTLE_BY = 0.085  # s, exercise 2 (c): within ±2 % of f_d from then on
_clamped = {}


def clamped_leg(foot_mass=None):
    """The leg with its hip held at the height where the rest-length leg touches the ground; `foot_mass`
    (kg, default the robot's 0.1) gives it another foot (built once per mass)."""
    key = None if foot_mass is None else float(foot_mass)
    if key not in _clamped:
        _clamped[key] = boom_leg(hip="clamped") if key is None else boom_leg(hip="clamped", foot_mass=key)
    return _clamped[key]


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
    """`hop_metrics` for a grid of k and thrust: a dict of arrays of shape (len(ks), len(thrusts)).

    The notebook's sweep (4 stiffnesses, 6 thrusts, 3 s) is recorded (`course_lib.precomputed`, which
    tests/test_precomputed.py recomputes); any other sweep is simulated now."""
    from .. import precomputed
    return precomputed.recorded("monopod.hop_sweep", {"ks": ks, "thrusts": thrusts, "duration": duration},
                                lambda: compute_hop_sweep(ks, thrusts, duration))


def compute_hop_sweep(ks, thrusts, duration=3.0):
    """`hop_sweep`, simulated now: one run of `duration` s per pair."""
    plant = hopping_leg()
    runs = [[run_hop(k, thrust, duration=duration, plant=plant)[1] for thrust in thrusts] for k in ks]
    return {name: np.array([[m[name] for m in row] for row in runs]) for name in runs[0][0]}


def run_force_control(controller, duration=1.0, control_rate=1000.0, plant=None, model=None, foot_mass=None):
    """Run a ground-force controller on the clamped leg (foot resting on the ground); `foot_mass` (kg) gives
    the leg another foot (the controller's model then knows it, unless `model` says otherwise)."""
    plant = clamped_leg(foot_mass) if plant is None else plant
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


def legends_beside(live):
    """Move the legends of a `cl.LivePlot` (`live`) beside its panels, out of the data (where curves fill
    the axes, loc="best" still covers some), and redraw; returns `live`."""
    for ax in live.axes.values():
        if ax.get_legend() is not None:
            ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize="small")
    live.redraw()
    return live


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


LIFT = 8.0   # N, the upward pull on the foot that takes the ground away (more than the 6 N pressing it down)
LEG_FOOT_MASS = boom_leg().params.foot_mass   # kg, the robot's foot


def run_lifted(controller, lift=LIFT, duration=1.0, control_rate=1000.0):
    """A ground-force controller on the clamped leg while a hand pulls its foot up with `lift` N."""
    return simulate(clamped_leg(), controller, duration, control_rate=control_rate, external_force=[lift],
                    progress=False)
