"""The hidden tests' random cases of assignment 04, drawn from the generator a hidden test is given
(in the order the checks always drew them, so that a student's regrade meets the same inputs).

    random_spd(rng, n, low, high)          a clearly coupled symmetric positive definite matrix
    step_case(rng, n, profile, dt)         Exercise 3: a target, a start and a force over time
    controller_args(rng)                   Exercise 4: (x_r, M_d, B_d, K_d, K_p, K_v, dt) of the direct calls
    call_states(rng, model)                Exercise 4: the direct calls' joint angles, velocities, forces
    push_case(rng)                         Exercise 4: (x_r, M_d, B_d, K_d, hand) of a simulated push
    design_cases(rng)                      Exercise 5 (b): a compliance and two corners to design for
    force_cases(rng)                       Exercise 6: (k_wall, K_p, K_d, gap) of a press
"""

from __future__ import annotations

import math

import numpy as np

from ... import admittance as adm

_eigvals = np.linalg.eigvals


def random_spd(rng, n, low, high, coupling=0.2):
    """A symmetric positive definite n×n matrix with eigenvalues in [low, high], clearly not diagonal:
    its largest off-diagonal entry is at least `coupling` times the spread high - low."""
    if n == 1:
        return np.array([[rng.uniform(low, high)]])
    while True:
        Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
        eigenvalues = rng.uniform(low, high, n)
        eigenvalues[:2] = low + (high - low) * rng.uniform(0.0, 0.2), high - (high - low) * rng.uniform(0.0, 0.2)
        A = Q @ np.diag(eigenvalues) @ Q.T
        A = 0.5 * (A + A.T)
        if np.abs(A - np.diag(np.diag(A))).max() >= coupling * (high - low):
            return A


def step_case(rng, n, profile, dt):
    """A random target and force, drawn so that the mistakes of Exercise 3 show on every draw:
    M_d 0.1 to 0.3 kg (far from 1 kg), damping ratio 0.4 to 1.2, natural
    frequency 5 to 30 rad/s; a start well away from the force's equilibrium; a force step, a
    ramp to its final value in a fifth of the run, or a sinusoid near the natural frequency."""
    while True:
        m = rng.uniform(0.1, 0.3)
        M = random_spd(rng, n, 0.8 * m, 1.2 * m)
        omega = rng.uniform(5.0, 30.0)
        K = random_spd(rng, n, 0.7 * m * omega ** 2, 1.3 * m * omega ** 2)
        zeta = rng.uniform(0.4, 1.2)
        B = random_spd(rng, n, 1.6 * zeta * m * omega, 2.4 * zeta * m * omega)
        poles = _eigvals(adm.target_model(M, B, K).A)
        if poles.real.max() < -1.0 and (np.abs(poles) < 40).all() and (np.abs(poles) > 3).all():
            break
    x_r = rng.uniform(-0.2, 0.6, n)
    yield_ = rng.uniform(0.01, 0.1, n) * rng.choice([-1.0, 1.0], n)     # m, under the force's size
    f0 = K @ yield_
    x0 = x_r + yield_ * rng.uniform(-0.6, 0.4)
    dx0 = yield_ * omega * rng.uniform(-0.5, 0.5)
    duration = float(min(1.0, max(0.3, 4.0 / (zeta * omega))))     # four decay times: every mistake has shown
    t = np.arange(int(round(duration / dt)) + 1) * dt
    if profile == "step":
        f = np.tile(f0, (len(t), 1))
    elif profile == "ramp":
        f = np.outer(np.minimum(t / min(0.2 * duration, 2.0 / omega), 1.0), f0)
    else:
        w = omega * rng.uniform(0.6, 1.4)
        f = np.outer(np.sin(w * t), f0)
    if n == 1:
        M, B, K = float(M[0, 0]), float(B[0, 0]), float(K[0, 0])
        x_r, x0, dx0 = float(x_r[0]), float(x0[0]), float(dx0[0])
        f = f[:, :1]
    return dict(M_d=M, B_d=B, K_d=K, x_r=x_r, x0=x0, dx0=dx0, t=t, f=f, profile=profile)


def controller_args(rng):
    """(x_r, M_d, B_d, K_d, K_p, K_v, dt) of a direct check: coupled matrices, plain-float gains."""
    M = random_spd(rng, 2, 0.5, 3.0)
    K = random_spd(rng, 2, 200.0, 800.0)
    B = random_spd(rng, 2, 20.0, 80.0)
    K_p = float(rng.uniform(20000.0, 60000.0))
    dt = float(rng.choice([0.0005, 0.002]))
    return (np.asarray(adm.X_R) + rng.uniform(-0.03, 0.03, 2), M, B, K, K_p, float(adm.inner_velocity_gain(K_p)), dt)


def call_states(rng, model, n_calls=5):
    """(qs, dqs, Fs) of known states near the reference pose: q, dq random, F a push (the tip's x
    and ẋ then come from the model, `adm.states_at`)."""
    qs, dqs, Fs = [], [], []
    for _ in range(n_calls):
        x = np.asarray(adm.X_R) + rng.uniform(-0.02, 0.02, 2)
        qs.append(np.asarray(model.params.inverse_kinematics(x)) + rng.uniform(-0.01, 0.01, 2))
        dqs.append(rng.uniform(-0.4, 0.4, 2))
        Fs.append(rng.uniform(3.0, 10.0, 2) * rng.choice([-1.0, 1.0], 2))
    return np.array(qs), np.array(dqs), np.array(Fs)


def push_case(rng):
    """(x_r, M_d, B_d, K_d, hand) of a simulated push: a well-damped coupled target, a random push."""
    while True:
        M = random_spd(rng, 2, 0.6, 2.0)
        K = random_spd(rng, 2, 250.0, 700.0)
        B = random_spd(rng, 2, 30.0, 70.0)
        poles = _eigvals(adm.target_model(M, B, K).A)
        if poles.real.max() < -8.0 and (np.abs(poles.imag) <= 0.8 * np.abs(poles.real)).all():
            break
    angle = rng.uniform(0, 2 * np.pi)
    push = rng.uniform(3.0, 8.0) * np.array([math.cos(angle), math.sin(angle)])
    return np.asarray(adm.X_R) + rng.uniform(-0.03, 0.03, 2), M, B, K, adm.Hand(push, 0.05, 0.75)


def design_cases(rng, n=3):
    """Exercise 5 (b): (compliance, w_spring_damper, w_damper_mass): 0.1 to 10 mm/N, the first corner 2 to
    30 rad/s, the second 3 to 20 times higher (a target with a damper band)."""
    cases = []
    for _ in range(n):
        w_1 = float(rng.uniform(2.0, 30.0))
        cases.append((float(10 ** rng.uniform(-4.0, -2.0)), w_1, float(w_1 * rng.uniform(3.0, 20.0))))
    return cases


def force_cases(rng, n=6):
    """Exercise 6: (k_wall, K_p, K_d, gap): K_d 200 to 2000 N/m, the inner loop 5 to 50 times and the wall
    2 to 50 times stiffer, a gap of 5 to 30 mm: each spring's give is at least 1 % of the gap, so every
    missing term shows (FORCE_TOLERANCE is 0.1 %)."""
    cases = []
    for _ in range(n):
        K_d = float(round(rng.uniform(200.0, 2000.0), -1))
        cases.append((float(round(K_d * rng.uniform(2.0, 50.0), -1)), float(round(K_d * rng.uniform(5.0, 50.0), -1)),
                      K_d, float(round(rng.uniform(0.005, 0.03), 4))))
    return cases
