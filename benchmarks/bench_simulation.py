"""How much the course's simulation loop costs over a bare MuJoCo loop.

Both loops run the same numpy controller on the same MuJoCo model (with the sensors the
course loop reads the state from); the bare loop only sets `ctrl` and calls `mj_step`, the
course loop also builds the state, checks the controller's output and records every step.
The two loops take turns, five rounds, and the best time of each counts, so a machine busy
with other work slows both alike. Prints, for each model, the cost ratio (course / bare)
and the speed against real time. Run: .venv/bin/python benchmarks/bench_simulation.py
"""

import time

import mujoco
import numpy as np

import course_lib as cl

DURATION = 5.0  # simulated seconds


def planar_jacobian(q, l1=0.5, l2=0.5):
    """The 2-link arm's tip Jacobian (written here: course_lib leaves it to exercise 02)."""
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def arm_controller(q, dq):
    """Gravity compensation, a push of 10 N along +x through J^T, joint damping."""
    return cl.planar_gravity_torques(q) + planar_jacobian(q).T @ np.array([10.0, 0.0]) - 0.5 * dq


def leg_controller(q, dq):
    """The lesson's virtual spring-damper on the leg (k = 120 N/m, b = 5 N·s/m)."""
    return np.array([-120.0 * q[-1] - 5.0 * dq[-1]])


def bare_loop(plant, controller, q0, steps):
    m, d = plant.mj_model, plant.mj_data
    qi, vi = plant.qpos_index, plant.dof_index
    mujoco.mj_resetData(m, d)
    d.qpos[qi] = q0
    for _ in range(steps):
        d.ctrl[:] = controller(d.qpos[qi], d.qvel[vi])
        mujoco.mj_step(m, d)


def best_of(runs, *fns):
    """The least CPU time of each function over `runs` rounds; the functions take turns
    within a round, so a busy machine slows them alike."""
    times = [[] for _ in fns]
    for _ in range(runs):
        for fn, spent in zip(fns, times):
            start = time.process_time()
            fn()
            spent.append(time.process_time() - start)
    return [min(spent) for spent in times]


def main():
    cases = [
        ("planar arm at a wall", cl.planar_arm(environment="wall", wall_x=0.6), arm_controller,
         cl.inverse_kinematics([0.58, 0.0])),
        ("monopod hopping", cl.boom_leg(), leg_controller, np.array([0.5, 0.0])),
    ]
    print(f"{DURATION:.0f} simulated seconds at 1 kHz, best of 5 runs (bare and course loop in turns), CPU time")
    print(f"{'model':24s} {'bare MuJoCo':>12s} {'course loop':>12s} {'ratio':>7s} {'x real time':>12s}")
    for name, plant, controller, q0 in cases:
        steps = int(DURATION / plant.mj_model.opt.timestep)
        bare, course = best_of(5, lambda: bare_loop(plant, controller, q0, steps),
                               lambda: cl.simulate(plant, lambda s, m: controller(s.q, s.dq), DURATION, q0=q0))
        print(f"{name:24s} {bare:11.3f}s {course:11.3f}s {course / bare:6.2f}x {DURATION / course:11.0f}x")


if __name__ == "__main__":
    main()
