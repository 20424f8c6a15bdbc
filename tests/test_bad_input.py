"""Bad input to course_lib gets a course message, never a raw numpy or MuJoCo traceback.

Each message names the parameter, shows what was given and says what would work; the
tables below assert those three parts. Numpy numbers are welcome wherever a number is.
"""

import mujoco
import numpy as np
import pytest

import course_lib as cl
from course_lib.robot import ParameterError, ParameterTypeError
from course_lib.sim import MAX_DURATION, MAX_TORQUE


@pytest.fixture(scope="module")
def wall():
    return cl.planar_arm(environment="wall", wall_x=0.6)


@pytest.fixture(scope="module")
def leg():
    return cl.boom_leg()


def hold(state, model):
    return model.gravity_torques(state.q)


def rest(state, model):
    return np.array([0.0])


# -- the plants' constructors ------------------------------------------------------------

@pytest.mark.parametrize("kwargs, error, message", [
    (dict(l1="0.5"), ParameterTypeError, r"l1 must be a positive number \(m\), got '0.5' \(a str\) \(e.g. l1=0.5\)"),
    (dict(m1=None), ParameterTypeError, r"m1 must be a positive number \(kg\), got None \(e.g. m1=1.0\)"),
    (dict(m1=[1.0]), ParameterTypeError, r"m1 must be a positive number \(kg\), got \[1.0\] \(a list\)"),
    (dict(m2=True), ParameterTypeError, r"m2 must be a positive number \(kg\), got True \(a bool\)"),
    (dict(l2=-0.5), ParameterError, r"l2 must be a positive number \(m\), got -0.5"),
    (dict(stiffness=float("inf")), ParameterError, r"stiffness must be a positive number \(N/m\), got inf"),
    (dict(damping=-1.0), ParameterError, r"damping must be zero or positive \(N·s/m\), got -1.0"),
    (dict(friction="high"), ParameterTypeError, r"friction must be zero or positive .*got 'high'"),
    (dict(wall_x=float("nan")), ParameterError, r"wall_x must be a finite number \(m\), got nan"),
    (dict(environment=None), ParameterError, r"unknown environment None: choose one of \('none', 'wall', 'table'\)"),
    (dict(environment="floor"), ParameterError, r"unknown environment 'floor'"),
    (dict(timestep="1ms"), ParameterTypeError,
     r"timestep must be a time step in seconds between 1e-05 and 0.002, got '1ms'"),
    (dict(timestep=0.005), ParameterError,
     r"timestep 0.005 s is too coarse for contact.*chatters.*use timestep <= 0.002 s"),
    (dict(timestep=0.01), ParameterError, r"timestep 0.01 s is too coarse"),
    (dict(timestep=1e-7), ParameterError, r"timestep 1e-07 s is finer than the course needs.*between 1e-05 and 0.002"),
    (dict(timestep=-0.001), ParameterError, r"timestep must be a time step .* got -0.001"),
    (dict(table_tilt=0.8), ParameterError, r"table_tilt 0.8 rad is steeper .*\|tilt\| <= 0.5 rad"),
    (dict(wall_x=0.6, wall=1), ParameterError, r"unknown arm parameter\(s\) \['wall'\]; the arm knows"),
    # placements that make no sense: through the base, behind it, out of reach
    (dict(environment="table", table_z=0), ParameterError,
     r"table_z = 0 m cuts through the arm's base .*table_z between -1.02 and -0.04 m"),
    (dict(environment="table", table_z=0.2), ParameterError, r"table_z = 0.2 m puts the arm's base under the table"),
    (dict(environment="table", table_z=-3.0), ParameterError, r"table_z = -3 m is out of the tip's reach"),
    (dict(environment="wall", wall_x=-0.2), ParameterError,
     r"wall_x = -0.2 m puts the arm's base behind the wall.*wall_x between 0.04 and 1.02 m"),
    (dict(environment="wall", wall_x=2.0), ParameterError,
     r"wall_x = 2 m is out of the tip's reach .*environment='none'"),
    (dict(environment="wall", wall_x=0.02), ParameterError, r"wall_x = 0.02 m cuts through the arm's base"),
])
def test_planar_arm_refuses(kwargs, error, message):
    with pytest.raises(error, match=message):
        cl.planar_arm(**kwargs)


