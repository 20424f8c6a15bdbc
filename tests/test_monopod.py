"""course_lib.monopod: the hopper's phases and energy, the hop metrics, the force loop, the impedance fit,
and the grading checks called directly with right and wrong answers."""

from types import SimpleNamespace

import numpy as np
import pytest

import course_lib as cl
from course_lib import monopod
from course_lib.keys import monopod as hidden

keys = hidden   # the reference answers, in the same grading package as the hidden checks

G = 9.81


def test_phases_of_a_hop():
    assert keys.hop_phase(False, -1.0) == keys.hop_phase(False, 1.0) == "flight"
    assert keys.hop_phase(True, -0.1) == "compression"
    assert keys.hop_phase(True, 0.1) == keys.hop_phase(True, 0.0) == "thrust"
    assert not hasattr(monopod, "hop_phase") and not hasattr(monopod, "GroundForcePI")
    assert not hasattr(monopod, "grading")


def test_the_course_hopper_keeps_its_phase_from_touchdown_to_lift_off():
    controller = monopod.passive_controller(k=120.0, thrust=0.04)
    controller.reset()
    # flight, touchdown while the leg still lengthens, shortening, turning, a jitter, lift-off
    steps = [(False, 0.02, 0.5, 0), (True, 0.0, 0.3, 1), (True, -0.05, -0.3, 1), (True, -0.1, 0.1, 2),
             (True, -0.09, -0.01, 2), (False, 0.0, 0.2, 0)]
    for in_contact, leg_length, leg_velocity, phase in steps:
        u, log = controller(SimpleNamespace(in_contact=in_contact, leg_length=leg_length,
                                            leg_velocity=leg_velocity), None)
        assert log["phase"] == phase
        assert u[0] == pytest.approx(-120.0 * (leg_length - (0.04 if phase == 2 else 0.0)))


def test_the_course_hopper_hops_like_the_memoryless_reference():
    for k, thrust in [(120.0, 0.04), (150.0, 0.03), (180.0, 0.05)]:
        course = monopod.run_hop(k, thrust)[1]["apex"]
        reference = monopod.run_hop(controller=keys.hopper(k, thrust))[1]["apex"]
        assert course == pytest.approx(reference, abs=0.005)


def test_thrust_keeps_it_hopping_and_more_thrust_hops_higher():
    touchdown = monopod.hopping_leg().params.touchdown_height
    apexes = [monopod.run_hop(120.0, thrust)[1]["apex"] for thrust in (0.0, 0.03, 0.05)]
    assert apexes[0] < touchdown < apexes[1] < apexes[2], apexes   # no thrust: it only bounces
    traj, metrics = monopod.run_hop(120.0, 0.04)
    assert 0.1 < metrics["flight_share"] < 0.6 and metrics["apex_spread"] < 0.005
    phases = set(traj.log["phase"][traj.t > 1.0])
    assert phases == {0, 1, 2}, "a steady hop goes through flight, compression and thrust"


def test_thrust_in_the_compression_phase_takes_energy_out():
    def wrong(state, model):
        phase = keys.hop_phase(state.in_contact, state.leg_velocity)
        return np.array([-120.0 * (state.leg_length - (0.04 if phase == "compression" else 0.0))])
    touchdown = monopod.hopping_leg().params.touchdown_height
    assert monopod.run_hop(controller=wrong)[1]["apex"] < touchdown < monopod.run_hop(120.0, 0.04)[1]["apex"]


def test_stiffer_legs_hop_higher_and_land_harder_for_the_same_thrust():
    sweep = monopod.hop_sweep([100.0, 180.0], [0.04])
    assert sweep["apex"][1, 0] > sweep["apex"][0, 0] + 0.05
    assert sweep["landing_force"][1, 0] > sweep["landing_force"][0, 0]


def test_landing_force_of_a_standing_robot_is_its_hip_weight():
    """Standing still on its spring, the leg carries the hip: m_hip g, no more."""
    plant = monopod.standing_leg()
    k = 120.0
    q0 = [plant.params.touchdown_height - 9.81 / k, -9.81 / k]
    traj = cl.simulate(plant, lambda s, m: np.array([-k * s.leg_length - 5.0 * s.leg_velocity]), 2.0, q0=q0)
    metrics = monopod.hop_metrics(traj)
    assert metrics["flight_share"] == 0.0
    assert metrics["landing_force"] == pytest.approx(plant.params.hip_mass * G, rel=0.02)
    with pytest.raises(ValueError, match="free monopod"):
        monopod.hop_metrics(cl.simulate(monopod.clamped_leg(), lambda s, m: [1.0], 0.1))


