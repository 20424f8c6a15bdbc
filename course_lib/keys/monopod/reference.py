"""Reference answers of assignment 07 (the monopod), for its hidden tests only.

`course_lib.monopod`'s checks read these when they are given an `rng` (the hidden
tests); the visible self-checks use fixed numbers instead. The student release of the
course leaves this package out, and the checks refuse these objects as answers.

    hop_phase(in_contact, leg_velocity)          exercise 1 (a)
    passive_leg_force(state, k, thrust)          exercise 1 (b)
    hopper(k, thrust)                            a controller for cl.simulate built from it
    GroundForcePI                                exercise 2 (a), the PI loop on the estimated ground force
    ground_force_pi_outputs(...)                 what that law commands for a recorded sequence (both orders)
    MeasuredForcePI                              exercise 2 (b), the same PI loop on the measured ground force
    measured_force_pi_outputs(...)               what that law commands for a recorded sequence (both orders)
    LegImpedance                                 exercise 3, the spring-damper with a backward difference
"""

from __future__ import annotations

import numpy as np

G = 9.81


def hop_phase(in_contact, leg_velocity):
    """"flight" with the foot off the ground, else "compression" while the leg shortens, else "thrust"."""
    if not in_contact:
        return "flight"
    return "compression" if leg_velocity < 0 else "thrust"


def passive_leg_force(state, k=120.0, thrust=0.04):
    """u = -k (leg_length - neutral), neutral = thrust in the thrust phase, else 0 (N)."""
    neutral = thrust if hop_phase(state.in_contact, state.leg_velocity) == "thrust" else 0.0
    return -k * (state.leg_length - neutral)


def hopper(k=120.0, thrust=0.04):
    """The memoryless passive hopper of exercise 1 (b), as a controller for cl.simulate."""
    return lambda state, model: np.array([passive_leg_force(state, k, thrust)])


class GroundForcePI:
    """PI control of the estimated ground force through the neutral of the virtual leg spring.

    f_hat = k (neutral - leg_length) + foot mass g (the model's), e = f_d - f_hat,
    I <- I + e period, neutral = (K_p e + K_i I) / k, u = k (neutral - leg_length).
    """

    def __init__(self, f_d=6.0, K_p=0.5, K_i=50.0, k=120.0, period=0.001):
        self.f_d, self.K_p, self.K_i, self.k, self.period = f_d, K_p, K_i, k, period
        self.reset()

    def reset(self):
        self.neutral, self.integral = 0.0, 0.0

    def __call__(self, state, model):
        estimate = self.k * (self.neutral - state.leg_length) + model.params.foot_mass * G
        return self._leg_force(self.f_d - estimate, state.leg_length), {"estimate": estimate}

    def _leg_force(self, error, leg_length):
        """I <- I + e period, neutral = (K_p e + K_i I) / k; u = k (neutral - leg_length), as np.array([u])."""
        self.integral += error * self.period
        self.neutral = (self.K_p * error + self.K_i * self.integral) / self.k
        return np.array([self.k * (self.neutral - leg_length)])


def ground_force_pi_outputs(leg_lengths, foot_mass, f_d, K_p, K_i, k, period, update_first=True):
    """The leg forces (N) the PI law commands for a sequence of measured leg lengths, from reset.

    `update_first`: the integral grows before it is used (the notebook's order); False: after
    (the same law one period later, which the checks accept too)."""
    return _pi_leg_forces(leg_lengths, lambda n, neutral, leg_length: f_d - (k * (neutral - leg_length)
                                                                           + foot_mass * G),
                          K_p, K_i, k, period, update_first)


def _pi_leg_forces(leg_lengths, error_at, K_p, K_i, k, period, update_first):
    """u = k (neutral - leg_length) along the sequence, neutral = (K_p e + K_i I) / k, with the
    error of call n `error_at(n, previous neutral, leg_length)`."""
    neutral, integral, out = 0.0, 0.0, []
    for n, leg_length in enumerate(leg_lengths):
        error = error_at(n, neutral, leg_length)
        if update_first:
            integral += error * period
            neutral = (K_p * error + K_i * integral) / k
        else:
            neutral = (K_p * error + K_i * integral) / k
            integral += error * period
        out.append(k * (neutral - leg_length))
    return np.array(out)


class MeasuredForcePI(GroundForcePI):
    """The same PI loop closed on the measured ground force (state.ground_force = -state.F[0]).

    e = f_d - ground_force, I <- I + e period, neutral = (K_p e + K_i I) / k, u = k (neutral - leg_length).
    """

    def __call__(self, state, model):
        return self._leg_force(self.f_d - state.ground_force, state.leg_length)


def measured_force_pi_outputs(leg_lengths, ground_forces, f_d, K_p, K_i, k, period, update_first=True):
    """The leg forces (N) the measured-force PI law commands for recorded leg lengths and ground
    forces, from reset (`update_first` as in `ground_force_pi_outputs`)."""
    forces = list(ground_forces)
    return _pi_leg_forces(list(leg_lengths)[:len(forces)], lambda n, neutral, leg_length: f_d - forces[n],
                          K_p, K_i, k, period, update_first)


class LegImpedance:
    """u = -k leg_length - b v, v = (leg_length - previous) / period, 0 at the first call."""

    def __init__(self, k=120.0, b=5.0, period=0.001):
        self.k, self.b, self.period = k, b, period
        self.reset()

    def reset(self):
        self.previous_leg_length = None

    def __call__(self, state, model):
        leg_length = state.leg_length
        v = 0.0 if self.previous_leg_length is None else (leg_length - self.previous_leg_length) / self.period
        self.previous_leg_length = leg_length
        return np.array([-self.k * leg_length - self.b * v])


def leg_impedance_outputs(leg_lengths, k, b, period):
    """The forces (N) the spring-damper commands for a sequence of leg lengths, from reset."""
    lengths = np.asarray(leg_lengths, dtype=float)
    v = np.concatenate([[0.0], np.diff(lengths) / period])
    return -k * lengths - b * v
