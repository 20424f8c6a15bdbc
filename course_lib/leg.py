"""The 1-DOF leg on a boom (the monopod), and the same leg with its hip clamped.

Joint coordinates are the lesson's variables: `hip_height` (the boom, m above the
ground's surface) and `leg_length` (the leg's extension from its rest length, m;
negative when compressed). The leg's actuator force `u` pushes the foot down and
the hip up. Task space is the foot's height `[z]`; the measured contact force is
the force on the ground, world frame, so pressing down gives `F[0] < 0`; the
state also carries `ground_force = -F[0]`, positive while the foot pushes.

Why these numbers: with the lesson's virtual spring `k = 120 N/m` the 1.1 kg
monopod sags about 9 cm of its 20 cm travel when standing, so a thrust of a few
centimetres gives visible hops; `b = 5 N·s/m` makes that spring-mass system
under-damped (damping ratio ≈ 0.22), and `f_d = 6 N` is within reach of the
clamped leg (the free leg's steady ground force must equal its weight, 10.8 N).
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from importlib import resources

import mujoco
import numpy as np

from .arm import _set, add_contact_sensor
from .robot import Plant, RobotModel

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
        if self.hip not in HIP_MODES:
            raise ValueError(f"unknown hip mode {self.hip!r}: choose one of {HIP_MODES}")
        for name in ("hip_mass", "foot_mass", "rest_length", "travel", "foot_radius",
                     "ground_stiffness", "timestep", "hip_height"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        for name in ("leg_damping", "ground_damping"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be zero or positive, got {value!r}")
        if self.travel >= self.rest_length:
            raise ValueError(f"travel ({self.travel} m) must be shorter than rest_length ({self.rest_length} m)")
        if self.timestep > 0.01:
            raise ValueError(f"timestep {self.timestep} s is too coarse for contact; use at most 0.01 s")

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
    return ET.tostring(root, encoding="unicode")


def _leg_model(p: LegParameters) -> RobotModel:
    xml = leg_xml(p, with_ground=False)
    return RobotModel(mujoco.MjModel.from_xml_string(xml), site="foot", task_axes=[2], params=p)


def _leg_extras(p: LegParameters):
    def extras(state):
        state.leg_length = state.q[-1]
        state.leg_velocity = state.dq[-1]
        state.hip_height = state.q[0] if p.hip == "free" else p.hip_height
        state.ground_force = -state.F[0]
    return extras


def boom_leg(**parameters) -> Plant:
    """The monopod on its boom, e.g. `boom_leg()` or `boom_leg(hip="clamped", ground_stiffness=2000)`.

    Keyword arguments are the fields of `LegParameters`; an unknown one is refused.
    State: `q = [hip_height, leg_length]` (free hip) or `[leg_length]` (clamped);
    the controller returns the leg force `[u]` in N.
    """
    known = {f.name for f in dataclasses.fields(LegParameters)}
    unknown = sorted(set(parameters) - known)
    if unknown:
        raise ValueError(f"unknown leg parameter(s) {unknown}; the leg knows {sorted(known)}")
    p = LegParameters(**parameters)
    joints = ["boom", "leg"] if p.hip == "free" else ["leg"]
    home = [p.touchdown_height + 0.1, 0.0] if p.hip == "free" else [0.0]
    return Plant("boom leg", mujoco.MjModel.from_xml_string(leg_xml(p)), p,
                 site="foot", task_axes=[2], robot_joints=joints, tip_geom="foot",
                 environment_bodies=["ground"], build_model=_leg_model, max_speed=30.0,
                 extras=_leg_extras(p), home=home)
