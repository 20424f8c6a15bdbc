"""course_lib/identity.py: refusing the course's own code by identity, never by name."""

from __future__ import annotations

import functools

from course_lib.identity import reaches, used_objects
from course_lib.keys import laws as key_laws


def test_the_course_function_and_code_that_runs_it_are_refused():
    direct = key_laws.pi_force_step

    def through_a_module(*args):
        return key_laws.pi_force_step(*args)

    def through_an_import(*args):
        from course_lib.keys.laws import pi_force_step as step
        return step(*args)

    def through_own_helper(*args):
        return through_a_module(*args)

    for answer in (direct, through_a_module, through_an_import, through_own_helper,
                   functools.partial(direct, [0.0])):
        assert reaches(answer, [key_laws.pi_force_step]), answer


def test_a_students_own_function_of_the_same_name_is_not_refused():
    def pi_force_step(F_d, F, integral, dt, K_p, K_i):   # the student's own, named like the law
        error = [a - b for a, b in zip(F_d, F)]
        return error, integral

    def caller(*args):
        return pi_force_step(*args)

    assert not reaches(pi_force_step, [key_laws.pi_force_step])
    assert not reaches(caller, [key_laws.pi_force_step])
    assert key_laws.pi_force_step not in used_objects(caller)


def test_classes_subclasses_and_instances_of_a_course_class():
    class Course:
        def __call__(self):
            return 1
    Course.__module__ = "course_lib.demo"

    class Mine(Course):
        pass

    assert reaches(Mine, [Course]) and reaches(Course(), [Course])
    assert not reaches(object, [Course])