@pytest.mark.parametrize("kwargs, error, message", [
    (dict(hip=1), ParameterError, r"unknown hip mode 1: choose one of \('free', 'clamped'\)"),
    (dict(hip_mass="1kg"), ParameterTypeError, r"hip_mass must be a positive number \(kg\), got '1kg' \(a str\)"),
    (dict(foot_radius=None), ParameterTypeError, r"foot_radius must be a positive number \(m\), got None"),
    (dict(leg_damping=-2.0), ParameterError, r"leg_damping must be zero or positive \(N·s/m\), got -2.0"),
    (dict(ground_stiffness=float("nan")), ParameterError, r"ground_stiffness must be a positive number"),
    (dict(travel=0.4), ParameterError, r"travel \(0.4 m\) must be shorter than rest_length \(0.35 m\)"),
    (dict(timestep=0.005), ParameterError, r"timestep 0.005 s is too coarse for contact"),
    (dict(spring=120), ParameterError, r"unknown leg parameter\(s\) \['spring'\]; the leg knows"),
    (dict(hip="clamped", hip_height=0.1), ParameterError,
     r"hip_height = 0.1 m .*in the ground even with the leg fully retracted.*between 0.175 and 0.575 m"),
    (dict(hip="clamped", hip_height=0.9), ParameterError, r"hip_height = 0.9 m .*can never reach the ground"),
])
def test_boom_leg_refuses(kwargs, error, message):
    with pytest.raises(error, match=message):
        cl.boom_leg(**kwargs)


@pytest.mark.parametrize("kwargs", [
    dict(l1=np.float32(0.5), m1=np.int64(2), stiffness=np.float64(4000), timestep=np.float32(0.001)),
    dict(environment="wall", wall_x=np.float32(0.6), friction=np.float16(0.3)),
    dict(m2=np.array(1.5)),  # a 0-d array is a number too
])
def test_numpy_numbers_are_numbers(kwargs):
    plant = cl.planar_arm(**kwargs)
    for name, value in kwargs.items():
        if name != "environment":
            got = getattr(plant.params, name)
            assert type(got) is float and got == pytest.approx(float(value), rel=1e-6)


def test_numpy_numbers_for_the_leg():
    leg = cl.boom_leg(hip_mass=np.float32(1.0), travel=np.int64(0) + 0.2, ground_stiffness=np.int32(8000))
    assert leg.params.ground_stiffness == 8000.0 and type(leg.params.hip_mass) is float


