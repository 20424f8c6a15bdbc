"""Assignment 01: a position-controlled arm pushed into a wall, and the checks of the exercises.

    run = push_into_wall(K_p=1000.0, K_v=40.0)    # the joint PD controller, stiff
    impact_peak(run)                              # the largest force in the first 20 ms of contact
    sketch_scene()                                # the arm, the wall and where the reference ends

The scene: the planar arm (two 0.5 m links) in front of a wall whose face is at
x = 0.6 m, its plate on a 5000 N/m spring; the tip is a ball of 2 cm radius with a rubber
friction coefficient of 0.5, as in assignment 02. A joint-space PD controller with gravity
compensation, tau = g~(q) + K_p (q_ref - q) - K_v dq, moves its reference in a straight
line from 3 cm in front of the wall to 2 cm behind its face: the contact force is then
whatever the controller's stiffness makes of that position error.

The exercises are labellings and a multiple choice. Their self-checks here look only at the
format and say so (`labelling`, the labelling cell's analogue of `exercise.choice`, and
`exercise.choice`); the hidden tests, in `course_lib.keys.interaction` (which the student
release leaves out), score the answer against the keys with the same functions and return the
points (none, "flagged for review", for an answer that reads those keys). Labels compare case-
and whitespace-insensitively (`checks.normalize`).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from . import checks, exercise
from .arm import planar_arm
from .sim import simulate

WALL_X = 0.6          # face of the wall, m
START_GAP = 0.03      # the tip's ball starts this far in front of the wall, m
GOAL_DEPTH = 0.02     # the reference ends this far behind the wall's face, m
RAMP_TIME = 0.5       # the reference reaches its end in this time, s
DURATION = 1.5        # s
FRICTION = 0.5        # a rubber tip (02's too): with MuJoCo's default 0.2 the tip slides along the wall
                      # and the contact chatters, spikes of twice the force at every dropped step

# The exercises' items and vocabularies, as the notebook shows them (the checks use these copies).
CONTROL_TYPES = ("force", "motion")
TASKS = (
    "peg-in-hole assembly",
    "pick-and-place in free space",
    "surface polishing",
    "3D printing",
    "human handshaking robot",
    "flying a drone for inspection",
    "wiping a table or window",
)
INTERACTION_TYPES = ("passive", "active")
PROPERTIES = (
    "measures contact force and moment with sensors",
    "does not measure force",
    "simple and inexpensive",
    "uses feedback to actively regulate force",
    "performance limited by mechanical design",
    "can be programmed for precise and variable force outputs",
    "cannot adapt the trajectory, only tolerates small deviations",
    "typically more complex and costly",
    "deforms passively under contact",
    "slower due to sensing and computation",
    "fast response but limited adaptability",
    "cannot guarantee prevention of high contact forces",
)
EXERCISE_3_OPTIONS = {
    "a": "In passive control the robot controls F_tip, while F_d is dictated by the environment.",
    "b": "In both passive and active control, the controller acts directly on F_d.",
    "c": "In active control the robot commands the desired force F_d; the actual F_tip is the result of what "
         "the robot does.",
    "d": "In both passive and active control, the controller acts on F_tip, and F_d is only an abstract goal.",
}
POINTS = {"tasks": 2, "properties": 2, "exercise_3": 1}   # as in the notebook's graded cells

_scenes = {}


def scene(stiffness=5000.0):
    """The wall scene (built once per wall stiffness, N/m): `plant`, `tip_radius` (m), the tip
    centre's `x_start`, `x_touch` (its ball touches the wall) and `x_goal` (where the reference
    ends) as [x, z] in m, and `q_start` (rad)."""
    if stiffness not in _scenes:
        plant = planar_arm(environment="wall", wall_x=WALL_X, stiffness=stiffness, friction=FRICTION)
        tip_radius = float(plant.mj_model.geom_size[plant.tip_geom][0])
        x_touch = np.array([WALL_X - tip_radius, 0.0])
        x_start = x_touch - np.array([START_GAP, 0.0])
        _scenes[stiffness] = SimpleNamespace(
            plant=plant, tip_radius=tip_radius, x_start=x_start, x_touch=x_touch,
            x_goal=x_touch + np.array([GOAL_DEPTH, 0.0]), q_start=plant.inverse_kinematics(x_start))
    return _scenes[stiffness]


def wall_plant(stiffness=5000.0):
    """The planar arm with a wall at x = 0.6 m on a spring of `stiffness` N/m."""
    return scene(stiffness).plant


def joint_pd_controller(K_p, K_v, ramp_time=RAMP_TIME, stiffness=5000.0):
    """tau = g~(q) + K_p (q_ref - q) - K_v dq, whose reference moves the tip from the start to
    2 cm behind the wall's face in `ramp_time` s. K_p in N·m/rad, K_v (the derivative gain) in
    N·m·s/rad; g~ from the controller's model. Logs the tip reference `x_ref`."""
    s = scene(stiffness)

    def controller(state, model):
        x_ref = s.x_start + min(state.t / ramp_time, 1.0) * (s.x_goal - s.x_start)
        q_ref = s.plant.inverse_kinematics(x_ref)
        return model.gravity_torques(state.q) + K_p * (q_ref - state.q) - K_v * state.dq, {"x_ref": x_ref}
    return controller


