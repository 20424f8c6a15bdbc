"""What a controller may know about a robot, and the true robot it acts on.

`RobotModel` gives the robot's equations at any state, named like the lesson:
tip position and velocity, Jacobian `J`, mass matrix `M`, gravity torques `g`,
bias torques (gravity + Coriolis), task-space inertia `Λ = (J M⁻¹ Jᵀ)⁻¹`.
MuJoCo computes every one of them; nothing here re-derives dynamics.

`Plant` is the true robot *and* its environment (wall, table, ground), the thing
`course_lib.simulate` steps. It also measures the contact force, in the course's
sign convention: the force the robot applies **on the environment**, world frame,
task-space components only ([x, z] for the arm, [z] for the leg).
"""

from __future__ import annotations

import numpy as np
import mujoco


def as_vector(name, value, size):
    """`value` as a float vector of length `size`, or a ValueError that says what is wrong."""
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {size} numbers, got {value!r}") from None
    if v.shape != (size,):
        hint = " (use a flat array, e.g. np.ravel(...))" if v.size == size else ""
        raise ValueError(f"{name} must have shape ({size},), got shape {v.shape}{hint}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite, got {v}")
    return v


class RobotModel:
    """The robot's equations of motion, evaluated by MuJoCo at the state you give.

    A controller receives one of these as its *internal model*; it may differ from
    the true plant on purpose (see `Plant.internal_model`).
    """

    def __init__(self, mj_model: mujoco.MjModel, site: str, task_axes, params=None):
        self.mj_model = mj_model
        self.params = params
        self._data = mujoco.MjData(mj_model)
        self._site = mj_model.site(site).id
        self.task_axes = list(task_axes)
        self.n = mj_model.nv  # joints of the robot; the model holds no environment
        self._jac = np.zeros((3, self.n))
        self._M = np.zeros((self.n, self.n))

    def _at(self, q, dq=None):
        d = self._data
        d.qpos[:] = as_vector("q", q, self.n)
        d.qvel[:] = 0.0 if dq is None else as_vector("dq", dq, self.n)
        mujoco.mj_kinematics(self.mj_model, d)
        mujoco.mj_comPos(self.mj_model, d)
        return d

    def tip_position(self, q):
        """Tip (end-effector) position in task space, m."""
        return self._at(q).site_xpos[self._site][self.task_axes].copy()

    def jacobian(self, q):
        """Task-space Jacobian `J(q)`: tip velocity = J @ dq."""
        d = self._at(q)
        mujoco.mj_jacSite(self.mj_model, d, self._jac, None, self._site)
        return self._jac[self.task_axes].copy()

    def tip_velocity(self, q, dq):
        """Tip velocity in task space, m/s."""
        return self.jacobian(q) @ as_vector("dq", dq, self.n)

    def mass_matrix(self, q):
        """Joint-space mass matrix `M(q)`."""
        d = self._at(q)
        mujoco.mj_crb(self.mj_model, d)
        mujoco.mj_fullM(self.mj_model, d, self._M)
        return self._M.copy()

    def bias_torques(self, q, dq):
        """Gravity plus Coriolis/centrifugal torques: `M ddq + bias = tau` in free motion."""
        d = self._at(q, dq)
        mujoco.mj_comVel(self.mj_model, d)
        out = np.zeros(self.n)
        mujoco.mj_rne(self.mj_model, d, 0, out)
        return out

    def gravity_torques(self, q):
        """`g(q)`: the joint torques that hold the robot still against gravity."""
        return self.bias_torques(q, np.zeros(self.n))

    def task_space_inertia(self, q):
        """`Λ(q) = (J M⁻¹ Jᵀ)⁻¹`, the mass the tip feels like in task space."""
        J = self.jacobian(q)
        return np.linalg.inv(J @ np.linalg.solve(self.mass_matrix(q), J.T))