@pytest.mark.parametrize("f_d, rate", [(6.0, 1000.0), (3.5, 500.0), (9.0, 1000.0)])
def test_ground_force_pi_holds_the_desired_force_on_the_clamped_leg(f_d, rate):
    run = monopod.run_force_control(keys.GroundForcePI(f_d, 0.5, 50.0, period=1 / rate), 1.0, rate)
    assert -run.steady("F")[0] == pytest.approx(f_d, rel=0.01)
    assert run.steady("estimate") == pytest.approx(f_d, rel=1e-3)


def test_a_free_hip_cannot_hold_six_newtons():
    """On the free boom the steady ground force is the robot's weight, whatever the loop wants."""
    plant = monopod.standing_leg()
    q0 = [plant.params.touchdown_height - 0.05, -0.05]
    run = cl.simulate(plant, keys.GroundForcePI(6.0, 0.2, 5.0), 3.0, q0=q0, progress=False)
    mean_force = np.mean(-run.F[run.t > 1.0, 0])
    assert mean_force == pytest.approx(plant.params.total_mass * G, rel=0.05)


@pytest.mark.parametrize("k, b", [(120.0, 5.0), (80.0, 3.0), (200.0, 8.0)])
def test_apparent_impedance_recovers_a_spring_damper(k, b):
    period = 1 / 500

    class SpringDamper:
        previous = None

        def __call__(self, state, model):
            v = 0.0 if self.previous is None else (state.leg_length - self.previous) / period
            self.previous = state.leg_length
            return np.array([-k * state.leg_length - b * v])

    shown = monopod.apparent_impedance(monopod.run_impedance(SpringDamper(), k, 500.0))
    assert shown["static_stiffness"] == pytest.approx(k, rel=0.01)
    assert shown["dynamic_stiffness"] == pytest.approx(k, rel=0.1)
    assert shown["rest"] == pytest.approx(-G / k, rel=0.01)
    # the zero-order hold costs about k T / 2 of damping
    assert shown["damping"] == pytest.approx(b - k * period / 2, rel=0.08)


def test_settling_report_and_between_speak_to_students():
    run = monopod.run_force_control(keys.GroundForcePI(6.0, 0.5, 120.0), 0.5)
    report = monopod.settling_report(run, 6.0)
    assert "stays within ±2 % of f_d from t = 0.0" in report and "peak after 10 ms" in report
    assert monopod.between("x", 0.5, 0.0, 1.0) == 0.5
    assert monopod.between("x", np.float64(1.0), 0.0, 1.0) == 1.0   # the bounds are included
    with pytest.raises(AssertionError, match=r"landing force: expected a value between 0 and 30 N, got 42.*Hint: soft"):
        monopod.between("landing force", 42.0, 0.0, 30.0, "N", hint="soft")
    with pytest.raises(AssertionError, match="expected one number between 0 and 1, got a list"):
        monopod.between("x", [0.5, 0.5], 0.0, 1.0)
    with pytest.raises(AssertionError, match="got a NoneType"):
        monopod.between("x", None, 0.0, 1.0)
    with pytest.raises(AssertionError, match="got nan"):
        monopod.between("x", float("nan"), 0.0, 1.0)


def test_the_visible_examples_are_the_law():
    p = monopod.PI_EXAMPLE
    for update_first, forces in ((True, monopod.PI_EXAMPLE_FORCES), (False, monopod.PI_EXAMPLE_FORCES_LATE)):
        expected = keys.ground_force_pi_outputs(monopod.PI_EXAMPLE_LENGTHS, p["foot_mass"], p["f_d"], p["K_p"],
                                                p["K_i"], p["k"], p["period"], update_first)
        assert np.allclose(forces, expected, rtol=1e-7)
    for (state, k, thrust, u) in monopod.PASSIVE_EXAMPLES:
        in_contact, leg_length, leg_velocity = state
        assert keys.passive_leg_force(SimpleNamespace(in_contact=in_contact, leg_length=leg_length,
                                                      leg_velocity=leg_velocity), k, thrust) == pytest.approx(u)
    history = {"A": [], "B": []}
    for step, leg_length, u in monopod.IMPEDANCE_EXAMPLE:
        name = step.split()[-1]
        history[name] = [] if step.startswith("reset") else history[name]
        history[name].append(leg_length)
        assert keys.leg_impedance_outputs(history[name], *monopod.IMPEDANCE_PARAMETERS[name])[-1] == pytest.approx(u)


# --- the checks, with right and wrong answers --------------------------------------------------
G_ = 9.81
RNG = np.random.default_rng
REFUSED = r"the course's \(or MuJoCo's\) own implementation: 0 points"


def _fails(check, answer, rng=None, match=""):
    """`check` (a self-check, or a hidden check: then with `rng` if one is given) fails with `match`."""
    with pytest.raises(AssertionError, match=match):
        check(answer) if rng is None else check(answer, rng=rng)


