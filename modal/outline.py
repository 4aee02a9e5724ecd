"""Planform outlines of flat insect wings: a validated polygon with a flagged leading edge.

Conventions
-----------
Wing-fixed frame, SI units (metres) everywhere:

* origin at the root of the leading edge,
* ``x`` chordwise, pointing from the leading edge to the trailing edge,
* ``y`` spanwise, root at ``y = 0``, tip at ``y = span``,
* ``z`` normal to the wing plane; outlines are stored counter-clockwise as
  seen from ``+z``.

The leading edge is clamped in the modal analysis, so it is carried through
every step as a named boundary: :class:`Outline` flags the polygon vertices
that lie on the leading edge, :func:`modal.meshing.mesh_planform` turns them
into the mesh group ``leading_edge``.  Outlines without flags (see
:mod:`modal.outline_io`) get them from :func:`default_leading_edge`.

An outline may carry veins (:class:`~modal.vein_lines.VeinLine` polylines in the
same frame): inside the wing or along its edges, meeting or crossing each other
(:mod:`modal.vein_network` states the rules); the mesher makes mesh edges
follow every vein.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .polygon import counter_clockwise, cross_z, signed_area
from .vein_lines import VeinLine
from .vein_network import VeinNetwork, vein_network

__all__ = ["Outline", "rectangle_outline", "default_leading_edge"]

# Relative geometric tolerance (times the size of the bounding box).
_REL_TOL = 1e-10


# ---------------------------------------------------------------------------
# Polygon validation
# ---------------------------------------------------------------------------


def _length_scale(points: np.ndarray) -> float:
    """Diagonal [m] of the bounding box of ``points`` (n, 2)."""
    return float(np.hypot(*(points.max(axis=0) - points.min(axis=0))))


def _find_self_intersection(points: np.ndarray, tol: float) -> str | None:
    """Describe the first self-intersection of a closed polygon, or None.

    Parameters
    ----------
    points : np.ndarray
        (n, 2) vertices [m], no repeated consecutive vertices.
    tol : float
        Distance [m] below which a point counts as lying on a line.

    Returns
    -------
    str or None
        Human-readable description of the first intersection found.
    """
    n = len(points)
    start = points
    edge = np.roll(points, -1, axis=0) - points  # edge k: points[k] -> points[k+1]
    length = np.hypot(edge[:, 0], edge[:, 1])

    # Adjacent edges share a vertex; they overlap only if the boundary folds
    # back on itself (anti-parallel edges).
    prev = np.roll(edge, 1, axis=0)
    fold = (np.abs(cross_z(prev, edge)) <= tol * np.roll(length, 1)) & (
        np.einsum("ij,ij->i", prev, edge) < 0
    )
    if np.any(fold):
        k = int(np.argmax(fold))
        return f"the boundary folds back on itself at points[{k}] = {points[k].tolist()}"

    def side(k: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """Sign (-1, 0, 1) of pts relative to the lines of edges k."""
        d = cross_z(edge[k], pts - start[k])
        return np.where(np.abs(d) <= tol * length[k], 0, np.sign(d))

    for i in range(n - 2):
        # Non-adjacent edges j > i (edge n-1 is adjacent to edge 0).
        j = np.arange(i + 2, n if i > 0 else n - 1)
        if j.size == 0:
            continue
        ii = np.full_like(j, i)
        s1 = side(ii, start[j])
        s2 = side(ii, start[j] + edge[j])
        s3 = side(j, np.broadcast_to(start[i], (j.size, 2)))
        s4 = side(j, np.broadcast_to(start[i] + edge[i], (j.size, 2)))
        collinear = (s1 == 0) & (s2 == 0)
        crossing = (s1 * s2 <= 0) & (s3 * s4 <= 0) & ~collinear
        if np.any(collinear):
            # Collinear edges intersect if their projections overlap.
            a0, a1 = start[i], start[i] + edge[i]
            b0, b1 = start[j], start[j] + edge[j]
            lo = np.maximum(np.minimum(a0, a1), np.minimum(b0, b1))
            hi = np.minimum(np.maximum(a0, a1), np.maximum(b0, b1))
            crossing |= collinear & np.all(lo <= hi + tol, axis=1)
        if np.any(crossing):
            k = int(j[np.argmax(crossing)])
            return (
                f"edge points[{i}]-points[{(i + 1) % n}] intersects edge "
                f"points[{k}]-points[{(k + 1) % n}]"
            )
    return None


def _has_bool(values: Any, depth: int = 2) -> bool:
    """True if ``values`` (an array, or nested sequences ``depth`` deep) holds booleans: True is not 1 m."""
    if isinstance(values, (bool, np.bool_)):
        return True
    if isinstance(values, np.ndarray):
        return values.dtype == bool or (values.dtype == object and depth > 0
                                        and any(_has_bool(v, depth - 1) for v in values.reshape(-1)))
    if depth > 0 and isinstance(values, (list, tuple)):
        return any(_has_bool(v, depth - 1) for v in values)
    return False


def _validated_polygon(points: Any) -> np.ndarray:
    """Check a simple closed polygon and return it as a float array.

    Parameters
    ----------
    points : array_like
        (n, 2) vertices [m] in either orientation, closing point not repeated.

    Returns
    -------
    np.ndarray
        (n, 2) float64 copy.  Orientation is left as given.

    Raises
    ------
    ValueError
        On wrong shape, fewer than 3 vertices, non-finite values, repeated
        consecutive vertices, zero area or self-intersection.
    """
    if _has_bool(points):
        raise ValueError("points must be numbers [m], got booleans")
    try:
        pts = np.array(points, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"points must be a numeric (n, 2) array: {exc}") from None
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points must have shape (n, 2), got shape {pts.shape}")
    n = len(pts)
    if n < 3:
        raise ValueError(f"points must contain at least 3 vertices, got {n}")
    bad = ~np.all(np.isfinite(pts), axis=1)
    if np.any(bad):
        rows = np.flatnonzero(bad).tolist()
        raise ValueError(f"points contain non-finite values (NaN or inf) in rows {rows}")
    scale = _length_scale(pts)
    tol = _REL_TOL * scale
    step = np.hypot(*(np.roll(pts, -1, axis=0) - pts).T)
    if scale == 0.0 or np.any(step <= tol):
        k = int(np.argmin(step))
        nxt = (k + 1) % n
        hint = " (do not repeat the first point at the end)" if nxt == 0 else ""
        raise ValueError(
            f"points[{k}] and points[{nxt}] are repeated consecutive points "
            f"{pts[k].tolist()}{hint}"
        )
    area = signed_area(pts)
    where = _find_self_intersection(pts, tol)
    # A zero-area polygon is self-intersecting unless all its vertices are
    # collinear; report the degenerate (collinear) case as zero area.
    collinear = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)[-1] <= tol * math.sqrt(n)
    if abs(area) <= _REL_TOL * scale**2 and (where is None or collinear):
        raise ValueError(f"polygon has zero area (signed area {area:.3g} m^2)")
    if where is not None:
        raise ValueError(f"polygon is self-intersecting: {where}")
    return pts


def _validated_flags(flags: Any, n: int) -> np.ndarray:
    """Check leading-edge vertex flags and return them as a bool array.

    Parameters
    ----------
    flags : array_like
        (n,) booleans or 0/1 values.
    n : int
        Number of polygon vertices.

    Raises
    ------
    ValueError
        If the flags are not (n,) booleans forming one cyclically contiguous
        run of at least 2 and at most n - 1 vertices.
    """
    arr = np.asarray(flags)
    if arr.shape != (n,):
        raise ValueError(f"leading_edge must have shape ({n},) like points, got {arr.shape}")
    if arr.dtype != bool:
        if not (np.issubdtype(arr.dtype, np.number) and np.all(np.isin(arr, (0, 1)))):
            raise ValueError(f"leading_edge must contain booleans or 0/1 values, got {arr!r}")
        arr = arr.astype(bool)
    count = int(arr.sum())
    starts = np.flatnonzero(arr & ~np.roll(arr, 1))
    if count < 2:
        raise ValueError(
            f"leading_edge must flag at least 2 vertices, got {count} "
            f"(indices {np.flatnonzero(arr).tolist()})"
        )
    if count == n:
        raise ValueError(
            "leading_edge flags every vertex; at least one vertex must be off the "
            "leading edge (the free edge cannot be empty)"
        )
    if len(starts) != 1:
        raise ValueError(
            "leading_edge flags must form one contiguous run of vertices (cyclically), "
            f"got {len(starts)} runs at indices {np.flatnonzero(arr).tolist()}"
        )
    return arr.copy()


def _positive_length(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise ValueError unless it is a positive finite number."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number [m], got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number [m], got {value!r}")
    return float(value)


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr.setflags(write=False)
    return arr


def _validated_veins(veins: Any) -> tuple[VeinLine, ...]:
    """The veins as a tuple of VeinLine with unique names usable as mesh group names."""
    if isinstance(veins, (str, bytes, VeinLine)) or not isinstance(veins, Sequence):
        raise TypeError(f"veins must be a sequence of VeinLine, got {type(veins).__name__}")
    seen: set[str] = set()
    for k, vein in enumerate(veins):
        if not isinstance(vein, VeinLine):
            raise TypeError(f"veins[{k}] must be a VeinLine, got {type(vein).__name__}")
        if vein.name in seen:
            raise ValueError(f"vein names must be unique: {vein.name!r} is given twice")
        seen.add(vein.name)
        # names become mesh physical-group names ("name" in a .msh file)
        if vein.name != vein.name.strip() or any(c in vein.name for c in '"\\') or not vein.name.isprintable():
            raise ValueError(f"vein name {vein.name!r} cannot name a mesh group: use printable characters "
                             "without quotes or backslashes, and no leading or trailing spaces")
    return tuple(veins)


# ---------------------------------------------------------------------------
# Outline
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Outline:
    """Planform outline: a simple polygon with a flagged leading edge.

    Parameters
    ----------
    points : np.ndarray
        (n, 2) vertices ``(x, y)`` [m], n >= 3, without repeating the first
        point at the end.  Either orientation is accepted; the polygon is
        stored counter-clockwise as seen from +z (if the input is clockwise,
        the order is reversed keeping ``points[0]`` first, and the flags are
        reordered with it).
    leading_edge : np.ndarray
        (n,) bool (or 0/1), True for the vertices on the leading edge.  The
        leading edge is the polyline through the consecutive True vertices;
        they must form one cyclically contiguous run of at least 2 vertices,
        and at least one vertex must be False.
    veins : sequence of VeinLine, optional
        The wing's veins (default none), stored as a tuple.  Names must be
        unique; each vein lies inside the polygon or along its edges; veins
        may meet or cross each other (a crossing becomes a shared point of
        both) but not overlap along a stretch.  See :mod:`modal.vein_network`
        for the rules, and :attr:`vein_network` for the planar graph the
        mesher follows.

    Attributes are read-only copies.  Instances compare equal when their
    arrays are equal and their veins have the same names and points, in the
    same order.

    Raises
    ------
    ValueError
        For fewer than 3 points, wrong shapes, non-finite values, repeated
        consecutive points, zero area, a self-intersecting polygon,
        leading-edge flags that are not one contiguous run of >= 2 vertices,
        or veins with repeated or unusable names, outside the wing, crossing
        its outline, or overlapping each other (one line naming the vein and
        the point).
    TypeError
        If a vein is not a :class:`~modal.vein_lines.VeinLine`.
    """

    points: np.ndarray
    leading_edge: np.ndarray
    veins: tuple[VeinLine, ...] = ()

    def __post_init__(self) -> None:
        pts = _validated_polygon(self.points)
        flags = _validated_flags(self.leading_edge, len(pts))
        order = counter_clockwise(np.arange(len(pts)), signed_area(pts))
        pts, flags = pts[order], flags[order]
        object.__setattr__(self, "points", _readonly(pts))
        object.__setattr__(self, "leading_edge", _readonly(flags))
        veins = _validated_veins(self.veins)
        object.__setattr__(self, "veins", veins)
        network = vein_network(pts, veins, _REL_TOL * _length_scale(pts)) if veins else None
        object.__setattr__(self, "_network", network)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Outline):
            return NotImplemented
        return bool(
            np.array_equal(self.points, other.points)
            and np.array_equal(self.leading_edge, other.leading_edge)
            and len(self.veins) == len(other.veins)
            and all(a.name == b.name and np.array_equal(a.points, b.points)
                    for a, b in zip(self.veins, other.veins))
        )

    def __hash__(self) -> int:
        return hash((self.points.tobytes(), self.leading_edge.tobytes(),
                     tuple((v.name, v.points.tobytes()) for v in self.veins)))

    @property
    def vein_network(self) -> VeinNetwork | None:
        """The planar graph of the outline and its veins (None without veins): outline edges and
        vein segments split at every junction and crossing, see :class:`~modal.vein_network.VeinNetwork`."""
        return self._network

    def vein(self, name: str) -> VeinLine:
        """The vein called ``name``; ValueError listing the names if there is none."""
        for v in self.veins:
            if v.name == name:
                return v
        raise ValueError(f"no vein named {name!r}; the outline's veins: {[v.name for v in self.veins] or 'none'}")

    @property
    def n_vertices(self) -> int:
        """Number of polygon vertices n."""
        return len(self.points)

    @property
    def area(self) -> float:
        """Planform area [m^2] (shoelace formula, positive)."""
        return signed_area(self.points)

    @property
    def diameter(self) -> float:
        """Largest distance [m] between two vertices."""
        from scipy.spatial import ConvexHull  # here: scipy.spatial costs 0.1-0.3 s to import

        hull = self.points[ConvexHull(self.points).vertices]
        d = hull[:, None, :] - hull[None, :, :]
        return float(np.sqrt(np.max(np.einsum("ijk,ijk->ij", d, d))))

    @property
    def leading_edge_indices(self) -> np.ndarray:
        """(m,) int indices of the leading-edge vertices in polyline order.

        The order follows the counter-clockwise boundary, i.e. from the tip
        to the root for a wing with its leading edge on the small-x side.
        """
        flags = self.leading_edge
        start = int(np.flatnonzero(flags & ~np.roll(flags, 1))[0])
        return (start + np.arange(int(flags.sum()))) % self.n_vertices

    @property
    def leading_edge_segments(self) -> np.ndarray:
        """(n,) bool, True if edge ``points[k] -> points[(k+1) % n]`` is on the leading edge."""
        idx = self.leading_edge_indices[:-1]
        seg = np.zeros(self.n_vertices, dtype=bool)
        seg[idx] = True
        return seg


def rectangle_outline(span: float, chord: float) -> Outline:
    """Rectangular planform with the leading edge on x = 0.

    Parameters
    ----------
    span : float
        Wing length R [m] (y from 0 to span), positive and finite.
    chord : float
        Chord c [m] (x from 0 to chord), positive and finite.

    Returns
    -------
    Outline
        Corners (0, 0), (chord, 0), (chord, span), (0, span); the leading
        edge is the side x = 0 from (0, 0) to (0, span).
    """
    span, chord = _positive_length("span", span), _positive_length("chord", chord)
    points = [(0.0, 0.0), (chord, 0.0), (chord, span), (0.0, span)]
    return Outline(np.array(points), np.array([True, False, False, True]))


def default_leading_edge(points: Any) -> np.ndarray:
    """Leading-edge flags from the default rule, for outlines without flags.

    The rule: the root is the vertex closest to the origin, the tip the
    vertex with the largest y (ties: smallest x, then lowest index).  The
    boundary splits into two vertex chains between root and tip; the leading
    edge is the chain on the side of smaller x, i.e. the chain with the
    smaller length-weighted mean x of its edges (ties: the chain that runs
    from the tip to the root counter-clockwise).

    Parameters
    ----------
    points : array_like
        (n, 2) vertices [m] of a valid polygon, either orientation.

    Returns
    -------
    np.ndarray
        (n,) bool flags, in the order of ``points``.

    Raises
    ------
    ValueError
        If the polygon is invalid, the root and tip coincide, or the rule
        would flag every vertex.
    """
    pts = _validated_polygon(points)
    n = len(pts)
    root = int(np.argmin(np.hypot(pts[:, 0], pts[:, 1])))
    ymax = pts[:, 1].max()
    candidates = np.flatnonzero(pts[:, 1] == ymax)
    tip = int(candidates[np.argmin(pts[candidates, 0])])
    if root == tip:
        raise ValueError(
            f"cannot apply the default leading-edge rule: the vertex closest to the "
            f"origin is also the tip (points[{root}] = {pts[root].tolist()})"
        )

    def chain(a: int, b: int) -> np.ndarray:
        """Vertex indices from a to b following the index order."""
        return (a + np.arange((b - a) % n + 1)) % n

    def mean_x(idx: np.ndarray) -> float:
        p, q = pts[idx[:-1]], pts[idx[1:]]
        w = np.hypot(*(q - p).T)
        return float(np.dot(w, 0.5 * (p[:, 0] + q[:, 0])) / w.sum())

    ccw = signed_area(pts) > 0
    # Chain from tip to root in the counter-clockwise sense first (tie winner).
    first, second = (chain(tip, root), chain(root, tip)) if ccw else (chain(root, tip), chain(tip, root))
    chosen = second if mean_x(second) < mean_x(first) else first
    flags = np.zeros(n, dtype=bool)
    flags[chosen] = True
    return _validated_flags(flags, n)
