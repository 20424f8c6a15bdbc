"""The planar arm: the lesson's formulas against MuJoCo, statics at a wall and a table, bad input."""

import numpy as np
import pytest

import course_lib as cl
from course_lib.arm import ArmParameters

rng = np.random.default_rng(20261214)


def random_arm():
    return dict(l1=rng.uniform(0.2, 1.0), l2=rng.uniform(0.2, 1.0),
                m1=rng.uniform(0.3, 3.0), m2=rng.uniform(0.3, 3.0))


def numeric_jacobian(q, l1=0.5, l2=0.5, h=1e-6):
    """dx/dq of the forward kinematics by central differences (the analytic J is exercise 02)."""
    q = np.asarray(q, dtype=float)
    return np.column_stack([(cl.forward_kinematics(q + h * e, l1, l2) - cl.forward_kinematics(q - h * e, l1, l2))
                            / (2 * h) for e in np.eye(2)])


def test_jacobian_matches_mujoco_at_random_configurations():
    for _ in range(25):
        params = random_arm()
        model = cl.planar_arm(**params).true_model
        q = rng.uniform(-np.pi, np.pi, 2)
        np.testing.assert_allclose(model.jacobian(q), numeric_jacobian(q, params["l1"], params["l2"]),
                                   atol=1e-7)
        np.testing.assert_allclose(model.tip_position(q), cl.forward_kinematics(q, params["l1"], params["l2"]),
                                   atol=1e-12)


