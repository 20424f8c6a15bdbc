"""The simulation loop: run a controller on a plant and record what happened.

A controller is a function `controller(state, model) -> tau` (or an object with
that `__call__`, and optionally a `reset()` the loop calls before the run). It is
called once per control step with the measured `state` and the controller's
internal `model` (a `RobotModel`, which may be wrong on purpose). It returns one
torque (or force) per actuator (the arm has 2, the leg 1: its boom is passive),
or `(tau, {"name": value, ...})` to log values.

`state` holds `t`, `q`, `dq` (joints), `x`, `dx` (task space), `F` (the measured
contact force the robot applies on the environment, world frame), `in_contact`,
and whatever the plant adds (the leg adds `leg_length`, `hip_height`, ...). The
force is measured on the last physics step, so it lags by one step (as a sensor would).
MuJoCo's sensors compute the whole state in C at each step (see `arm.add_state_sensors`);
the loop copies their row once, hands the controller fresh arrays from it, and keeps the
row as the record.

Bad input gets a course message that names the parameter, what was given and what would
work (`robot.ParameterError`, a ValueError; `ParameterTypeError` for the wrong kind of
value, also a TypeError): a start inside the environment, a run longer than
`MAX_DURATION`, a torque beyond `MAX_TORQUE`, a control rate that does not divide the
physics rate, ...
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import mujoco
import numpy as np

from .robot import ParameterError, ParameterTypeError, Plant, RobotModel, _given, as_number, as_vector


class SimulationError(RuntimeError):
    """The simulation could not go on; the message says when and why."""


class ControllerError(SimulationError):
    """The controller raised, or returned something that is not a torque per joint."""


class UnstableSimulationError(SimulationError):
    """The state diverged (NaN, runaway speed): usually gains too high for the time step."""


_RECORDED = ("t", "q", "dq", "x", "dx", "F", "tau", "in_contact", "qpos")


class Trajectory(SimpleNamespace):
    """Recorded arrays, one row per control step: `t`, `q`, `dq`, `x`, `dx`, `F`,
    `tau`, `in_contact`, `log` (a dict of arrays the controller logged), and `qpos`
    (MuJoCo's whole position vector, environment included, for animations)."""

    def steady(self, name, window=0.2):
        """Mean of a recorded signal over the last `window` seconds (e.g. the steady force)."""
        if name in self.log:
            values = self.log[name]
        elif name in _RECORDED or name in vars(self) and isinstance(vars(self)[name], np.ndarray):
            values = getattr(self, name)
        else:
            raise ParameterError(f"steady({name!r}): the trajectory recorded no signal named {name!r}; "
                                 f"use one of {list(_RECORDED)} or a logged name {sorted(self.log)}")
        return np.mean(values[self.t >= self.t[-1] - window], axis=0)

    def until(self, duration):
        """The first `duration` seconds of the run (its first round(duration * control_rate) steps) as a
        Trajectory of their own: what a run of that duration records, without simulating it again (the
        simulation is deterministic, and a controller that does not look at the run's length cannot tell)."""
        duration = as_number("duration", duration, f"a positive number of seconds, at most the run's "
                             f"{len(self.t) / self.control_rate:g} s", positive=True, example=1.0)
        steps = int(round(duration * self.control_rate))
        if not 1 <= steps <= len(self.t):
            raise ParameterError(f"until({duration:g}): the run is {len(self.t) / self.control_rate:g} s long "
                                 f"({len(self.t)} steps); give a duration from one step to that")
        fields = {}
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray) and value.shape[:1] == self.t.shape:
                value = value[:steps].copy()
            elif name == "log":
                value = {key: np.asarray(v)[:steps].copy() for key, v in value.items()}
            fields[name] = value
        return Trajectory(**fields)

    def __repr__(self):
        return (f"<Trajectory of {self.plant.name}: {len(self.t)} steps, "
                f"{self.t[-1]:.3f} s, logged {sorted(self.log)}>")


_CHECK_EVERY = 50  # steps between divergence checks (cheap, and errors still name the step)
_BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
              mujoco.mjtWarning.mjWARN_BADQPOS)
MAX_DURATION = 600.0   # s of simulated time in one run
MAX_STEPS = 1_000_000  # recorded control steps in one run (a few hundred MB of arrays)
MAX_TORQUE = 1e7       # N·m (or N): no course robot needs more; MuJoCo drops |ctrl| > 1e10 silently


def _where(k, t):
    return f"at step {k} (t = {t:.3f} s)"


def _unstable(k, t, what):
    return UnstableSimulationError(
        f"the simulation became unstable {_where(k, t)}: {what}. This usually means the "
        f"controller's gains are too high for the control rate: try lower gains, more damping, "
        f"or a smaller time step (a higher control_rate and a smaller plant timestep).")


