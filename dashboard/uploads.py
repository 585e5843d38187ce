"""Uploaded files: the size limit, a user's own curve or patch (JSON or CSV), and CAD files
(Rhino's ``.3dm``, geomdl's JSON) read by :func:`knotlab.io.load`.

Every check that a shape can be faired is knotlab's own (the constructors of
:class:`knotlab.NurbsCurve`/:class:`knotlab.NurbsSurface` and
:class:`knotlab.fairing.problem.FairingProblem`), made here, on upload, so a bad file is
refused with a message at once rather than at Run. Messages quote the file name and the
user's data as text: the views show them escaped (:func:`dashboard.views.show_message`).
"""

from __future__ import annotations

import json
import os
import tempfile
from typing import Any

import numpy as np

import knotlab as kl

__all__ = ["MAX_UPLOAD_BYTES", "MAX_UPLOAD_TEXT", "cad_choices", "check_size", "is_cad_upload",
           "parse_cad_upload", "parse_shape_upload", "read_csv_upload", "shape_labels"]

#: The largest file any upload takes (the browser refuses larger ones before sending).
MAX_UPLOAD_BYTES = 5 * 1024 * 1024
MAX_UPLOAD_TEXT = "5MB"  # the same limit as the FileDropper widget spells it


def check_size(data: bytes, filename: str) -> None:
    """Refuse more than :data:`MAX_UPLOAD_BYTES` (checked again on arrival)."""
    if len(data) > MAX_UPLOAD_BYTES:
        raise ValueError(f"{filename}: {len(data) / 1e6:.1f} MB is larger than the "
                         f"{MAX_UPLOAD_BYTES // (1024 * 1024)} MB limit")


def read_csv_upload(data: bytes, filename: str, layout: str) -> tuple[np.ndarray, np.ndarray]:
    """An uploaded data CSV through :func:`knotlab.data.read_csv`: ``(first column, the other
    columns (m, n))``; a ValueError naming ``filename`` (``layout`` says what is expected)."""
    from knotlab import data as kd

    check_size(data, filename)
    if not filename.lower().endswith(".csv"):
        raise ValueError(f"{filename}: expected a .csv file ({layout})")
    fd, path = tempfile.mkstemp(suffix=".csv")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        first, rest = kd.read_csv(path)
    except ValueError as exc:
        raise ValueError(str(exc).replace(path, filename)) from exc
    finally:
        os.unlink(path)
    return np.asarray(first), np.asarray(rest)


def shape_labels() -> list[str]:
    """The problems of :mod:`knotlab.shapes` as the dashboard lists them."""
    from knotlab import shapes

    return [f"Curve: {n}" for n in shapes.CURVES] + [f"Patch: {n}" for n in shapes.SURFACES]


def parse_shape_upload(data: bytes, filename: str) -> kl.NurbsCurve | kl.NurbsSurface:
    """A user's own curve or patch from an uploaded JSON or CSV file, ready to be faired.

    JSON: ``{"control_points": [[x, y], ...], "weights": [...], "knots": [...], "degree": 3}``
    (a nested ``(nu, nv, dim)`` list of control points gives a patch, with ``knots_u``,
    ``knots_v``, ``degree_u``, ``degree_v``). CSV: a header row, then one control point per row
    with columns ``x, y[, z][, w]`` (``w`` the weight), degree 3, default knots.

    Raises
    ------
    ValueError, TypeError
        With a message that names the file and what is wrong (a degree of 2.7 or ``true`` is
        a TypeError, as in the constructors; a shape with nothing to fair is a ValueError).
    """
    check_size(data, filename)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{filename}: not UTF-8 text ({exc.reason} at byte {exc.start})") from exc
    name = filename.lower()
    try:
        if name.endswith(".json"):
            shape = _from_json(text, filename)
        elif name.endswith(".csv"):
            shape = _from_csv(text, filename)
        else:
            raise ValueError(f"{filename}: expected a .json or .csv file")
        check_fairable(shape)
    except (ValueError, TypeError) as exc:
        raise _named(exc, filename) from exc
    return shape


def _named(exc: Exception, prefix: str) -> Exception:
    """``exc`` again, its message starting with ``prefix: `` (a file name, an object)."""
    text = str(exc)
    if not text.startswith(f"{prefix}:"):
        text = f"{prefix}: {text}"
    return type(exc)(text)


def check_fairable(shape: kl.NurbsCurve | kl.NurbsSurface) -> None:
    """What a fairing run needs (dimension, interior knots): knotlab's own
    :class:`~knotlab.fairing.problem.FairingProblem` checks, raising ValueError/TypeError."""
    from knotlab.fairing.problem import FairingProblem

    FairingProblem(shape)


