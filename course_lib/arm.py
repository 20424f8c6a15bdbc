"""The 2-link planar arm: its parameters, its MuJoCo model, and its textbook equations.

The arm moves in the vertical x-z plane under gravity. Task space is `[x, z]`;
`q = [q1, q2]`, with `q = 0` the arm stretched along +x and positive angles
turning it towards +z. Each link is a uniform rod: centre of mass at half its
length, inertia `m l² / 12` about it. The MJCF file is `models/planar_arm.xml`.

The analytic functions below (`planar_jacobian`, `planar_mass_matrix`,
`planar_gravity_torques`) are the formulas of the lesson; the tests check them
against MuJoCo, which computes the same quantities from the model.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from importlib import resources

import mujoco
import numpy as np

from .robot import Plant, RobotModel, as_vector

ENVIRONMENTS = ("none", "wall", "table")
GRAVITY = 9.81


@dataclasses.dataclass(frozen=True)
class ArmParameters:
    """Every number of the arm and its environment, in one place (SI units).

    Robot: `l1`, `l2` link lengths (m); `m1`, `m2` link masses (kg);
    `joint_damping` viscous friction in both joints (N·m·s/rad).
    Environment: `environment` is "none", "wall" (a vertical wall whose face is at
    `x = wall_x`) or "table" (a horizontal table whose top is at `z = table_z`,
    tilted by `table_tilt` rad, positive rising towards +x). The surface sits on a
    spring of `stiffness` (N/m) and `damping` (N·s/m) behind a stiff contact, so a
    steady contact force is stiffness × deflection; `friction` is the Coulomb
    coefficient between tip and surface. `timestep` is MuJoCo's step (s).
    """

    l1: float = 0.5
    l2: float = 0.5
    m1: float = 1.0
    m2: float = 1.0
    joint_damping: float = 0.0
    environment: str = "none"
    wall_x: float = 0.7
    table_z: float = -0.3
    table_tilt: float = 0.0
    stiffness: float = 5000.0
    damping: float = 40.0
    friction: float = 0.2
    timestep: float = 0.001

    def __post_init__(self):
        if self.environment not in ENVIRONMENTS:
            raise ValueError(f"unknown environment {self.environment!r}: choose one of {ENVIRONMENTS}")
        for name in ("l1", "l2", "m1", "m2", "stiffness", "timestep"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        for name in ("joint_damping", "damping", "friction"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be zero or positive, got {value!r}")
        for name in ("wall_x", "table_z", "table_tilt"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)!r}")
        if self.timestep > 0.01:
            raise ValueError(f"timestep {self.timestep} s is too coarse for contact; use at most 0.01 s")
        if abs(self.table_tilt) > 0.5:
            raise ValueError(f"table_tilt {self.table_tilt} rad is steeper than the course supports (|tilt| <= 0.5)")

    def with_model_error(self, mass_scale=1.0, **overrides):
        scale = np.broadcast_to(np.asarray(mass_scale, dtype=float), (2,))
        changed = dict(m1=self.m1 * scale[0], m2=self.m2 * scale[1])
        changed.update(overrides)
        return dataclasses.replace(self, **changed)

    def inverse_kinematics(self, x, elbow="up"):
        return inverse_kinematics(x, self.l1, self.l2, elbow=elbow)

    def describe(self):
        text = f"l1={self.l1} m, l2={self.l2} m, m1={self.m1} kg, m2={self.m2} kg"
        if self.environment == "wall":
            text += f", wall at x={self.wall_x} m ({self.stiffness} N/m)"
        elif self.environment == "table":
            text += f", table at z={self.table_z} m ({self.stiffness} N/m)"
        return text


def _set(element, **attributes):
    for key, value in attributes.items():
        element.set(key, " ".join(f"{v:.12g}" for v in np.atleast_1d(value)))


def add_contact_sensor(root, robot_geom, environment_body):
    """A sensor of the net contact force between the robot's geom and the environment,
    world frame; MuJoCo reports it as the force on the environment."""
    sensor = ET.SubElement(root, "sensor")
    ET.SubElement(sensor, "contact", name="contact_force", geom1=robot_geom, subtree2=environment_body,
                  data="found force", reduce="netforce", num="1")


def arm_xml(p: ArmParameters) -> str:
    """The MJCF text of the arm with parameters `p` (the file's values overwritten)."""
    root = ET.fromstring(resources.files(__package__).joinpath("models/planar_arm.xml").read_text())
    bodies = {b.get("name"): b for b in root.iter("body")}
    geoms = {g.get("name"): g for g in root.iter("geom")}
    _set(root.find("option"), timestep=p.timestep)
    for i, (l, m) in enumerate(((p.l1, p.m1), (p.l2, p.m2)), start=1):
        body = bodies[f"link{i}"]
        rod = m * l * l / 12.0
        _set(body.find("inertial"), pos=[l / 2, 0, 0], mass=m, diaginertia=[1e-6 * m, rod, rod])
        _set(body.find("joint"), damping=p.joint_damping)
        _set(geoms[f"link{i}"], fromto=[0, 0, 0, l, 0, 0])
    _set(bodies["link2"], pos=[p.l1, 0, 0])
    _set(root.find(".//site[@name='tip']"), pos=[p.l2, 0, 0])
    _set(geoms["tip"], pos=[p.l2, 0, 0])
    worldbody = root.find("worldbody")
    for env in ("wall", "table"):
        if p.environment != env:
            worldbody.remove(bodies[env])
            continue
        _set(bodies[env].find("joint"), stiffness=p.stiffness, damping=p.damping)
        for geom in (geoms[env], geoms["tip"]):
            _set(geom, friction=[p.friction, 0.005, 0.0001])
            geom.set("condim", "3" if p.friction > 0 else "1")
        add_contact_sensor(root, "tip", env)
    _set(bodies["wall"], pos=[p.wall_x, 0, 0])
    _set(bodies["table"], pos=[0, 0, p.table_z], euler=[0, -p.table_tilt, 0])
    return ET.tostring(root, encoding="unicode")


def _arm_model(p: ArmParameters) -> RobotModel:
    """The robot alone, as a controller knows it: no wall, no table."""
    p = dataclasses.replace(p, environment="none")
    return RobotModel(mujoco.MjModel.from_xml_string(arm_xml(p)), site="tip", task_axes=[0, 2], params=p)


def planar_arm(**parameters) -> Plant:
    """The true 2-link arm in its environment, e.g. `planar_arm(environment="wall", wall_x=0.6)`.

    Keyword arguments are the fields of `ArmParameters`; an unknown one is refused.
    """
    known = {f.name for f in dataclasses.fields(ArmParameters)}
    unknown = sorted(set(parameters) - known)
    if unknown:
        raise ValueError(f"unknown arm parameter(s) {unknown}; the arm knows {sorted(known)}")
    p = ArmParameters(**parameters)
    env_bodies = [] if p.environment == "none" else [p.environment]
    return Plant("planar arm", mujoco.MjModel.from_xml_string(arm_xml(p)), p,
                 site="tip", task_axes=[0, 2], robot_joints=["q1", "q2"], tip_geom="tip",
                 environment_bodies=env_bodies, build_model=_arm_model, max_speed=60.0,
                 home=[-np.pi / 4, np.pi / 2])  # elbow bent, tip level with the base


# -- the lesson's equations, written out ---------------------------------------------

def forward_kinematics(q, l1=0.5, l2=0.5):
    """Tip position `[x, z]` of the planar arm."""
    q1, q2 = as_vector("q", q, 2)
    return np.array([l1 * math.cos(q1) + l2 * math.cos(q1 + q2),
                     l1 * math.sin(q1) + l2 * math.sin(q1 + q2)])


def planar_jacobian(q, l1=0.5, l2=0.5):
    """`J(q)` of the tip `[x, z]`: rows x and z, columns q1 and q2."""
    q1, q2 = as_vector("q", q, 2)
    s1, c1 = math.sin(q1), math.cos(q1)
    s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12],
                     [l1 * c1 + l2 * c12, l2 * c12]])


