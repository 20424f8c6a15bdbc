"""The 2-link planar arm: its parameters, its MuJoCo model, and its textbook equations.

The arm moves in the vertical x-z plane under gravity. Task space is `[x, z]`;
`q = [q1, q2]`, with `q = 0` the arm stretched along +x and positive angles
turning it towards +z. Each link is a uniform rod: centre of mass at half its
length, inertia `m l² / 12` about it. The MJCF file is `models/planar_arm.xml`.

The analytic functions below (`planar_mass_matrix`, `planar_gravity_torques`) are the
formulas of the lesson; the tests check them against MuJoCo, which computes the same
quantities from the model. The controllers use MuJoCo's Jacobian (`RobotModel.jacobian`);
the analytic one is assignment 02's exercise, so it lives with the answer keys
(`course_lib.keys.laws.planar_jacobian`, instructor only).
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from importlib import resources

import mujoco
import numpy as np

from .robot import ParameterError, Plant, RobotModel, as_vector, check_numbers, check_timestep, compiled_model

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
    `sliding_contact` (06's table) replaces the tip's contact with the surface by one built for sliding
    (`SLIDING_CONTACT`): MuJoCo's default soft contact pushes a sliding tip off the surface (it hops, no
    contact in most samples, with spikes in between); this one keeps the contact and gives Coulomb's
    friction, mu times the normal force, while the tip slides faster than a few cm/s (see SLIDING_CONTACT).
    The default (False) is the contact of 01-05, unchanged.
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
    sliding_contact: bool = False

    def __post_init__(self):
        if not isinstance(self.environment, str) or self.environment not in ENVIRONMENTS:
            raise ParameterError(f"unknown environment {self.environment!r}: choose one of {ENVIRONMENTS}")
        check_numbers(self, positive=dict(l1="m", l2="m", m1="kg", m2="kg", stiffness="N/m"),
                   non_negative=dict(joint_damping="N·m·s/rad", damping="N·s/m", friction="a Coulomb coefficient"),
                   finite=dict(wall_x="m", table_z="m", table_tilt="rad"))
        check_timestep(self)
        if not isinstance(self.sliding_contact, bool):
            raise ParameterError(f"sliding_contact must be True or False, got {self.sliding_contact!r}")
        if abs(self.table_tilt) > 0.5:
            raise ParameterError(f"table_tilt {self.table_tilt} rad is steeper than the course supports "
                                 f"(|tilt| <= 0.5 rad, about 29 degrees)")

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


# The tip-surface contact of `sliding_contact=True`, for a tip that slides along the surface under a normal force.
# MuJoCo's contact is a soft constraint that asks each friction direction for an acceleration
# -b v (v the sliding speed); a sliding contact cannot give it (friction is capped at mu f_n) and the
# solver makes up for it along the normal, pushing the surfaces apart: with the course's stiff
# contact (solref 0.002 1: b = 1000 1/s) the stroke of 06 loses contact in 74 % of its samples. An
# elliptic friction cone with its own, weak friction reference (solreffriction: b = 10 1/s, no
# stiffness term acts on friction) and MuJoCo's default impedance (solimp 0.9 0.95) keeps the
# contact in every sample, with friction mu f_n while the tip slides faster than a few cm/s;
# slower than that the friction is soft (the tip creeps instead of sticking, as joint friction does in 04).
SLIDING_CONTACT = dict(cone="elliptic", solref="0.002 1", solimp="0.9 0.95 0.001", solreffriction="-250000 -10")


def _set(element, **attributes):
    for key, value in attributes.items():
        element.set(key, " ".join(f"{v:.12g}" for v in np.atleast_1d(value)))


def add_state_sensors(root, joints, site):
    """Sensors of everything the simulation loop reads at each control step: every joint's
    position (the environment's too, in MuJoCo's qpos order, for animations), the robot's
    joint velocities and its tip's position and velocity (world frame). MuJoCo fills them
    in C during `mj_step1`; `Plant.sensor_layout` says where. Call it on the finished tree."""
    sensor = root.find("sensor")
    if sensor is None:
        sensor = ET.SubElement(root, "sensor")
    for joint in root.find("worldbody").iter("joint"):  # document order is MuJoCo's qpos order
        ET.SubElement(sensor, "jointpos", name=f"{joint.get('name')}_pos", joint=joint.get("name"))
    for joint in joints:
        ET.SubElement(sensor, "jointvel", name=f"{joint}_vel", joint=joint)
    ET.SubElement(sensor, "framepos", name="tip_pos", objtype="site", objname=site)
    ET.SubElement(sensor, "framelinvel", name="tip_vel", objtype="site", objname=site)


def add_contact_sensor(root, robot_geom, environment_body):
    """A sensor of the net contact force between the robot's geom and the environment,
    world frame; MuJoCo reports it as the force on the environment."""
    sensor = root.find("sensor")
    if sensor is None:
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
        if p.sliding_contact:
            _sliding_contact(root, env, p.friction)
        add_contact_sensor(root, "tip", env)
    add_state_sensors(root, ["q1", "q2"], "tip")
    _set(bodies["wall"], pos=[p.wall_x, 0, 0])
    _set(bodies["table"], pos=[0, 0, p.table_z], euler=[0, -p.table_tilt, 0])
    return ET.tostring(root, encoding="unicode")


def _sliding_contact(root, env, friction):
    """`SLIDING_CONTACT` for the tip and the `env` geom: an explicit contact pair (which alone can set
    solreffriction) in place of the geoms' own contact (excluded), and an elliptic friction cone."""
    root.find("option").set("cone", SLIDING_CONTACT["cone"])
    contact = root.find("contact")
    if contact is None:
        contact = ET.SubElement(root, "contact")
    ET.SubElement(contact, "exclude", body1="link2", body2=env)
    ET.SubElement(contact, "pair", geom1="tip", geom2=env, condim="3" if friction > 0 else "1",
                  friction=" ".join(f"{v:.12g}" for v in (friction, friction, 0.005, 0.0001, 0.0001)),
                  **{k: SLIDING_CONTACT[k] for k in ("solref", "solimp", "solreffriction")})