# -- simulate ------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, error, message", [
    (dict(duration="2"), ParameterTypeError,
     r"duration must be a positive number of seconds \(at most 600 s\), got '2' \(a str\) \(e.g. duration=2.0\)"),
    (dict(duration=None), ParameterTypeError, r"duration must be a positive number of seconds .*got None"),
    (dict(duration=[1.0]), ParameterTypeError, r"duration must be .*got \[1.0\] \(a list\)"),
    (dict(duration=True), ParameterTypeError, r"duration must be .*got True \(a bool\)"),
    (dict(duration=0.0), ParameterError, r"duration must be a positive number of seconds .*got 0.0"),
    (dict(duration=float("inf")), ParameterError, r"duration must be .*got inf"),
    (dict(duration=1e7), ParameterError, r"duration 1e\+07 s is longer than one run may be \(at most 600 s"),
    (dict(duration=1e-5), ParameterError, r"duration 1e-05 s is shorter than one control period \(0.001 s"),
    (dict(duration=1.0, control_rate="fast"), ParameterTypeError,
     r"control_rate must be a positive number of Hz, got 'fast' \(a str\) \(e.g. control_rate=1000\)"),
    (dict(duration=1.0, control_rate=0), ParameterError, r"control_rate must be a positive number of Hz, got 0"),
    (dict(duration=1.0, control_rate=-500.0), ParameterError, r"control_rate must be a positive .*got -500.0"),
    (dict(duration=1.0, control_rate=300.0), ParameterError,
     r"control_rate 300 Hz must divide the physics rate 1000 Hz .*e.g. 1000, 500 or 200 Hz"),
    (dict(duration=1.0, control_rate=2000.0), ParameterError,
     r"control_rate 2000 Hz must divide .*cannot be faster than the physics"),
    (dict(duration=1.0, force_delay="5ms"), ParameterTypeError,
     r"force_delay must be zero or a positive number of seconds, got '5ms' \(a str\)"),
    (dict(duration=1.0, force_delay=float("nan")), ParameterError, r"force_delay must be zero or a positive .*got nan"),
    (dict(duration=1.0, force_delay=-0.1), ParameterError, r"force_delay must be zero or a positive .*got -0.1"),
    (dict(duration=1.0, force_delay=0.0015), ParameterError,
     r"force_delay 0.0015 s is not a whole number of control periods \(0.001 s at 1000 Hz\): use e.g. 0.002"),
    (dict(duration=1.0, q0="home"), ParameterTypeError,
     r"q0 must be 2 numbers \(an array of shape \(2,\)\), got 'home'"),
    (dict(duration=1.0, q0=[None, 0.1]), ParameterTypeError, r"q0 must be 2 numbers .*got \[None, 0.1\] \(a list\)"),
    (dict(duration=1.0, q0=["0.1", "0.2"]), ParameterTypeError, r"q0 must be 2 numbers .*got \['0.1', '0.2'\]"),
    (dict(duration=1.0, q0=[0.1, 0.2, 0.3]), ParameterError,
     r"q0 must have shape \(2,\), got shape \(3,\): \[0.1, 0.2, 0.3\]"),
    (dict(duration=1.0, q0=[np.nan, 0.2]), ParameterError,
     r"q0 must be finite, got \[nan 0.2\]; give 2 finite numbers"),
    (dict(duration=1.0, dq0=[[1.0, 2.0]]), ParameterError,
     r"dq0 must have shape \(2,\), got shape \(1, 2\) \(use a flat array"),
    (dict(duration=0.1, external_force=[1.0]), ParameterError,
     r"external_force must have shape \(2,\), got shape \(1,\)"),
    (dict(duration=0.1, external_force="push"), ParameterTypeError, r"external_force must be 2 numbers .*got 'push'"),
    (dict(duration=0.1, external_force=lambda t: np.zeros(3)), ParameterError,
     r"external_force\(t\) returned array\(\[0., 0., 0.\]\) \(an ndarray\) at step 0 \(t = 0.000 s\); it must "
     r"return the force on the tip in N, 2 number\(s\)"),
    (dict(duration=0.1, external_force=lambda t: None if t > 0.05 else np.zeros(2)), ParameterTypeError,
     r"external_force\(t\) returned None at step 51 \(t = 0.051 s\)"),
    (dict(duration=0.1, external_force=lambda t: 1 / 0), cl.SimulationError,
     r"external_force raised ZeroDivisionError: division by zero at step 0"),
    (dict(duration=0.1, model="exact"), ParameterTypeError,
     r"model must be the controller's RobotModel, e.g. plant.true_model or plant.internal_model\(mass_scale=1.2\), "
     r"got 'exact' \(a str\)"),
])
def test_simulate_refuses(wall, kwargs, error, message):
    with pytest.raises(error, match=message):
        cl.simulate(wall, hold, **kwargs)


