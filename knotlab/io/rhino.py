"""Rhino's ``.3dm`` files through ``rhino3dm`` (OpenNURBS, McNeel's own reader and writer).

How OpenNURBS stores a NURBS, and what knotlab does about it:

* **Knots.** OpenNURBS keeps ``n + degree - 1`` knots: the textbook vector (``n + degree + 1``)
  without its first and last knot, which no basis function on the domain depends on. Reading
  adds them back as OpenNURBS' own "superfluous knots" (the end knot of a clamped end, the
  extrapolated spacing of an unclamped one); writing drops them.
* **Rational control points** are stored in homogeneous form ``(w x, w y, w z, w)``. Reading
  divides by ``w``; writing multiplies.
* **Exactness.** ``x = (w x) / w`` is not always the same double as ``x`` in floating point, a
  2-D curve is stored in 3-D with ``z = 0``, and an unclamped curve's own end knots are lost
  with the superfluous ones. So that a knotlab -> .3dm -> knotlab round trip is exact to the
  bit, the writer stores whatever the reader would not reproduce exactly (the Euclidean control
  points, the full knot vector, the dimension) in the geometry's user string
  ``knotlab.exact``, with a SHA-256 fingerprint of the OpenNURBS data it belongs to. The reader
  uses it only while the fingerprint still matches, so an object edited in Rhino is read from
  its OpenNURBS data alone. Nothing is stored when the OpenNURBS data already say it exactly
  (every non-rational 3-D curve or surface).
* **Periodic** curves and surfaces are refused (``unsupported="raise"``) or kept untouched as
  ``"other"`` (``unsupported="keep"``): moving a periodic curve's knots independently would
  break its periodicity, and fairing them needs knot constraints knotlab does not have.

What is read: NURBS curves and surfaces; the NURBS form of lines, arcs, circles, polylines,
polycurves (``ToNurbsCurve``) and of plane, revolution and sum surfaces (``ToNurbsSurface``),
marked ``native=False``; the surface of an untrimmed one-face Brep (Rhino stores most surfaces
that way). Everything else (points, meshes, extrusions, polysurfaces, trimmed surfaces,
annotations, block definitions) is listed as ``"other"`` and kept untouched when the model is
written back.

Writing back (:meth:`Rhino3dmModel.to_bytes`): a replaced NURBS curve or surface with the same
degree, size and control points (what fairing changes: only knots) is edited in place, so its
control points stay exactly as they were in the file and the object keeps its place, id and
attributes. Any other replacement (a Brep, a curve that was an arc, new control points) gets new
geometry under the same attributes (id, name, layer, colour, ...) and moves to the end of the
object table.
"""

from __future__ import annotations

import base64
import hashlib
import json
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..geometry.nurbs import NurbsCurve, NurbsSurface
from ._model import CadModel, CadObject, object_label, shape_meta

__all__ = ["Rhino3dmModel", "dumps", "load_bytes"]

EXACT_KEY = "knotlab.exact"
_DEFAULT_LAYER = "Default"

Shape = NurbsCurve | NurbsSurface


def rhino3dm():
    """The ``rhino3dm`` module; an ``ImportError`` that says how to install it."""
    try:
        import rhino3dm as rh
    except ImportError:
        raise ImportError(".3dm files need rhino3dm: pip install 'knotlab[cad]' "
                          "(or pip install rhino3dm)") from None
    return rh


# --------------------------------------------------------------------------------------------
# OpenNURBS data <-> knotlab arrays
# --------------------------------------------------------------------------------------------
def _knot_list(knots) -> np.ndarray:
    """A rhino3dm knot list with OpenNURBS' superfluous end knots added back."""
    inner = list(knots.ToList())
    return np.array([knots.SuperfluousKnot(True), *inner, knots.SuperfluousKnot(False)], float)


def _curve_data(nc) -> tuple[dict[str, Any], bytes]:
    """The arrays of a ``rhino3dm.NurbsCurve`` and the fingerprint of its OpenNURBS data."""
    n = len(nc.Points)
    hom = np.array([[p.X, p.Y, p.Z, p.W] for p in (nc.Points[i] for i in range(n))], float)
    knots = _knot_list(nc.Knots)
    dim = int(nc.Dimension)
    rational = bool(nc.IsRational)
    data = {"degree": int(nc.Degree), "knots": knots, "dim": dim, "rational": rational}
    _split_homogeneous(data, hom, rational, dim)
    head = f"curve {nc.Order} {n} {dim} {int(rational)}".encode()
    return data, _fingerprint(head, hom, knots[1:-1])