def _append_log(logs, info, k, t):
    """Append one step's logged values; the names must be the same at every step."""
    if k == 0 and not logs:
        logs.update({name: [] for name in info})
    elif info.keys() != logs.keys():
        raise ControllerError(f"the controller logged {sorted(info)} {_where(k, t)} but {sorted(logs)} "
                              f"before; log the same names at every step")
    for name, value in info.items():
        logs[name].append(value)


def _torques(out, k, t, n, guard):
    """Check the controller's torques, as an array of shape (n,) (the loop's slow path)."""
    if out is None:
        raise ControllerError(f"the controller returned None {_where(k, t)}; expected {n} actuator "
                              f"torque(s) or force(s) as an array of shape ({n},). Did you forget `return`?")
    try:
        tau = np.asarray(out)
        if tau.dtype.kind not in "iuf":  # strings, bools, None inside a list
            raise TypeError
        tau = tau.astype(float)
    except (TypeError, ValueError):
        raise ControllerError(f"the controller returned {out!r} {_where(k, t)}; expected {n} "
                              f"actuator torque(s) or force(s) as an array of shape ({n},)") from None
    if tau.shape != (n,):
        hint = (" Flatten it with np.ravel(tau), or compute J.T @ F with F of shape (m,)."
                if tau.size == n else "")
        raise ControllerError(f"the controller returned an array of shape {tau.shape} {_where(k, t)}; "
                              f"expected shape ({n},), one torque (or force) per actuator.{hint}")
    if not np.all(np.isfinite(tau)):
        raise ControllerError(f"the controller returned {tau} {_where(k, t)}; torques must be finite "
                              f"numbers (check for a division by zero, or an integral that blew up)")
    if np.max(np.abs(tau)) > MAX_TORQUE:
        guard(k)  # a diverging state explains a huge torque best
        shown = ", ".join(f"{value:.3g}" for value in tau)
        raise ControllerError(f"the controller returned [{shown}] {_where(k, t)}: beyond ±{MAX_TORQUE:.0e} "
                              f"(N·m or N), far more than the course's robots can use (tens of N·m) and "
                              f"more than MuJoCo applies faithfully. Check the units and the gains.")
    return tau