def test_simulate_refuses_wrong_objects(wall, leg):
    class PI:
        def __init__(self, K_p, K_i):
            pass
    with pytest.raises(ParameterTypeError, match=r"plant must be a robot built by course_lib, e.g. "
                                                 r"cl.planar_arm\(\) .*got 'arm' \(a str\)"):
        cl.simulate("arm", hold, 0.1)
    with pytest.raises(ParameterTypeError, match=r"controller must be a function controller\(state, model\) "
                                                 r"-> tau .*got None"):
        cl.simulate(wall, None, 0.1)
    with pytest.raises(ParameterTypeError, match=r"controller is the class PI, not a controller: pass an "
                                                 r"instance, e.g. PI\(...\)"):
        cl.simulate(wall, PI, 0.1)
    with pytest.raises(ParameterTypeError, match=r"model must be the controller's RobotModel, e.g. "
                                                 r"plant.true_model .*got a Plant"):
        cl.simulate(wall, hold, 0.1, model=wall)
    with pytest.raises(ParameterError, match=r"model is a RobotModel of 2 joint\(s\) and task axes \[2\], "
                                             r"but the planar arm has 2 and \[0, 2\]"):
        cl.simulate(wall, hold, 0.1, model=leg.true_model)


@pytest.mark.parametrize("duration, control_rate, force_delay", [
    (np.int64(1), 1000, 0.0),
    (np.float32(0.5), np.int64(500), np.float32(0.004)),
    (np.array(0.2), np.float64(1000.0), np.int64(0)),
])
def test_numpy_numbers_run(wall, duration, control_rate, force_delay):
    traj = cl.simulate(wall, hold, duration, control_rate=control_rate, force_delay=force_delay)
    assert len(traj.t) == round(float(duration) * float(control_rate))
    assert type(traj.control_rate) is float


def test_durations_are_bounded_before_allocating(wall):
    """1e7 s used to end in numpy's 'Unable to allocate 74.5 GiB'; now it is refused at once."""
    with pytest.raises(ParameterError, match=f"at most {MAX_DURATION:g} s"):
        cl.simulate(wall, hold, 1e7)
    fine = cl.boom_leg(timestep=1e-4)  # 600 s at 10 kHz would record 6 million steps
    with pytest.raises(ParameterError, match=r"would record 6,000,000 steps, more than the 1,000,000 a run may "
                                             r"record: use a shorter duration \(at most 100 s at this rate\)"):
        cl.simulate(fine, rest, 600, control_rate=10000)


# -- what the controller returns -----------------------------------------------------------

def late(value, after=0.02):
    """A controller that holds the arm, then returns `value` from t = `after` on."""
    return lambda s, m: value if s.t >= after else m.gravity_torques(s.q)


@pytest.mark.parametrize("controller, message", [
    (late(np.array([1e11, 0.0])), r"returned \[1e\+11, 0\] at step 20 \(t = 0.020 s\): beyond ±1e\+07"),
    (late(np.array([0.0, -2e7])), r"returned \[0, -2e\+07\] at step 20 \(t = 0.020 s\): beyond ±1e\+07 "
                                  r"\(N·m or N\).*Check the units and the gains"),
    (late([3e7, 0.0]), r"at step 20 .*beyond ±1e\+07"),
    (late(None), r"returned None at step 20 \(t = 0.020 s\); expected 2 .*Did you forget `return`\?"),
    (late(["1", "2"]), r"returned \['1', '2'\] at step 20 .*array of shape \(2,\)"),
    (late([True, False]), r"returned \[True, False\] at step 20 .*array of shape \(2,\)"),
    (late(np.zeros((1, 2))), r"shape \(1, 2\) at step 20 .*expected shape \(2,\).*np.ravel"),
    (late(np.array([np.nan, 0.0])), r"at step 20 \(t = 0.020 s\); torques must be finite"),
])
def test_controller_output_is_checked(wall, controller, message):
    with pytest.raises(cl.ControllerError, match=message):
        cl.simulate(wall, controller, 0.1)


def test_the_torque_limit_sits_below_where_mujoco_drops_controls():
    """MuJoCo zeroes a control beyond 1e10 without a word (simulate used to record it anyway);
    up to MAX_TORQUE the torque recorded is the torque applied."""
    plant = cl.planar_arm()
    m, d = plant.mj_model, plant.mj_data
    mujoco.mj_resetData(m, d)
    d.ctrl[:] = [MAX_TORQUE, -MAX_TORQUE]
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.actuator_force, [MAX_TORQUE, -MAX_TORQUE])
    d.ctrl[:] = [1e11, 0.0]
    mujoco.mj_forward(m, d)
    assert d.actuator_force[0] == 0.0


