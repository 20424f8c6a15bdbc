"""The simulation loop: what it records, and the clear errors it gives for bad controllers."""

import numpy as np
import pytest

import course_lib as cl


@pytest.fixture(scope="module")
def wall():
    return cl.planar_arm(environment="wall", wall_x=0.6)


def gravity_only(state, model):
    return model.gravity_torques(state.q)


def test_records_one_row_per_control_step(wall):
    traj = cl.simulate(wall, gravity_only, 0.5, control_rate=500)
    assert traj.t.shape == (250,) and traj.q.shape == (250, 2) and traj.F.shape == (250, 2)
    assert traj.tau.shape == (250, 2) and traj.x.shape == (250, 2) and traj.qpos.shape[1] == wall.mj_model.nq
    assert traj.t[1] == pytest.approx(1 / 500)
    np.testing.assert_allclose(traj.q[-1], wall.home, atol=1e-3, err_msg="gravity compensation holds the arm still")
    np.testing.assert_allclose(traj.x[-1], cl.forward_kinematics(traj.q[-1]), atol=1e-9)


def test_controller_logs_and_reset(wall):
    class Counter:
        def __init__(self):
            self.calls = 0

        def reset(self):
            self.calls = 0

        def __call__(self, state, model):
            self.calls += 1
            return model.gravity_torques(state.q), {"calls": self.calls, "x": state.x}

    counter = Counter()
    first = cl.simulate(wall, counter, 0.1)
    second = cl.simulate(wall, counter, 0.1)
    np.testing.assert_array_equal(first.log["calls"], second.log["calls"])
    assert second.log["calls"][-1] == 100 and second.log["x"].shape == (100, 2)


def test_external_force_on_a_task_space_spring():
    """A tip held by K (x_r - x) deflects by f / K under a constant external force f."""
    plant = cl.planar_arm()
    x_r, K = np.array([0.6, 0.1]), 400.0

    def spring(state, model):
        return (model.gravity_torques(state.q)
                + model.jacobian(state.q).T @ (K * (x_r - state.x) - 20.0 * state.dx))
    f = np.array([4.0, -2.0])
    traj = cl.simulate(plant, spring, 2.0, q0=plant.inverse_kinematics(x_r), external_force=f)
    np.testing.assert_allclose(traj.steady("x") - x_r, f / K, rtol=1e-3)


def test_force_delay_shifts_the_measurement(wall):
    push = lambda s, m: m.gravity_torques(s.q) + m.jacobian(s.q).T @ np.array([8.0, 0.0])  # noqa: E731
    q0 = wall.inverse_kinematics([0.57, 0.0])
    now = cl.simulate(wall, push, 0.3, q0=q0)
    late = cl.simulate(wall, push, 0.3, q0=q0, force_delay=0.01)
    np.testing.assert_allclose(late.F[10:], now.F[:-10], atol=1e-12)


# -- bad input gets a clear error -------------------------------------------------------

def test_wrong_shape_names_step_time_and_expectation(wall):
    column = lambda s, m: m.gravity_torques(s.q).reshape(2, 1)  # noqa: E731
    with pytest.raises(cl.ControllerError) as error:
        cl.simulate(wall, column, 0.1)
    message = str(error.value)
    for part in ("shape (2, 1)", "at step 0 (t = 0.000 s)", "expected shape (2,)", "np.ravel"):
        assert part in message


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_torques_are_refused(wall, bad):
    def late_nan(state, model):
        return np.array([bad, 0.0]) if state.t >= 0.05 else model.gravity_torques(state.q)
    with pytest.raises(cl.ControllerError, match=r"at step 50 \(t = 0.050 s\).*must be finite"):
        cl.simulate(wall, late_nan, 0.1)


def test_controller_that_raises(wall):
    def broken(state, model):
        return model.jacobian(state.q).T @ state.F_desired
    with pytest.raises(cl.ControllerError, match="raised AttributeError.*F_desired.*at step 0") as error:
        cl.simulate(wall, broken, 0.1)
    assert isinstance(error.value.__cause__, AttributeError)


def test_non_numeric_output(wall):
    with pytest.raises(cl.ControllerError, match="returned 'fast'.*shape \\(2,\\)"):
        cl.simulate(wall, lambda s, m: "fast", 0.1)


def test_unstable_gains_stop_with_advice(wall):
    q_target = np.array([0.0, 0.5])

    def too_stiff(state, model):  # a joint PD whose gain is far beyond what 1 kHz can hold
        return 1e6 * (q_target - state.q) - 10.0 * state.dq
    with pytest.raises(cl.UnstableSimulationError) as error:
        cl.simulate(wall, too_stiff, 1.0)
    message = str(error.value)
    assert "unstable at step" in message and "lower gains" in message and "smaller time step" in message


@pytest.mark.parametrize("kwargs, message", [
    (dict(duration=-1.0), "duration must be a positive"),
    (dict(duration=float("nan")), "duration must be a positive"),
    (dict(duration=1.0, control_rate=300.0), "must divide the physics rate"),
    (dict(duration=1.0, q0=[0.1, 0.2, 0.3]), r"q0 must have shape \(2,\)"),
    (dict(duration=1.0, force_delay=-0.1), "force_delay"),
])
def test_bad_simulation_arguments(wall, kwargs, message):
    with pytest.raises(ValueError, match=message):
        cl.simulate(wall, gravity_only, **kwargs)


