"""geomdl's JSON exchange format, read and written without geomdl.

The layout is ``geomdl.exchange.export_json``'s::

    {"shape": {"type": "curve" | "surface", "count": n, "data": [item, ...]}}

a curve item ``{"type": "spline", "rational", "dimension", "degree", "knotvector",
"control_points": {"points": [[x, y, ...], ...], "weights": [...]}}``; a surface item has
``degree_u``, ``degree_v``, ``size_u``, ``size_v``, ``knotvector_u``, ``knotvector_v`` and the
control points in one list, ``v`` varying fastest. The points are Euclidean (not multiplied by
the weights). knotlab adds ``name`` (which geomdl reads too) and ``layer`` (which it ignores).
One file holds curves or surfaces, not both (the format has one ``type``).

Floats are written with ``repr`` precision, so a round trip is exact to the bit. Reading keeps
every key of every item; :meth:`JsonModel.to_bytes` changes only the geometry keys of the
replaced items. Trimmed surfaces (with ``trims``) are listed as ``"other"`` and kept.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..geometry.nurbs import NurbsCurve, NurbsSurface
from ._model import CadModel, CadObject, object_label, shape_meta

__all__ = ["JsonModel", "dumps", "load_bytes"]

Shape = NurbsCurve | NurbsSurface
_TYPES = {"curve": NurbsCurve, "surface": NurbsSurface}


def _item(shape: Shape, name: str, layer: str) -> dict[str, Any]:
    rational = bool(np.any(shape.weights != 1.0))
    if isinstance(shape, NurbsCurve):
        out: dict[str, Any] = {
            "type": "spline", "rational": rational, "dimension": shape.dim,
            "degree": shape.degree, "knotvector": shape.knots.tolist(),
            "control_points": {"points": shape.control_points.tolist()}}
        weights = shape.weights
    else:
        nu, nv = shape.shape
        out = {
            "type": "spline", "rational": rational, "dimension": shape.dim,
            "degree_u": shape.degree_u, "degree_v": shape.degree_v,
            "knotvector_u": shape.knots_u.tolist(), "knotvector_v": shape.knots_v.tolist(),
            "size_u": nu, "size_v": nv,
            "control_points": {"points": shape.control_points.reshape(nu * nv, -1).tolist()}}
        weights = shape.weights.reshape(-1)
    if rational:
        out["control_points"]["weights"] = weights.tolist()
    if name:
        out["name"] = name
    if layer:
        out["layer"] = layer
    return out


def _kind_of(shapes: Sequence[Shape]) -> str:
    kinds = set()
    for i, shape in enumerate(shapes):
        shape_meta(shape, i)  # TypeError for a non-shape, naming its index
        kinds.add("curve" if isinstance(shape, NurbsCurve) else "surface")
    if len(kinds) > 1:
        raise ValueError("a geomdl JSON file holds curves or surfaces, not both; write them "
                         "to two files")
    return kinds.pop() if kinds else "curve"


def _document(kind: str, items: list[dict[str, Any]]) -> bytes:
    doc = {"shape": {"type": kind, "count": len(items), "data": items}}
    return (json.dumps(doc, indent=2, allow_nan=False) + "\n").encode("utf-8")


def dumps(shapes: Sequence[Shape]) -> bytes:
    """geomdl JSON holding ``shapes`` (all curves or all surfaces), names and layers from
    their ``meta``."""
    kind = _kind_of(shapes)
    items = [_item(s, *shape_meta(s, i)) for i, s in enumerate(shapes)]
    return _document(kind, items)


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------
def _get(item: Mapping[str, Any], key: str) -> Any:
    if key not in item:
        raise ValueError(f"has no {key!r} entry")
    return item[key]


def _count(item: Mapping[str, Any], key: str) -> int:
    v = _get(item, key)
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"{key!r} must be an integer, got {v!r}")
    return v


def _array(value: Any, key: str) -> np.ndarray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{key!r} must hold numbers only") from None


def _shape_of(kind: str, item: Mapping[str, Any]) -> Shape:
    cp = _get(item, "control_points")
    if not isinstance(cp, Mapping):
        raise ValueError("'control_points' must be an object with 'points' (and 'weights')")
    pts = _array(_get(cp, "points"), "control_points.points")
    w = _array(cp["weights"], "control_points.weights") if "weights" in cp else None
    if pts.ndim != 2:
        raise ValueError(f"'control_points.points' must be a list of points, got shape "
                         f"{pts.shape}")
    if kind == "curve":
        return NurbsCurve(pts, w, _array(_get(item, "knotvector"), "knotvector"),
                          _count(item, "degree"))
    nu, nv = _count(item, "size_u"), _count(item, "size_v")
    if pts.shape[0] != nu * nv:
        raise ValueError(f"size_u * size_v = {nu} * {nv} = {nu * nv} control points "
                         f"expected, got {pts.shape[0]}")
    if w is not None:
        if w.shape != (nu * nv,):
            raise ValueError(f"'control_points.weights' must hold {nu * nv} weights, got "
                             f"shape {w.shape}")
        w = w.reshape(nu, nv)
    return NurbsSurface(pts.reshape(nu, nv, -1), w,
                        _array(_get(item, "knotvector_u"), "knotvector_u"),
                        _array(_get(item, "knotvector_v"), "knotvector_v"),
                        _count(item, "degree_u"), _count(item, "degree_v"))


def _text(item: Mapping[str, Any], key: str) -> str:
    v = item.get(key, "")
    return v if isinstance(v, str) else str(v)


def load_bytes(data: bytes, source: str, unsupported: str = "raise") -> JsonModel:
    """A :class:`JsonModel` from a geomdl JSON file's bytes (``source`` names it in errors)."""
    try:
        doc = json.loads(data.decode("utf-8-sig") if isinstance(data, bytes) else data)
    except UnicodeDecodeError as exc:
        raise ValueError(f"{source}: not a geomdl JSON file (not UTF-8 text: {exc})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{source}: malformed JSON: {exc.msg} at line {exc.lineno} column "
                         f"{exc.colno}") from None
    shape = doc.get("shape") if isinstance(doc, Mapping) else None
    if not isinstance(shape, Mapping):
        raise ValueError(f"{source}: not a geomdl JSON exchange file (no 'shape' object at the "
                         f"top)")
    kind = shape.get("type")
    if kind not in _TYPES:
        raise ValueError(f"{source}: unsupported geomdl shape type {kind!r}; knotlab reads "
                         f"'curve' and 'surface'")
    items = shape.get("data")
    if not isinstance(items, list):
        raise ValueError(f"{source}: 'shape.data' must be a list of {kind}s")
    objects = []
    for index, item in enumerate(items):
        if not isinstance(item, Mapping):
            raise ValueError(f"{source}: {object_label(index)} must be a JSON object, got "
                             f"{type(item).__name__}")
        name, layer = _text(item, "name"), _text(item, "layer")
        source_type = _text(item, "type") or "spline"
        base = {"index": index, "source": source_type, "name": name, "layer": layer}
        label = object_label(index, name, source_type)
        if kind == "surface" and item.get("trims"):
            objects.append(CadObject(kind="other", note="a trimmed surface (its trims would not "
                                     "follow new knots)",
                                     **base))
            continue
        try:
            if source_type != "spline":
                raise ValueError(f"is a geomdl {source_type!r} {kind}; knotlab reads "
                                 f"'spline' items only")
            geom = _shape_of(kind, item)
        except (ValueError, TypeError) as exc:
            if unsupported == "raise":
                raise ValueError(f"{source}: {label}: {exc}") from None
            objects.append(CadObject(kind="other", note=f"unsupported: {exc}", **base))
            continue
        geom = geom.with_meta(name=name, layer=layer, source=source_type, index=index)
        objects.append(CadObject(kind=kind, shape=geom, native=True, **base))
    return JsonModel(source, objects, bytes(data) if isinstance(data, bytes) else
                     data.encode("utf-8"))


class JsonModel(CadModel):
    """A geomdl JSON file as read; writing back keeps every key it had."""

    format = "json"

    def _replaced(self, repl: dict[int, Shape]) -> bytes:
        doc = json.loads(self._data.decode("utf-8-sig"))
        items = doc["shape"]["data"]
        for index, shape in repl.items():
            new = _item(shape, "", "")
            keep = {k: v for k, v in items[index].items()
                    if k not in new and k != "control_points"}
            items[index] = {**keep, **new}
        return (json.dumps(doc, indent=2, allow_nan=False) + "\n").encode("utf-8")

