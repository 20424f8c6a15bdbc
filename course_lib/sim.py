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
"""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import mujoco
import numpy as np

from .robot import Plant, as_vector


class SimulationError(RuntimeError):
    """The simulation could not go on; the message says when and why."""


class ControllerError(SimulationError):
    """The controller raised, or returned something that is not a torque per joint."""


class UnstableSimulationError(SimulationError):
    """The state diverged (NaN, runaway speed): usually gains too high for the time step."""


class Trajectory(SimpleNamespace):
    """Recorded arrays, one row per control step: `t`, `q`, `dq`, `x`, `dx`, `F`,
    `tau`, `in_contact`, `log` (a dict of arrays the controller logged), and `qpos`
    (MuJoCo's whole position vector, environment included, for animations)."""

    def steady(self, name, window=0.2):
        """Mean of a recorded signal over the last `window` seconds (e.g. the steady force)."""
        values = self.log[name] if name in self.log else getattr(self, name)
        return np.mean(values[self.t >= self.t[-1] - window], axis=0)

    def __repr__(self):
        return (f"<Trajectory of {self.plant.name}: {len(self.t)} steps, "
                f"{self.t[-1]:.3f} s, logged {sorted(self.log)}>")


_CHECK_EVERY = 50  # steps between divergence checks (cheap, and errors still name the step)
_BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
              mujoco.mjtWarning.mjWARN_BADQPOS)


def _where(k, t):
    return f"at step {k} (t = {t:.3f} s)"


def _unstable(k, t, what):
    return UnstableSimulationError(
        f"the simulation became unstable {_where(k, t)}: {what}. This usually means the "
        f"controller's gains are too high for the control rate: try lower gains, more damping, "
        f"or a smaller time step (a higher control_rate and a smaller plant timestep).")


def _torques(out, k, t, n, log_names):
    """Check the controller's output and split off its log entries."""
    if type(out) is np.ndarray and out.shape == (n,) and out.dtype == np.float64:
        if math.isfinite(out.sum()):  # the common case, checked quickly
            return out, None
    info = None
    if isinstance(out, tuple) and len(out) == 2 and isinstance(out[1], dict):
        out, info = out
    try:
        tau = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        raise ControllerError(f"the controller returned {out!r} {_where(k, t)}; expected {n} "
                              f"actuator torque(s) or force(s) as an array of shape ({n},)") from None
    if tau.shape != (n,):
        hint = (" Flatten it with np.ravel(tau), or compute J.T @ F with F of shape (m,)."
                if tau.size == n else "")
        raise ControllerError(f"the controller returned an array of shape {tau.shape} {_where(k, t)}; "
                              f"expected shape ({n},), one torque (or force) per actuator.{hint}")
    if not math.isfinite(tau.sum()):
        raise ControllerError(f"the controller returned {tau} {_where(k, t)}; torques must be finite "
                              f"numbers (check for a division by zero, or an integral that blew up)")
    if info is not None and log_names is not None and set(info) != log_names:
        raise ControllerError(f"the controller logged {sorted(info)} {_where(k, t)} but {sorted(log_names)} "
                              f"before; log the same names at every step")
    return tau, info


