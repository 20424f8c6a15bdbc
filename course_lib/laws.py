"""The lesson's control laws: one function per equation, the same argument names everywhere.

Like the Modern Robotics library, every equation of the lesson is one plain function
of numbers and arrays, with its units and a worked example (`tests/test_laws.py` runs
the examples). Controllers in the assignment modules are built from these; the grading
checks compare a student's law with them.

Symbols, one meaning each (as in every notebook):

    J, M, g        Jacobian [x, z] by joints, joint mass matrix (kg, kg·m²), gravity torques (N·m)
    F, F_d, F_e    force the tip applies on the environment, its desired value, F_e = F_d - F (N)
    f, f_d         the same for one direction (N)
    x, dx, ddx     tip position (m), velocity (m/s), acceleration (m/s²); x_r reference, x_c
                   compliant reference (admittance), x_com position command (direct force)
    M_d, B_d, K_d  desired (target) inertia (kg), damping (N·s/m), stiffness (N/m)
    K_p, K_i, K_v  proportional, integral and derivative (velocity) gains of a feedback loop
    s              selection vector of hybrid control: 1 = force-controlled axis, 0 = motion
    dt             control period (s)

Gains and target parameters may be plain numbers (the same on every axis) or matrices.

    jacobian_transpose_torques(J, F, g=None)             tau = g + J^T F
    force_error(F_d, F)                                  F_e = F_d - F
    pi_force_step(F_d, F, integral, dt, K_p, K_i)        one step of the PI force law
    task_space_inertia(J, M)                             Lambda = (J M^-1 J^T)^-1
    target_force(x, dx, ddx, x_r, M_d, B_d, K_d)         M_d ddx + B_d dx + K_d (x - x_r)
    impedance_torques(J, Lambda, eta, x, dx, ddx, x_r, M_d, B_d, K_d)   the lesson's full law
    impedance_force(x, dx, x_r, B_d, K_d)                form 1: -B_d dx - K_d (x - x_r)
    force_feedback_impedance_force(F, Lambda, x, dx, x_r, M_d, B_d, K_d)  form 2, with a sensor
    admittance_step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt)   one step of the outer loop
    position_loop_force(x_c, x, dx, K_p, K_v, dx_c=0)    the inner position loop
    direct_force_offset(f_d, f, f_previous, K_p, K_v, dt)     x_e of direct force control
    hybrid_errors(x, x_d, F, F_d, s)                     s (F - F_d) + (1 - s) (x - x_d), per axis
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "gain", "jacobian_transpose_torques", "force_error", "pi_force_step", "task_space_inertia",
    "target_force", "impedance_torques", "impedance_force", "force_feedback_impedance_force",
    "admittance_step", "position_loop_force", "direct_force_offset", "hybrid_errors",
]


def _vector(name, value):
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} should be numbers (a float or an array), got {type(value).__name__} "
                        f"{value!r}.") from None
    return v


def gain(K, n, name="K"):
    """A gain or target parameter as an n x n matrix: a plain number means the same on every axis.

    >>> gain(2.0, 2)
    array([[2., 0.],
           [0., 2.]])
    >>> gain([[1, 2], [3, 4]], 2).shape
    (2, 2)
    """
    K = _vector(name, K)
    if K.ndim == 0:
        return float(K) * np.eye(n)
    if K.shape == (n,):
        return np.diag(K)
    if K.shape == (n, n):
        return K
    raise ValueError(f"{name} should be a plain number or a {n}x{n} matrix (for {n} axes), "
                     f"got an array of shape {K.shape}.")


def _apply(K, v, name):
    """K v for a gain K that is a plain number or a matrix (and v of any length)."""
    v = np.asarray(v, dtype=float)
    return gain(K, v.size, name) @ v.reshape(-1) if v.ndim else float(np.asarray(K, dtype=float)) * v


def _solve(A, b, name):
    """A^-1 b for a parameter A that is a plain number or a matrix."""
    b = np.asarray(b, dtype=float)
    if np.ndim(A) == 0:
        return b / float(A)
    return np.linalg.solve(gain(A, b.size, name), b.reshape(-1))


# --- 02: Jacobian-transpose torques and PI force feedback ---------------------------------------
def jacobian_transpose_torques(J, F, g=None):
    """Joint torques that make the tip apply the force F: tau = g + J^T F (N·m).

    J is n x m (n task directions, m joints), F has n entries (N), g has m (N·m) or is None.
    The lesson's Exercise 2, J = [[1, 2], [0, 1]]:

    >>> jacobian_transpose_torques([[1, 2], [0, 1]], [3, 1])
    array([3., 7.])
    >>> jacobian_transpose_torques([[1, 2], [0, 1]], [2, 0.5])
    array([2. , 4.5])
    """
    tau = np.asarray(J, dtype=float).T @ np.asarray(F, dtype=float)
    return tau if g is None else tau + np.asarray(g, dtype=float)


def force_error(F_d, F):
    """F_e = F_d - F (N): positive while the tip presses less than desired.

    >>> force_error([10.0, 0.0], [9.0, 0.5])
    array([ 1. , -0.5])
    """
    return np.asarray(F_d, dtype=float) - np.asarray(F, dtype=float)


def pi_force_step(F_d, F, integral, dt, K_p, K_i):
    """One control period of the PI force law; returns (F_command, new integral).

        F_e = F_d - F,   integral <- integral + F_e dt,   F_command = F_d + K_p F_e + K_i integral

    (N, N·s). The torques are then tau = g + J^T F_command. Updating the integral after
    using it is the same law one period later; the checks accept both orders.

    >>> F_command, integral = pi_force_step([10.0, 0.0], [9.0, 0.5], [0.1, -0.2], 0.001, 0.5, 20.0)
    >>> F_command, integral
    (array([12.52, -4.26]), array([ 0.101 , -0.2005]))
    """
    F_e = force_error(F_d, F)
    integral = np.asarray(integral, dtype=float) + F_e * dt
    return np.asarray(F_d, dtype=float) + _apply(K_p, F_e, "K_p") + _apply(K_i, integral, "K_i"), integral


# --- 03: impedance -------------------------------------------------------------------------------
def task_space_inertia(J, M):
    """The task-space inertia Lambda = (J M^-1 J^T)^-1 (kg), for any n x m J with n <= m.

    >>> task_space_inertia([[1.0, 0.0]], [[2.0, 0.0], [0.0, 1.0]])
    array([[2.]])
    """
    J, M = np.asarray(J, dtype=float), np.asarray(M, dtype=float)
    return np.linalg.inv(J @ np.linalg.solve(M, J.T))


def target_force(x, dx, ddx, x_r, M_d, B_d, K_d):
    """The external force the target behaviour answers with: M_d ddx + B_d dx + K_d (x - x_r) (N).

    The lesson's cosine exercise at t = 0, x = cos(10 t), m_d = 0.01, b_d = 0, k_d = 3:

    >>> float(target_force(1.0, 0.0, -100.0, 0.0, 0.01, 0.0, 3.0))
    2.0
    """
    x, dx, ddx = (np.asarray(v, dtype=float) for v in (x, dx, ddx))
    return _apply(M_d, ddx, "M_d") + _apply(B_d, dx, "B_d") + _apply(K_d, x - np.asarray(x_r, float), "K_d")


def impedance_torques(J, Lambda, eta, x, dx, ddx, x_r, M_d, B_d, K_d):
    """The lesson's impedance law, literally: tau = J^T (Lambda ddx + eta - (M_d ddx + B_d dx + K_d (x - x_r))).

    Lambda and eta are the controller's model of the task-space inertia and of the
    gravity and velocity terms seen from the tip. It needs the tip acceleration, which
    is why the practical forms below exist.

    >>> impedance_torques(np.eye(2), np.eye(2), [0.0, 1.0], [0.1, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], 1.0, 10.0, 100.0)
    array([-10.,   1.])
    """
    virtual = target_force(x, dx, ddx, x_r, M_d, B_d, K_d)
    return np.asarray(J, dtype=float).T @ (np.asarray(Lambda, float) @ np.asarray(ddx, float)
                                           + np.asarray(eta, float) - virtual)


def impedance_force(x, dx, x_r, B_d, K_d):
    """Form 1 (M_d = the robot's own inertia, no force sensor): the force to command,
    F = -B_d dx - K_d (x - x_r) (N); the torques are tau = g + J^T F.

    >>> impedance_force([0.61, 0.1], [0.0, 0.0], [0.6, 0.1], 30.0, 500.0)
    array([-5., -0.])
    """
    x, dx = np.asarray(x, dtype=float), np.asarray(dx, dtype=float)
    return -_apply(B_d, dx, "B_d") - _apply(K_d, x - np.asarray(x_r, dtype=float), "K_d")


def force_feedback_impedance_force(F, Lambda, x, dx, x_r, M_d, B_d, K_d):
    """Form 2 (any M_d, with a force sensor): the force to command (N), tau = g + J^T (this).

        ddx_d = M_d^-1 (-F - B_d dx - K_d (x - x_r)),   command = Lambda ddx_d + F

    F is the measured force on the environment (f_ext = -F). The measurement reaches the
    motors with the gain (I - Lambda M_d^-1): making the robot feel lighter amplifies it.

    >>> force_feedback_impedance_force([5.0, 0.0], 2 * np.eye(2), [0.6, 0.0], [0.0, 0.0], [0.6, 0.0], 1.0, 10.0, 100.0)
    array([-5.,  0.])
    """
    F = np.asarray(F, dtype=float)
    ddx_d = _solve(M_d, -F + impedance_force(x, dx, x_r, B_d, K_d), "M_d")
    return np.asarray(Lambda, dtype=float) @ ddx_d + F


# --- 04: admittance --------------------------------------------------------------------------------
def admittance_step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt):
    """One control period of the admittance outer loop; returns the new (x_c, dx_c).

    The target M_d ddx_c + B_d dx_c + K_d (x_c - x_r) = f_e, integrated over dt by the
    semi-implicit Euler step (velocity first, then position with the new velocity):

        ddx_c = M_d^-1 (f_e - B_d dx_c - K_d (x_c - x_r)),  dx_c += ddx_c dt,  x_c += dx_c dt

    A 10 N push on a 1 kg, 20 N·s/m, 100 N/m target at rest, 1 ms:

    >>> x_c, dx_c = admittance_step(0.0, 0.0, 10.0, 0.0, 1.0, 20.0, 100.0, 0.001)
    >>> float(x_c), float(dx_c)
    (1e-05, 0.01)
    """
    x_c, dx_c = np.asarray(x_c, dtype=float), np.asarray(dx_c, dtype=float)
    ddx_c = _solve(M_d, np.asarray(f_e, dtype=float) - _apply(B_d, dx_c, "B_d")
                   - _apply(K_d, x_c - np.asarray(x_r, dtype=float), "K_d"), "M_d").reshape(x_c.shape)
    dx_c = dx_c + ddx_c * dt
    return x_c + dx_c * dt, dx_c


def position_loop_force(x_c, x, dx, K_p, K_v, dx_c=0.0):
    """The inner position loop: F = K_p (x_c - x) + K_v (dx_c - dx) (N), then tau = g + J^T F.

    The same law serves the arm (task space [x, z]) and the leg (its one coordinate). The
    lesson writes its derivative gain K_d; here K_v, since K_d is the desired stiffness.

    >>> float(position_loop_force(0.01, 0.0, 0.0, 3000.0, 30.0))
    30.0
    """
    x, dx = np.asarray(x, dtype=float), np.asarray(dx, dtype=float)
    return (_apply(K_p, np.asarray(x_c, dtype=float) - x, "K_p")
            + _apply(K_v, np.asarray(dx_c, dtype=float) - dx, "K_v"))


# --- 05: direct force control ---------------------------------------------------------------------
def direct_force_offset(f_d, f, f_previous, K_p, K_v, dt):
    """The PD law from force error to position offset: x_e = K_p e + K_v (e - e_previous) / dt (m).

    e = f_d - f now, e_previous = f_d - f_previous one control period dt earlier; K_p in m/N,
    K_v in m·s/N. The command is then x_com[n] = x_com[n-1] + x_e[n].

    >>> round(direct_force_offset(6.0, 4.0, 3.5, 2e-5, 2e-7, 0.001), 9)
    -6e-05
    """
    e, e_previous = f_d - f, f_d - f_previous
    return K_p * e + K_v * (e - e_previous) / dt


# --- 06: hybrid force/motion control ------------------------------------------------------------------
def hybrid_errors(x, x_d, F, F_d, s):
    """The per-axis errors of the hybrid objective, s (F - F_d) + (1 - s) (x - x_d) (N or m by axis).

    s_j = 1 makes axis j force-controlled, s_j = 0 motion-controlled. The lesson's drawing
    exercise:

    >>> hybrid_errors([0.3, 0.5, 0.1], [0.35, 0.55, 0.0], [0.0, 1.0, 8.0], [0.0, 0.0, 10.0], [0, 0, 1])
    array([-0.05, -0.05, -2.  ])
    """
    s = np.asarray(s, dtype=float)
    x, x_d, F, F_d = (np.asarray(v, dtype=float) for v in (x, x_d, F, F_d))
    return s * (F - F_d) + (1.0 - s) * (x - x_d)
