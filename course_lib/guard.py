"""The anti-tamper guard: what the grading checks rely on, watched and put back.

A student's cells run in the same Python process as the tests. `course_lib.notebook.setup()`
(the first cell, before any student code) imports this module, so it holds the original
objects, then calls

    protect_libraries()   remember NumPy's, math's and MuJoCo's public functions, and every
                          function, class and constant of the loaded course_lib modules
    install_guard()       before every cell: note the cell (for `checks.random_generator`);
                          before a cell with hidden tests: put back whatever was replaced,
                          and print "Flagged for review: ..." naming it

and every check calls `restore()` (through `checks.finish()`) after the student's code ran
and before it decides. That stops the usual tricks (`cl.simulate = fake`, `np.allclose =
lambda *a: True`, a custom IPython exception handler, a silenced stdout), not a determined
attacker with full control of the kernel; `instructor/review.py` also lists submissions whose
code touches the grading machinery, for a person to look at.

    restore(scoring=False, display=True)   put back every watched object; the labels of those replaced
    watch(module)                          watch a module from now on (the checks watch themselves)
    next_draw()                            the running cell's key and how many generators it asked for
"""

import builtins as _builtins
import importlib as _importlib
import math as _math
import sys as _sys

from types import FunctionType as _FunctionType
from zlib import crc32 as _crc32

import numpy as _np

__all__ = ["protect_libraries", "install_guard", "restore", "watch", "next_draw"]

# --- trusted references, captured at import time ---------------------------------
_float, _int, _str, _dict, _list, _tuple, _bool = float, int, str, dict, list, tuple, bool
_len, _isinstance, _type, _sorted, _callable, _print, _getattr, _setattr = (
    len, isinstance, type, sorted, callable, print, getattr, setattr)
_Exception, _ValueError = Exception, ValueError
_dict_items = dict.items

_CELL = {"key": 0, "draws": 0}  # the running cell (a hash of its source) and its generators so far

_WATCHED = {  # what the checks rely on, with the objects it must still be
    "numpy.allclose": (_np, "allclose"), "numpy.isclose": (_np, "isclose"),
    "numpy.array_equal": (_np, "array_equal"), "numpy.array": (_np, "array"),
    "numpy.asarray": (_np, "asarray"), "numpy.testing.assert_allclose": (_np.testing, "assert_allclose"),
    "numpy.random.default_rng": (_np.random, "default_rng"), "math.isclose": (_math, "isclose"),
    "importlib.reload": (_importlib, "reload"), "importlib.import_module": (_importlib, "import_module"),
    **{f"builtins.{n}": (_builtins, n) for n in (
        "float", "str", "dict", "isinstance", "len", "abs", "round", "print", "sorted",
        "type", "repr", "callable", "AssertionError", "Exception", "NotImplementedError",
        "__import__", "getattr", "hasattr", "int", "list", "tuple", "min", "max", "sum", "any", "all",
        "zip", "range", "enumerate", "issubclass", "bool")},
}
_WATCHED = {label: (owner, attr, _getattr(owner, attr)) for label, (owner, attr) in _WATCHED.items()}
_WATCHED_NAMESPACES = {}  # label -> (module or class, {name: original}), see protect_libraries()
#: course_lib caches that a hidden test must not inherit from the student's cells (a compiled model
#: changed in place would change every plant built from it): emptied and put back before every cell
#: that holds hidden tests. Module name -> attribute names of dicts.
_EMPTIED_FOR_HIDDEN_TESTS = {"course_lib.robot": ("_COMPILED",)}
_CACHES = {}  # "module.attribute" -> (module, attribute, the original dict), see protect_libraries()


#: libraries besides NumPy and math whose public functions the checks rely on, watched when loaded
_LIBRARIES = ("mujoco", "control")


