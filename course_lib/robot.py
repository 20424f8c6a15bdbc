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

import copy
import dataclasses
import math
import numbers
from types import SimpleNamespace

import mujoco
import numpy as np


class ParameterError(ValueError):
    """A parameter of a course function cannot work; the message names it, says what was
    given and what would work."""


class ParameterTypeError(ParameterError, TypeError):
    """A parameter of the wrong kind (a string, None or a list where a number is wanted)."""


def _shown(value, limit=60):
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _given(value):
    """The value, and its type unless it is a plain number or None."""
    if value is None or type(value) in (int, float):
        return _shown(value)
    kind = type(value).__name__
    return f"{_shown(value)} ({'an' if kind[0] in 'aeiou' or kind == 'ndarray' else 'a'} {kind})"


def as_number(name, value, what="a number", minimum=None, maximum=None, positive=False, example=None):
    """`value` as a Python float, or a course error naming `name`, the value and what works.

    Python and numpy numbers are accepted (`np.int64(2)`, `np.float32(0.5)`, a 0-d array);
    strings, None, bools and sequences are not. `positive` refuses zero; `minimum` and
    `maximum` are inclusive bounds; `what` describes what works, bounds included."""
    hint = f" (e.g. {name}={example})" if example is not None else ""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ParameterTypeError(f"{name} must be {what}, got {_given(value)}{hint}")
    number = float(value)
    if not (math.isfinite(number) and (number > 0 or not positive)
            and (minimum is None or number >= minimum) and (maximum is None or number <= maximum)):
        raise ParameterError(f"{name} must be {what}, got {_shown(value)}{hint}")
    return number


MIN_TIMESTEP = 1e-5   # s: finer steps only make the simulation slow
MAX_TIMESTEP = 0.002  # s: above it the stiff contacts chatter (see check_timestep)


def check_numbers(params, positive=(), non_negative=(), finite=()):
    """Check the numeric fields of a frozen parameter dataclass, by kind (dicts name -> unit),
    and store them as Python floats (numpy numbers are welcome)."""
    defaults = {f.name: f.default for f in dataclasses.fields(params)}
    for fields, what, rule in ((positive, "a positive number", dict(positive=True)),
                               (non_negative, "zero or positive", dict(minimum=0.0)),
                               (finite, "a finite number", {})):
        for name, unit in dict(fields).items():
            value = as_number(name, getattr(params, name), f"{what} ({unit})", example=defaults[name], **rule)
            object.__setattr__(params, name, value)


def check_timestep(params):
    """MuJoCo's time step, within [MIN_TIMESTEP, MAX_TIMESTEP] s."""
    what = f"a time step in seconds between {MIN_TIMESTEP:g} and {MAX_TIMESTEP:g}"
    value = as_number("timestep", params.timestep, what, positive=True, example=0.001)
    if value > MAX_TIMESTEP:
        raise ParameterError(
            f"timestep {value:g} s is too coarse for contact: with steps above {MAX_TIMESTEP * 1000:g} ms "
            f"the stiff contact chatters (a steady 10 N push on the wall reads 10 N ± 2.7 N at 5 ms and "
            f"loses contact 4 % of the time; ± 3.4 N at 10 ms), at {MAX_TIMESTEP * 1000:g} ms it is steady; use "
            f"timestep <= {MAX_TIMESTEP:g} s (the default is 0.001 s)")
    if value < MIN_TIMESTEP:
        raise ParameterError(f"timestep {value:g} s is finer than the course needs and would make the "
                             f"simulation very slow; use {what} (the default is 0.001 s)")
    object.__setattr__(params, "timestep", value)


def as_vector(name, value, size):
    """`value` as a float vector of length `size`, or a ValueError that says what is wrong."""
    what = f"{size} number{'s' if size > 1 else ''} (an array of shape ({size},))"
    if type(value) is np.ndarray and value.dtype == np.float64:
        v = value  # the common case, e.g. state.q
    else:
        try:
            a = np.asarray(value)
        except (TypeError, ValueError):  # ragged nesting, e.g. [1.0, [2.0, 3.0]]
            raise ParameterTypeError(f"{name} must be {what}, got {_given(value)}") from None
        if a.dtype.kind not in "iuf":  # strings, None, bools, complex, ragged lists
            raise ParameterTypeError(f"{name} must be {what}, got {_given(value)}")
        v = a.astype(float, copy=False)
    if v.shape != (size,):
        hint = " (use a flat array, e.g. np.ravel(...))" if v.size == size else ""
        raise ParameterError(f"{name} must have shape ({size},), got shape {v.shape}{hint}: "
                             f"{_shown(value)}; give {what}")
    # a tenth of np.isfinite's time on these few numbers: this runs several times in every control step
    if not all(map(math.isfinite, v.tolist())):
        raise ParameterError(f"{name} must be finite, got {v}; give {size} finite number{'s' if size > 1 else ''}")
    return v


#: MuJoCo models compiled from XML, one per distinct XML text (`compiled_model`)
_COMPILED: dict[str, mujoco.MjModel] = {}
_COMPILED_LIMIT = 64


def compiled_model(xml: str) -> mujoco.MjModel:
    """A fresh MjModel of `xml`: compiled once per distinct text, then copied (mj_copyModel, a few
    times faster than compiling). Each call returns a model of its own, so one that a scene
    changes (friction, a solver setting) changes no other."""
    model = _COMPILED.get(xml)
    if model is None:
        if len(_COMPILED) >= _COMPILED_LIMIT:
            _COMPILED.pop(next(iter(_COMPILED)))
        model = _COMPILED[xml] = mujoco.MjModel.from_xml_string(xml)
    return _copy_model(model)