def simulate(plant: Plant, controller, duration, q0=None, dq0=None, model=None,
             control_rate=1000.0, external_force=None, force_delay=0.0, progress=True):
    """Run `controller` on `plant` for `duration` seconds and return a `Trajectory`.

    `q0`, `dq0`: initial joint state (default: the plant's home pose, at rest).
    `model`: the controller's internal model (default: the exact one).
    `control_rate`: controller calls per second (Hz); the physics may step faster.
    `external_force(t) -> array` (or a constant array): a force in task space applied
    *to* the robot's tip by someone else (a hand, a test), N.
    `force_delay`: extra delay of the measured contact force, s (a slow sensor).
    `progress`: print a line every 2 s of computing time, for long runs (False: never).
    """
    m, d = plant.mj_model, plant.mj_data
    n, nu, dt = plant.n, m.nu, m.opt.timestep
    model = plant.true_model if model is None else model
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    if not (math.isfinite(control_rate) and control_rate > 0):
        raise ValueError(f"control_rate must be a positive number of Hz, got {control_rate!r}")
    substeps = round(1.0 / (control_rate * dt))
    if substeps < 1 or abs(substeps * dt * control_rate - 1.0) > 1e-6:
        raise ValueError(f"control_rate {control_rate} Hz must divide the physics rate {1 / dt:.0f} Hz "
                         f"(e.g. {1 / dt:.0f}, {1 / dt / 2:.0f} or {1 / dt / 5:.0f} Hz)")
    if not force_delay >= 0:
        raise ValueError(f"force_delay must be zero or positive seconds, got {force_delay!r}")
    steps = int(round(duration * control_rate))
    period = 1.0 / control_rate
    delay_steps = int(round(force_delay * control_rate))

    mujoco.mj_resetData(m, d)
    d.qpos[plant.qpos_index] = plant.home if q0 is None else as_vector("q0", q0, n)
    d.qvel[plant.dof_index] = 0.0 if dq0 is None else as_vector("dq0", dq0, n)
    mujoco.mj_forward(m, d)
    if hasattr(controller, "reset"):
        controller.reset()

    if external_force is not None and not callable(external_force):
        constant = as_vector("external_force", external_force, len(plant.task_axes))
        external_force = lambda t: constant  # noqa: E731
    n_task, axes, site = len(plant.task_axes), plant.task_axes, plant.site
    qi, vi = _index(plant.qpos_index), _index(plant.dof_index)
    jac, jac_index = np.zeros((3, m.nv)), plant._jac_index
    T = np.arange(steps) * period
    Q, DQ = np.empty((steps, n)), np.empty((steps, n))
    X, DX = np.empty((steps, n_task)), np.empty((steps, n_task))
    F, TAU = np.empty((steps, n_task)), np.empty((steps, nu))
    QPOS, CONTACT = np.empty((steps, m.nq)), np.zeros(steps, dtype=bool)
    logs, log_names = {}, None
    contact_history = [plant.measure_contact()] * (delay_steps + 1)
    extras = plant.extras
    started, next_report = time.perf_counter(), 2.0

    for k, t in enumerate(T.tolist()):
        # 1. measure: kinematics of the current state (mj_step1), contact force of the last step
        mujoco.mj_step1(m, d)
        mujoco.mj_jacSite(m, d, jac, None, site)
        J = jac.take(jac_index)
        measured_force, touching = contact_history[0]
        q, dq = d.qpos[qi].copy(), d.qvel[vi].copy()
        state = SimpleNamespace(t=t, q=q, dq=dq, x=d.site_xpos[site].take(axes), dx=J @ dq,
                                F=measured_force, in_contact=touching)
        if extras is not None:
            extras(state)
        Q[k], DQ[k], X[k], DX[k], F[k], QPOS[k], CONTACT[k] = q, dq, state.x, state.dx, measured_force, d.qpos, touching
        # 2. control
        try:
            out = controller(state, model)
        except Exception as error:
            raise ControllerError(f"the controller raised {type(error).__name__}: {error} "
                                  f"{_where(k, t)}") from error
        tau, info = _torques(out, k, t, nu, log_names)
        TAU[k] = tau
        if info is not None:
            if log_names is None:
                log_names = set(info)
                logs = {name: [] for name in info}
            for name, value in info.items():
                logs[name].append(value)
        # 3. act and integrate
        d.ctrl[:] = tau
        if external_force is not None:
            d.qfrc_applied[vi] = J.T @ as_vector("external_force(t)", external_force(t), n_task)
        mujoco.mj_step2(m, d)
        for _ in range(substeps - 1):
            mujoco.mj_step(m, d)
        if delay_steps:
            contact_history.append(plant.measure_contact())
            del contact_history[0]
        else:
            contact_history[0] = plant.measure_contact()
        # 4. guard against divergence
        if k % _CHECK_EVERY == _CHECK_EVERY - 1 or k == steps - 1:
            _check_stability(plant, d, DQ, k, T)
            if progress and time.perf_counter() - started > next_report:
                print(f"  simulated {t:.1f} of {duration:.1f} s ...", flush=True)
                next_report += 2.0

    log = {name: np.asarray(values) for name, values in logs.items()}
    return Trajectory(plant=plant, t=T, q=Q, dq=DQ, x=X, dx=DX, F=F, tau=TAU,
                      in_contact=CONTACT, qpos=QPOS, log=log, control_rate=control_rate)


def _index(indices):
    """A slice where the indices are contiguous (cheaper to read than a fancy index)."""
    if np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices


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
