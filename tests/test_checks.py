"""knotlab._checks: TypeError for a wrong type, ValueError for a bad value, named in the message."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from knotlab import _checks as ck

NOT_NUMBERS = ["1e9", True, False, np.bool_(True), None, 1 + 2j, np.complex128(1), [1.0],
               np.array([1.0])]
NOT_INTEGERS = [2.5, 2.0, np.float64(3.0), "3", True, np.bool_(False), None, 1j]


@pytest.mark.parametrize("bad", NOT_NUMBERS, ids=repr)
def test_number_refuses_non_reals_with_type_error(bad):
    with pytest.raises(TypeError, match=r"^alpha must be a number, got "):
        ck.number("alpha", bad)


@pytest.mark.parametrize("bad", NOT_INTEGERS, ids=repr)
def test_integer_refuses_non_integers_with_type_error(bad):
    with pytest.raises(TypeError, match=r"^max_knots must be an integer, got "):
        ck.integer("max_knots", bad)


@pytest.mark.parametrize("bad", ["no", "yes", 0, 1, None, 1.0])
def test_boolean_takes_only_bools(bad):
    with pytest.raises(TypeError, match=r"^rational must be True or False, got "):
        ck.boolean("rational", bad)
    assert ck.boolean("rational", np.bool_(True)) is True


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_number_returns_the_float(x):
    v = ck.number("x", x)
    assert type(v) is float and v == x


@given(st.integers(-(2**70), 2**70))
def test_integer_returns_the_int(n):
    assert ck.integer("n", n) == n and type(ck.integer("n", np.int64(7))) is int


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_number_non_finite(value):
    with pytest.raises(ValueError, match=r"^t0 must be (finite|a number), got"):
        ck.number("t0", value)
    if not math.isnan(value):
        assert ck.number("t0", value, finite=False) == value


def test_ranges_and_messages():
    assert ck.unit_interval("cooling", 0.999) == 0.999
    for bad in (0.0, 1.0, 1.5, -0.1):
        with pytest.raises(ValueError, match=r"^cooling must lie in \(0, 1\), got "):
            ck.unit_interval("cooling", bad)
    with pytest.raises(ValueError, match=r"^bound must be > 0, got 0"):
        ck.positive("bound", 0)
    with pytest.raises(ValueError, match=r"^sweeps must be >= 1, got 0"):
        ck.positive_integer("sweeps", 0)
    with pytest.raises(ValueError, match=r"^degree must lie in \[1, 5\], got 9"):
        ck.integer("degree", 9, low=1, high=5)
    with pytest.raises(ValueError, match=r"^unknown move 'some'; valid: single, all"):
        ck.choice("move", "some", ("single", "all"))
    with pytest.raises(TypeError, match=r"^move must be one of single, all, got 3"):
        ck.choice("move", 3, ("single", "all"))


def test_real_array_types_shapes_and_values():
    a = ck.real_array("z", [[1, 2], [3, 4]], ndim=2)
    assert a.dtype == float and a.shape == (2, 2)
    for bad in (["a", "b"], [True, False], [1j], None, {"x": 1}):
        with pytest.raises(TypeError, match=r"^z must be an array of numbers"):
            ck.real_array("z", bad)
    with pytest.raises(ValueError, match=r"^z is ragged"):
        ck.real_array("z", [[1.0, 2.0], [3.0]])
    with pytest.raises(ValueError, match=r"^u must have 1 dimension\(s\), got shape \(2, 2\)"):
        ck.real_array("u", np.ones((2, 2)), ndim=1)
    with pytest.raises(ValueError, match=r"^z must be finite; z\[1, 0\]=inf"):
        ck.real_array("z", [[1.0, 2.0], [np.inf, 3.0]])
    assert np.isnan(ck.real_array("z", [np.nan], finite=False)[0])


def test_strictly_increasing_names_the_pair():
    a = np.array([0.0, 1.0, 1.0, 2.0])
    with pytest.raises(ValueError, match=r"^v must increase strictly; v\[1\]=1.0 >= v\[2\]=1.0"):
        ck.strictly_increasing("v", a)
    np.testing.assert_array_equal(ck.strictly_increasing("v", a[:2]), [0.0, 1.0])


def test_library_integer_arguments_share_the_checks():
    """A wrong type is a TypeError, a bad value a ValueError, wherever an integer enters."""
    import knotlab as kl
    from knotlab.experiments.compare import compare_samplers
    from knotlab.experiments.sweep import sweep

    c = kl.shapes.curve("wave")
    with pytest.raises(TypeError, match=r"order must be an integer, got 1\.5"):
        c.derivatives([0.5], 1.5)
    with pytest.raises(TypeError, match="times must be an integer, got True"):
        c.insert_knot(2.5, True)
    with pytest.raises(TypeError, match="workers must be an integer, got '2'"):
        sweep({"shape": "wave"}, workers="2")
    with pytest.raises(ValueError, match="workers must be >= 0, got -1"):
        sweep({"shape": "wave"}, workers=-1)
    with pytest.raises(TypeError, match=r"budget must be an integer, got 100\.0"):
        compare_samplers(c, budget=100.0)