def _arm_model(p: ArmParameters) -> RobotModel:
    """The robot alone, as a controller knows it: no wall, no table."""
    p = dataclasses.replace(p, environment="none")
    return RobotModel(compiled_model(arm_xml(p)), site="tip", task_axes=[0, 2], params=p)


BASE_RADIUS = 0.04   # m, the base cylinder of models/planar_arm.xml
PLATE = 0.02         # m, thickness of the wall's and the table's plate
START_TOLERANCE = 1e-4  # m: a start this far into a surface counts as resting on it


def _surface(p: ArmParameters):
    """(signed distance function of a point [x, z] in front of the surface, name, description)."""
    if p.environment == "wall":
        return (lambda point: p.wall_x - point[0]), "wall", f"the wall's face at x = wall_x = {p.wall_x:g} m"
    s, c = math.sin(p.table_tilt), math.cos(p.table_tilt)
    where = f"the table top at z = table_z = {p.table_z:g} m" + (
        f" (tilted by table_tilt = {p.table_tilt:g} rad)" if p.table_tilt else "")
    return (lambda point: -s * point[0] + c * (point[1] - p.table_z)), "table", where


def _check_placement(p: ArmParameters, tip_radius):
    """The wall or table must face the arm's base from in front and be within the tip's reach."""
    if p.environment == "none":
        return
    distance, env, where = _surface(p)
    base, reach = distance(np.zeros(2)), p.l1 + p.l2 + tip_radius
    if BASE_RADIUS < base <= reach:
        return
    name = "wall_x" if env == "wall" else "table_z"
    if env == "wall":
        works = f"between {BASE_RADIUS:g} and {reach:g} m"
    else:
        c = math.cos(p.table_tilt)
        works = f"between {-reach / c:.3g} and {-BASE_RADIUS / c:.3g} m"
    behind = "behind the wall" if env == "wall" else "under the table"
    problem = (f"cuts through the arm's base (x = z = 0, radius {BASE_RADIUS:g} m)" if abs(base) <= BASE_RADIUS
               else f"puts the arm's base {behind}" if base < 0
               else f"is out of the tip's reach ({base:.3g} m from the base, the tip reaches {reach:g} m)")
    front = "in front of" if env == "wall" else "below"
    raise ParameterError(f"{name} = {getattr(p, name):g} m {problem}: {where}. Put the {env} {front} "
                         f"the base and within reach, {name} {works} (or use environment='none' for "
                         f"free motion)")


def _start_check(p: ArmParameters, tip_radius):
    """A start pose whose tip (its ball included) or elbow is inside or behind the wall or table."""
    if p.environment == "none":
        return None
    distance, env, where = _surface(p)
    name = "wall_x" if env == "wall" else "table_z"

    def check(q, given):
        q1, q2 = q
        elbow = np.array([p.l1 * math.cos(q1), p.l1 * math.sin(q1)])
        tip = elbow + p.l2 * np.array([math.cos(q1 + q2), math.sin(q1 + q2)])
        depth, elbow_depth = tip_radius - distance(tip), -distance(elbow)
        if depth <= START_TOLERANCE and elbow_depth <= START_TOLERANCE:
            return
        pose = (f"q0 = {np.round(q, 4).tolist()}" if given else
                f"the arm's home pose q = {np.round(q, 4).tolist()} (simulate's start without q0)")
        front, behind = ("in front of", "behind") if env == "wall" else ("above", "below")
        if depth > START_TOLERANCE:
            what = (f"puts the tip at [{tip[0]:.3f}, {tip[1]:.3f}] m, its {tip_radius * 100:g} cm ball "
                    + (f"{depth * 100:.1f} cm into" if depth <= 2 * tip_radius + PLATE else behind)
                    + f" {where}")
        else:
            what = (f"puts the elbow at [{elbow[0]:.3f}, {elbow[1]:.3f}] m, {elbow_depth * 100:.1f} cm "
                    f"{behind} {where}")
        fix = (f"start with the whole arm {front} it, e.g. q0 = plant.inverse_kinematics(x) for a tip "
               f"position x at least {tip_radius * 100:g} cm {front} the surface" if given else
               f"give simulate a q0 {front} it, or move the {env} ({name})")
        raise ParameterError(f"{pose} {what}: MuJoCo would push it out with a huge force at t = 0. "
                             f"Instead {fix}.")
    return check


