"""Assignment 04's target model M_d ẍ_c + B_d ẋ_c + K_d (x_c - x_r) = f_e: exact (python-control)
and stepped by the semi-implicit Euler map, how fast a step may be, and the discretisation demo."""

from __future__ import annotations

import control
import numpy as np

# Captured at import (the notebook's first cell): a student's cell that replaces them changes no check.
_forced_response, _ss = control.forced_response, control.ss
_solve, _inv, _eigvals = np.linalg.solve, np.linalg.inv, np.linalg.eigvals


def target_model(M_d, B_d, K_d):
    """M_d ẍ_c + B_d ẋ_c + K_d (x_c - x_r) = f_e as a python-control state-space system:
    state [x_c - x_r, ẋ_c], input f_e (N), output x_c - x_r (m); n×n matrices or numbers."""
    M_d, B_d, K_d = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (M_d, B_d, K_d))
    n = M_d.shape[0]
    zero, eye = np.zeros((n, n)), np.eye(n)
    A = np.block([[zero, eye], [-_solve(M_d, K_d), -_solve(M_d, B_d)]])
    return _ss(A, np.vstack([zero, _inv(M_d)]), np.hstack([eye, zero]), np.zeros((n, n)))


def exact_response(M_d, B_d, K_d, x_r, x0, dx0, t, f):
    """x_c(t) of the target from x0, dx0 under the force samples f (rows: times t), exact for a
    force that is linear between the samples (python-control's forced_response)."""
    x_r = np.atleast_1d(np.asarray(x_r, dtype=float))
    state0 = np.concatenate([np.atleast_1d(np.asarray(x0, float)) - x_r, np.atleast_1d(np.asarray(dx0, float))])
    f = np.asarray(f, dtype=float).reshape(len(t), -1)
    response = _forced_response(target_model(M_d, B_d, K_d), np.asarray(t, float), f.T, state0)
    return np.asarray(response.outputs).reshape(len(x_r), len(t)).T + x_r




def semi_implicit_map(M_d, B_d, K_d, dt):
    """(Phi, Gamma): one semi-implicit Euler period of the target as a linear map,
    [x_c - x_r, ẋ_c] <- Phi [x_c - x_r, ẋ_c] + Gamma f_e (1 axis or n×n matrices)."""
    M_d, B_d, K_d = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (M_d, B_d, K_d))
    n = M_d.shape[0]
    a_x, a_v, a_f = -_solve(M_d, K_d), -_solve(M_d, B_d), _inv(M_d)
    eye = np.eye(n)
    velocity = np.hstack([a_x * dt, eye + a_v * dt])                   # v' = v + dt (a_x x + a_v v + a_f f)
    position = np.hstack([eye, np.zeros((n, n))]) + dt * velocity      # x' = x + dt v'
    Gamma = np.vstack([a_f * dt * dt, a_f * dt])
    return np.vstack([position, velocity]), Gamma


def own_step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
    """The course's own semi-implicit step through `semi_implicit_map`, (x_c, dx_c) as arrays: the
    discretisation demo's step, and what the checks refuse as an answer (by identity)."""
    x_c, dx_c, f_e, x_r = [np.atleast_1d(np.asarray(value, dtype=float)) for value in (x_c, dx_c, f_e, x_r)]
    Phi, Gamma = semi_implicit_map(M_d, B_d, K_d, dt)
    new = Phi @ np.concatenate([x_c - x_r, dx_c]) + Gamma @ f_e
    return x_r + new[:x_c.size], new[x_c.size:]


def step_growth(M_d, B_d, K_d, dt):
    """Spectral radius of one semi-implicit Euler step of the target (1 axis or matrices): below 1
    the discrete outer loop settles, above 1 it blows up, however the target was meant."""
    return float(np.max(np.abs(_eigvals(semi_implicit_map(M_d, B_d, K_d, dt)[0]))))


#: The two targets of section 2 of the notebook: (M_d, B_d, K_d), one axis.
DISCRETE_TARGETS = {"example: M_d = 1 kg, K_d = 400 N/m": (1.0, 40.0, 400.0),
                    "stiff: M_d = 0.1 kg, K_d = 1e5 N/m": (0.1, 140.0, 1e5)}


def stable_period(M_d, B_d, K_d, longest=0.5):
    """The longest control period (s) for which the semi-implicit step of the target settles."""
    low, high = 1e-6, longest
    for _ in range(60):   # bisection on the period
        period = (low + high) / 2
        low, high = (period, high) if step_growth(M_d, B_d, K_d, period) < 1.0 else (low, period)
    return low


def discretisation_errors(rates=(1000.0, 100.0), force=5.0, duration=0.6):
    """The example target under a `force` step from rest, stepped by the semi-implicit step at each
    rate, against the exact solution: {"runs": {rate: (t, x_c)}, "errors": {rate: largest error (m)},
    "exact": (t, x_c), "limits": {target name: stable_period}}."""
    M_d, B_d, K_d = DISCRETE_TARGETS["example: M_d = 1 kg, K_d = 400 N/m"]
    runs, errors = {}, {}
    for rate in rates:
        t = np.arange(int(round(duration * rate)) + 1) / rate
        x_c, dx_c, out = 0.0, 0.0, [0.0]
        for _ in t[1:]:
            x_c, dx_c = own_step(x_c, dx_c, force, 0.0, M_d, B_d, K_d, 1.0 / rate)
            out.append(float(x_c[0]))
        exact = exact_response(M_d, B_d, K_d, 0.0, 0.0, 0.0, t, np.full((len(t), 1), force))[:, 0]
        runs[rate], errors[rate] = (t, np.array(out)), float(np.max(np.abs(np.array(out) - exact)))
    fine = np.linspace(0.0, duration, 1201)
    exact = exact_response(M_d, B_d, K_d, 0.0, 0.0, 0.0, fine, np.full((len(fine), 1), force))[:, 0]
    limits = {name: stable_period(*target) for name, target in DISCRETE_TARGETS.items()}
    return {"runs": runs, "errors": errors, "exact": (fine, exact), "limits": limits}