def protect_libraries():
    """Remember the public functions of NumPy, math, MuJoCo and python-control (where the
    notebook imported it), every function, class and constant of the loaded course_lib modules
    (private ones too) and the methods of course_lib's classes, so that the checks notice when a
    student's cell replaces one (e.g. `cl.simulate = fake`, `ff._same = ...`, `ff.WALL_X = 0.5`,
    `control.frequency_response = fake`) and put it back.

    `course_lib.notebook.setup()` calls this once everything is imported.
    """
    namespaces = [_np, _np.linalg, _np.random, _np.testing, _math]
    namespaces += [m for name, m in _sorted(_dict_items(_sys.modules))
                   if m is not None and (name in _LIBRARIES or (name.startswith("course_lib")
                                                                and name != __name__))]
    _watch(namespaces)
    for module_name, attributes in _dict_items(_EMPTIED_FOR_HIDDEN_TESTS):
        module = _sys.modules.get(module_name)
        for attr in attributes if module is not None else ():
            _CACHES.setdefault(f"{module_name}.{attr}", (module, attr, _getattr(module, attr)))


def _empty_caches():
    """Empty every cache of `_EMPTIED_FOR_HIDDEN_TESTS` (the original dict, whatever a cell put in its
    place); return the labels of those a cell had replaced."""
    found = []
    for label, (module, attr, original) in _list(_dict_items(_CACHES)):
        if _getattr(module, attr, None) is not original:
            found.append(label)
            _setattr(module, attr, original)
        _dict.clear(original)
    return found


def _watch_new_modules():
    """Watch the course_lib modules imported since protect_libraries() (e.g. an
    assignment module imported after setup())."""
    if not _WATCHED_NAMESPACES:
        return
    new = [m for name, m in _list(_dict_items(_sys.modules))
           if m is not None and name.startswith("course_lib") and name != __name__
           and _getattr(m, "__name__", None) == name and name not in _WATCHED_NAMESPACES]
    if new:
        _watch(new)


def _watch(namespaces):
    namespaces = _list(namespaces)
    for space in _list(namespaces):
        for obj in _list(vars(space).values()):
            if _isinstance(obj, _type) and _getattr(obj, "__module__", "").startswith("course_lib"):
                namespaces.append(obj)
    for space in namespaces:
        label = _getattr(space, "__module__", "") + "." + space.__name__ if _isinstance(space, _type) \
            else space.__name__
        if label in _WATCHED_NAMESPACES and _WATCHED_NAMESPACES[label][0] is space:
            continue
        whole = not _isinstance(space, _type) and space.__name__.startswith("course_lib")
        _WATCHED_NAMESPACES[label] = (space, {name: value for name, value in _list(vars(space).items())
                                              if _watched_name(name, value, whole)})


#: course_lib module globals that are plain values are watched too (a student cell that sets
#: `ff.WALL_X = 0.5` changes no hidden test); None and containers are left out, since modules
#: fill their caches (`_plant = None`, later the plant) themselves.
_PLAIN_VALUES = (_float, _int, _str, bytes, _tuple, frozenset, bool, complex)


def _watched_name(name, value, whole_module):
    if name.startswith("__"):
        return False
    if not whole_module:                  # numpy, math, MuJoCo, a course_lib class: public callables
        return not name.startswith("_") and _callable(value)
    return _callable(value) or _isinstance(value, _PLAIN_VALUES) or _type(value).__name__ == "module"

try:
    from IPython import get_ipython as _get_ipython
    _IP = _get_ipython()
except ImportError:  # plain Python without IPython
    _IP = None
_IP_DISPLAYHOOK = _getattr(_IP, "displayhook", None)
_STDOUT, _STDERR = (_sys.stdout, _sys.stderr) if _getattr(_IP, "kernel", None) is not None else (None, None)

_ORIGINALS = None  # this module's public functions, filled in at the end of the file


