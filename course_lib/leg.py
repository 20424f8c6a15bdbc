"""The 1-DOF leg on a boom (the monopod), and the same leg with its hip clamped.

Joint coordinates are the lesson's variables: `hip_height` (the boom, m above the
ground's surface) and `leg_length` (the leg's extension from its rest length, m;
negative when compressed). The leg's actuator force `u` pushes the foot down and
the hip up. Task space is the foot's height `[z]`; the measured contact force is
the force on the ground, world frame, so pressing down gives `F[0] < 0`; the
state also carries `ground_force = -F[0]`, positive while the foot pushes.

Why these numbers: standing, the leg's spring carries the 1 kg hip (the 0.1 kg foot
rests on the ground), so with the lesson's virtual spring `k = 120 N/m` the monopod
sags hip_mass g / k ≈ 8.2 cm of its 20 cm travel, and a thrust of a few centimetres
gives visible hops; `b = 5 N·s/m` makes that spring and the hip's mass under-damped
(damping ratio b / (2 √(k hip_mass)) ≈ 0.23), and `f_d = 6 N` is within reach of the
clamped leg (the free leg's steady ground force must equal its whole weight, 10.8 N).
(tests/test_leg.py computes these numbers from `LegParameters` and checks the sag in MuJoCo.)
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from importlib import resources
from types import SimpleNamespace

import mujoco
import numpy as np

from .arm import START_TOLERANCE, _set, add_contact_sensor, add_state_sensors
from .robot import ParameterError, Plant, RobotModel, check_numbers, check_timestep, compiled_model

HIP_MODES = ("free", "clamped")


@dataclasses.dataclass(frozen=True)
class LegParameters:
    """Every number of the monopod and its ground, in one place (SI units).

    `hip_mass`, `foot_mass` (kg); `rest_length` hip-to-foot-centre at
    `leg_length = 0` (m); `travel` the leg's stroke each way from rest (m);
    `foot_radius` (m); `leg_damping` passive viscous friction of the leg (N·s/m).
    `hip` is "free" (the boom lets the hip move vertically) or "clamped" (the hip is
    held at `hip_height`; the leg becomes a 1-DOF robot pressing on the ground).
    The ground is a plate on a spring of `ground_stiffness` (N/m) and
    `ground_damping` (N·s/m). `timestep` is MuJoCo's step (s).
    """

    hip_mass: float = 1.0
    foot_mass: float = 0.1
    rest_length: float = 0.35
    travel: float = 0.2
    foot_radius: float = 0.025
    leg_damping: float = 0.0
    hip: str = "free"
    hip_height: float = 0.375
    ground_stiffness: float = 10000.0
    ground_damping: float = 60.0
    timestep: float = 0.001

    def __post_init__(self):
        if not isinstance(self.hip, str) or self.hip not in HIP_MODES:
            raise ParameterError(f"unknown hip mode {self.hip!r}: choose one of {HIP_MODES}")
        check_numbers(self, positive=dict(hip_mass="kg", foot_mass="kg", rest_length="m", travel="m",
                                          foot_radius="m", ground_stiffness="N/m", hip_height="m"),
                      non_negative=dict(leg_damping="N·s/m", ground_damping="N·s/m"))
        if self.travel >= self.rest_length:
            raise ParameterError(f"travel ({self.travel} m) must be shorter than rest_length "
                                 f"({self.rest_length} m): the leg cannot fold through its hip")
        check_timestep(self)

    @property
    def touchdown_height(self):
        """Hip height at which the foot of a leg at rest length touches the ground, m."""
        return self.rest_length + self.foot_radius

    @property
    def total_mass(self):
        return self.hip_mass + self.foot_mass

    def with_model_error(self, mass_scale=1.0, **overrides):
        scale = np.broadcast_to(np.asarray(mass_scale, dtype=float), (2,))
        changed = dict(hip_mass=self.hip_mass * scale[0], foot_mass=self.foot_mass * scale[1])
        changed.update(overrides)
        return dataclasses.replace(self, **changed)

    def inverse_kinematics(self, x, **kwargs):
        raise NotImplementedError("the leg has no inverse kinematics: set hip_height and leg_length directly")

    def describe(self):
        hip = f"hip clamped at {self.hip_height} m" if self.hip == "clamped" else "hip free on the boom"
        return f"{self.total_mass} kg, {hip}, ground {self.ground_stiffness} N/m"


def leg_xml(p: LegParameters, with_ground=True) -> str:
    """The MJCF text of the leg with parameters `p` (the file's values overwritten)."""
    root = ET.fromstring(resources.files(__package__).joinpath("models/boom_leg.xml").read_text())
    bodies = {b.get("name"): b for b in root.iter("body")}
    _set(root.find("option"), timestep=p.timestep)
    hip, foot = bodies["hip"], bodies["foot"]
    _set(hip.find("inertial"), mass=p.hip_mass)
    _set(foot, pos=[0, 0, -p.rest_length])
    _set(foot.find("inertial"), mass=p.foot_mass)
    _set(foot.find("joint"), range=[-p.travel, p.travel], damping=p.leg_damping)
    _set(foot.find("geom[@name='foot']"), size=p.foot_radius)
    _set(foot.find("geom[@name='shin']"), fromto=[0, 0, 0, 0, 0, p.rest_length - p.travel])
    if p.hip == "clamped":
        hip.remove(hip.find("joint"))
        _set(hip, pos=[0, 0, p.hip_height])
    ground = bodies["ground"]
    _set(ground.find("joint"), stiffness=p.ground_stiffness, damping=p.ground_damping)
    if with_ground:
        add_contact_sensor(root, "foot", "ground")
    else:
        root.find("worldbody").remove(ground)
    add_state_sensors(root, ["boom", "leg"] if p.hip == "free" else ["leg"], "foot")
    return ET.tostring(root, encoding="unicode")


def _leg_model(p: LegParameters) -> RobotModel:
    xml = leg_xml(p, with_ground=False)
    return RobotModel(compiled_model(xml), site="foot", task_axes=[2], params=p)


def _leg_state_type(p: LegParameters):
    """The class of the leg's state: `q`, `dq`, `F`, ... and the lesson's names, read from them."""
    clamped_height = p.hip_height

    class LegState(SimpleNamespace):
        leg_length = property(lambda self: self.q[-1], doc="the leg's extension from rest, m")
        leg_velocity = property(lambda self: self.dq[-1], doc="d leg_length / dt, m/s")
        hip_height = property((lambda self: self.q[0]) if p.hip == "free" else (lambda self: clamped_height),
                              doc="the hip's height above the ground's surface, m")
        ground_force = property(lambda self: -self.F[0], doc="force the foot pushes the ground with, N")

        def __repr__(self):
            derived = ", ".join(f"{name}={getattr(self, name)!r}"
                                for name in ("leg_length", "leg_velocity", "hip_height", "ground_force"))
            return f"{super().__repr__()[:-1]}, {derived})"
    return LegState


def _start_check(p: LegParameters):
    """A start with the leg beyond its travel, or the foot inside the ground."""
    def check(q, given):
        leg_length = q[-1]
        hip = q[0] if p.hip == "free" else p.hip_height
        pose = f"q0 = {np.round(q, 4).tolist()}" if given else f"the leg's home pose q = {np.round(q, 4).tolist()}"
        if abs(leg_length) > p.travel + START_TOLERANCE:
            raise ParameterError(f"{pose} sets leg_length = {leg_length:g} m, beyond the leg's travel of "
                                 f"±{p.travel:g} m: start with -{p.travel:g} <= leg_length <= {p.travel:g}")
        depth = p.rest_length + leg_length + p.foot_radius - hip
        if depth > START_TOLERANCE:
            fix = (f"start with hip_height >= leg_length + {p.touchdown_height:g} m, e.g. q0 = "
                   f"[{p.touchdown_height + leg_length + 0.05:.3g}, {leg_length:g}]" if p.hip == "free" else
                   f"start with leg_length <= {hip - p.touchdown_height:.3g} m, "
                   f"e.g. q0 = [{hip - p.touchdown_height:.3g}]")
            raise ParameterError(f"{pose} puts the foot's bottom at z = {-depth:.3f} m, "
                                 f"{depth * 100:.1f} cm into the ground (its surface is at z = 0, "
                                 f"hip_height = {hip:g} m): MuJoCo would push it out with a huge force at "
                                 f"t = 0. Instead {fix}.")
    return check


def boom_leg(**parameters) -> Plant:
    """The monopod on its boom, e.g. `boom_leg()` or `boom_leg(hip="clamped", ground_stiffness=2000)`.

    Keyword arguments are the fields of `LegParameters`; an unknown one is refused.
    State: `q = [hip_height, leg_length]` (free hip) or `[leg_length]` (clamped);
    the controller returns the leg force `[u]` in N.
    """
    known = {f.name for f in dataclasses.fields(LegParameters)}
    unknown = sorted(set(parameters) - known)
    if unknown:
        raise ParameterError(f"unknown leg parameter(s) {unknown}; the leg knows {sorted(known)}")
    p = LegParameters(**parameters)
    if p.hip == "clamped" and not (p.touchdown_height - p.travel <= p.hip_height <= p.touchdown_height + p.travel):
        raise ParameterError(
            f"hip_height = {p.hip_height:g} m puts the clamped hip where the foot "
            + ("is in the ground even with the leg fully retracted" if p.hip_height < p.touchdown_height - p.travel
               else "can never reach the ground") + f" (rest_length {p.rest_length:g} m ± travel {p.travel:g} m, "
            f"foot radius {p.foot_radius:g} m): use hip_height between {p.touchdown_height - p.travel:.3g} and "
            f"{p.touchdown_height + p.travel:.3g} m (the default {LegParameters.hip_height} m touches at rest length)")
    joints = ["boom", "leg"] if p.hip == "free" else ["leg"]
    home = [p.touchdown_height + 0.1, 0.0] if p.hip == "free" else [0.0]
    return Plant("boom leg", compiled_model(leg_xml(p)), p,
                 site="foot", task_axes=[2], robot_joints=joints, tip_geom="foot",
                 environment_bodies=["ground"], build_model=_leg_model, max_speed=30.0,
                 home=home, state_type=_leg_state_type(p), check_start=_start_check(p))