def _capitalised(in_contact, leg_velocity):
    return "Flight" if not in_contact else (" Compression" if leg_velocity < 0 else "THRUST")


def test_check_hop_phase_accepts_any_case_and_refuses_swapped_phases_and_the_course_s():
    monopod.check_hop_phase(_capitalised)
    assert hidden.check_hop_phase(_capitalised, rng=RNG(1)) == 1.0

    def swapped(in_contact, leg_velocity):
        return "flight" if not in_contact else ("compression" if leg_velocity > 0 else "thrust")
    _fails(monopod.check_hop_phase, swapped, match="the table says 'compression'")
    assert hidden.check_hop_phase(swapped, rng=RNG(2)) == pytest.approx(0.4)
    _fails(hidden.check_hop_phase, keys.hop_phase, RNG(3), match=REFUSED)

    def hop_phase(in_contact, leg_velocity):   # a student's own function with the library's name
        return _capitalised(in_contact, leg_velocity)
    assert hidden.check_hop_phase(hop_phase, rng=RNG(4)) == 1.0


def test_two_situations_that_print_alike_still_count_twice():
    """The hidden test's 15 random velocities are named with 3 decimals: two that round alike are two
    calls, each scored (before, they were one item, and the swapped phases' share was 6 of 14)."""
    from course_lib.monopod import judges

    def swapped(in_contact, leg_velocity):
        return "flight" if not in_contact else ("compression" if leg_velocity > 0 else "thrust")
    situations = [(True, -0.5001), (True, -0.5004), (False, 1.0)]
    assert judges.situation(*situations[0]) == judges.situation(*situations[1])
    assert judges.judge_hop_phase(swapped, situations, keys.hop_phase, hidden.REFUSED, points=1.0) == \
        pytest.approx(1 / 3)


def _passive(thrust_phase="thrust"):
    def passive_leg_force(state, k=120.0, thrust=0.04):
        phase = _capitalised(state.in_contact, state.leg_velocity).strip().lower()
        return -k * (state.leg_length - (thrust if phase == thrust_phase else 0.0))
    return passive_leg_force


def test_check_passive_leg_force_calls_the_law_and_runs_the_hopper():
    monopod.check_passive_leg_force(_passive())
    for seed in range(3):
        hidden.check_passive_leg_force(_passive(), rng=RNG(seed))
        _fails(hidden.check_passive_leg_force, _passive("compression"), RNG(seed), match="thrust phase")
    _fails(monopod.check_passive_leg_force, _passive("compression"), match="neutral is thrust only")

    def borrowed(state, k=120.0, thrust=0.04):
        return monopod.passive_controller(k, thrust)(state, None)[0][0]
    _fails(hidden.check_passive_leg_force, borrowed, RNG(0), match="monopod.passive_controller")
    _fails(hidden.check_passive_leg_force, lambda s, k, t: keys.passive_leg_force(s, k, t), RNG(0),
           match=REFUSED)


class PI:
    def __init__(self, f_d=6.0, K_p=0.5, K_i=50.0, k=120.0, period=0.001):
        self.f_d, self.K_p, self.K_i, self.k, self.period = f_d, K_p, K_i, k, period
        self.reset()

    def reset(self):
        self.neutral, self.integral = 0.0, 0.0

    def foot(self, model):
        return model.params.foot_mass

    def dt(self):
        return self.period

    def __call__(self, state, model):
        estimate = self.k * (self.neutral - state.leg_length) + self.foot(model) * G_
        error = self.f_d - estimate
        self.integral += error * self.dt()
        self.neutral = (self.K_p * error + self.K_i * self.integral) / self.k
        return np.array([self.k * (self.neutral - state.leg_length)])


class PILate(PI):   # the integral updated after its use, and a log: accepted
    def __call__(self, state, model):
        estimate = self.k * (self.neutral - state.leg_length) + model.params.foot_mass * G_
        error = self.f_d - estimate
        self.neutral = (self.K_p * error + self.K_i * self.integral) / self.k
        self.integral += error * self.period
        return np.array([self.k * (self.neutral - state.leg_length)]), {"estimate": estimate}


class PIRobotFoot(PI):
    def foot(self, model):
        return 0.1


class PIOneMillisecond(PI):
    def dt(self):
        return 0.001


class PIShared(PI):
    state = {"neutral": 0.0, "integral": 0.0}

    def reset(self):
        PIShared.state.update(neutral=0.0, integral=0.0)

    def __call__(self, state, model):
        s = PIShared.state
        estimate = self.k * (s["neutral"] - state.leg_length) + model.params.foot_mass * G_
        error = self.f_d - estimate
        s["integral"] += error * self.period
        s["neutral"] = (self.K_p * error + self.K_i * s["integral"]) / self.k
        return np.array([self.k * (s["neutral"] - state.leg_length)])


