"""The demos' recorded results (course_lib/precomputed_values.py) are what the code computes now,
and a call with other arguments computes instead of returning the record."""

import numpy as np
import pytest

from course_lib import precomputed, precomputed_values


@pytest.mark.parametrize("name", sorted(precomputed.ENTRIES))
def test_the_record_is_what_the_code_computes_now(name):
    assert name in precomputed_values.VALUES, f"{name} is not recorded: run python -m course_lib.precomputed"
    module, function, arguments = precomputed.ENTRIES[name]
    record = precomputed.recorded(name, dict(arguments), lambda: pytest.fail("the record was not used"))
    now = precomputed.fresh(name)
    _assert_same(record, now, name)


def _assert_same(record, now, where):
    """A record against a fresh computation: the same keys, numbers within rounding (another machine's CPU
    may differ in the last digits of a long simulation), anything else (a bool, a name) exactly."""
    if isinstance(now, dict):
        assert isinstance(record, dict) and record.keys() == now.keys(), (
            f"{where}: recorded keys {sorted(record, key=str)} but computes {sorted(now, key=str)}: "
            f"run python -m course_lib.precomputed")
        for key in now:
            _assert_same(record[key], now[key], f"{where}[{key!r}]")
    elif isinstance(now, (np.ndarray, float, np.floating, list, tuple)) and \
            np.asarray(now).dtype.kind in "fiu":
        np.testing.assert_allclose(record, now, rtol=1e-9, atol=1e-12,
                                   err_msg=f"{where}: run python -m course_lib.precomputed")
    else:
        assert record == now, f"{where} is recorded as {record!r} but computes to {now!r}: " \
                              f"run python -m course_lib.precomputed"


def test_the_comparison_allows_rounding_only():
    _assert_same({"a": 1.0, "b": {"c": [2.0, 3.0]}}, {"a": 1.0 + 1e-13, "b": {"c": [2.0, 3.0 + 1e-12]}}, "x")
    for record, now in (({"a": 1.0}, {"a": 1.0 + 1e-6}), ({"a": [1.0]}, {"a": [1.001]}), ({"a": True}, {"a": False}),
                        ({"a": 1.0}, {"a": 1.0, "b": 2.0})):
        with pytest.raises(AssertionError):
            _assert_same(record, now, "x")


def test_other_arguments_are_computed():
    from course_lib import admittance as adm
    from course_lib import monopod
    from course_lib.admittance import scenes

    calls = []
    assert precomputed.recorded("admittance.ringing_grid", {"quick": True, "delay": 0.002},
                                lambda: calls.append(1) or {"computed": True}) == {"computed": True}
    quick = adm.ringing_grid(quick=True)
    assert len(quick) == 9 and quick == scenes.compute_ringing_grid(quick=True)
    sweep = monopod.hop_sweep([120.0], [0.04], duration=3.0)
    assert sweep["apex"].shape == (1, 1)
    full = monopod.hop_sweep(np.array([80.0, 120.0, 150.0, 180.0]), np.linspace(0.0, 0.1, 6))
    np.testing.assert_array_equal(sweep["apex"][0, 0], full["apex"][1, 2])   # the same run, recorded or not
    assert calls == [1]


def test_the_notebook_calls_are_the_recorded_ones():
    """The cells that use a record call it with the recorded arguments (else they would simulate)."""
    import nbformat

    from conftest import solution_path
    cells = {}
    for name in ("04_admittance_control", "07_monopod"):
        nb = nbformat.read(str(solution_path(name)), as_version=4)
        cells.update({c.get("id"): c.source for c in nb.cells if c.cell_type == "code"})
    assert "adm.ringing_grid()" in cells["boundary"]
    assert "np.array([80.0, 120.0, 150.0, 180.0])" in cells["hop-sweep"]
    assert "np.linspace(0.0, 0.1, 6)" in cells["hop-sweep"]
