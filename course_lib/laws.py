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

    force_error(F_d, F)                                  F_e = F_d - F
    target_force(x, dx, ddx, x_r, M_d, B_d, K_d)         M_d ddx + B_d dx + K_d (x - x_r)
    impedance_torques(J, Lambda, eta, x, dx, ddx, x_r, M_d, B_d, K_d)   the lesson's full law
    force_feedback_impedance_force(F, Lambda, x, dx, x_r, M_d, B_d, K_d)  form 2, with a sensor
    position_loop_force(x_c, x, dx, K_p, K_v, dx_c=0)    the inner position loop

The laws that are the answer to a graded exercise (tau = g + J^T F, the PI force step, the
task-space inertia, the impedance force of form 1, the admittance step, the direct force
offset, the hybrid errors, and the arm's analytic Jacobian) are the students' to write: they
are not here: the course's reference implementations are the grading package's (which imports
this module, never the reverse, and which the student release leaves out). `laws.<name>` of
one of them says so, on every machine.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "gain", "apply_gain", "solve_gain", "force_error", "target_force", "impedance_torques", "force_feedback_impedance_force",
    "position_loop_force",
]
#: the laws students write (the grading package holds the course's references)
EXERCISES = ("jacobian_transpose_torques", "pi_force_step", "task_space_inertia", "impedance_force",
             "admittance_step", "direct_force_offset", "hybrid_errors")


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


def apply_gain(K, v, name="K"):
    """K v for a gain K that is a plain number or a matrix (and v of any length).

    >>> apply_gain(2.0, [1.0, -1.0])
    array([ 2., -2.])
    """
    v = np.asarray(v, dtype=float)
    return gain(K, v.size, name) @ v.reshape(-1) if v.ndim else float(np.asarray(K, dtype=float)) * v


def solve_gain(A, b, name="A"):
    """A^-1 b for a parameter A that is a plain number or a matrix.

    >>> solve_gain(2.0, [1.0, -1.0])
    array([ 0.5, -0.5])
    """
    b = np.asarray(b, dtype=float)
    if np.ndim(A) == 0:
        return b / float(A)
    return np.linalg.solve(gain(A, b.size, name), b.reshape(-1))


# --- 02: Jacobian-transpose torques and PI force feedback ---------------------------------------


def force_error(F_d, F):
    """F_e = F_d - F (N): positive while the tip presses less than desired.

    >>> force_error([10.0, 0.0], [9.0, 0.5])
    array([ 1. , -0.5])
    """
    return np.asarray(F_d, dtype=float) - np.asarray(F, dtype=float)




# --- 03: impedance -------------------------------------------------------------------------------


def target_force(x, dx, ddx, x_r, M_d, B_d, K_d):
    """The external force the target behaviour answers with: M_d ddx + B_d dx + K_d (x - x_r) (N).

    The lesson's cosine exercise at t = 0, x = cos(10 t), m_d = 0.01, b_d = 0, k_d = 3:

    >>> float(target_force(1.0, 0.0, -100.0, 0.0, 0.01, 0.0, 3.0))
    2.0
    """
    x, dx, ddx = (np.asarray(v, dtype=float) for v in (x, dx, ddx))
    return apply_gain(M_d, ddx, "M_d") + apply_gain(B_d, dx, "B_d") + apply_gain(K_d, x - np.asarray(x_r, float), "K_d")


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




def force_feedback_impedance_force(F, Lambda, x, dx, x_r, M_d, B_d, K_d):
    """Form 2 (any M_d, with a force sensor): the force to command (N), tau = g + J^T (this).

        ddx_d = M_d^-1 (-F - B_d dx - K_d (x - x_r)),   command = Lambda ddx_d + F

    F is the measured force on the environment (f_ext = -F). The measurement reaches the
    motors with the gain (I - Lambda M_d^-1): making the robot feel lighter amplifies it.

    >>> force_feedback_impedance_force([5.0, 0.0], 2 * np.eye(2), [0.6, 0.0], [0.0, 0.0], [0.6, 0.0], 1.0, 10.0, 100.0)
    array([-5.,  0.])
    """
    F, x, dx = (np.asarray(v, dtype=float) for v in (F, x, dx))
    spring_damper = apply_gain(B_d, dx, "B_d") + apply_gain(K_d, x - np.asarray(x_r, dtype=float), "K_d")
    ddx_d = solve_gain(M_d, -F - spring_damper, "M_d")
    return np.asarray(Lambda, dtype=float) @ ddx_d + F


# --- 04: admittance --------------------------------------------------------------------------------


def position_loop_force(x_c, x, dx, K_p, K_v, dx_c=0.0):
    """The inner position loop: F = K_p (x_c - x) + K_v (dx_c - dx) (N), then tau = g + J^T F.

    The same law serves the arm (task space [x, z]) and the leg (its one coordinate). The
    lesson writes its derivative gain K_d; here K_v, since K_d is the desired stiffness.

    >>> float(position_loop_force(0.01, 0.0, 0.0, 3000.0, 30.0))
    30.0
    """
    x, dx = np.asarray(x, dtype=float), np.asarray(dx, dtype=float)
    return (apply_gain(K_p, np.asarray(x_c, dtype=float) - x, "K_p")
            + apply_gain(K_v, np.asarray(dx_c, dtype=float) - dx, "K_v"))




# --- 06: hybrid force/motion control ------------------------------------------------------------------


def __getattr__(name):
    """A friendly word for `laws.pi_force_step` and the other laws that are an exercise of the course."""
    if name in EXERCISES:
        raise AttributeError(f"course_lib.laws has no {name}: it is an exercise of the course, yours to write.")
    raise AttributeError(f"module 'course_lib.laws' has no attribute {name!r}")