def is_cad_upload(data: bytes, filename: str) -> bool:
    """Whether an upload is a CAD file for :func:`parse_cad_upload`: a ``.3dm``, or a ``.json``
    in geomdl's exchange format (an object with a ``"shape"`` entry; the dashboard's own shape
    JSON has ``"control_points"`` at the top)."""
    name = filename.lower()
    if name.endswith(".3dm"):
        return True
    if not name.endswith(".json"):
        return False
    try:
        spec = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        return False  # parse_shape_upload names the problem
    return isinstance(spec, dict) and "shape" in spec and "control_points" not in spec


def parse_cad_upload(data: bytes, filename: str) -> tuple[Any, dict[str, int]]:
    """An uploaded ``.3dm`` or geomdl JSON as a :class:`knotlab.io.CadModel` and its pick list.

    Objects knotlab cannot read (periodic curves, trimmed surfaces, meshes, ...) are kept as
    ``"other"`` (a download writes them back untouched); the pick list holds the curves and
    surfaces that can be faired (:func:`cad_choices`).

    Raises
    ------
    ValueError
        Naming the file: not a .3dm / malformed JSON, or no curve or surface to fair (with the
        reason for each one that cannot be).
    ImportError
        rhino3dm is missing (a .3dm).
    """
    from knotlab import io as kio

    check_size(data, filename)
    model = kio.load(data, name=filename, unsupported="keep")
    choices, refused = cad_choices(model)
    if not choices:
        why = "; ".join(refused) or "it holds no curves or surfaces"
        raise ValueError(f"{filename}: no curve or surface that can be faired ({why})")
    return model, choices


def cad_choices(model: Any) -> tuple[dict[str, int], list[str]]:
    """The pick list of a CAD model: ``{label: object index}`` of the curves and surfaces that
    can be faired (label: name, kind, the file's type), and why the others cannot."""
    choices: dict[str, int] = {}
    refused: list[str] = []
    for obj in model.objects:
        if obj.shape is None:
            continue
        try:
            check_fairable(obj.shape)
        except (ValueError, TypeError) as exc:
            refused.append(f"{obj.label()}: {exc}")
            continue
        name = obj.name or "(unnamed)"
        choices[f"{obj.index}: {name} ({obj.kind}, {obj.source})"] = obj.index
    return choices, refused


def _from_json(text: str, filename: str) -> kl.NurbsCurve | kl.NurbsSurface:
    try:
        spec = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"invalid JSON at line {exc.lineno}: {exc.msg}") from exc
    except RecursionError as exc:
        raise ValueError("the JSON is nested too deeply") from exc
    if not isinstance(spec, dict) or "control_points" not in spec:
        raise ValueError("expected an object with a 'control_points' list")
    cp = _array("control_points", spec["control_points"])
    if cp.ndim == 3:
        return kl.NurbsSurface(
            cp,
            weights=_optional_array("weights", spec.get("weights")),
            knots_u=_optional_array("knots_u", spec.get("knots_u")),
            knots_v=_optional_array("knots_v", spec.get("knots_v")),
            degree_u=spec.get("degree_u", 3),
            degree_v=spec.get("degree_v", 3),
        )
    return kl.NurbsCurve(
        cp, weights=_optional_array("weights", spec.get("weights")),
        knots=_optional_array("knots", spec.get("knots")), degree=spec.get("degree", 3),
    )


def _array(name: str, value: Any) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (ValueError, TypeError, RecursionError) as exc:
        raise ValueError(f"{name} must be a list of numbers (of lists of numbers): {exc}") \
            from exc


def _optional_array(name: str, value: Any) -> np.ndarray | None:
    return None if value is None else _array(name, value)


def _from_csv(text: str, filename: str) -> kl.NurbsCurve:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if len(lines) < 2:
        raise ValueError("need a header row and at least one data row")
    header = [h.strip().lower() for h in lines[0].split(",")]
    rows = []
    for i, line in enumerate(lines[1:], start=2):
        cells = line.split(",")
        if len(cells) != len(header):
            raise ValueError(f"row {i} has {len(cells)} columns, the header has {len(header)}")
        try:
            rows.append([float(c) for c in cells])
        except ValueError as exc:
            raise ValueError(f"row {i}: {exc}") from exc
    table = np.asarray(rows)
    weights = None
    if header[-1] in ("w", "weight", "weights"):
        weights, table = table[:, -1], table[:, :-1]
    return kl.NurbsCurve(table, weights=weights)