def _surface_data(ns) -> tuple[dict[str, Any], bytes]:
    """The arrays of a ``rhino3dm.NurbsSurface`` and the fingerprint of its OpenNURBS data."""
    nu, nv = int(ns.Points.CountU), int(ns.Points.CountV)
    pts = ns.Points
    hom = np.array([[[p.X, p.Y, p.Z, p.W] for p in (pts[i, j] for j in range(nv))]
                    for i in range(nu)], float).reshape(nu, nv, 4)
    ku, kv = _knot_list(ns.KnotsU), _knot_list(ns.KnotsV)
    rational = bool(ns.IsRational)
    data = {"degree_u": int(ns.OrderU) - 1, "degree_v": int(ns.OrderV) - 1, "knots_u": ku,
            "knots_v": kv, "dim": 3, "rational": rational}
    _split_homogeneous(data, hom, rational, 3)
    head = f"surface {ns.OrderU} {ns.OrderV} {nu} {nv} {int(rational)}".encode()
    return data, _fingerprint(head, hom, ku[1:-1], kv[1:-1])


def _split_homogeneous(data: dict[str, Any], hom: np.ndarray, rational: bool, dim: int) -> None:
    w = hom[..., 3] if rational else np.ones(hom.shape[:-1])
    pts = hom[..., :3] / w[..., None] if rational else hom[..., :3].copy()
    data["control_points"] = pts[..., :dim]
    data["weights"] = w


def _fingerprint(head: bytes, *arrays: np.ndarray) -> bytes:
    h = hashlib.sha256(head)
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype="<f8").tobytes())
    return h.digest()


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype="<f8").tobytes()).decode("ascii")


def _unb64(text: str, shape: tuple[int, ...]) -> np.ndarray:
    a = np.frombuffer(base64.b64decode(text.encode("ascii"), validate=True), dtype="<f8")
    return a.astype(float).reshape(shape)


def _apply_exact(data: dict[str, Any], fp: bytes, geom) -> None:
    """Replace ``data``'s arrays by the exact ones stored in ``geom``'s ``knotlab.exact``
    string, if it belongs to these OpenNURBS data (matching fingerprint)."""
    text = geom.GetUserString(EXACT_KEY)
    if not text:
        return
    try:
        extra = json.loads(text)
        if extra.get("fingerprint") != fp.hex():
            return  # edited since knotlab wrote it: the OpenNURBS data rule
        dim = int(extra.get("dim", data["dim"]))
        pts = data["control_points"]
        if "control_points" in extra:
            pts = _unb64(extra["control_points"], (*pts.shape[:-1], dim))
        elif dim != pts.shape[-1]:
            pts = pts[..., :dim]
        for key in ("knots", "knots_u", "knots_v"):
            if key in extra:
                data[key] = _unb64(extra[key], data[key].shape)
        data["control_points"] = pts
        data["dim"] = dim
    except (ValueError, TypeError, KeyError, AttributeError):
        return  # not ours or damaged: the OpenNURBS data rule


def _shape_from(data: dict[str, Any], surface: bool) -> Shape:
    if surface:
        return NurbsSurface(data["control_points"], data["weights"], data["knots_u"],
                            data["knots_v"], data["degree_u"], data["degree_v"])
    return NurbsCurve(data["control_points"], data["weights"], data["knots"], data["degree"])


def _homogeneous(shape: Shape, rational: bool) -> np.ndarray:
    p = np.asarray(shape.control_points, float)
    pad = np.zeros((*p.shape[:-1], 3))
    pad[..., : p.shape[-1]] = p
    w = np.asarray(shape.weights, float)
    if not rational:
        return np.concatenate([pad, np.ones((*w.shape, 1))], axis=-1)
    return np.concatenate([pad * w[..., None], w[..., None]], axis=-1)


def _check_writable(shape: Shape, label: str) -> None:
    if shape.dim == 1:
        kind = "scalar function" if isinstance(shape, NurbsCurve) else "height field"
        hint = (" write knotlab.io.graph_curve(shape), the plane curve (t, f(t)), or"
                if isinstance(shape, NurbsCurve) else "")
        raise ValueError(f"{label} is a {kind} (dim=1); a .3dm file holds 2-D and 3-D "
                         f"geometry:{hint} use .json")
    if shape.dim > 3:
        raise ValueError(f"{label} has dim={shape.dim}; a .3dm file holds 2-D and 3-D "
                         f"geometry")
    if isinstance(shape, NurbsSurface) and shape.dim != 3:
        raise ValueError(f"{label} is a surface with dim={shape.dim}; a .3dm surface is 3-D")