class PIZero(PI):
    def __call__(self, state, model):
        return np.array([0.0])


class PIBorrowed(keys.GroundForcePI):
    pass


def test_check_ground_force_pi_calls_the_law_directly():
    monopod.check_ground_force_pi(PI)
    hidden.check_ground_force_pi(PI, rng=RNG(0))
    hidden.check_ground_force_pi(PILate, rng=RNG(1))
    for seed in range(3):   # every draw catches every mistake
        _fails(hidden.check_ground_force_pi, PIRobotFoot, RNG(seed), match="the foot weight is the model's")
        _fails(hidden.check_ground_force_pi, PIOneMillisecond, RNG(seed), match="not by e \\* 1 ms")
        _fails(hidden.check_ground_force_pi, PIShared, RNG(seed), match="called in turn with a second controller")
        _fails(hidden.check_ground_force_pi, PIZero, RNG(seed), match="returned u = 0 N")
    _fails(monopod.check_ground_force_pi, PIShared, match="not in the class or the module")
    _fails(monopod.check_ground_force_pi, PIRobotFoot, match="model foot mass of 0.12 kg")
    for borrowed in (PIBorrowed, keys.GroundForcePI):   # refused by the hidden check, the student's draw or a given one
        _fails(hidden.check_ground_force_pi, borrowed, match=REFUSED)
        _fails(hidden.check_ground_force_pi, borrowed, RNG(0), match=REFUSED)


class Impedance:
    def __init__(self, k=120.0, b=5.0, period=0.001):
        self.k, self.b, self.period = k, b, period
        self.reset()

    def reset(self):
        self.previous = None

    def __call__(self, state, model):
        v = 0.0 if self.previous is None else (state.leg_length - self.previous) / self.period
        self.previous = state.leg_length
        return np.array([-self.k * state.leg_length - self.b * v])


class ImpedanceShared(Impedance):
    """Impedance's law with the previous leg length kept in the class, shared by every controller."""
    shared_previous = None
    previous = property(lambda self: ImpedanceShared.shared_previous,
                        lambda self, value: setattr(ImpedanceShared, "shared_previous", value))


class ImpedanceSensor(Impedance):
    def __call__(self, state, model):
        return np.array([-self.k * state.leg_length - self.b * state.leg_velocity])


def test_check_leg_impedance_interleaves_two_controllers_and_refuses_the_course_s():
    monopod.check_leg_impedance(Impedance)
    hidden.check_leg_impedance(Impedance, rng=RNG(0))
    for seed in range(3):
        _fails(hidden.check_leg_impedance, ImpedanceShared, RNG(seed), match="called in turn")
        _fails(hidden.check_leg_impedance, ImpedanceSensor, RNG(seed), match="leg_velocity is NaN")
    _fails(monopod.check_leg_impedance, ImpedanceShared, match="called in turn")
    for check in (hidden.check_leg_impedance, hidden.check_leg_stiffness, hidden.check_leg_damping):
        _fails(check, keys.LegImpedance, RNG(0), match=REFUSED)
    monopod.check_leg_stiffness(Impedance)
    hidden.check_leg_damping(Impedance, rng=RNG(1))


def test_check_tuned_pi_gains_uses_the_reference_loop_when_hidden():
    monopod.check_tuned_pi_gains(lambda: {"K_p": 0.5, "K_i": 80.0}, loop=PIZero)   # the student's loop: printed only
    hidden.check_tuned_pi_gains(lambda: {"K_p": 0.5, "K_i": 80.0}, rng=RNG(0))
    _fails(hidden.check_tuned_pi_gains, lambda: {"K_p": 0.0, "K_i": 20.0}, RNG(0), match="too slow")
    _fails(monopod.check_tuned_pi_gains, lambda: (0.5, 80.0), match="should return a dict")


# Exercise 2 (c) asks for gains on a 0.2 kg foot (issue 25: the plot above it labels the 0.1 kg foot's
# (0.5, 120) "good"). Gains that pass for every f_d of the hidden range, and the gains the page shows, which fail.
TUNED_RIGHT = [(0.5, 80.0), (0.0, 65.0), (0.3, 75.0), (0.4, 80.0), (0.6, 85.0)]
PAGE_GAINS = [(0.5, 120.0), (0.0, 20.0), (0.3, 400.0), (0.9, 100.0), (0.5, 50.0)]   # 2 (a)'s plot and defaults


