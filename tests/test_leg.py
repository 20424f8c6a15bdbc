"""The boom leg: ground force against the actuator, energy against the damping, its numbers."""

import numpy as np
import pytest

import course_lib as cl

G = 9.81


@pytest.mark.parametrize("u", [2.0, 6.0, 15.0])
def test_clamped_leg_ground_force_equals_actuator_force(u):
    leg = cl.boom_leg(hip="clamped")
    traj = cl.simulate(leg, lambda s, m: [u], 0.5)
    weight = leg.params.foot_mass * G
    # the ground carries the actuator's push plus the foot's own weight
    assert traj.steady("F")[0] == pytest.approx(-(u + weight), rel=0.01)
    # with the foot's weight compensated, tau = g + J^T F gives exactly F on the ground
    F_d = np.array([-u])
    traj = cl.simulate(leg, lambda s, m: m.gravity_torques(s.q) + m.jacobian(s.q).T @ F_d, 0.5)
    assert traj.steady("F")[0] == pytest.approx(-u, rel=0.01)
    assert traj.steady("F")[0] < 0, "pushing down on the ground must measure F[0] < 0"


def test_ground_force_is_stiffness_times_deflection():
    leg = cl.boom_leg(hip="clamped", ground_stiffness=3000.0)
    traj = cl.simulate(leg, lambda s, m: [9.0], 0.5)
    deflection = -traj.qpos[-1, leg.mj_model.joint("ground_spring").qposadr[0]]
    assert 3000.0 * deflection == pytest.approx(-traj.F[-1, 0], rel=1e-3)


def test_standing_leg_carries_its_weight():
    leg = cl.boom_leg()
    spring = lambda s, m: [-120.0 * s.leg_length - 5.0 * s.leg_velocity]  # noqa: E731
    traj = cl.simulate(leg, spring, 4.0, q0=[0.4, 0.0])
    state_ground = traj.steady("F")[0]
    assert -state_ground == pytest.approx(leg.params.total_mass * G, rel=0.01)
    # the virtual spring sags by (hip weight) / k
    assert traj.q[-1, 1] == pytest.approx(-leg.params.hip_mass * G / 120.0, rel=0.02)


def energy(traj, k):
    p = traj.plant.params
    hip, leg = traj.q[:, 0], traj.q[:, 1]
    v_hip, v_foot = traj.dq[:, 0], traj.dx[:, 0]
    return (0.5 * p.hip_mass * v_hip ** 2 + 0.5 * p.foot_mass * v_foot ** 2 + 0.5 * k * leg ** 2
            + G * (p.hip_mass * hip + p.foot_mass * traj.x[:, 0]))


@pytest.mark.parametrize("b", [0.0, 2.0])
def test_flight_loses_exactly_what_the_damping_dissipates(b):
    """In the air, a leg spring-damper's energy falls by the integral of b * v^2, no more, no less.

    Euler integration errs on the energy in proportion to the time step (3 % of the
    spring's energy at 1 ms here), so this runs at 0.2 ms and asks for 1 %."""
    k, dt = 120.0, 2e-4
    leg = cl.boom_leg(timestep=dt)
    traj = cl.simulate(leg, lambda s, m: [-k * s.leg_length - b * s.leg_velocity], 0.3,
                       q0=[2.0, 0.1], control_rate=1 / dt)
    assert not traj.in_contact.any()
    E, v = energy(traj, k), traj.dq[:, 1]
    dissipated = np.sum(b * v[:-1] * v[1:]) * dt
    assert E[0] - E[-1] == pytest.approx(dissipated, abs=0.01 * 0.5 * k * 0.1 ** 2)


def apexes(traj):
    hip = traj.q[:, 0]
    return [hip[i] for i in range(1, len(hip) - 1) if hip[i - 1] < hip[i] >= hip[i + 1]]


def test_passive_spring_rebounds_and_damping_takes_energy():
    leg, k = cl.boom_leg(), 120.0
    drop = leg.params.touchdown_height + 0.08
    undamped = cl.simulate(leg, lambda s, m: [-k * s.leg_length], 2.0, q0=[drop, 0.0])
    damped = cl.simulate(leg, lambda s, m: [-k * s.leg_length - 5.0 * s.leg_velocity], 2.0, q0=[drop, 0.0])
    assert undamped.in_contact.any() and not undamped.in_contact[-300:].all(), "the undamped leg hops again"
    first = apexes(undamped)[0]
    # only the foot's impact takes energy from the undamped leg: most of the drop comes back
    assert first - leg.params.touchdown_height > 0.6 * 0.08
    assert max(energy(undamped, k)) <= energy(undamped, k)[0] + 1e-3, "no energy is created"
    assert apexes(damped)[0] < first, "damping takes energy a spring alone would give back"