class Plant:
    """The true robot and its environment in one MuJoCo model, ready to simulate.

    Built by `course_lib.planar_arm` or `course_lib.boom_leg`, not by hand.
    """

    def __init__(self, name, mj_model, params, *, site, task_axes, robot_joints,
                 tip_geom, environment_bodies, build_model, max_speed, extras=None,
                 home=None):
        self.name = name
        self.mj_model = mj_model
        self.mj_data = mujoco.MjData(mj_model)
        self.params = params
        self.site = mj_model.site(site).id
        self.task_axes = list(task_axes)
        self.joint_names = tuple(robot_joints)
        self.qpos_index = np.array([mj_model.joint(j).qposadr[0] for j in robot_joints])
        self.dof_index = np.array([mj_model.joint(j).dofadr[0] for j in robot_joints])
        self.n = len(robot_joints)
        self.tip_geom = mj_model.geom(tip_geom).id
        env_body_ids = [mj_model.body(b).id for b in environment_bodies]
        self.environment_geoms = frozenset(
            g for g in range(mj_model.ngeom) if mj_model.geom_bodyid[g] in env_body_ids)
        self.max_speed = max_speed
        self.extras = extras
        self.home = np.zeros(self.n) if home is None else np.asarray(home, float)
        self._build_model = build_model
        self.true_model = build_model(params)
        self._jac = np.zeros((3, mj_model.nv))
        self._jac_index = np.array([[r * mj_model.nv + c for c in self.dof_index] for r in self.task_axes])
        self._f6 = np.zeros(6)
        self._no_force = np.zeros(len(self.task_axes))
        if mj_model.nsensor:  # the contact sensor reads [found, fx, fy, fz]
            self._sensor = mj_model.sensor("contact_force").adr[0]
            self._force_index = self._sensor + 1 + np.array(self.task_axes)
        else:
            self._sensor = None

    def internal_model(self, mass_scale=1.0, **overrides):
        """The controller's model of the robot: exact by default.

        `mass_scale` multiplies every link mass (and inertia), e.g. 1.2 for a model
        that believes the links 20 % heavier than they are; other keyword arguments
        replace single parameters (e.g. `m1=1.3`). The environment is never part of it.
        """
        return self._build_model(self.params.with_model_error(mass_scale, **overrides))

    def inverse_kinematics(self, x, **kwargs):
        """Joint angles that put the tip at task-space position `x` (see the robot's module)."""
        return self.params.inverse_kinematics(x, **kwargs)

    # -- measurements on the current simulation state ------------------------------
    def measure_contact(self, data=None):
        """`(F, in_contact)`: the force the tip applies on the environment (world frame,
        task axes, N) and whether the tip touches it, during MuJoCo's last step.

        Read from the model's `contact` sensor (net force, world frame), which MuJoCo
        computes in C; `contact_force_from_contacts` is the same sum written out.
        """
        if self._sensor is None:
            return self._no_force.copy(), False
        values = (self.mj_data if data is None else data).sensordata
        return values.take(self._force_index), bool(values[self._sensor] > 0)

    def contact_force_from_contacts(self, data=None):
        """The tip's force on the environment summed over MuJoCo's contacts one by one."""
        m, d = self.mj_model, (self.mj_data if data is None else data)
        total = np.zeros(3)
        for i in range(d.ncon):
            g1, g2 = d.contact.geom[i]
            if g1 == self.tip_geom and g2 in self.environment_geoms:
                sign = 1.0   # MuJoCo's contact force acts on geom2, along the normal from geom1 to geom2
            elif g2 == self.tip_geom and g1 in self.environment_geoms:
                sign = -1.0
            else:
                continue
            mujoco.mj_contactForce(m, d, i, self._f6)
            # the contact frame's rows are the normal and two tangents, in world coordinates
            total += sign * (self._f6[:3] @ d.contact.frame[i].reshape(3, 3))
        return total.take(self.task_axes)

    def contact_force(self, data=None):
        """Force the robot's tip applies on the environment, world frame, task axes, N."""
        return self.measure_contact(data)[0].copy()

    def tip_jacobian(self, data=None):
        """Jacobian of the tip w.r.t. the robot's joints on the simulated state."""
        d = self.mj_data if data is None else data
        mujoco.mj_jacSite(self.mj_model, d, self._jac, None, self.site)
        return self._jac.take(self._jac_index)

    def __repr__(self):
        return f"<{self.name}: {self.params.describe()}>"