def test_a_runaway_torque_is_reported_as_the_instability_it_is(wall):
    """Gains far too high: the huge torques come from a diverging state, so the advice is about the gains."""
    q_target = np.array([0.0, 0.5])
    with pytest.raises(cl.UnstableSimulationError, match="unstable at step .*lower gains"):
        cl.simulate(wall, lambda s, m: 1e6 * (q_target - s.q) - 10.0 * s.dq, 1.0)


# -- start poses inside the environment ------------------------------------------------------

def test_table_through_the_base_was_a_kilonewton_spike():
    with pytest.raises(ParameterError, match=r"table_z = 0 m cuts through the arm's base"):
        cl.planar_arm(environment="table", table_z=0)


@pytest.mark.parametrize("environment, q0_tip, message", [
    (dict(environment="wall", wall_x=0.6), [0.6, 0.0],
     r"q0 = \[0.9273, -1.8546\] puts the tip at \[0.600, 0.000\] m, its 2 cm ball 2.0 cm into the wall's face at "
     r"x = wall_x = 0.6 m: MuJoCo would push it out .* at least 2 cm in front of the surface"),
    (dict(environment="wall", wall_x=0.6), [0.59, 0.1], r"ball 1.0 cm into the wall's face"),
    (dict(environment="wall", wall_x=0.6), [0.8, 0.0], r"puts the tip at \[0.800, 0.000\] m, its 2 cm ball behind "
                                                       r"the wall's face"),
    (dict(environment="table", table_z=-0.3), [0.6, -0.29], r"ball 1.0 cm into the table top at z = table_z = -0.3 m"),
    (dict(environment="table", table_z=-0.3), [0.6, -0.5], r"ball below the table top .* above the surface"),
    (dict(environment="table", table_z=-0.3, table_tilt=0.3), [0.6, -0.14],
     r"into the table top at z = table_z = -0.3 m \(tilted by table_tilt = 0.3 rad\)"),
])
def test_start_inside_the_environment_is_refused(environment, q0_tip, message):
    plant = cl.planar_arm(**environment)
    with pytest.raises(ParameterError, match=message):
        cl.simulate(plant, hold, 0.1, q0=plant.inverse_kinematics(q0_tip))


def test_start_with_the_elbow_through_the_wall():
    plant = cl.planar_arm(environment="wall", wall_x=0.3)
    with pytest.raises(ParameterError, match=r"q0 = \[0.3, 2.5\] puts the elbow at \[0.478, 0.148\] m, 17.8 cm "
                                             r"behind the wall's face at x = wall_x = 0.3 m"):
        cl.simulate(plant, hold, 0.1, q0=[0.3, 2.5])


def test_home_pose_that_the_placement_crosses_names_the_placement():
    tilted = cl.planar_arm(environment="table", table_tilt=0.5)
    with pytest.raises(ParameterError, match=r"the arm's home pose q = \[0.7854, -1.5708\] \(simulate's start "
                                             r"without q0\) .* below the table top .* give simulate a q0 above "
                                             r"it, or move the table \(table_z\)"):
        cl.simulate(tilted, hold, 0.1)
    uneven = cl.planar_arm(environment="wall", wall_x=0.15, l1=0.7, l2=0.3)  # no level pose in front of it
    with pytest.raises(ParameterError, match=r"home pose .*behind the wall's face at x = wall_x = 0.15 m.*"
                                             r"move the wall \(wall_x\)"):
        cl.simulate(uneven, hold, 0.1)


@pytest.mark.parametrize("arm", [dict(environment="wall", wall_x=0.6), dict(environment="wall", wall_x=0.3),
                                 dict(environment="table", table_z=-0.3), dict(environment="table", table_z=-0.1),
                                 dict(environment="none")])