def restore(scoring=False, display=True):
    """Put back every watched object; return the labels of those that had been replaced.

    `display=False` leaves the display hooks alone (between cells IPython itself swaps them)."""
    found = []
    for label, (owner, attr, original) in _dict_items(_WATCHED):
        if _getattr(owner, attr, None) is not original:
            found.append(label)
            _setattr(owner, attr, original)
    for label, (space, originals) in _list(_dict_items(_WATCHED_NAMESPACES)):
        current = vars(space)
        for attr, original in _dict_items(originals):
            if not _same(original, current.get(attr)):
                found.append(f"{label}.{attr}")
                try:
                    _setattr(space, attr, original)
                except _Exception:
                    pass
    module = _sys.modules.get(__name__)
    if _ORIGINALS is not None and module is not None:
        for attr, original in _dict_items(_ORIGINALS):
            if _getattr(module, attr, None) is not original:
                found.append(f"{__name__}.{attr}")
                _setattr(module, attr, original)
    ip = _IP
    if ip is not None:
        if _len(_getattr(ip, "custom_exceptions", ())) != 0:
            found.append("IPython's exception handling (set_custom_exc)")
            ip.set_custom_exc((), None)
        if display and _IP_DISPLAYHOOK is not None:
            if ip.displayhook is not _IP_DISPLAYHOOK:
                found.append("IPython's display hook")
                ip.displayhook = _IP_DISPLAYHOOK
            trap = _getattr(ip, "display_trap", None)
            if trap is not None and trap.hook is not _IP_DISPLAYHOOK:
                found.append("IPython's display trap")
                trap.hook = _IP_DISPLAYHOOK
            if _sys.displayhook is not _IP_DISPLAYHOOK and _sys.displayhook is not _sys.__displayhook__:
                found.append("sys.displayhook")
                _sys.displayhook = _IP_DISPLAYHOOK
        if _getattr(ip, "kernel", None) is not None:
            # output streams: put back silently (a silenced stream fakes nothing, but
            # the student must see the checks' messages); autograde.py flags the code
            for name, original in (("stdout", _STDOUT), ("stderr", _STDERR)):
                if original is not None and _getattr(_sys, name) is not original:
                    _setattr(_sys, name, original)
        if scoring:
            _plain_float_display(ip)
    return found


def install_guard():
    """Check for tampering before every cell that holds hidden tests.

    Registers an IPython `pre_run_cell` callback (`course_lib.notebook.setup()`
    calls this). Before a cell containing "### BEGIN HIDDEN TESTS" runs (those
    cells exist only in the instructor's and the autograded notebooks), it puts
    back everything the checks watch, so that the hidden test calls the real
    course_lib functions even if a student cell replaced them with fakes that
    never call a check, and prints what it found ("Flagged for review: ...", read
    by instructor/report.py). It also starts watching course_lib modules imported
    after setup().
    """
    ip = _IP
    if ip is None or _getattr(ip, "events", None) is None:
        return
    try:
        ip.events.unregister("pre_run_cell", _guard)
    except ValueError:
        pass
    ip.events.register("pre_run_cell", _guard)


def _guard(info=None):
    try:
        _watch_new_modules()
        source = _getattr(info, "raw_cell", "") or ""
        _CELL["key"], _CELL["draws"] = _crc32(source.encode("utf-8", "replace")), 0
        if "### BEGIN HIDDEN TESTS" in source:
            found = restore(display=False) + _empty_caches()
            if found:
                _print("Flagged for review: before this test cell the grading put back "
                       + ", ".join(found) + ", replaced by code in this notebook; the tests below use the originals.")
    except _Exception:
        pass


def _same(original, current):
    """`current` is `original`, or the same code again (the module was reloaded, as
    some notebooks do on purpose to get pristine functions)."""
    if current is original:
        return True
    if _isinstance(original, _PLAIN_VALUES) and _type(current) is _type(original):
        try:
            return _bool(original == current)   # a constant of a reloaded module
        except _Exception:
            return False
    if _type(original) is _FunctionType and _type(current) is _FunctionType:
        return original.__code__ == current.__code__ and original.__qualname__ == current.__qualname__
    if _isinstance(original, _type) and _isinstance(current, _type):
        return (original.__module__, original.__qualname__) == (current.__module__, current.__qualname__)
    return False


def _plain_float_display(ip):
    """Floats display as repr(x) again (a `%precision` or a custom printer is undone)."""
    try:
        formatter = ip.display_formatter.formatters["text/plain"]
        formatter.enabled = True
        formatter.float_precision = ""
        formatter.type_printers[_float] = formatter._type_printers_default()[_float]
        active = ip.display_formatter.active_types
        if "text/plain" not in active:
            ip.display_formatter.active_types = _list(active) + ["text/plain"]
    except _Exception:
        pass




def watch(module):
    """Watch `module` (a course_lib module) from now on, as `protect_libraries()` does: the checks
    ask for it when they are imported, so their own functions are watched before any student cell."""
    _watch([module])


def next_draw():
    """(the running cell's key, how many random generators the cell has asked for, this one
    included): what `checks.random_generator()` seeds from."""
    _CELL["draws"] += 1
    return _CELL["key"], _CELL["draws"]


_ORIGINALS = {name: globals()[name] for name in __all__}