def _copy_model(model: mujoco.MjModel) -> mujoco.MjModel:
    return copy.deepcopy(model)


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

    def task_space_inertia(self, q, J=None):
        """`Λ(q) = (J M⁻¹ Jᵀ)⁻¹`, the mass the tip feels like in task space; `J`: the Jacobian at `q`, if
        the caller has it already (a controller that also needs it for its torques)."""
        J = self.jacobian(q) if J is None else J
        return np.linalg.inv(J @ np.linalg.solve(self.mass_matrix(q), J.T))


class Plant:
    """The true robot and its environment in one MuJoCo model, ready to simulate.

    Built by `course_lib.planar_arm` or `course_lib.boom_leg`, not by hand.
    """

    def __init__(self, name, mj_model, params, *, site, task_axes, robot_joints,
                 tip_geom, environment_bodies, build_model, max_speed, extras=None,
                 home=None, state_type=SimpleNamespace, check_start=None):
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
        self.extras = extras            # optional extras(state) -> None, adding fields per step
        self.state_type = state_type    # the class of the controller's state (may derive fields)
        self._check_start = check_start
        self.home = np.zeros(self.n) if home is None else np.asarray(home, float)
        self._build_model = build_model
        self.true_model = build_model(params)
        self._jac = np.zeros((3, mj_model.nv))
        self._jac_index = np.array([[r * mj_model.nv + c for c in self.dof_index] for r in self.task_axes])
        self._f6 = np.zeros(6)
        self._no_force = np.zeros(len(self.task_axes))
        names = {mj_model.sensor(i).name for i in range(mj_model.nsensor)}
        if "contact_force" in names:  # the contact sensor reads [found, fx, fy, fz]
            self._sensor = mj_model.sensor("contact_force").adr[0]
            self._force_index = self._sensor + 1 + np.array(self.task_axes)
        else:
            self._sensor = None
        self.sensor_layout = _sensor_layout(mj_model, robot_joints, self.task_axes, self._sensor, names)

    def check_start(self, q, given=True):
        """Raise a ParameterError if the robot at joint position `q` starts inside (or behind)
        its environment; `given` says whether the user chose `q` (else it is the home pose)."""
        if self._check_start is not None:
            self._check_start(q, given)

    def internal_model(self, mass_scale=1.0, **overrides):
        """The controller's model of the robot: exact by default.

        `mass_scale` multiplies every link mass (and inertia), e.g. 1.2 for a model
        that believes the links 20 % heavier than they are, or one factor per body (2 numbers);
        other keyword arguments replace single parameters (e.g. `m1=1.3`). The environment
        is never part of it.
        """
        what = "a positive number (e.g. 1.2: every mass 20 % heavier) or 2 positive numbers, one per body"
        if np.ndim(mass_scale) == 0:
            scale = as_number("mass_scale", mass_scale, what, positive=True)
        else:
            try:
                scale = as_vector("mass_scale", mass_scale, 2)
            except ParameterError as error:
                raise type(error)(f"mass_scale must be {what}, got {_given(mass_scale)}") from None
            if not np.all(scale > 0):
                raise ParameterError(f"mass_scale must be {what}, got {_shown(mass_scale)}")
        known = {f.name for f in dataclasses.fields(self.params)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ParameterError(f"internal_model got unknown parameter(s) {unknown}; the {self.name} "
                                 f"knows {sorted(known)}")
        return self._build_model(self.params.with_model_error(scale, **overrides))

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


def _as_slice(indices):
    """A slice for evenly spaced indices (a view, cheap to take), else the index array."""
    indices = [int(i) for i in indices]
    if len(indices) == 1:
        return slice(indices[0], indices[0] + 1)
    step = indices[1] - indices[0]
    if step > 0 and all(b - a == step for a, b in zip(indices, indices[1:])):
        return slice(indices[0], indices[-1] + 1, step)
    return np.array(indices)


def _sensor_layout(m, joints, task_axes, contact, names):
    """Where the simulation loop reads the state in `sensordata` (see `arm.add_state_sensors`):
    `qpos` (all joints), `q`, `dq`, `x`, `dx`, `F` (slices) and `found` (index of the contact
    count, or None); None if the model lacks these sensors."""
    every_joint = [m.joint(i).name for i in range(m.njnt)]
    wanted = [f"{j}_pos" for j in every_joint] + [f"{j}_vel" for j in joints] + ["tip_pos", "tip_vel"]
    if not set(wanted) <= names or m.nq != m.njnt:  # (every joint a hinge or a slide)
        return None
    adr = {name: int(m.sensor(name).adr[0]) for name in wanted}
    by_qpos = sorted(every_joint, key=lambda j: m.joint(j).qposadr[0])
    return SimpleNamespace(
        qpos=_as_slice([adr[f"{j}_pos"] for j in by_qpos]),
        q=_as_slice([adr[f"{j}_pos"] for j in joints]),
        dq=_as_slice([adr[f"{j}_vel"] for j in joints]),
        x=_as_slice([adr["tip_pos"] + a for a in task_axes]),
        dx=_as_slice([adr["tip_vel"] + a for a in task_axes]),
        found=None if contact is None else int(contact),
        F=None if contact is None else _as_slice([contact + 1 + a for a in task_axes]))