def _new_geometry(shape: Shape, label: str):
    """A ``rhino3dm.NurbsCurve``/``NurbsSurface`` holding ``shape`` (plus its exact string)."""
    rh = rhino3dm()
    _check_writable(shape, label)
    rational = bool(np.any(shape.weights != 1.0))
    hom = _homogeneous(shape, rational)
    if isinstance(shape, NurbsCurve):
        n, p = shape.n_basis, shape.degree
        geom = rh.NurbsCurve(3, rational, p + 1, n)
        for i in range(n):
            geom.Points[i] = rh.Point4d(*hom[i])
        _set_knots(geom.Knots, shape.knots)
    else:
        nu, nv = shape.shape
        geom = rh.NurbsSurface.Create(3, rational, shape.degree_u + 1, shape.degree_v + 1,
                                      nu, nv)
        for i in range(nu):
            for j in range(nv):
                geom.Points[i, j] = rh.Point4d(*hom[i, j])
        _set_knots(geom.KnotsU, shape.knots_u)
        _set_knots(geom.KnotsV, shape.knots_v)
    if not geom.IsValid:
        raise ValueError(f"{label}: OpenNURBS finds the NURBS invalid "
                         f"({_log(geom)})")
    _store_exact(geom, geom, shape)
    return geom


def _log(geom) -> str:
    try:
        _, log = geom.IsValidWithLog()
        return " ".join(str(log).split())[:200] or "no detail"
    except Exception:
        return "no detail"


def _set_knots(knot_list, knots: np.ndarray) -> None:
    for i, k in enumerate(np.asarray(knots, float)[1:-1]):
        knot_list[i] = float(k)


def _store_exact(holder, nurbs, shape: Shape) -> None:
    """Set (or clear) ``holder``'s ``knotlab.exact`` string so that reading ``nurbs`` gives
    ``shape`` exactly."""
    surface = isinstance(shape, NurbsSurface)
    data, fp = (_surface_data if surface else _curve_data)(nurbs)
    extra: dict[str, Any] = {}
    if shape.dim != data["dim"]:
        extra["dim"] = shape.dim
    if not np.array_equal(data["control_points"][..., : shape.dim], shape.control_points):
        extra["control_points"] = _b64(shape.control_points)
    keys = ("knots_u", "knots_v") if surface else ("knots",)
    for key in keys:
        if not np.array_equal(data[key], getattr(shape, key)):
            extra[key] = _b64(getattr(shape, key))
    if extra:
        extra["fingerprint"] = fp.hex()
        holder.SetUserString(EXACT_KEY, json.dumps(extra, sort_keys=True))
    elif holder.GetUserString(EXACT_KEY):
        holder.SetUserString(EXACT_KEY, "")  # an empty value removes the entry


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------
_CURVE_SOURCES_NATIVE = ("NurbsCurve",)
_SURFACE_SOURCES_NATIVE = ("NurbsSurface",)


def _layer_path(f3dm, index: int) -> str:
    layer = f3dm.Layers.FindIndex(index) if index >= 0 else None
    return str(layer.FullPath) if layer is not None else ""


class _Unsupported(ValueError):
    """An object that looks like a curve or surface but that knotlab cannot read."""


def _read_object(rh, obj, index: int, name: str, layer: str) -> CadObject:
    geom = obj.Geometry
    source = type(geom).__name__
    base = {"index": index, "source": source, "name": name, "layer": layer}
    if obj.Attributes.IsInstanceDefinitionObject:
        return CadObject(kind="other", note="block definition geometry (not read)", **base)
    otype = geom.ObjectType
    if otype == rh.ObjectType.Curve:
        return _read_curve(geom, base)
    if otype == rh.ObjectType.Surface:
        return _read_surface(rh, geom, geom, base, native=source in _SURFACE_SOURCES_NATIVE)
    if otype == rh.ObjectType.Brep:
        faces = geom.Faces
        if len(faces) == 1 and geom.IsSurface:
            under = _face_surface(rh, geom)
            note = "the surface of an untrimmed one-face Brep"
            if faces[0].OrientationIsReversed:
                note += " (face orientation reversed: its normal is -Su x Sv)"
            return _read_surface(rh, under, geom, base, native=isinstance(under,
                                 rh.NurbsSurface), note=note)
        what = ("a trimmed surface (its trims would not follow new knots)" if len(faces) == 1
                else f"a polysurface of {len(faces)} faces")
        return CadObject(kind="other", note=what, **base)
    what = str(otype).split(".")[-1].lower()
    return CadObject(kind="other", note=f"a {what}, not a curve or surface", **base)