def simulate(plant: Plant, controller, duration, q0=None, dq0=None, model=None,
             control_rate=1000.0, external_force=None, force_delay=0.0, progress=True):
    """Run `controller` on `plant` for `duration` seconds and return a `Trajectory`.

    `q0`, `dq0`: initial joint state (default: the plant's home pose, at rest); a start
    inside (or behind) the wall, table or ground is refused.
    `model`: the controller's internal model (default: the exact one).
    `control_rate`: controller calls per second (Hz); the physics may step faster.
    `external_force(t) -> array` (or a constant array): a force in task space applied
    *to* the robot's tip by someone else (a hand, a test), N.
    `force_delay`: extra delay of the measured contact force, s (a slow sensor).
    `progress`: print a line every 2 s of computing time, for long runs (False: never).
    Runs are at most `MAX_DURATION` s and `MAX_STEPS` control steps long; torques beyond
    ±`MAX_TORQUE` are refused.
    """
    if not isinstance(plant, Plant):
        raise ParameterTypeError(f"plant must be a robot built by course_lib, e.g. cl.planar_arm() or "
                                 f"cl.boom_leg(), got {_given(plant)}")
    m, d = plant.mj_model, plant.mj_data
    n, nu, dt = plant.n, m.nu, m.opt.timestep
    layout = plant.sensor_layout
    if layout is None:
        raise ParameterError(f"plant {plant.name!r} lacks the sensors simulate reads (see "
                             f"course_lib.arm.add_state_sensors): build it with cl.planar_arm() or cl.boom_leg()")
    _check_controller(controller)
    model = _check_model(plant, model)
    duration, control_rate, substeps, steps, delay_steps = _check_timing(
        dt, duration, control_rate, force_delay)
    period = 1.0 / control_rate
    q_start = plant.home if q0 is None else as_vector("q0", q0, n)
    plant.check_start(q_start, given=q0 is not None)
    n_task, site = len(plant.task_axes), plant.site
    if external_force is not None and not callable(external_force):
        constant = as_vector("external_force", external_force, n_task)
        external_force = lambda t: constant  # noqa: E731

    mujoco.mj_resetData(m, d)
    d.qpos[plant.qpos_index] = q_start
    d.qvel[plant.dof_index] = 0.0 if dq0 is None else as_vector("dq0", dq0, n)
    mujoco.mj_forward(m, d)  # also measures the contact of the start pose
    if hasattr(controller, "reset"):
        controller.reset()

    # MuJoCo's sensors hold the whole state the controller sees (see Plant.sensor_layout);
    # one row of them per step is the record, from which q, dq, x, dx and F are read afterwards
    ctrl, sensordata, vi = d.ctrl, d.sensordata, plant.dof_index
    q_at, dq_at, x_at, dx_at, F_at, found = (layout.q, layout.dq, layout.x, layout.dx, layout.F, layout.found)
    State, extras, no_force = plant.state_type, plant.extras, plant._no_force
    jac, jac_index = np.zeros((3, m.nv)), plant._jac_index
    step1, step2, step = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step
    T = np.arange(steps) * period
    SENS, TAU = np.empty((steps, m.nsensordata)), np.empty((steps, nu))
    shape, torque_bound = (nu,), MAX_TORQUE ** 2
    logs = {}
    started, next_report = time.perf_counter(), 2.0
    next_check = min(_CHECK_EVERY, steps) - 1

    def guard(k):
        _check_stability(plant, d, SENS[:, dq_at], k, T)

    for k, t in enumerate(T.tolist()):
        # 1. measure: mj_step1 computes positions and velocities now, and runs the sensors on
        #    them; the contact sensor still holds the force of the last physics step
        step1(m, d)
        s = sensordata.copy()
        SENS[k] = s
        if found is None:
            F, touching = no_force.copy(), False
        elif delay_steps:  # the force of `delay_steps` control steps ago (the start's before that)
            seen = SENS[max(k - delay_steps, 0)]
            F, touching = seen[F_at].copy(), seen.item(found) > 0
        else:
            F, touching = s[F_at], s.item(found) > 0
        state = State(t=t, q=s[q_at], dq=s[dq_at], x=s[x_at], dx=s[dx_at], F=F, in_contact=touching)
        if extras is not None:
            extras(state)
        # 2. control
        try:
            out = controller(state, model)
        except Exception as error:
            raise ControllerError(f"the controller raised {type(error).__name__}: {error} "
                                  f"{_where(k, t)}") from error
        if type(out) is tuple and len(out) == 2 and type(out[1]) is dict:
            out, info = out
            _append_log(logs, info, k, t)
        if type(out) is np.ndarray and out.shape == shape and out.dtype == np.float64 \
                and out.dot(out) <= torque_bound:  # the common case, checked quickly (NaN fails too)
            tau = out
        else:
            tau = _torques(out, k, t, nu, guard)
        TAU[k] = tau
        # 3. act and integrate
        ctrl[:] = tau
        if external_force is not None:
            mujoco.mj_jacSite(m, d, jac, None, site)
            d.qfrc_applied[vi] = jac.take(jac_index).T @ _external_force(external_force, t, k, n_task)
        step2(m, d)
        if substeps > 1:
            for _ in range(substeps - 1):
                step(m, d)
        # 4. guard against divergence
        if k == next_check:
            guard(k)
            next_check = min(k + _CHECK_EVERY, steps - 1)
            if progress and time.perf_counter() - started > next_report:
                print(f"  simulated {t:.1f} of {duration:.1f} s ...", flush=True)
                next_report += 2.0

    if logs and len(next(iter(logs.values()))) != steps:
        raise ControllerError("the controller logged values at some steps only; return (tau, log) at every "
                              "step, or tau alone at every step")
    return Trajectory(plant=plant, t=T, **_recorded(SENS, layout, delay_steps, no_force),
                      tau=TAU, log={name: np.asarray(v) for name, v in logs.items()},
                      control_rate=control_rate)


def _recorded(SENS, layout, delay_steps, no_force):
    """The per-step record of the state the controller saw, read from the sensor rows."""
    steps = len(SENS)
    record = dict(qpos=SENS[:, layout.qpos].copy(), q=SENS[:, layout.q].copy(), dq=SENS[:, layout.dq].copy(),
                  x=SENS[:, layout.x].copy(), dx=SENS[:, layout.dx].copy())
    if layout.found is None:
        record.update(F=np.tile(no_force, (steps, 1)), in_contact=np.zeros(steps, dtype=bool))
    else:
        seen = np.maximum(np.arange(steps) - delay_steps, 0)  # the row each step's force came from
        record.update(F=SENS[seen][:, layout.F], in_contact=SENS[seen, layout.found] > 0)
    return record


def _external_force(external_force, t, k, n_task):
    try:
        value = external_force(t)
    except Exception as error:
        raise SimulationError(f"external_force raised {type(error).__name__}: {error} {_where(k, t)}") from error
    try:
        return as_vector("external_force(t)", value, n_task)
    except ParameterError as error:
        raise type(error)(f"external_force(t) returned {_given(value)} {_where(k, t)}; it must return the "
                          f"force on the tip in N, {n_task} number(s) along the task axes (an array of "
                          f"shape ({n_task},))") from None