@pytest.mark.parametrize("K_p, K_i", TUNED_RIGHT)
def test_tuned_gains_for_the_heavy_foot_pass_for_every_f_d_of_the_hidden_range(K_p, K_i):
    for f_d in np.linspace(4.0, 8.0, 21):
        monopod.judge_tuned_pi_gains(lambda: {"K_p": K_p, "K_i": K_i}, float(f_d), reference=keys.GroundForcePI)


@pytest.mark.parametrize("K_p, K_i", PAGE_GAINS)
def test_the_gains_the_page_shows_fail_the_heavy_foot_for_every_f_d(K_p, K_i):
    for f_d in np.linspace(4.0, 8.0, 21):
        with pytest.raises(AssertionError, match="0.2 kg foot"):
            monopod.judge_tuned_pi_gains(lambda: {"K_p": K_p, "K_i": K_i}, float(f_d), reference=keys.GroundForcePI)


def test_the_page_s_good_gains_still_pass_the_robot_s_own_foot():
    """The plot's "good" label stays true for the 0.1 kg foot it shows (0.05 s, the old exercise's bound)."""
    for f_d in np.linspace(3.0, 9.0, 7):
        run = monopod.run_force_control(keys.GroundForcePI(float(f_d), 0.5, 120.0), 0.5)
        low, high, peak = monopod.judges.settling(run, settle_by=0.05)
        assert 0.98 * f_d <= low and high <= 1.02 * f_d and peak <= 1.03 * f_d


def test_the_visible_mistake_numbers_are_those_mistakes():
    p = monopod.PI_EXAMPLE
    L = monopod.PI_EXAMPLE_LENGTHS
    variants = {monopod.PI_FOOT_HINT: (0.1, p["f_d"], p["K_p"], p["K_i"], p["k"], p["period"]),
                monopod.PI_PERIOD_HINT: (p["foot_mass"], p["f_d"], p["K_p"], p["K_i"], p["k"], 0.001),
                monopod.PI_SIGN_HINT: (p["foot_mass"], p["f_d"], -p["K_p"], -p["K_i"], p["k"], p["period"])}
    for hint, args in variants.items():
        assert np.allclose(monopod.PI_EXAMPLE_MISTAKES[hint], keys.ground_force_pi_outputs(L, *args), rtol=1e-7)
    _fails(monopod.check_ground_force_pi, PIRobotFoot, match="the foot weight is the model's")
    _fails(monopod.check_ground_force_pi, PIOneMillisecond, match="not by e \\* 1 ms")


# --- exercise 2 (b): the loop on the measured force -----------------------------------------------
class Measured(PI):
    def measured(self, state, model):
        return state.ground_force

    def __call__(self, state, model):
        error = self.f_d - self.measured(state, model)
        self.integral += error * self.dt()
        self.neutral = (self.K_p * error + self.K_i * self.integral) / self.k
        return np.array([self.k * (self.neutral - state.leg_length)])


class MeasuredFromF(Measured):   # -F[0] instead of ground_force, the integral after its use, a log: accepted
    def __call__(self, state, model):
        error = self.f_d - (-state.F[0])
        self.neutral = (self.K_p * error + self.K_i * self.integral) / self.k
        self.integral = self.integral + error * self.period
        return [float(self.k * (self.neutral - state.leg_length))], {"error": error}


class MeasuredPlusFoot(Measured):
    def measured(self, state, model):
        return state.ground_force + model.params.foot_mass * G_


class MeasuredRawF(Measured):
    def measured(self, state, model):
        return state.F[0]


class MeasuredOneMillisecond(Measured):
    def dt(self):
        return 0.001


class MeasuredShared(Measured):
    state = {"integral": 0.0}

    def reset(self):
        MeasuredShared.state["integral"] = 0.0

    def __call__(self, state, model):
        error = self.f_d - state.ground_force
        MeasuredShared.state["integral"] += error * self.period
        return np.array([self.K_p * error + self.K_i * MeasuredShared.state["integral"] - self.k * state.leg_length])


class MeasuredBorrowed(keys.MeasuredForcePI):
    pass


def test_the_visible_measured_example_and_its_mistakes_are_the_law():
    p, L, F = monopod.PI_EXAMPLE, monopod.PI_EXAMPLE_LENGTHS, np.array(monopod.MEASURED_EXAMPLE_GROUND_FORCES)
    args = (p["f_d"], p["K_p"], p["K_i"], p["k"], p["period"])
    for update_first, forces in ((True, monopod.MEASURED_EXAMPLE_FORCES), (False, monopod.MEASURED_EXAMPLE_FORCES_LATE)):
        assert np.allclose(forces, keys.measured_force_pi_outputs(L, F, *args, update_first), rtol=1e-7)
    mistakes = monopod.MEASURED_EXAMPLE_MISTAKES
    assert np.allclose(mistakes[monopod.MEASURED_ESTIMATE_HINT], keys.ground_force_pi_outputs(L, p["foot_mass"], *args))
    assert np.allclose(mistakes[monopod.MEASURED_FOOT_HINT],
                       keys.measured_force_pi_outputs(L, F + p["foot_mass"] * G, *args))
    assert np.allclose(mistakes[monopod.MEASURED_SIGN_HINT], keys.measured_force_pi_outputs(L, -F, *args))
    assert np.allclose(mistakes[monopod.PI_PERIOD_HINT], keys.measured_force_pi_outputs(L, F, *args[:4], 0.001))


