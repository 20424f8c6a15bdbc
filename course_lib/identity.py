"""Is a student's answer the course's own code? Judged by identity, never by name.

A check that must refuse the course's implementation of what the student writes (a law
from `course_lib.keys.laws`, a demo controller) asks `reaches(answer, targets)`: True if
the answer is one of the targets (or a subclass, or an instance of a target class), or its
code uses one, directly or through functions and classes of the student's own that it
calls. What a function uses is read from its bytecode (`used_objects`), so a student's own
helper that merely shares a course function's name is not the course's.

    reaches(answer, targets, depth=4)   the answer is, or runs, one of `targets`
    used_objects(function)              what a function's code names: globals, closure,
                                        module and class attributes, imports, defaults
    is_course(obj, target)              `obj` is `target`, or its copy from before a reload
"""

from __future__ import annotations

import dis
import sys
from types import FunctionType, MethodType, ModuleType

__all__ = ["reaches", "used_objects", "is_course"]


def is_course(obj, target):
    """`obj` is the course's `target`, also a copy of it from before an importlib.reload."""
    if obj is target:
        return True
    module = getattr(target, "__module__", None)
    return (isinstance(obj, (FunctionType, type)) and module is not None and module.startswith("course_lib")
            and getattr(obj, "__module__", None) == module
            and getattr(obj, "__qualname__", None) == getattr(target, "__qualname__", None))


def _codes(code):
    """A code object and those of the functions and classes defined inside it."""
    stack = [code]
    while stack:
        code = stack.pop()
        yield code
        stack.extend(c for c in code.co_consts if hasattr(c, "co_code"))


def used_objects(function):
    """The objects a function's code names: its globals and closure variables, the attributes
    it reads from modules and classes (`cl.laws.direct_force_offset`), what it imports, and
    its default arguments. Read from the bytecode, so a local variable or an attribute of
    `self` that happens to share a course function's name is not mistaken for it."""
    space = function.__globals__
    closure = dict(zip(function.__code__.co_freevars,
                       [_cell(c) for c in function.__closure__ or ()]))
    out = list(function.__defaults__ or ()) + list((function.__kwdefaults__ or {}).values())
    out += [v for v in closure.values() if v is not None]
    for code in _codes(function.__code__):
        bases, modules, local = [], [], {}
        for ins in dis.get_instructions(code):
            name = ins.argval
            if ins.opname in ("LOAD_GLOBAL", "LOAD_NAME"):
                bases = [space[name]] if name in space else []
            elif ins.opname in ("LOAD_DEREF", "LOAD_CLASSDEREF") and code is function.__code__:
                bases = [closure[name]] if closure.get(name) is not None else []
            elif ins.opname == "LOAD_FAST":
                bases = local.get(name, [])
            elif ins.opname in ("STORE_FAST", "STORE_NAME"):   # f = cl.laws.direct_force_offset, then f(...)
                local[name] = bases
                bases = []
                continue
            elif ins.opname == "IMPORT_NAME" and isinstance(name, str):
                modules = [m for m in (sys.modules.get(name), sys.modules.get(name.split(".")[0])) if m is not None]
                bases = modules
            elif ins.opname == "IMPORT_FROM":   # the module stays on the stack for the next name
                bases = [v for v in (getattr(m, name, None) for m in modules) if v is not None]
                out.extend(bases)
                continue
            elif ins.opname in ("LOAD_ATTR", "LOAD_METHOD") and bases:
                bases = [v for v in (getattr(b, name, None) for b in bases if isinstance(b, (ModuleType, type)))
                         if v is not None]
            else:
                bases = []
            out.extend(bases)
    return out


def _cell(cell):
    try:
        return cell.cell_contents
    except ValueError:
        return None


def reaches(answer, targets, depth=4):
    """True if `answer` is one of the course's `targets` (or a subclass of one), or its code
    uses one (see `used_objects`), directly or through a function or class of the student's
    own that it calls (followed `depth` levels). Judged by identity: a student's own
    function that shares a course function's name is not the course's."""
    seen = set()

    def found(obj, depth):
        if any(is_course(obj, t) for t in targets):
            return True
        if any(isinstance(t, type) and isinstance(obj, t) for t in targets):   # an instance of a course class
            return True
        if isinstance(obj, type) and any(is_course(c, t) for c in obj.__mro__ for t in targets):
            return True
        if id(obj) in seen or depth < 0 or isinstance(obj, ModuleType):
            return False
        seen.add(id(obj))
        if isinstance(obj, (MethodType, staticmethod, classmethod)):
            return found(obj.__func__, depth)
        if isinstance(obj, property):
            return any(found(f, depth - 1) for f in (obj.fget, obj.fset) if f is not None)
        if isinstance(obj, type):
            return any(found(v, depth - 1) for c in obj.__mro__ if c is not object for v in vars(c).values()
                       if callable(v) or isinstance(v, (staticmethod, classmethod, property)))
        if not isinstance(obj, FunctionType):
            inner = getattr(obj, "func", None)   # functools.partial
            if inner is not None:
                return found(inner, depth - 1)
            return callable(obj) and found(type(obj), depth)
        for used in used_objects(obj):
            if any(is_course(used, t) or (isinstance(t, type) and isinstance(used, t)) for t in targets):
                return True
            if isinstance(used, (FunctionType, MethodType, type)) \
                    and getattr(used, "__module__", None) == obj.__module__ and found(used, depth - 1):
                return True
        return False

    return found(answer, depth)

