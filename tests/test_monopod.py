"""course_lib.monopod: the hopper's phases and energy, the hop metrics, the force loop, the impedance fit."""

from types import SimpleNamespace

import numpy as np
import pytest

import course_lib as cl
from course_lib import monopod

G = 9.81


def test_phases_of_a_hop():
    assert monopod.hop_phase(False, -1.0) == monopod.hop_phase(False, 1.0) == "flight"
    assert monopod.hop_phase(True, -0.1) == "compression"
    assert monopod.hop_phase(True, 0.1) == "thrust"


def test_passive_controller_applies_the_offset_only_in_the_thrust_phase():
    controller = monopod.passive_controller(k=120.0, thrust=0.04)
    cases = [(False, 0.02, 0.5, 0.0), (True, -0.1, -0.3, 0.0), (True, -0.1, 0.3, 0.04)]
    for in_contact, leg_length, leg_velocity, neutral in cases:
        u, log = controller(SimpleNamespace(in_contact=in_contact, leg_length=leg_length,
                                            leg_velocity=leg_velocity), None)
        assert u[0] == pytest.approx(-120.0 * (leg_length - neutral))
        assert monopod.PHASES[log["phase"]] == monopod.hop_phase(in_contact, leg_velocity)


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
        phase = monopod.hop_phase(state.in_contact, state.leg_velocity)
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
    run = monopod.run_force_control(monopod.GroundForcePI(f_d, 0.5, 50.0, period=1 / rate), 1.0, rate)
    assert -run.steady("F")[0] == pytest.approx(f_d, rel=0.01)
    assert run.steady("estimate") == pytest.approx(f_d, rel=1e-3)


def test_a_free_hip_cannot_hold_six_newtons():
    """On the free boom the steady ground force is the robot's weight, whatever the loop wants."""
    plant = monopod.standing_leg()
    q0 = [plant.params.touchdown_height - 0.05, -0.05]
    run = cl.simulate(plant, monopod.GroundForcePI(6.0, 0.2, 5.0), 3.0, q0=q0, progress=False)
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


def test_settling_report_and_check_between_speak_to_students():
    run = monopod.run_force_control(monopod.GroundForcePI(6.0, 0.5, 120.0), 0.5)
    report = monopod.settling_report(run, 6.0)
    assert "stays within ±2 % of f_d from t = 0.0" in report and "peak after 10 ms" in report
    monopod.check_between("x", 0.5, 0.0, 1.0)
    monopod.check_between("x", np.float64(1.0), 0.0, 1.0)   # the bounds are included
    with pytest.raises(AssertionError, match=r"landing force: expected a value between 0 and 30 N, got 42.*Hint: soft"):
        monopod.check_between("landing force", 42.0, 0.0, 30.0, "N", hint="soft")
    with pytest.raises(AssertionError, match="expected a value between 0 and 1, got"):
        monopod.check_between("x", [0.5, 0.5], 0.0, 1.0)
    with pytest.raises(AssertionError, match="got None"):
        monopod.check_between("x", None, 0.0, 1.0)
