"""course_lib.exercise: the one way every assignment writes a check."""

from __future__ import annotations

import numpy as np
import pytest

import course_lib as cl
from course_lib import checks, exercise
from course_lib.checks import CheckFailed


def test_check_turns_a_stub_into_the_courses_message():
    @exercise.check
    def judge(answer):
        return answer()

    def stub():
        raise NotImplementedError()

    with pytest.raises(CheckFailed, match=r"still raises NotImplementedError.*raise NotImplementedError\(\)"):
        judge(stub)
    assert judge(lambda: 3) == 3


def test_check_explains_a_stopped_simulation_and_a_stub_inside_one():
    plant = cl.planar_arm()

    @exercise.check
    def judge(controller):
        return cl.simulate(plant, controller, 0.01, q0=[0.3, 0.8], progress=False)

    def stub(state, model):
        raise NotImplementedError()

    with pytest.raises(CheckFailed, match="Your controller still raises NotImplementedError"):
        judge(stub)
    with pytest.raises(CheckFailed, match="The simulation of your code stopped"):
        judge(lambda state, model: np.array([np.nan, 0.0]))


def test_simulated_names_where_and_the_hint():
    plant = cl.planar_arm()
    with pytest.raises(CheckFailed, match=r"^run 2: the simulation stopped\. .*Hint: lower the gains\.$"):
        exercise.simulated("run 2", cl.simulate, plant, lambda s, m: [np.inf, 0.0], 0.01, q0=[0.3, 0.8],
                           progress=False, hint="lower the gains.")


def test_refuse_judges_by_identity_not_by_name():
    def course_law(x):
        return 2 * x

    def uses_it(x):
        return course_law(x)

    def own(x):          # the student's own, with no tie to course_law
        return x + x

    own.__name__ = "course_law"
    exercise.refuse("f(1)", own, {"the course's law": course_law}, "Write it yourself.")
    with pytest.raises(CheckFailed, match=r"^f\(1\) runs the course's law, the course's .*Write it yourself\."):
        exercise.refuse("f(1)", uses_it, {"the course's law": course_law}, "Write it yourself.")
    with pytest.raises(CheckFailed, match=r"^f\(1\) runs the course's simulation, the course's"):
        exercise.refuse("f(1)", uses_it, {"the course's simulation": [len, course_law]}, "Write it yourself.")


def test_expect_names_a_typical_mistake_and_otherwise_says_what_was_expected():
    J, F = np.array([[1.0, 2.0], [0.0, 1.0]]), np.array([3.0, 1.0])
    variants = [(J @ F, "returned J @ F: use the transpose.")]
    exercise.expect("tau", J.T @ F, J.T @ F, variants)
    with pytest.raises(CheckFailed, match=r"^tau returned J @ F: use the transpose\.$"):
        exercise.expect("tau", J @ F, J.T @ F, variants)
    with pytest.raises(AssertionError, match="expected"):
        exercise.expect("tau", [0.0, 0.0], J.T @ F, variants)
    assert exercise.diagnose([5.0, 1.0], variants) == "returned J @ F: use the transpose."
    assert exercise.diagnose([9.0, 9.0], variants) is None


def test_choice_checks_the_form_without_a_key_and_scores_with_one(capsys):
    options = {"a": "one", "b": "two"}
    exercise.choice("b", options)
    with pytest.raises(AssertionError):
        exercise.choice("z", options)
    assert exercise.choice("b", options, key="b", points=2) == 2
    capsys.readouterr()
    assert exercise.choice("a", options, key="b", points=2) == 0
    assert "'b'" not in capsys.readouterr().out                        # never prints the right letter


def test_hidden_rng_is_the_given_one_or_the_students():
    rng = np.random.default_rng(3)
    assert exercise.hidden_rng(rng) is rng
    assert isinstance(exercise.hidden_rng(), np.random.Generator)
    assert checks.random_generator is exercise.checks.random_generator


def test_construct_makes_refuses_and_resets_the_students_object():
    class Law:
        resets = 0

        def __init__(self, gain):
            self.gain = gain

        def reset(self):
            Law.resets += 1

        def __call__(self, x):
            return self.gain * x

    law = exercise.construct("Law(2)", Law, 2.0, refused={}, task="", usage="law(x)")
    assert law(3.0) == 6.0 and Law.resets == 1
    with pytest.raises(CheckFailed, match=r"^Law\(2\) should make an object you can call as law\(x\), got a float\.$"):
        exercise.construct("Law(2)", lambda gain: gain, 2.0, refused={}, task="", usage="law(x)")
    with pytest.raises(CheckFailed, match=r"^Law\(2\) runs the course's law, .*Write it yourself\."):
        exercise.construct("Law(2)", Law, 2.0, refused={"the course's law": Law}, task="Write it yourself.",
                           usage="law(x)")


def test_transfer_function_values_are_the_students_tf_at_the_frequencies():
    import control

    omega = np.array([1.0, 10.0])
    values = exercise.transfer_function_values("Y(1, 2, 3)", lambda m, b, k: control.tf([1], [m, b, k]),
                                               (1.0, 2.0, 3.0), omega, call_name="admittance_tf")
    np.testing.assert_allclose(values, 1 / (3.0 - omega ** 2 + 2j * omega), rtol=1e-9)
    with pytest.raises(CheckFailed, match="Y\\(1, 2, 3\\) should return a control.TransferFunction, got a list"):
        exercise.transfer_function_values("Y(1, 2, 3)", lambda m, b, k: [1, 2], (1.0, 2.0, 3.0), omega,
                                          call_name="admittance_tf")