def test_mass_matrix_and_gravity_match_mujoco():
    for _ in range(25):
        p = ArmParameters(**random_arm())
        model = cl.planar_arm(**{k: getattr(p, k) for k in ("l1", "l2", "m1", "m2")}).true_model
        q = rng.uniform(-np.pi, np.pi, 2)
        np.testing.assert_allclose(model.mass_matrix(q), cl.planar_mass_matrix(q, p), rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(model.gravity_torques(q), cl.planar_gravity_torques(q, p), rtol=1e-9, atol=1e-9)


def test_bias_torques_hold_coriolis_terms():
    """With velocity, bias = gravity + Coriolis; the textbook term for link 2 is m2 l1 lc2 sin(q2) dq1^2."""
    p = ArmParameters()
    model = cl.planar_arm().true_model
    q, dq = np.array([0.3, 0.7]), np.array([2.0, 0.0])
    coriolis = model.bias_torques(q, dq) - model.gravity_torques(q)
    assert coriolis[1] == pytest.approx(p.m2 * p.l1 * (p.l2 / 2) * np.sin(q[1]) * dq[0] ** 2, rel=1e-6)


def test_task_space_inertia_and_tip_velocity():
    model = cl.planar_arm().true_model
    q, dq = np.array([0.4, -1.1]), np.array([0.3, -0.2])
    J, M = model.jacobian(q), cl.planar_mass_matrix(q)
    np.testing.assert_allclose(model.task_space_inertia(q), np.linalg.inv(J @ np.linalg.inv(M) @ J.T), rtol=1e-6)
    np.testing.assert_allclose(model.tip_velocity(q, dq), J @ dq, atol=1e-12)


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_inverse_kinematics_round_trip(elbow):
    for _ in range(10):
        x = rng.uniform([0.2, -0.5], [0.8, 0.5])
        np.testing.assert_allclose(cl.forward_kinematics(cl.inverse_kinematics(x, elbow=elbow)), x, atol=1e-12)
    with pytest.raises(ValueError, match="out of reach"):
        cl.inverse_kinematics([2.0, 0.0])


def hold_against(plant, F_d, q0, model=None, duration=1.5):
    def statics(state, model):
        return model.gravity_torques(state.q) + model.jacobian(state.q).T @ F_d
    return cl.simulate(plant, statics, duration, q0=q0, model=model)


@pytest.mark.parametrize("F_x", [2.0, 5.0, 10.0, 25.0])
def test_statics_at_the_wall_measure_the_commanded_force(F_x):
    """tau = g + J^T F_d with the true model presses on the wall with F_d (within 2 %), sign +x."""
    plant = cl.planar_arm(environment="wall", wall_x=0.6)
    traj = hold_against(plant, np.array([F_x, 0.0]), plant.inverse_kinematics([0.55, 0.05]))
    F = traj.steady("F")
    assert F[0] > 0, "pushing into a wall along +x must measure a positive F[0]"
    assert F[0] == pytest.approx(F_x, rel=0.02)
    assert abs(F[1]) < 0.02 * F_x
    # the wall is a spring: force = stiffness x deflection of the plate
    deflection = traj.qpos[-1, plant.mj_model.joint("wall_spring").qposadr[0]]
    assert plant.params.stiffness * deflection == pytest.approx(F[0], rel=1e-3)


@pytest.mark.parametrize("F_z", [3.0, 12.0])
def test_statics_on_the_table_push_down(F_z):
    plant = cl.planar_arm(environment="table", table_z=-0.3)
    traj = hold_against(plant, np.array([0.0, -F_z]), plant.inverse_kinematics([0.6, -0.26]))
    F = traj.steady("F")
    assert F[1] == pytest.approx(-F_z, rel=0.02), "pushing down on a table must measure F[1] = -F_z"


def test_friction_carries_tangential_force_and_none_without_it():
    F_d = np.array([10.0, 2.0])  # inside a friction cone of 0.5, outside one of 0
    sticky = cl.planar_arm(environment="wall", wall_x=0.6, friction=0.5)
    F = hold_against(sticky, F_d, sticky.inverse_kinematics([0.58, 0.0])).steady("F")
    np.testing.assert_allclose(F, F_d, rtol=0.02, atol=0.05)
    slippery = cl.planar_arm(environment="wall", wall_x=0.6, friction=0.0)
    traj = hold_against(slippery, F_d, slippery.inverse_kinematics([0.58, 0.0]), duration=0.3)
    assert np.all(np.abs(traj.F[:, 1]) < 1e-9), "a frictionless wall cannot push tangentially"


def test_contact_sensor_matches_the_sum_over_contacts():
    """The fast sensor reading and MuJoCo's per-contact forces agree at every step of a bumpy run."""
    plant = cl.planar_arm(environment="wall", wall_x=0.6, friction=0.3)
    model = plant.true_model
    import mujoco
    d = plant.mj_data
    mujoco.mj_resetData(plant.mj_model, d)
    d.qpos[:2] = plant.inverse_kinematics([0.5, 0.1])
    touched = 0
    for k in range(600):
        q = d.qpos[:2].copy()
        d.ctrl[:] = model.gravity_torques(q) + model.jacobian(q).T @ np.array([15.0, -3.0 * np.sin(k / 50)])
        mujoco.mj_step(plant.mj_model, d)
        F, touching = plant.measure_contact()
        np.testing.assert_allclose(F, plant.contact_force_from_contacts(), atol=1e-9)
        touched += touching
    assert touched > 300


def test_internal_model_can_be_wrong_on_purpose():
    plant = cl.planar_arm(environment="wall", wall_x=0.6)
    heavy = plant.internal_model(mass_scale=1.2)
    q = np.array([0.2, 0.5])
    np.testing.assert_allclose(heavy.gravity_torques(q), 1.2 * plant.true_model.gravity_torques(q), rtol=1e-9)
    np.testing.assert_allclose(heavy.mass_matrix(q), 1.2 * plant.true_model.mass_matrix(q), rtol=1e-5)
    np.testing.assert_allclose(heavy.jacobian(q), plant.true_model.jacobian(q))
    assert plant.internal_model(m1=2.0).params.m1 == 2.0
    assert heavy.mj_model.nv == 2, "the controller's model holds the robot only, not the wall"


@pytest.mark.parametrize("kwargs, message", [
    (dict(environment="ceiling"), "unknown environment 'ceiling'"),
    (dict(stiffness=-5000.0), "stiffness must be a positive number"),
    (dict(l1=0.0), "l1 must be a positive number"),
    (dict(m2=float("nan")), "m2 must be a positive number"),
    (dict(friction=-0.1), "friction must be zero or positive"),
    (dict(wall=0.6), r"unknown arm parameter\(s\) \['wall'\]"),
    (dict(timestep=0.05), "too coarse"),
    (dict(table_tilt=1.0), "steeper"),
])
def test_impossible_parameters_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        cl.planar_arm(**kwargs)


def test_model_functions_refuse_bad_joint_vectors():
    model = cl.planar_arm().true_model
    with pytest.raises(ValueError, match=r"q must have shape \(2,\), got shape \(3,\)"):
        model.jacobian([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match=r"got shape \(2, 1\) \(use a flat array"):
        model.mass_matrix(np.zeros((2, 1)))
    with pytest.raises(ValueError, match="q must be finite"):
        model.gravity_torques([np.nan, 0.0])


def test_mjcf_file_defaults_are_the_parameter_defaults():
    """The XML file loads alone and holds the same numbers as ArmParameters()."""
    import mujoco
    from importlib import resources
    path = resources.files("course_lib").joinpath("models/planar_arm.xml")
    from_file = mujoco.MjModel.from_xml_path(str(path))
    built = mujoco.MjModel.from_xml_string(cl.arm.arm_xml(ArmParameters(environment="wall")))
    np.testing.assert_allclose(from_file.body_mass[:3], built.body_mass[:3])
    np.testing.assert_allclose(from_file.body_pos[:3], built.body_pos[:3])
    np.testing.assert_allclose(from_file.body_inertia[1:3, 1], built.body_inertia[1:3, 1], rtol=1e-5)