def _face_surface(rh, brep):
    """The surface of a Brep's first face in its own class: rhino3dm hands it out as a plain
    ``Surface``; decoding its archive gives the real one (a NurbsSurface, the same data)."""
    under = brep.Faces[0].UnderlyingSurface()
    return rh.CommonObject.Decode(under.Encode()) or under


def _read_nurbs(nurbs, holder, native: bool, periodic: bool) -> Shape:
    """The knotlab shape of a ``rhino3dm`` NURBS curve or surface; a native one's exact string
    (on ``holder``) applied. Periodic ones are refused."""
    surface = not hasattr(nurbs, "Knots")
    kind = "surface" if surface else "curve"
    if periodic:
        raise _Unsupported(f"is a periodic {kind}: knotlab reads non-periodic (clamped or "
                           f"unclamped) NURBS only, because moving a periodic {kind}'s knots "
                           "one by one breaks its periodicity; make it non-periodic first")
    data, fp = (_surface_data if surface else _curve_data)(nurbs)
    if native:
        _apply_exact(data, fp, holder)
    return _shape_from(data, surface=surface)


def _read_curve(geom, base: dict[str, Any]) -> CadObject:
    native = base["source"] in _CURVE_SOURCES_NATIVE
    nc = geom if native else geom.ToNurbsCurve()
    if nc is None:
        raise _Unsupported("has no NURBS form")
    shape = _read_nurbs(nc, geom, native, periodic=nc.IsPeriodic)
    note = "" if native else f"the NURBS form of a {base['source']}"
    return _record("curve", shape, base, native, note)


def _read_surface(rh, surf, holder, base: dict[str, Any], native: bool,
                  note: str = "") -> CadObject:
    ns = surf if isinstance(surf, rh.NurbsSurface) else surf.ToNurbsSurface()
    if ns is None:
        raise _Unsupported("has no NURBS form")
    shape = _read_nurbs(ns, holder, native, periodic=ns.IsPeriodic(0) or ns.IsPeriodic(1))
    if not native:
        note = note or f"the NURBS form of a {type(surf).__name__}"
    return _record("surface", shape, base, native, note)


def _record(kind: str, shape: Shape, base: dict[str, Any], native: bool,
            note: str) -> CadObject:
    shape = shape.with_meta(name=base["name"], layer=base["layer"], source=base["source"],
                            index=base["index"])
    return CadObject(kind=kind, shape=shape, native=native, note=note, **base)


def load_bytes(data: bytes, source: str, unsupported: str = "raise") -> Rhino3dmModel:
    """A :class:`Rhino3dmModel` from a ``.3dm`` file's bytes (``source`` names it in errors)."""
    rh = rhino3dm()
    f3dm = _decode(rh, data, source)
    objects = []
    for index, obj in enumerate(f3dm.Objects):
        attrs = obj.Attributes
        name = str(attrs.Name or "")
        layer = _layer_path(f3dm, int(attrs.LayerIndex))
        try:
            objects.append(_read_object(rh, obj, index, name, layer))
        except ValueError as exc:  # _Unsupported, or data NurbsCurve/NurbsSurface refuse
            label = object_label(index, name, type(obj.Geometry).__name__)
            if unsupported == "raise":
                where = f" on layer {layer!r}" if layer else ""
                raise ValueError(f"{source}: {label}{where} {_unsupported_text(exc)}") from None
            objects.append(CadObject(index=index, kind="other",
                                     source=type(obj.Geometry).__name__, name=name,
                                     layer=layer, note=f"unsupported: {exc}"))
    return Rhino3dmModel(source, objects, bytes(data))


def _unsupported_text(exc: Exception) -> str:
    if isinstance(exc, _Unsupported):
        return f"is not supported: it {exc}"
    return f"is not a valid NURBS: {exc}"


def _decode(rh, data: bytes, source: str):
    f3dm = rh.File3dm.FromByteArray(bytes(data)) if data else None
    if f3dm is None:
        raise ValueError(f"{source}: not a .3dm file (OpenNURBS cannot read it)")
    return f3dm


def _encode(f3dm) -> bytes:
    return base64.b64decode(f3dm.Encode())