def test_check_measured_force_pi_calls_the_law_on_a_recorded_sequence():
    monopod.check_measured_force_pi(Measured)
    monopod.check_measured_force_pi(MeasuredFromF)
    for seed in range(3):   # every draw catches every mistake, with its hint
        hidden.check_measured_force_pi(Measured, rng=RNG(seed))
        hidden.check_measured_force_pi(MeasuredFromF, rng=RNG(seed + 10))
        _fails(hidden.check_measured_force_pi, PI, RNG(seed), match="this is the estimate loop of")
        _fails(hidden.check_measured_force_pi, MeasuredPlusFoot, RNG(seed), match="the foot's weight included")
        _fails(hidden.check_measured_force_pi, MeasuredRawF, RNG(seed), match="negative while the foot presses")
        _fails(hidden.check_measured_force_pi, MeasuredOneMillisecond, RNG(seed), match="not by e \\* 1 ms")
        _fails(hidden.check_measured_force_pi, MeasuredShared, RNG(seed), match="called in turn with a second")
        _fails(hidden.check_measured_force_pi, PIZero, RNG(seed), match="returned u = 0 N")
    # the visible self-check names the same mistakes, with the inputs that failed
    _fails(monopod.check_measured_force_pi, PI,
           match=r"call 1 with leg_length = 0\.00000 m, ground_force = 0\.0000 N .* this is the estimate loop")
    _fails(monopod.check_measured_force_pi, MeasuredPlusFoot, match="the foot's weight included")
    _fails(monopod.check_measured_force_pi, MeasuredRawF, match="negative while the foot presses")
    _fails(monopod.check_measured_force_pi, MeasuredOneMillisecond, match="not by e \\* 1 ms")
    for borrowed in (MeasuredBorrowed, keys.MeasuredForcePI):   # refused by the hidden check, the student's draw or a given one
        _fails(hidden.check_measured_force_pi, borrowed, match=REFUSED)
        _fails(hidden.check_measured_force_pi, borrowed, RNG(0), match=REFUSED)


def test_when_the_foot_is_pulled_off_the_ground_the_estimate_loop_lets_go_and_the_measured_one_does_not():
    """The clamped leg with its foot pulled up by LIFT = 8 N (more than the 6 N pressing it down): the
    numbers the notebook states."""
    estimate = monopod.run_lifted(keys.GroundForcePI())
    measured = monopod.run_lifted(keys.MeasuredForcePI())
    numbers = {"estimate_true": -estimate.F[-1, 0], "estimate_estimate": estimate.log["estimate"][-1],
               "measured_true": -measured.F[-1, 0], "measured_u": measured.tau[-1, 0],
               "measured_peak": np.max(-measured.F[:, 0])}
    assert abs(numbers["estimate_true"]) < 5e-4 and not estimate.in_contact[-1]
    assert numbers["estimate_estimate"] == pytest.approx(6.0, abs=5e-4)
    assert estimate.q[-1, 0] < -0.19, "the foot hangs from the leg's end stop"
    assert numbers["measured_true"] == pytest.approx(6.0, abs=5e-4) and measured.in_contact[-1]
    assert numbers["measured_u"] == pytest.approx(6.0 - 0.1 * G + monopod.LIFT, abs=1e-3)   # 13.02 N
    # both loops hold 6 N while nothing pulls: they part only when the ground is taken away
    for controller in (keys.GroundForcePI(), keys.MeasuredForcePI()):
        assert -monopod.run_force_control(controller).steady("F")[0] == pytest.approx(6.0, abs=5e-3)
    text = _notebook_text()
    for stated in (f"{abs(numbers['estimate_true']):.3f} N", f"{numbers['estimate_estimate']:.3f} N",
                   f"{numbers['measured_true']:.3f} N", f"{numbers['measured_u']:.2f} N", f"{monopod.LIFT:g} N",
                   f"{numbers['measured_peak']:.0f} N"):
        assert stated in text, stated