def test_state_has_the_lessons_names():
    seen = {}

    def probe(state, model):
        seen.update(leg_length=state.leg_length, hip_height=state.hip_height,
                    ground_force=state.ground_force, in_contact=state.in_contact)
        return [0.0]
    cl.simulate(cl.boom_leg(), probe, 0.01, q0=[0.6, 0.05])
    assert seen["leg_length"] == pytest.approx(0.05, abs=1e-3) and seen["hip_height"] == pytest.approx(0.6, abs=1e-3)
    assert seen["ground_force"] == 0.0 and seen["in_contact"] is False


@pytest.mark.parametrize("kwargs, message", [
    (dict(hip="welded"), "unknown hip mode"),
    (dict(ground_stiffness=-1.0), "ground_stiffness must be a positive"),
    (dict(rest_length=0.0), "rest_length must be a positive"),
    (dict(travel=0.5), "travel"),
    (dict(spring=120), "unknown leg parameter"),
])
def test_impossible_leg_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        cl.boom_leg(**kwargs)


def test_leg_controller_returns_one_force():
    with pytest.raises(cl.ControllerError, match=r"expected shape \(1,\)"):
        cl.simulate(cl.boom_leg(), lambda s, m: [0.0, 0.0], 0.01)


def test_docstring_numbers_are_computed_from_the_parameters():
    """leg.py's docstring: k = 120 N/m sags the standing monopod hip_mass g / k (the spring
    carries the hip; the foot rests on the ground) and b = 5 N·s/m gives ζ = b / (2 √(k hip_mass))."""
    import re
    from course_lib import leg as leg_module
    p, k, b = cl.LegParameters(), 120.0, 5.0
    text = " ".join(leg_module.__doc__.split())
    sag = p.hip_mass * G / k
    zeta = b / (2.0 * np.sqrt(k * p.hip_mass))
    assert f"≈ {sag * 100:.1f} cm of its {p.travel * 100:.0f} cm travel" in text
    assert f"≈ {zeta:.2f})" in text
    assert re.search(rf"whole weight, {p.total_mass * G:.1f} N", text)
    # and MuJoCo agrees on the sag: standing, the leg settles at -hip_mass g / k
    leg = cl.boom_leg()
    traj = cl.simulate(leg, lambda s, m: [-k * s.leg_length - b * s.leg_velocity], 4.0,
                       q0=[leg.params.touchdown_height, 0.0])
    assert -traj.q[-1, 1] == pytest.approx(sag, rel=0.01)
    assert round(-traj.q[-1, 1] * 100, 1) == round(sag * 100, 1)


def test_damping_ratio_shows_in_the_simulated_bounce():
    """The standing leg's bounce decays like a spring-mass-damper of the hip's mass with ζ from the docstring."""
    k, b = 120.0, 5.0
    leg = cl.boom_leg()
    p = leg.params
    traj = cl.simulate(leg, lambda s, m: [-k * s.leg_length - b * s.leg_velocity], 2.0,
                       q0=[p.touchdown_height - 0.04, -0.04])
    x = traj.q[:, 1] + p.hip_mass * G / k  # deviation from the sag
    peaks = [i for i in range(1, len(x) - 1) if x[i - 1] < x[i] >= x[i + 1] and x[i] > 1e-4]
    decrement = np.log(x[peaks[0]] / x[peaks[1]])
    zeta = decrement / np.sqrt(4 * np.pi ** 2 + decrement ** 2)
    assert zeta == pytest.approx(b / (2 * np.sqrt(k * p.hip_mass)), rel=0.1)


def test_leg_state_repr_shows_the_lessons_names():
    seen = []
    cl.simulate(cl.boom_leg(), lambda s, m: seen.append(repr(s)) or [0.0], 0.002, q0=[0.6, 0.05])
    assert "leg_length=" in seen[0] and "hip_height=" in seen[0] and "ground_force=" in seen[0]
