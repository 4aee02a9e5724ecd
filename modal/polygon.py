"""Signed area and orientation of closed planar polygons: wing outlines and mesh triangles alike.

Vertices are ``(x, y)`` [m] in the wing-fixed frame, the first point not repeated at the end.
A positive signed area means counter-clockwise as seen from +z, the orientation every outline
and triangle of this package is stored in.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cross_z", "signed_area", "triangle_areas", "counter_clockwise"]


def cross_z(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """z-component ``u_x v_y - u_y v_x`` of the cross product of 2-vectors (..., 2) -> (...)."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def signed_area(vertices: np.ndarray, origin: np.ndarray | None = None) -> float | np.ndarray:
    """Shoelace signed area of closed polygons.

    A = ½ Σ_k (x_k y_{k+1} − x_{k+1} y_k), indices mod n, with (x, y) = p − ``origin``.
    The sum does not depend on the reference point in exact arithmetic; in floating point
    a point on the polygon (e.g. its first vertex) avoids cancelling terms of size |p|².

    Parameters
    ----------
    vertices : np.ndarray
        (..., n, 2) vertices [m], n >= 3: one polygon (n, 2), or a batch such as
        ``points[triangles]`` (m, 3, 2).
    origin : np.ndarray, optional
        (..., 2) reference point [m] of each polygon; default the frame origin (0, 0).

    Returns
    -------
    float or np.ndarray
        Signed area [m^2], positive for a counter-clockwise polygon: a float for one polygon,
        an (...) array for a batch.
    """
    p = np.asarray(vertices, dtype=float)
    if origin is not None:
        p = p - np.asarray(origin, dtype=float)[..., None, :]
    x, y = p[..., 0], p[..., 1]  # (..., n)
    x_next, y_next = np.roll(x, -1, axis=-1), np.roll(y, -1, axis=-1)
    area = 0.5 * (_inner(x, y_next) - _inner(x_next, y))
    return float(area) if area.ndim == 0 else area


def triangle_areas(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Signed areas [m^2] of triangles, ½ (b − a) × (c − a) (:func:`signed_area` about vertex a).

    Parameters
    ----------
    points : np.ndarray
        (n_nodes, 2) node coordinates [m].
    triangles : np.ndarray
        (m, 3) node indices.

    Returns
    -------
    np.ndarray
        (m,) signed areas, positive for counter-clockwise triangles.
    """
    return signed_area(points[triangles], origin=points[triangles[:, 0]])


def _inner(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Σ_k a_k b_k over the last axis, (..., n) -> (...), one BLAS dot per polygon (as np.dot)."""
    return (a[..., None, :] @ b[..., :, None])[..., 0, 0]


def counter_clockwise(polygons: np.ndarray, areas: float | np.ndarray) -> np.ndarray:
    """Vertex orders with every clockwise polygon reversed, keeping its first vertex first.

    Parameters
    ----------
    polygons : np.ndarray
        (..., n) vertex indices of closed polygons: triangles (m, 3), or ``np.arange(n)``
        for the order of one polygon's n vertices.
    areas : float or np.ndarray
        (...) signed areas [m^2] of the polygons, see :func:`signed_area`.

    Returns
    -------
    np.ndarray
        (..., n) like ``polygons``; a polygon with negative area in the order 0, n-1, ..., 1
        (for a triangle: 0, 2, 1).
    """
    polygons = np.asarray(polygons)
    reverse = np.r_[0, np.arange(polygons.shape[-1] - 1, 0, -1)]
    return np.where((np.asarray(areas) < 0)[..., None], polygons[..., reverse], polygons)
