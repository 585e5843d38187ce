"""Argument checkers: the one home of the checks public functions make where input enters.

Conventions (the same as NumPy's and SciPy's):

* a value of the wrong *type* raises ``TypeError`` ("alpha must be a number, got '1e9'");
* a value of the right type but outside its range raises ``ValueError``
  ("cooling must lie in (0, 1), got 1.5").

Every message names the argument and shows the bad value with ``repr``. ``bool`` is never a
number or an integer here (``True`` is not a knot count), strings are never numbers (``"3"`` is
not converted), complex numbers are never real, and an integer argument takes no float, even an
integral one (``degree=2.7`` must not become 2). Each checker returns the value converted to the
plain Python type (``float``, ``int``, ``bool``, ``str``), so callers store clean values.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "boolean",
    "choice",
    "integer",
    "number",
    "positive",
    "positive_integer",
    "real_array",
    "strictly_increasing",
    "unit_interval",
]

_REAL = (int, float, np.integer, np.floating)
_INT = (int, np.integer)


def _is_real(value: Any) -> bool:
    return isinstance(value, _REAL) and not isinstance(value, bool | np.bool_)


def number(name: str, value: Any, *, finite: bool = True, low: float | None = None,
           high: float | None = None, low_open: bool = False, high_open: bool = False) -> float:
    """``value`` as a ``float``; optionally finite and within ``[low, high]``.

    ``low_open``/``high_open`` exclude the end. Raises ``TypeError`` for a non-real (strings,
    bools, complex, None, arrays) and ``ValueError`` for NaN, an infinity when ``finite``, or a
    value outside the range.
    """
    if not _is_real(value):
        raise TypeError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if math.isnan(v):
        raise ValueError(f"{name} must be a number, got nan")
    if finite and not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    below = low is not None and (v <= low if low_open else v < low)
    above = high is not None and (v >= high if high_open else v > high)
    if below or above:
        raise ValueError(f"{name} must {_range_text(low, high, low_open, high_open)}, "
                         f"got {value!r}")
    return v


def _range_text(low, high, low_open, high_open) -> str:
    if low is not None and high is not None:
        return (f"lie in {'(' if low_open else '['}{low:g}, {high:g}"
                f"{')' if high_open else ']'}")
    if low is not None:
        return f"be {'>' if low_open else '>='} {low:g}"
    return f"be {'<' if high_open else '<='} {high:g}"


def positive(name: str, value: Any) -> float:
    """``value`` as a finite ``float > 0``."""
    return number(name, value, low=0.0, low_open=True)


def unit_interval(name: str, value: Any) -> float:
    """``value`` as a ``float`` in the open interval ``(0, 1)`` (cooling factors, targets)."""
    return number(name, value, low=0.0, high=1.0, low_open=True, high_open=True)


def integer(name: str, value: Any, *, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an ``int`` within ``[low, high]``.

    ``TypeError`` for anything but a Python or NumPy integer (``2.0``, ``2.5``, ``"3"`` and
    ``True`` included); ``ValueError`` outside the range.
    """
    if not isinstance(value, _INT) or isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        raise ValueError(f"{name} must {_range_text(low, high, False, False)}, got {value!r}")
    return v


def positive_integer(name: str, value: Any) -> int:
    """``value`` as an ``int >= 1``."""
    return integer(name, value, low=1)


def boolean(name: str, value: Any) -> bool:
    """``value`` as a ``bool``; only ``True``/``False`` (NumPy's too), never ``"no"`` or 0."""
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def choice(name: str, value: Any, options: Sequence[str]) -> str:
    """``value`` if it is one of the strings ``options``; the message lists them."""
    valid = ", ".join(map(str, options))
    if not isinstance(value, str):
        raise TypeError(f"{name} must be one of {valid}, got {value!r}")
    if value not in options:
        raise ValueError(f"unknown {name} {value!r}; valid: {valid}")
    return value


def _nested_shape(value: Any) -> tuple[int, ...] | None:
    """The shape of nested lists/tuples/arrays, ``None`` if their rows differ in length."""
    if isinstance(value, np.ndarray):
        return value.shape
    if not isinstance(value, list | tuple):
        return ()
    shapes = {_nested_shape(x) for x in value}
    if None in shapes or len(shapes) > 1:
        return None
    return (len(value), *(shapes.pop() if shapes else ()))


def real_array(name: str, value: Any, *, ndim: int | Sequence[int] | None = None,
               finite: bool = True) -> np.ndarray:
    """``value`` as a new float ``ndarray``; optionally of ``ndim`` dimensions and finite.

    ``TypeError`` for anything but real numbers (strings, bools, complex, None, objects);
    ``ValueError`` for ragged nesting ("z is ragged"), another number of dimensions, or (with
    ``finite``) a NaN or infinity, whose index the message shows ("z must be finite;
    z[3, 1]=nan").
    """
    if _nested_shape(value) is None:
        raise ValueError(f"{name} is ragged: its rows differ in length")
    raw = np.asarray(value)
    if raw.dtype.kind not in "iufO" or (raw.dtype.kind == "O" and not all(
            map(_is_real, raw.ravel()))):
        raise TypeError(f"{name} must be an array of numbers, got {value!r:.80}")
    try:
        a = np.array(raw, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be an array of numbers, got {value!r:.80}") from None
    if ndim is not None:
        dims = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if a.ndim not in dims:
            want = " or ".join(map(str, dims))
            raise ValueError(f"{name} must have {want} dimension(s), got shape {a.shape}")
    if finite:
        bad = ~np.isfinite(a)
        if bad.any():
            idx = np.unravel_index(int(np.argmax(bad)), a.shape)
            raise ValueError(f"{name} must be finite; {name}[{', '.join(map(str, idx))}]"
                             f"={a[idx].item()!r}")
    return a


def strictly_increasing(name: str, a: np.ndarray) -> np.ndarray:
    """``a`` (1-D) if it increases strictly; else ``ValueError`` naming the first pair out of
    order ("u must increase strictly; u[3]=0.5 >= u[4]=0.4")."""
    bad = ~(np.diff(a) > 0)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{name} must increase strictly; {name}[{i}]={a[i].item()!r} >= "
                         f"{name}[{i + 1}]={a[i + 1].item()!r}")
    return a
