"""What every CAD format shares: the object records, the model, the errors."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._checks import choice
from .._files import write_atomic
from ..geometry.nurbs import NurbsCurve, NurbsSurface

__all__ = ["FORMATS", "CadModel", "CadObject", "format_of"]

#: file suffix -> format name
FORMATS = {".3dm": "3dm", ".json": "json"}

Shape = NurbsCurve | NurbsSurface


def format_of(path: str | os.PathLike, format: str | None = None) -> str:
    """The format of ``path`` (``"3dm"`` or ``"json"``), from its suffix unless given."""
    if format is not None:
        return choice("format", str(format).lower().lstrip("."), tuple(FORMATS.values()))
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(
            f"{path}: unknown format {suffix or '(no suffix)'!r}; knotlab.io reads and writes "
            f".3dm (Rhino, OpenNURBS) and .json (geomdl's exchange format)")
    return FORMATS[suffix]


def object_label(index: int, name: str = "", source: str = "") -> str:
    """``object 3 'rail' (NurbsCurve)``: how error messages name an object of a file."""
    text = f"object {index}"
    if name:
        text += f" {name!r}"
    if source:
        text += f" ({source})"
    return text


@dataclass(frozen=True)
class CadObject:
    """One object of a CAD file, as :func:`knotlab.io.load` lists it.

    Attributes
    ----------
    index : int
        Position in the file (the 3dm object table, the JSON ``data`` list).
    kind : {"curve", "surface", "other"}
        ``"other"`` objects (points, meshes, polysurfaces, trimmed surfaces, annotations, ...)
        are not read; :meth:`CadModel.write` keeps them untouched.
    source : str
        The file's own type: ``"NurbsCurve"``, ``"ArcCurve"``, ``"Brep"``, ``"Mesh"``, ...;
        ``"spline"`` for geomdl.
    name, layer : str
        Object name and full layer path (``"Parent::Child"``); ``""`` when there is none.
    shape : NurbsCurve, NurbsSurface or None
        The NURBS form (``None`` for ``"other"``); its ``meta`` holds ``name``, ``layer``,
        ``source`` and ``index``.
    native : bool
        Whether the file stores exactly this NURBS (a NURBS curve or surface, the surface of
        an untrimmed one-face Brep). False for a NURBS form derived from another type (line,
        arc, polyline, polycurve, plane or revolution surface): replacing it turns the object
        into a NURBS object. ``knotlab fair model.3dm`` fairs native objects only.
    note : str
        Why an object is ``"other"``, or how it was read.
    """

    index: int
    kind: str
    source: str
    name: str = ""
    layer: str = ""
    shape: Shape | None = None
    native: bool = False
    note: str = ""

    def label(self) -> str:
        return object_label(self.index, self.name, self.source)


class CadModel:
    """A CAD file as read: its curves and surfaces, and everything else, kept for writing back.

    Immutable; :meth:`write` and :meth:`to_bytes` take the replacements as an argument and
    start from the file as read each time. Build one with :func:`knotlab.io.load`.

    Attributes
    ----------
    source : str
        The file's path (or the name given with bytes), used in messages.
    format : {"3dm", "json"}
    objects : tuple of CadObject
        Every object of the file, in file order.
    """

    format: str = ""

    def __init__(self, source: str, objects: Sequence[CadObject], data: bytes) -> None:
        self.source = source
        self.objects = tuple(objects)
        self._data = bytes(data)  # the file as read: every write starts from it

    @property
    def shapes(self) -> list[Shape]:
        """The curves and surfaces (``kind != "other"``), in file order."""
        return [o.shape for o in self.objects if o.shape is not None]

    def __repr__(self) -> str:
        kinds = [o.kind for o in self.objects]
        return (f"{type(self).__name__}({self.source!r}: {kinds.count('curve')} curves, "
                f"{kinds.count('surface')} surfaces, {kinds.count('other')} other objects)")

    # ----- writing back ----------------------------------------------------------------
    def check_replacements(self, replace: Mapping[int, Shape] | None) -> dict[int, Shape]:
        """``replace`` as ``{index: shape}``; a ``ValueError``/``TypeError`` naming the object
        for an index that is not a curve or surface of this file, or a shape of the wrong kind."""
        if replace is None:
            return {}
        if not isinstance(replace, Mapping):
            raise TypeError(f"replace must be a mapping {{object index: shape}}, got "
                            f"{type(replace).__name__}")
        out = {}
        for index, shape in replace.items():
            if isinstance(index, bool) or not isinstance(index, int):
                raise TypeError(f"replace: object indices must be integers, got {index!r}")
            if not 0 <= index < len(self.objects):
                raise ValueError(f"{self.source}: no object {index} (the file has "
                                 f"{len(self.objects)} objects)")
            obj = self.objects[index]
            if obj.kind == "other":
                raise ValueError(f"{self.source}: {obj.label()} is not a curve or surface "
                                 f"({obj.note or 'not read'}); it cannot be replaced")
            want = NurbsCurve if obj.kind == "curve" else NurbsSurface
            if not isinstance(shape, want):
                raise TypeError(f"{self.source}: {obj.label()} is a {obj.kind}; its "
                                f"replacement must be a {want.__name__}, got "
                                f"{type(shape).__name__}")
            out[index] = shape
        return out

    def to_bytes(self, replace: Mapping[int, Shape] | None = None) -> bytes:
        """The file's bytes with the objects ``replace`` maps to new shapes.

        Every other object, and each replaced object's name, layer and attributes, are kept as
        read (no replacement: the file's own bytes). See the format modules for how a
        replacement is stored.
        """
        repl = self.check_replacements(replace)
        return self._replaced(repl) if repl else self._data

    def _replaced(self, repl: dict[int, Shape]) -> bytes:
        """The format's own write-back of checked, non-empty replacements."""
        raise NotImplementedError

    def write(self, path: str | os.PathLike, replace: Mapping[int, Shape] | None = None) -> Path:
        """Write :meth:`to_bytes` to ``path`` atomically (in ``path``'s format, which must be
        this model's)."""
        path = Path(path)
        fmt = format_of(path)
        if fmt != self.format:
            raise ValueError(f"{path}: a {self.format} model is written as .{self.format}, "
                             f"not {path.suffix}")
        return write_atomic(path, self.to_bytes(replace))


def shape_meta(shape: Any, index: int) -> tuple[str, str]:
    """``(name, layer)`` of a shape to write; a ``TypeError`` naming the index for anything
    that is not a curve or surface."""
    if not isinstance(shape, NurbsCurve | NurbsSurface):
        raise TypeError(f"shapes[{index}] must be a NurbsCurve or NurbsSurface, got "
                        f"{type(shape).__name__}")
    name = shape.meta.get("name", "")
    layer = shape.meta.get("layer", "")
    for key, val in (("name", name), ("layer", layer)):
        if not isinstance(val, str):
            raise TypeError(f"shapes[{index}].meta[{key!r}] must be a string, got {val!r}")
    return name, layer