def _check_controller(controller):
    if isinstance(controller, type):
        raise ParameterTypeError(f"controller is the class {controller.__name__}, not a controller: pass an "
                                 f"instance, e.g. {controller.__name__}(...)")
    if not callable(controller):
        raise ParameterTypeError(f"controller must be a function controller(state, model) -> tau (or an "
                                 f"object with that __call__), got {_given(controller)}")


def _check_model(plant, model):
    if model is None:
        return plant.true_model
    if isinstance(model, Plant):
        raise ParameterTypeError("model must be the controller's RobotModel, e.g. plant.true_model or "
                                 "plant.internal_model(mass_scale=1.2), got a Plant (the true robot and "
                                 "its environment)")
    if not isinstance(model, RobotModel) and not hasattr(model, "jacobian"):
        raise ParameterTypeError(f"model must be the controller's RobotModel, e.g. plant.true_model or "
                                 f"plant.internal_model(mass_scale=1.2), got {_given(model)}")
    if isinstance(model, RobotModel) and (model.n != plant.n or model.task_axes != plant.task_axes):
        raise ParameterError(f"model is a RobotModel of {model.n} joint(s) and task axes {model.task_axes}, "
                             f"but the {plant.name} has {plant.n} and {plant.task_axes}: use "
                             f"plant.internal_model(...) of this plant")
    return model


def _check_timing(dt, duration, control_rate, force_delay):
    """Validate duration, control_rate and force_delay; returns them with the step counts."""
    duration = as_number("duration", duration, f"a positive number of seconds (at most {MAX_DURATION:g} s)",
                         positive=True, example=2.0)
    control_rate = as_number("control_rate", control_rate, "a positive number of Hz", positive=True,
                             example=1000)
    physics_rate = 1.0 / dt
    substeps = round(physics_rate / control_rate)
    if substeps < 1 or abs(substeps * dt * control_rate - 1.0) > 1e-6:
        faster = (" (it cannot be faster than the physics)" if control_rate > physics_rate * (1 + 1e-9) else "")
        raise ParameterError(f"control_rate {control_rate:g} Hz must divide the physics rate {physics_rate:.0f} Hz "
                             f"(the plant's timestep {dt:g} s) by a whole number{faster}: e.g. "
                             f"{physics_rate:.0f}, {physics_rate / 2:.0f} or {physics_rate / 5:.0f} Hz")
    if duration > MAX_DURATION:
        raise ParameterError(f"duration {duration:g} s is longer than one run may be (at most {MAX_DURATION:g} s "
                             f"of simulated time): split it into shorter runs, or simulate less")
    steps = int(round(duration * control_rate))
    if steps < 1:
        raise ParameterError(f"duration {duration:g} s is shorter than one control period "
                             f"({1 / control_rate:g} s at control_rate {control_rate:g} Hz): give at least that")
    if steps > MAX_STEPS:
        raise ParameterError(f"duration {duration:g} s at control_rate {control_rate:g} Hz would record {steps:,} "
                             f"steps, more than the {MAX_STEPS:,} a run may record: use a shorter duration "
                             f"(at most {MAX_STEPS / control_rate:g} s at this rate) or a lower control_rate")
    force_delay = as_number("force_delay", force_delay, "zero or a positive number of seconds", minimum=0.0,
                            example=0.005)
    delay_steps = int(round(force_delay * control_rate))
    if abs(delay_steps / control_rate - force_delay) > 1e-9 + 1e-6 * force_delay:
        period = 1.0 / control_rate
        raise ParameterError(f"force_delay {force_delay:g} s is not a whole number of control periods "
                             f"({period:g} s at {control_rate:g} Hz): use e.g. {delay_steps * period:g} or "
                             f"{(delay_steps + 1) * period:g} s")
    return duration, control_rate, substeps, steps, delay_steps


def _check_stability(plant, d, DQ, k, T):
    start = max(0, k - _CHECK_EVERY + 1)
    for name in _BAD_STATE:
        if d.warning[name].number > 0:
            raise _unstable(k, T[k], "MuJoCo found the accelerations or velocities out of bounds "
                                     f"between t = {T[start]:.3f} s and {T[k]:.3f} s")
    block = np.abs(DQ[start:k + 1])
    bad = ~np.isfinite(block) | (block > plant.max_speed)
    if bad.any():
        first = start + int(np.argmax(bad.any(axis=1)))
        speed = np.max(np.abs(DQ[first]))
        raise _unstable(first, T[first], f"a joint moved at {speed:.3g} (limit {plant.max_speed:g} "
                                         f"rad/s or m/s)")