def test_the_largest_allowed_time_step_keeps_a_wall_press_steady():
    """At the largest physics step the course allows (2 ms), a 10 N press on the wall reads a
    steady 10 N; at 5 ms (refused) it read 10 N ± 2.7 N and lost contact 4 % of the time."""
    from course_lib.robot import MAX_TIMESTEP
    plant = cl.planar_arm(environment="wall", wall_x=0.6, timestep=MAX_TIMESTEP)
    F_d = np.array([10.0, 0.0])
    press = lambda s, m: m.gravity_torques(s.q) + m.jacobian(s.q).T @ F_d  # noqa: E731
    traj = cl.simulate(plant, press, 3.0, q0=plant.inverse_kinematics([0.58, 0.0]), control_rate=1 / MAX_TIMESTEP)
    settled = traj.t >= 1.0
    F = traj.F[settled, 0]
    assert F.mean() == pytest.approx(10.0, rel=0.01)
    assert F.std() < 0.02 * F.mean(), f"the force chatters: {F.mean():.3f} ± {F.std():.3f} N"
    assert traj.in_contact[settled].all()
    with pytest.raises(ValueError, match="too coarse for contact"):
        cl.planar_arm(environment="wall", timestep=2.5 * MAX_TIMESTEP)


def test_the_controller_sees_what_is_recorded_and_it_is_mujocos_state(wall):
    """The state comes from MuJoCo's sensors: q, dq are the joints, x the tip (forward kinematics),
    dx = J dq, F the contact force of the last physics step; the record holds the same values."""
    seen = []

    def press(state, model):
        seen.append((state.q.copy(), state.dq.copy(), state.x.copy(), state.dx.copy(), state.F.copy(),
                     state.in_contact, model.jacobian(state.q) @ state.dq))
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ np.array([12.0, -2.0])
    traj = cl.simulate(wall, press, 0.4, q0=wall.inverse_kinematics([0.55, 0.05]))
    for name, column in zip(("q", "dq", "x", "dx", "F", "in_contact"), range(6)):
        np.testing.assert_array_equal(np.array([row[column] for row in seen]), getattr(traj, name), err_msg=name)
    np.testing.assert_allclose(traj.dx, np.array([row[6] for row in seen]), atol=1e-12, err_msg="dx = J dq")
    np.testing.assert_allclose(traj.x, [cl.forward_kinematics(q) for q in traj.q], atol=1e-12)
    np.testing.assert_array_equal(traj.q, traj.qpos[:, wall.qpos_index])
    assert traj.in_contact.any() and np.abs(traj.F).max() > 5.0, "the run touches the wall"
    assert type(seen[-1][5]) is bool


def test_a_controller_may_change_its_state_without_changing_the_record(wall):
    def scribble(state, model):
        tau = model.gravity_torques(state.q)
        state.q += 1.0
        state.F *= 0.0
        return tau
    traj = cl.simulate(wall, scribble, 0.05)
    np.testing.assert_allclose(traj.q, np.tile(wall.home, (50, 1)), atol=1e-6)


def test_no_call_is_mistaken_for_an_assertion_with_a_message():
    """`np.testing.assert_allclose(a, b), "msg"` builds a tuple: the message never shows."""
    import ast
    from pathlib import Path
    here = Path(__file__).parent
    for name in ("test_sim.py", "test_arm.py", "test_leg.py", "test_bad_input.py"):
        for node in ast.walk(ast.parse((here / name).read_text())):
            if isinstance(node, ast.Expr) and isinstance(node.value, ast.Tuple) and node.value.elts:
                assert not isinstance(node.value.elts[0], ast.Call), f"{name}:{node.lineno} builds a tuple"


def test_the_first_seconds_of_a_run_are_the_shorter_run():
    """Trajectory.until(d): the rows of the first d seconds, equal to what a run of d seconds records
    (07 animates the first 1.6 s of its 3 s hopping run instead of simulating them again)."""
    from course_lib import monopod

    plant = monopod.hopping_leg()
    run = lambda duration: cl.simulate(plant, monopod.passive_controller(k=120.0, thrust=0.04), duration,  # noqa: E731
                                       q0=[monopod.DROP_HEIGHT, 0.0], progress=False)
    long, short = run(3.0), run(1.6)
    head = long.until(1.6)
    assert len(head.t) == len(short.t) == 1600 and head.control_rate == short.control_rate
    for name in ("t", "q", "dq", "x", "dx", "F", "tau", "in_contact", "qpos"):
        np.testing.assert_array_equal(getattr(head, name), getattr(short, name), err_msg=name)
    assert head.log.keys() == short.log.keys()
    for name in short.log:
        np.testing.assert_array_equal(head.log[name], short.log[name], err_msg=name)
    assert len(long.t) == 3000                      # the run itself is left whole
    with pytest.raises(cl.ParameterError, match="the run is 3 s long"):
        long.until(4.0)