def planar_mass_matrix(q, p: ArmParameters = ArmParameters()):
    """`M(q)` of two uniform rods (centre of mass at l/2, inertia m l²/12)."""
    _, q2 = as_vector("q", q, 2)
    lc1, lc2 = p.l1 / 2, p.l2 / 2
    I1, I2 = p.m1 * p.l1 ** 2 / 12, p.m2 * p.l2 ** 2 / 12
    c2 = math.cos(q2)
    m11 = I1 + I2 + p.m1 * lc1 ** 2 + p.m2 * (p.l1 ** 2 + lc2 ** 2 + 2 * p.l1 * lc2 * c2)
    m12 = I2 + p.m2 * (lc2 ** 2 + p.l1 * lc2 * c2)
    m22 = I2 + p.m2 * lc2 ** 2
    return np.array([[m11, m12], [m12, m22]])


def planar_gravity_torques(q, p: ArmParameters = ArmParameters(), gravity=GRAVITY):
    """`g(q)`: torques that hold the arm still against gravity."""
    q1, q2 = as_vector("q", q, 2)
    c1, c12 = math.cos(q1), math.cos(q1 + q2)
    g2 = p.m2 * (p.l2 / 2) * gravity * c12
    return np.array([(p.m1 * p.l1 / 2 + p.m2 * p.l1) * gravity * c1 + g2, g2])


def inverse_kinematics(x, l1=0.5, l2=0.5, elbow="up"):
    """Joint angles putting the tip at `x = [x, z]`; `elbow` is "up" or "down"."""
    px, pz = as_vector("x", x, 2)
    r2 = px * px + pz * pz
    c2 = (r2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if not -1.0 <= c2 <= 1.0:
        raise ValueError(f"the point [{px:g}, {pz:g}] is out of reach: the tip reaches between "
                         f"{abs(l1 - l2):.3f} m and {l1 + l2:.3f} m from the base, this is {math.sqrt(r2):.3f} m")
    if elbow not in ("up", "down"):
        raise ValueError(f"elbow must be 'up' or 'down', got {elbow!r}")
    q2 = math.acos(c2) * (-1.0 if elbow == "up" else 1.0)
    q1 = math.atan2(pz, px) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return np.array([q1, q2])
