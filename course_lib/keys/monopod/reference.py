"""Reference answers of assignment 07 (the monopod), for its hidden tests only.

The hidden tests (hidden.py) compare with these laws; the visible self-checks use the values
at fixed inputs instead. The student release of the course leaves this package out, and the
hidden tests refuse these objects as answers.

    hop_phase(in_contact, leg_velocity)          exercise 1 (a)
    passive_leg_force(state, k, thrust)          exercise 1 (b)
    hopper(k, thrust)                            a controller for cl.simulate built from it
    GroundForcePI                                exercise 2 (a), the PI loop on the estimated ground force
                                                 (its integral updated before or after its use)
    ground_force_pi_outputs(...)                 what that law commands for a recorded sequence (both orders)
    MeasuredForcePI                              exercise 2 (b), the same PI loop on the measured ground force
    measured_force_pi_outputs(...)               what that law commands for a recorded sequence (both orders)
    leg_forces(controller, steps, foot_mass)     what either loop commands for recorded steps
    LegImpedance                                 exercise 3, the spring-damper with a backward difference
"""

from __future__ import annotations

from types import SimpleNamespace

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
    `update_first=False`: the integral grows after its use (the same law one period later, which
    the checks accept too). Logs the estimate as "estimate"; `MeasuredForcePI` reads the sensor
    instead, with the same law.
    """

    log = "estimate"

    def __init__(self, f_d=6.0, K_p=0.5, K_i=50.0, k=120.0, period=0.001, update_first=True):
        self.f_d, self.K_p, self.K_i, self.k, self.period = f_d, K_p, K_i, k, period
        self.update_first = update_first
        self.reset()

    def reset(self):
        self.neutral, self.integral = 0.0, 0.0

    def ground_force(self, state, model):
        """The ground force the loop closes on: here the estimate from the spring and the model's foot."""
        return self.k * (self.neutral - state.leg_length) + model.params.foot_mass * G

    def __call__(self, state, model):
        force = self.ground_force(state, model)
        error = self.f_d - force
        if self.update_first:
            self.integral += error * self.period
            self.neutral = (self.K_p * error + self.K_i * self.integral) / self.k
        else:
            self.neutral = (self.K_p * error + self.K_i * self.integral) / self.k
            self.integral += error * self.period
        u = np.array([self.k * (self.neutral - state.leg_length)])
        return (u, {self.log: force}) if self.log else u


class MeasuredForcePI(GroundForcePI):
    """The same PI loop closed on the measured ground force (state.ground_force = -state.F[0]).

    e = f_d - ground_force, I <- I + e period, neutral = (K_p e + K_i I) / k, u = k (neutral - leg_length).
    """

    log = None

    def ground_force(self, state, model):
        return state.ground_force


def leg_forces(controller, steps, foot_mass=0.0):
    """What `controller` (a PI loop from reset) commands (N) for recorded steps [(leg_length,
    ground_force)], with a model whose foot is `foot_mass`."""
    model = SimpleNamespace(params=SimpleNamespace(foot_mass=foot_mass))
    out = []
    for leg_length, ground_force in steps:
        u = controller(SimpleNamespace(leg_length=leg_length, ground_force=ground_force), model)
        out.append(float((u[0] if isinstance(u, tuple) else u)[0]))
    return np.array(out)


def ground_force_pi_outputs(leg_lengths, foot_mass, f_d, K_p, K_i, k, period, update_first=True):
    """The leg forces (N) `GroundForcePI` commands for a sequence of measured leg lengths, from reset,
    with a model whose foot is `foot_mass` (`update_first` as in GroundForcePI)."""
    return leg_forces(GroundForcePI(f_d, K_p, K_i, k, period, update_first), [(x, np.nan) for x in leg_lengths],
                      foot_mass)


def measured_force_pi_outputs(leg_lengths, ground_forces, f_d, K_p, K_i, k, period, update_first=True):
    """The leg forces (N) `MeasuredForcePI` commands for recorded leg lengths and ground forces, from
    reset (`update_first` as in GroundForcePI)."""
    return leg_forces(MeasuredForcePI(f_d, K_p, K_i, k, period, update_first), zip(leg_lengths, ground_forces))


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
    """The forces (N) `LegImpedance` commands for a sequence of leg lengths, from reset."""
    controller = LegImpedance(k, b, period)
    return np.array([controller(SimpleNamespace(leg_length=float(x)), None)[0] for x in leg_lengths])
