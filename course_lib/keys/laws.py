"""The laws that are the answer to a graded exercise, and the arm's analytic Jacobian: the course's
reference implementations, for the hidden tests and the instructor's own tests only.

The student release of the course leaves course_lib/keys/ out, so these are not in it; the
visible self-checks never need them (their expected values are data in the assignment
modules). `course_lib.laws` holds the lesson's other laws; it never reaches the ones below
(`course_lib.laws.<name>` of one of them says it is an exercise).

    jacobian_transpose_torques(J, F, g=None)             tau = g + J^T F                      (02 joint_torques)
    pi_force_step(F_d, F, integral, dt, K_p, K_i)        one step of the PI force law         (02 pi_force_step)
    task_space_inertia(J, M)                             Lambda = (J M^-1 J^T)^-1             (03 task_space_inertia)
    impedance_force(x, dx, x_r, B_d, K_d)                form 1: -B_d dx - K_d (x - x_r)      (03 impedance_controller)
    admittance_step(x_c, dx_c, f_e, x_r, M_d, B_d, K_d, dt)   one step of the outer loop      (04 admittance_step)
    direct_force_offset(f_d, f, f_previous, K_p, K_v, dt)     x_e of direct force control     (05 force_to_position)
    hybrid_errors(x, x_d, F, F_d, s)                     s (F - F_d) + (1 - s) (x - x_d)      (06 hybrid_errors)
    planar_jacobian(q, l1=0.5, l2=0.5)                   J(q) of the arm's tip [x, z]         (02 tip_jacobian)
"""

from __future__ import annotations

import math

import numpy as np

from ..arm import as_vector
from ..laws import apply_gain, force_error, solve_gain

__all__ = ["jacobian_transpose_torques", "pi_force_step", "task_space_inertia", "impedance_force",
           "admittance_step", "direct_force_offset", "hybrid_errors", "planar_jacobian"]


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
    return np.asarray(F_d, dtype=float) + apply_gain(K_p, F_e, "K_p") + apply_gain(K_i, integral, "K_i"), integral


def task_space_inertia(J, M):
    """The task-space inertia Lambda = (J M^-1 J^T)^-1 (kg), for any n x m J with n <= m.

    >>> task_space_inertia([[1.0, 0.0]], [[2.0, 0.0], [0.0, 1.0]])
    array([[2.]])
    """
    J, M = np.asarray(J, dtype=float), np.asarray(M, dtype=float)
    return np.linalg.inv(J @ np.linalg.solve(M, J.T))


def impedance_force(x, dx, x_r, B_d, K_d):
    """Form 1 (M_d = the robot's own inertia, no force sensor): the force to command,
    F = -B_d dx - K_d (x - x_r) (N); the torques are tau = g + J^T F.

    >>> impedance_force([0.61, 0.1], [0.0, 0.0], [0.6, 0.1], 30.0, 500.0)
    array([-5., -0.])
    """
    x, dx = np.asarray(x, dtype=float), np.asarray(dx, dtype=float)
    return -apply_gain(B_d, dx, "B_d") - apply_gain(K_d, x - np.asarray(x_r, dtype=float), "K_d")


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
    ddx_c = solve_gain(M_d, np.asarray(f_e, dtype=float) - apply_gain(B_d, dx_c, "B_d")
                   - apply_gain(K_d, x_c - np.asarray(x_r, dtype=float), "K_d"), "M_d").reshape(x_c.shape)
    dx_c = dx_c + ddx_c * dt
    return x_c + dx_c * dt, dx_c


def direct_force_offset(f_d, f, f_previous, K_p, K_v, dt):
    """The PD law from force error to position offset: x_e = K_p e + K_v (e - e_previous) / dt (m).

    e = f_d - f now, e_previous = f_d - f_previous one control period dt earlier; K_p in m/N,
    K_v in m·s/N. The command is then x_com[n] = x_com[n-1] + x_e[n].

    >>> round(direct_force_offset(6.0, 4.0, 3.5, 2e-5, 2e-7, 0.001), 9)
    -6e-05
    """
    e, e_previous = f_d - f, f_d - f_previous
    return K_p * e + K_v * (e - e_previous) / dt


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


def planar_jacobian(q, l1=0.5, l2=0.5):
    """`J(q)` of the tip `[x, z]` of the planar arm: rows x and z, columns q1 and q2.

    >>> planar_jacobian([0.0, 0.0]).tolist()
    [[-0.0, -0.0], [1.0, 0.5]]
    """
    q1, q2 = as_vector("q", q, 2)
    s1, c1 = math.sin(q1), math.cos(q1)
    s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12],
                     [l1 * c1 + l2 * c12, l2 * c12]])