def test_home_pose_is_in_front_of_the_environment_and_at_rest(arm):
    """Without q0 the arm starts clear of its wall or table, so nothing pushes it at t = 0."""
    plant = cl.planar_arm(**arm)
    traj = cl.simulate(plant, hold, 0.05)
    assert not traj.in_contact.any()
    np.testing.assert_allclose(traj.q[-1], plant.home, atol=1e-6, err_msg="held still at home")


def test_a_tip_resting_on_the_wall_is_a_legitimate_start():
    """force_feedback's start: the 2 cm ball just touches the wall at x = 0.6 m."""
    plant = cl.planar_arm(environment="wall", wall_x=0.6)
    traj = cl.simulate(plant, hold, 0.05, q0=plant.inverse_kinematics([0.58, 0.0]))
    assert np.max(np.abs(traj.F)) < 1.0


@pytest.mark.parametrize("leg_kwargs, q0, message", [
    (dict(), [0.3, 0.0], r"q0 = \[0.3, 0.0\] puts the foot's bottom at z = -0.075 m, 7.5 cm into the ground .*"
                         r"hip_height >= leg_length \+ 0.375 m, e.g. q0 = \[0.425, 0\]"),
    (dict(), [1.0, 0.3], r"q0 = \[1.0, 0.3\] sets leg_length = 0.3 m, beyond the leg's travel of ±0.2 m"),
    (dict(hip="clamped"), [0.05], r"q0 = \[0.05\] puts the foot's bottom at z = -0.050 m, 5.0 cm into the ground"
                                  r".*leg_length <= 0 m"),
    (dict(hip="clamped", hip_height=0.3), None, r"the leg's home pose q = \[0.0\] puts the foot's bottom at "
                                                r"z = -0.075 m"),
])
def test_leg_start_inside_the_ground_is_refused(leg_kwargs, q0, message):
    with pytest.raises(ParameterError, match=message):
        cl.simulate(cl.boom_leg(**leg_kwargs), rest, 0.1, q0=q0)


def test_standing_start_on_the_ground_is_legitimate():
    leg = cl.boom_leg()
    compressed = -0.05
    traj = cl.simulate(leg, lambda s, m: [-120.0 * s.leg_length], 0.05,
                       q0=[leg.params.touchdown_height + compressed, compressed])
    assert traj.in_contact[-10:].all() and np.max(np.abs(traj.F)) < 20.0


# -- the model, inverse kinematics, the record -------------------------------------------------

@pytest.mark.parametrize("call, error, message", [
    (lambda p: p.internal_model(mass_scale="heavy"), ParameterTypeError,
     r"mass_scale must be a positive number \(e.g. 1.2: every mass 20 % heavier\) or 2 positive numbers, one per "
     r"body, got 'heavy' \(a str\)"),
    (lambda p: p.internal_model(mass_scale=0), ParameterError, r"mass_scale must be a positive number .*got 0$"),
    (lambda p: p.internal_model(mass_scale=-1.2), ParameterError, r"mass_scale must be .*got -1.2"),
    (lambda p: p.internal_model(mass_scale=np.nan), ParameterError, r"mass_scale must be .*got nan"),
    (lambda p: p.internal_model(mass_scale=[1.0, 2.0, 3.0]), ParameterError,
     r"mass_scale must be .*got \[1.0, 2.0, 3.0\]"),
    (lambda p: p.internal_model(mass_scale=[1.0, -2.0]), ParameterError, r"mass_scale must be .*got \[1.0, -2.0\]"),
    (lambda p: p.internal_model(mass_scale=None), ParameterTypeError, r"mass_scale must be .*got None"),
    (lambda p: p.internal_model(mass=2.0), ParameterError,
     r"internal_model got unknown parameter\(s\) \['mass'\]; the planar arm knows \[.*'m1'"),
    (lambda p: p.internal_model(m1="2"), ParameterTypeError, r"m1 must be a positive number \(kg\), got '2'"),
    (lambda p: p.inverse_kinematics([2.0, 0.0]), ParameterError,
     r"x = \[2, 0\] is out of reach: the tip reaches points between 0.000 m and 1.000 m from the base"),
    (lambda p: p.inverse_kinematics("top"), ParameterTypeError, r"x must be 2 numbers .*got 'top' \(a str\)"),
    (lambda p: p.inverse_kinematics([0.5, 0.1], elbow="left"), ParameterError,
     r"elbow must be 'up' or 'down', got 'left'"),
    (lambda p: p.true_model.jacobian("q"), ParameterTypeError, r"q must be 2 numbers .*got 'q' \(a str\)"),
    (lambda p: p.true_model.mass_matrix([0.1, None]), ParameterTypeError, r"q must be 2 numbers .*\[0.1, None\]"),
    (lambda p: p.true_model.tip_velocity([0.1, 0.2], [1.0]), ParameterError,
     r"dq must have shape \(2,\), got shape \(1,\)"),
])
def test_model_and_kinematics_refuse(wall, call, error, message):
    with pytest.raises(error, match=message):
        call(wall)