def _home(p: ArmParameters, tip_radius):
    """Elbow bent, tip level with the base at 45° joint angles: below the tip, or above it on a
    table; in front of a wall that the 45° pose would reach through, 5 cm from its face."""
    if p.environment == "table":
        return [np.pi / 4, -np.pi / 2]
    home = np.array([-np.pi / 4, np.pi / 2])
    if p.environment == "wall" and forward_kinematics(home, p.l1, p.l2)[0] + tip_radius > p.wall_x:
        try:
            home = inverse_kinematics([p.wall_x - tip_radius - 0.05, 0.0], p.l1, p.l2, elbow="down")
        except ParameterError:
            pass  # no level pose in front of this wall: simulate will ask for a q0
    return home


def planar_arm(**parameters) -> Plant:
    """The true 2-link arm in its environment, e.g. `planar_arm(environment="wall", wall_x=0.6)`.

    Keyword arguments are the fields of `ArmParameters`; an unknown one is refused, and so is a
    wall or table that cuts through the base or lies out of reach. The home pose (simulate's
    start without `q0`) has the elbow bent and the tip level with the base, the elbow below
    the tip (above it on a table), and the tip 5 cm in front of a wall it would otherwise cross.
    """
    known = {f.name for f in dataclasses.fields(ArmParameters)}
    unknown = sorted(set(parameters) - known)
    if unknown:
        raise ParameterError(f"unknown arm parameter(s) {unknown}; the arm knows {sorted(known)}")
    p = ArmParameters(**parameters)
    mj_model = compiled_model(arm_xml(p))
    tip_radius = float(mj_model.geom("tip").size[0])
    _check_placement(p, tip_radius)
    env_bodies = [] if p.environment == "none" else [p.environment]
    home = _home(p, tip_radius)
    return Plant("planar arm", mj_model, p,
                 site="tip", task_axes=[0, 2], robot_joints=["q1", "q2"], tip_geom="tip",
                 environment_bodies=env_bodies, build_model=_arm_model, max_speed=60.0,
                 home=home, check_start=_start_check(p, tip_radius))


# -- the lesson's equations, written out ---------------------------------------------

def forward_kinematics(q, l1=0.5, l2=0.5):
    """Tip position `[x, z]` of the planar arm."""
    q1, q2 = as_vector("q", q, 2)
    return np.array([l1 * math.cos(q1) + l2 * math.cos(q1 + q2),
                     l1 * math.sin(q1) + l2 * math.sin(q1 + q2)])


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
    return _planar_gravity(q1, q2, p, gravity)


def _planar_gravity(q1, q2, p, gravity=GRAVITY):
    """`planar_gravity_torques` of joint angles already checked (the course's controllers, every step)."""
    c1, c12 = math.cos(q1), math.cos(q1 + q2)
    g2 = p.m2 * (p.l2 / 2) * gravity * c12
    return np.array([(p.m1 * p.l1 / 2 + p.m2 * p.l1) * gravity * c1 + g2, g2])


def inverse_kinematics(x, l1=0.5, l2=0.5, elbow="up"):
    """Joint angles putting the tip at `x = [x, z]`; `elbow` is "up" or "down"."""
    px, pz = as_vector("x", x, 2)
    r2 = px * px + pz * pz
    c2 = (r2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if not -1.0 <= c2 <= 1.0:
        raise ParameterError(f"x = [{px:g}, {pz:g}] is out of reach: the tip reaches points between "
                             f"{abs(l1 - l2):.3f} m and {l1 + l2:.3f} m from the base (l1 = {l1:g} m, "
                             f"l2 = {l2:g} m), this one is {math.sqrt(r2):.3f} m away")
    if elbow not in ("up", "down"):
        raise ParameterError(f"elbow must be 'up' or 'down', got {elbow!r}")
    q2 = math.acos(c2) * (-1.0 if elbow == "up" else 1.0)
    q1 = math.atan2(pz, px) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return np.array([q1, q2])


def __getattr__(name):
    """A friendly word for `arm.planar_jacobian`, which is assignment 02's exercise (yours to write)."""
    if name == "planar_jacobian":
        raise AttributeError("course_lib has no planar_jacobian: the arm's Jacobian is an exercise of the course "
                             "(02), yours to write; controllers use model.jacobian(q).")
    raise AttributeError(f"module 'course_lib.arm' has no attribute {name!r}")