def push_into_wall(K_p, K_v, duration=DURATION, stiffness=5000.0):
    """Run the joint PD controller (exact model) from the start pose; returns the Trajectory."""
    s = scene(stiffness)
    return simulate(s.plant, joint_pd_controller(K_p, K_v, stiffness=stiffness), duration, q0=s.q_start,
                    model=s.plant.internal_model(), progress=False)


def impact_peak(run, window=0.02):
    """The largest force into the wall (N) within `window` s of the first contact: the impact,
    apart from what the controller does later."""
    touching = np.flatnonzero(run.in_contact)
    if touching.size == 0:
        return 0.0
    first = run.t[touching[0]]
    return float(run.F[(run.t >= first) & (run.t <= first + window), 0].max())


def sketch_scene(ax=None):
    """Draw the arm at its start pose, the wall and where the reference ends, in the arm's plane."""
    import matplotlib.pyplot as plt

    s, p = scene(), scene().plant.params
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4))
    q1, q2 = s.q_start
    elbow = p.l1 * np.array([np.cos(q1), np.sin(q1)])
    points = np.array([[0.0, 0.0], elbow, elbow + p.l2 * np.array([np.cos(q1 + q2), np.sin(q1 + q2)])])
    ax.plot(points[:, 0], points[:, 1], "o-", lw=4, color="tab:blue", label="arm at the start")
    ax.add_patch(plt.Circle(points[-1], s.tip_radius, color="k"))
    ax.axvspan(WALL_X, WALL_X + 0.1, color="0.8", label="wall")
    ax.plot(*s.x_goal, "rx", ms=10, mew=2, label="where the reference ends")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_aspect("equal")
    ax.set_xlim(-0.1, 0.75)
    ax.set_ylim(-0.3, 0.55)
    ax.legend(loc="lower left", fontsize="small")
    ax.set_title("The arm, the wall and the goal")
    return ax


# -- checks of the exercises -------------------------------------------------------------

_GRADED_LATER = ("Self-check passed: format OK, graded later. This check cannot tell a right {what} from a "
                 "wrong one; the hidden tests score each {what} when your work is graded.")


@exercise.check
def labelling(answer, items, vocabulary, what, key=None, points=1):
    """A labelling cell, as `exercise.choice` is a multiple-choice one. Without `key` (the self-check)
    only its form: every one of `items` carries one label of `vocabulary`, and a clear word that this
    is all it looks at; it never says whether a label is right. With `key` ({item: label}, which only
    the hidden test knows) the score: `points` shared among the items, returned as a float. `answer`
    is a dict {item: label} or a function returning one; labels compare case- and
    whitespace-insensitively."""
    if key is not None:
        return checks.check_labels(answer, key, vocabulary, points=points, what=what)
    checks.check_label_format(answer, items, vocabulary, what=what)
    labels = checks.call(answer) if callable(answer) and not isinstance(answer, dict) else answer
    if isinstance(labels, dict):
        vocab = {checks.normalize(v) for v in vocabulary}
        given = {checks.normalize(k): v for k, v in labels.items() if isinstance(k, str)}
        if set(given) == {checks.normalize(i) for i in items} and all(
                isinstance(v, str) and checks.normalize(v) in vocab for v in given.values()):
            print(_GRADED_LATER.format(what="label"))
    return None


@exercise.check
def check_classify_tasks(classify_tasks):
    """Exercise 1's self-check: the format (every task labelled "force" or "motion"), not whether it is
    right (the hidden test scores it: 2 points shared among the 7 tasks)."""
    return labelling(classify_tasks, TASKS, CONTROL_TYPES, "task")


@exercise.check
def check_classify_properties(classify_properties):
    """Exercise 2's self-check: the format (every statement labelled "passive" or "active"); the hidden
    test scores it, 2 points shared among the 12 statements."""
    return labelling(classify_properties, PROPERTIES, INTERACTION_TYPES, "statement")


@exercise.check
def check_exercise_3(answer_exercise_3):
    """Exercise 3's self-check: the format (one of the letters a-d), not whether it is right (the hidden
    test scores it, 1 point or none)."""
    exercise.choice(answer_exercise_3, EXERCISE_3_OPTIONS)
    letters = {checks.normalize(o) for o in EXERCISE_3_OPTIONS}
    got = checks.call(answer_exercise_3) if callable(answer_exercise_3) else answer_exercise_3
    if isinstance(got, str) and checks.normalize(got).strip("().") in letters:
        print(_GRADED_LATER.format(what="choice"))
    return None
