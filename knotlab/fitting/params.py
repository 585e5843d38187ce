"""Parameters ``t_i`` of data points: uniform, chord length, centripetal."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["METHODS", "parametrize"]

METHODS = ("uniform", "chord", "centripetal")


def parametrize(points: Any, method: str = "chord") -> np.ndarray:
    """Parameters in ``[0, 1]`` for an ordered point cloud.

    Parameters
    ----------
    points : array_like, shape (m, dim) or (m,)
        Finite points, in order along the curve.
    method : {"uniform", "chord", "centripetal"}
        ``uniform``: ``i / (m - 1)``; ``chord``: cumulative distance between neighbours;
        ``centripetal``: cumulative square root of that distance (Lee 1989).

    Returns
    -------
    ndarray, shape (m,)
        Non-decreasing, from 0 to 1.

    Raises
    ------
    ValueError
        If ``method`` is unknown, fewer than 2 points, or all points coincide (chord/centripetal).
    """
    if method not in METHODS:
        raise ValueError(f"params must be an array or one of {METHODS}, got {method!r}")
    p = np.asarray(points, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    m = p.shape[0]
    if m < 2:
        raise ValueError(f"params={method!r} needs at least 2 points, got {m}")
    if method == "uniform":
        return np.linspace(0.0, 1.0, m)
    d = np.linalg.norm(np.diff(p, axis=0), axis=1)
    if method == "centripetal":
        d = np.sqrt(d)
    total = d.sum()
    if not total > 0:
        raise ValueError(f"params={method!r}: all {m} points coincide; no parameters")
    t = np.concatenate([[0.0], np.cumsum(d) / total])
    t[-1] = 1.0
    return t
