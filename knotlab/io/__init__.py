"""CAD files in and out: Rhino's ``.3dm`` (through ``rhino3dm``) and geomdl's JSON.

The format comes from the suffix (``.3dm``, ``.json``) or ``format=``.

* :func:`read` / :func:`write`: a file's curves and surfaces as
  :class:`~knotlab.NurbsCurve`/:class:`~knotlab.NurbsSurface`, and back.
* :func:`load`: the whole file as a :class:`CadModel`: every object (:class:`CadObject`,
  curves, surfaces and the rest), to write back with some shapes replaced and everything else
  kept (``knotlab fair model.3dm`` and the dashboard's download do this).
* :func:`dumps`: a new file's bytes (for a download).
* :func:`graph_curve`: the plane curve ``(t, f(t))`` of a scalar function;
  :func:`graph_surface`: the 3-D surface ``(u, v, f(u, v))``.

Names and layers
----------------
Every shape read carries ``shape.meta`` (see :mod:`knotlab.geometry.nurbs`): ``name``,
``layer`` (the full path, ``"Parent::Child"``), ``source`` (the file's type, ``"NurbsCurve"``,
``"ArcCurve"``, ``"Brep"``, ``"spline"``...) and ``index`` (its place in the file). :func:`write`
names and places each shape by its ``meta["name"]`` and ``meta["layer"]`` (a .3dm gets the
layers it needs; no layer: ``Default``). ``meta`` survives ``with_knots`` and
:func:`knotlab.fair`, so ``write(path, [fair(s).shape for s in read(src)])`` keeps them. A
round trip keeps control points, weights, knots, degree, names and layers exactly, to the bit.

Errors
------
A file that is not of its format, a malformed JSON, an object knotlab cannot read (a periodic
curve or surface, a geomdl volume): ``ValueError`` naming the file and the object. A missing
file: ``FileNotFoundError``. rhino3dm missing: ``ImportError`` saying how to install it.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from .._checks import choice
from .._files import write_atomic
from ..geometry.nurbs import NurbsCurve, NurbsSurface
from . import geomdl_json, rhino
from ._model import FORMATS, CadModel, CadObject, format_of
from .graph import graph_curve, graph_surface

__all__ = ["FORMATS", "CadModel", "CadObject", "dumps", "format_of", "graph_curve",
           "graph_surface", "load", "read", "write"]

Shape = NurbsCurve | NurbsSurface
_MODULES = {"3dm": rhino, "json": geomdl_json}
_UNSUPPORTED = ("raise", "keep")


def load(source: str | os.PathLike | bytes, *, format: str | None = None,
         name: str | None = None, unsupported: str = "raise") -> CadModel:
    """A CAD file with all its objects.

    Parameters
    ----------
    source : str, path-like or bytes
        A file, or a file's bytes (an upload; ``format`` is then needed).
    format : {"3dm", "json"}, optional
        Default: from the suffix of ``source`` (or of ``name`` for bytes).
    name : str, optional
        What error messages call bytes (an upload's file name); default ``"<bytes>"``.
    unsupported : {"raise", "keep"}, optional
        An object that looks like a curve or surface but cannot be read (periodic, invalid):
        raise a ``ValueError`` naming it (default), or list it as ``"other"`` (kept as is).

    Returns
    -------
    CadModel
        ``.objects`` (every object, in file order), ``.shapes``, ``.write(path, replace)``,
        ``.to_bytes(replace)``.
    """
    unsupported = choice("unsupported", unsupported, _UNSUPPORTED)
    if isinstance(source, bytes | bytearray | memoryview):
        label = name or "<bytes>"
        if format is None and name is None:
            raise ValueError("load: bytes need format='3dm' or 'json' (or a name with a suffix)")
        fmt = format_of(label, format)
        return _MODULES[fmt].load_bytes(bytes(source), label, unsupported)
    if not isinstance(source, str | os.PathLike):
        raise TypeError(f"source must be a path or bytes, got {type(source).__name__}")
    fmt = format_of(source, format)
    with open(source, "rb") as fh:
        data = fh.read()
    return _MODULES[fmt].load_bytes(data, str(name or source), unsupported)


def read(source: str | os.PathLike | bytes, *, format: str | None = None,
         name: str | None = None) -> list[Shape]:
    """The curves and surfaces of a CAD file, in file order (see :func:`load`).

    Returns
    -------
    list of NurbsCurve and NurbsSurface
        Each with ``meta`` ``name``, ``layer``, ``source``, ``index``. Points, meshes and
        other objects that are not curves or surfaces are skipped.
    """
    return load(source, format=format, name=name).shapes


def dumps(shapes: Sequence[Shape], format: str) -> bytes:
    """The bytes of a new file in ``format`` (``"3dm"`` or ``"json"``) holding ``shapes``."""
    fmt = format_of("", format)
    if isinstance(shapes, NurbsCurve | NurbsSurface):
        shapes = [shapes]
    return _MODULES[fmt].dumps(list(shapes))


def write(path: str | os.PathLike, shapes: Sequence[Shape] | Shape, *,
          format: str | None = None) -> Path:
    """Write ``shapes`` to a new file, atomically (a temporary file renamed into place).

    Parameters
    ----------
    path : str or path-like
    shapes : sequence of NurbsCurve / NurbsSurface, or one of them
        Named and layered by their ``meta`` (see the module docstring). A JSON file holds
        curves or surfaces, not both; a .3dm holds 2-D and 3-D geometry (a scalar function:
        write :func:`graph_curve` of it).
    format : {"3dm", "json"}, optional
        Default: from the suffix.

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    fmt = format_of(path, format)
    try:
        data = dumps(shapes, fmt)
    except (ValueError, TypeError) as exc:
        raise type(exc)(f"{path}: {exc}") from None
    return write_atomic(path, data)