def test_inverse_kinematics_inside_the_inner_reach():
    with pytest.raises(ParameterError, match=r"x = \[0.1, 0\] is out of reach: the tip reaches points between "
                                             r"0.400 m and 1.000 m .* this one is 0.100 m away"):
        cl.inverse_kinematics([0.1, 0.0], 0.7, 0.3)


def test_numpy_mass_scales_work(wall):
    q = np.array([0.2, 0.5])
    for scale in (np.float32(1.2), np.int64(2), np.array([1.2, 1.2])):
        model = wall.internal_model(mass_scale=scale)
        expected = float(np.ravel(scale)[0]) * wall.true_model.gravity_torques(q)
        np.testing.assert_allclose(model.gravity_torques(q), expected, rtol=1e-6)


def test_leg_internal_model_per_body(leg):
    model = leg.internal_model(mass_scale=[2.0, 1.0])
    assert model.params.hip_mass == 2.0 and model.params.foot_mass == leg.params.foot_mass


def test_steady_of_an_unknown_signal(wall):
    traj = cl.simulate(wall, lambda s, m: (m.gravity_torques(s.q), {"e": 1.0}), 0.05)
    with pytest.raises(ParameterError, match=r"steady\('force'\): the trajectory recorded no signal named 'force'; "
                                             r"use one of \['t', 'q', .*\] or a logged name \['e'\]"):
        traj.steady("force")
    assert traj.steady("e") == 1.0


def test_errors_are_still_value_or_type_errors(wall):
    """Code that caught ValueError (or TypeError, for the wrong kind) keeps working."""
    with pytest.raises(ValueError):
        cl.simulate(wall, hold, "2")
    with pytest.raises(TypeError):
        cl.simulate(wall, hold, "2")
    with pytest.raises(ValueError):
        cl.planar_arm(l1=-1)


def test_logs_must_name_the_same_values_at_every_step(wall):
    def changing(state, model):
        tau = model.gravity_torques(state.q)
        return (tau, {"a": 1.0}) if state.t < 0.01 else (tau, {"b": 2.0})
    with pytest.raises(cl.ControllerError, match=r"logged \['b'\] at step 10 \(t = 0.010 s\) but \['a'\] before; "
                                                 r"log the same names at every step"):
        cl.simulate(wall, changing, 0.05)

    def late_start(state, model):
        tau = model.gravity_torques(state.q)
        return (tau, {"a": 1.0}) if state.t >= 0.01 else tau
    with pytest.raises(cl.ControllerError, match=r"logged \['a'\] at step 10 .* but \[\] before"):
        cl.simulate(wall, late_start, 0.05)

    def stops(state, model):
        tau = model.gravity_torques(state.q)
        return (tau, {"a": 1.0}) if state.t < 0.01 else tau
    with pytest.raises(cl.ControllerError, match=r"logged values at some steps only; "
                                                 r"return \(tau, log\) at every step"):
        cl.simulate(wall, stops, 0.05)