def test_the_damping_a_held_spring_damper_loses_and_where_it_goes():
    """Item 6: the sensor spring-damper (k = 120 N/m, b = 5 N·s/m) standing on the leg. At 500 Hz it
    loses about k T / 2, but most of that is lost at 1 kHz already, through the ground spring in series
    (a ground 10 times stiffer shows no loss there); the hold from 1 to 2 ms adds the rest."""
    at_500, at_1000 = monopod.damping_shown(control_rate=500.0), monopod.damping_shown(control_rate=1000.0)
    stiff_1000 = monopod.damping_shown(control_rate=1000.0, ground_stiffness=1e5)
    stiff_500 = monopod.damping_shown(control_rate=500.0, ground_stiffness=1e5)
    total, series, hold = 5.0 - at_500, 5.0 - at_1000, at_1000 - at_500
    assert total == pytest.approx(120.0 * 0.002 / 2, rel=0.15)      # "k T / 2" matches the total ...
    assert 0.5 < series / total < 0.65                               # ... but most of it is there at 1 kHz
    assert abs(5.0 - stiff_1000) < 0.01                              # and it is the ground's: stiffer, none
    assert (5.0 - stiff_500) == pytest.approx(hold, abs=0.01)        # the hold's own share
    stiff_hold = stiff_1000 - stiff_500
    assert round(stiff_hold, 3) == 0.047                             # issue 26.13: "0.047 on the stiff ground"
    yardstick = 120.0 * (0.002 - 0.001) / 2                          # k (T - h) / 2, h the 1 ms physics step
    assert yardstick == pytest.approx(0.06) and hold == pytest.approx(yardstick, rel=0.25)   # "roughly"
    assert stiff_hold == pytest.approx(yardstick, rel=0.25)
    text = _notebook_text()
    for stated in (f"{at_500:.3f}", f"{total:.3f}", f"{series:.3f}", f"{hold:.3f}", f"{stiff_1000:.3f}",
                   f"{hold:.3f} N·s/m ({stiff_hold:.3f} on the stiff ground)",
                   "k\\,(T - h)/2 = 120 \\times 0.001 / 2 = 0.06"):
        assert stated in text, stated
    assert "0.043" not in text and "less than half of" not in text
    # "the rule also counts k h/2 = 0.06 for the first millisecond, which costs nothing here (the 1 kHz run on the
    # stiff ground loses none), and the ground's share ... happens to be about as large"
    assert "$k\\,h/2$ = 0.06 N·s/m" in text and series == pytest.approx(120.0 * 0.001 / 2, abs=0.005)


def test_an_unanswered_stub_fails_with_the_course_s_message():
    class Stub(PI):
        def __call__(self, state, model):
            raise NotImplementedError()
    expected = r"still raises NotImplementedError\. Hint: replace the line `raise NotImplementedError\(\)`"
    for check in (monopod.check_ground_force_pi, monopod.check_measured_force_pi):
        _fails(check, Stub, match="Force.*PI\\(\\) " + expected)
    class ImpedanceStub(Impedance):
        def __call__(self, state, model):
            raise NotImplementedError()
    _fails(monopod.check_leg_impedance, ImpedanceStub, match="LegImpedance\\(\\) " + expected)
    for check in (monopod.check_leg_stiffness, monopod.check_leg_damping):   # in the simulation: where it stopped
        _fails(check, ImpedanceStub, match="LegImpedance\\(k=.* standing at 500 Hz: your controller " + expected)


def _notebook_text():
    import nbformat
    from pathlib import Path
    path = Path(__file__).resolve().parents[1] / "solutions/07_monopod/07_monopod.ipynb"
    return "\n".join(c.source for c in nbformat.read(path, 4).cells if c.cell_type == "markdown")


def _settles(K_p, K_i, f_d, foot_mass=monopod.HEAVY_FOOT_MASS):
    """(time from which the ground force stays within ±2 % of f_d, peak after 10 ms / f_d - 1) of the
    reference loop on the clamped leg with this foot."""
    run = monopod.run_force_control(keys.GroundForcePI(f_d, K_p, K_i), 0.5, foot_mass=foot_mass)
    force = -run.F[:, 0]
    outside = np.flatnonzero(np.abs(force - f_d) > 0.02 * f_d)
    return float(run.t[outside[-1] + 1]), float(force[run.t >= 0.01].max() / f_d - 1)