# --------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------
def _layer_index(rh, f3dm, path: str, cache: dict[str, int]) -> int:
    """The index of the layer ``"A::B::C"``, creating the missing levels."""
    path = path or _DEFAULT_LAYER
    if path in cache:
        return cache[path]
    parts = path.split("::")
    parent_id = None
    index = -1
    for depth in range(1, len(parts) + 1):
        sub = "::".join(parts[:depth])
        if sub not in cache:
            layer = rh.Layer()
            layer.Name = parts[depth - 1]
            if parent_id is not None:
                layer.ParentLayerId = parent_id
            cache[sub] = int(f3dm.Layers.Add(layer))
        index = cache[sub]
        parent_id = f3dm.Layers.FindIndex(index).Id
    return index


def dumps(shapes: Sequence[Shape]) -> bytes:
    """A new ``.3dm`` file holding ``shapes`` (names and layers from their ``meta``)."""
    rh = rhino3dm()
    f3dm = rh.File3dm()
    cache: dict[str, int] = {}
    for i, shape in enumerate(shapes):
        name, layer = shape_meta(shape, i)
        geom = _new_geometry(shape, f"shapes[{i}]")
        attrs = rh.ObjectAttributes()
        attrs.Name = name
        attrs.LayerIndex = _layer_index(rh, f3dm, layer, cache)
        f3dm.Objects.Add(geom, attrs)
    data = _encode(f3dm)
    _check_names(rh, data, shapes)
    return data


def _check_names(rh, data: bytes, shapes: Sequence[Shape]) -> None:
    """A ``ValueError`` for a name or layer that OpenNURBS changed on writing (it trims
    white space and drops names that start with a bracket or hold control characters)."""
    back = _decode(rh, data, "the written file")
    for i, (shape, obj) in enumerate(zip(shapes, back.Objects, strict=True)):
        name, layer = shape_meta(shape, i)
        kept = (str(obj.Attributes.Name or ""), _layer_path(back, int(obj.Attributes.LayerIndex)))
        for what, want, got in (("name", name, kept[0]), ("layer", layer or _DEFAULT_LAYER,
                                                           kept[1])):
            if want != got:
                raise ValueError(
                    f"shapes[{i}]: a .3dm file cannot keep the {what} {want!r} (OpenNURBS "
                    f"makes it {got!r}): names must not start or end with white space or "
                    f"start with a bracket, nor hold control characters; layer names at one "
                    f"level must differ in more than case")


class Rhino3dmModel(CadModel):
    """A ``.3dm`` file as read (see the module docstring for how it is written back)."""

    format = "3dm"

    def _replaced(self, repl: dict[int, Shape]) -> bytes:
        rh = rhino3dm()
        f3dm = _decode(rh, self._data, self.source)
        table = list(f3dm.Objects)
        rebuild = []
        for index, shape in sorted(repl.items()):
            obj, rec = table[index], self.objects[index]
            label = f"{self.source}: {rec.label()}"
            if not self._edit_in_place(obj.Geometry, rec, shape, label):
                rebuild.append((obj, self._rebuilt(rh, obj.Geometry, shape, label)))
        for obj, geom in rebuild:
            attrs = obj.Attributes
            f3dm.Objects.Delete(attrs.Id)
            f3dm.Objects.Add(geom, attrs)
        return _encode(f3dm)

    @staticmethod
    def _edit_in_place(geom, rec: CadObject, shape: Shape, label: str) -> bool:
        """New knots on the file's own NURBS when nothing else changed; False otherwise."""
        old = rec.shape
        if not rec.native or rec.source == "Brep" or type(shape) is not type(old):
            return False
        if shape.dim != old.dim or not (np.array_equal(shape.control_points, old.control_points)
                                        and np.array_equal(shape.weights, old.weights)):
            return False
        if isinstance(shape, NurbsCurve):
            if shape.degree != old.degree:
                return False
            _set_knots(geom.Knots, shape.knots)
        else:
            if (shape.degree_u, shape.degree_v) != (old.degree_u, old.degree_v):
                return False
            _set_knots(geom.KnotsU, shape.knots_u)
            _set_knots(geom.KnotsV, shape.knots_v)
        if not geom.IsValid:
            raise ValueError(f"{label}: OpenNURBS finds the new knots invalid ({_log(geom)})")
        _store_exact(geom, geom, shape)
        return True

    @staticmethod
    def _rebuilt(rh, geom, shape: Shape, label: str):
        new = _new_geometry(shape, label)
        if isinstance(geom, rh.Brep):
            brep = rh.Brep.CreateFromSurface(new)
            if brep is None:
                raise ValueError(f"{label}: OpenNURBS cannot make a Brep of the new surface")
            if geom.Faces[0].OrientationIsReversed:
                brep.Flip()
            _store_exact(brep, _face_surface(rh, brep), shape)
            return brep
        return new