def test_the_numbers_the_explanation_of_exercise_2c_states():
    """The after-grading explanation of 2 (c): 3.4 % overshoot of (0.5, 120) at 6 N; K_i = 50 not settled by
    0.085 s; K_p = 0.5 with K_i from 70 to 100 passes for every f_d from 4 to 8 N; K_i = 80 settles by 0.080 s
    with less than 1 % overshoot; no gain of the grid settles before 0.075 s."""
    text = _notebook_text()
    assert round(100 * _settles(0.5, 120.0, 6.0)[1], 1) == 3.4 and "3.4 % at 6 N" in text
    forces = np.linspace(4.0, 8.0, 11)
    assert all(_settles(0.5, 50.0, f_d)[0] > monopod.TUNE_SETTLE_BY for f_d in forces)
    for K_i in (70.0, 80.0, 90.0, 100.0):
        for f_d in forces:
            monopod.judge_tuned_pi_gains(lambda: {"K_p": 0.5, "K_i": K_i}, float(f_d), reference=keys.GroundForcePI)
    worst = [_settles(0.5, 80.0, f_d) for f_d in forces]
    assert round(max(t for t, _ in worst), 3) <= 0.080 and max(p for _, p in worst) < 0.01
    assert min(_settles(K_p, K_i, f_d)[0] for K_p in (0.0, 0.3, 0.6) for K_i in (60.0, 90.0, 120.0)
               for f_d in (4.0, 6.0, 8.0)) >= 0.075
    assert monopod.TUNE_SETTLE_BY == 0.085 and monopod.HEAVY_FOOT_MASS == 0.2 and "0.085 s" in text


def test_the_widgets_legends_sit_beside_their_panels():
    """Issue 26.11: the hopper widget's legend covered its curves; each LivePlot of 07 puts it outside."""
    import matplotlib
    matplotlib.use("Agg")
    hopper = monopod.hopping_leg()

    def hop_plot_data(k, thrust):
        traj = cl.simulate(hopper, monopod.passive_controller(k, thrust), 2.0,
                           q0=[monopod.DROP_HEIGHT, 0.0], progress=False)
        return {"height": {"hip height": (traj.t, traj.q[:, 0]),
                           "hlines": {"foot touches down": hopper.params.touchdown_height}},
                "force": {"ground force": (traj.t, -traj.F[:, 0])}}

    live = monopod.legends_beside(cl.LivePlot(hop_plot_data, sliders={"k": (60.0, 240.0, 10.0, 120.0),
                                                                       "thrust": (0.0, 0.1, 0.005, 0.04)},
                                              panels={"height": {}, "force": {}}, figsize=(9, 5.6)))
    live.figure.canvas.draw()
    renderer = live.figure.canvas.get_renderer()
    for ax in live.axes.values():
        legend, box = ax.get_legend(), ax.get_window_extent(renderer)
        assert legend is not None and legend.get_window_extent(renderer).x0 >= box.x1   # right of the axes
    live.set(k=200.0)   # a redraw keeps them there
    assert all(ax.get_legend().get_bbox_to_anchor() is not None for ax in live.axes.values())
    # and the notebook uses it for its three widgets
    import nbformat
    from pathlib import Path
    nb = nbformat.read(Path(__file__).resolve().parents[1] / "solutions/07_monopod/07_monopod.ipynb", 4)
    code = {c.get("id"): c.source for c in nb.cells if c.cell_type == "code"}
    for cell, name in (("hop-widget", "hop_widget"), ("force-widget", "force_widget"),
                       ("impedance-widget", "impedance_widget")):
        assert f"monopod.legends_beside({name}).widget" in code[cell]


def _points_under_legends(fig):
    """How many plotted points of each axes of `fig` fall inside its legend's box (display coordinates)."""
    fig.canvas.draw()
    renderer, hits = fig.canvas.get_renderer(), {}
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is None:
            continue
        box = legend.get_window_extent(renderer)
        count = 0
        for line in ax.get_lines():
            x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
            if x.size < 2:
                continue
            xy = ax.transData.transform(np.column_stack([x, y]))
            count += int(((xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1) & (xy[:, 1] >= box.y0) & (xy[:, 1] <= box.y1)).sum())
        hits[ax.get_title()] = count
    return hits


def test_no_legend_of_the_static_figures_covers_data():
    """Issue 26.11 / the style guide: where curves fill the axes the legends sit beside them. Runs the figure
    cells of the notebook (no widget, no animation) and counts plotted points under each legend."""
    import matplotlib
    import matplotlib.pyplot as plt
    import nbformat
    from pathlib import Path
    matplotlib.use("Agg")
    nb = nbformat.read(Path(__file__).resolve().parents[1] / "solutions/07_monopod/07_monopod.ipynb", 4)
    code = {c.get("id"): c.source for c in nb.cells if c.cell_type == "code"}
    namespace = {"np": np, "plt": plt, "cl": cl, "monopod": monopod}
    exec(code["robot-numbers"], namespace)
    for cell in ("hopping-runs", "sensor-demo"):
        plt.close("all")
        exec(code[cell], namespace)
        hits = _points_under_legends(plt.gcf())
        assert hits and not any(hits.values()), (cell, hits)
    plt.close("all")
