"""Parametric planform families: rectangle, tapered trapezoid, Ellington's beta-distribution wing.

Every family gives an :class:`~modal.outline.Outline` in the wing frame of :mod:`modal.outline`
(metres, root on y = 0, tip at y = span, leading edge flagged along x = 0 from the root).

Aspect ratio
------------
``aspect_ratio`` is *one wing's* R / mean chord = R² / S (S the area of the wing, R its span),
for every family: span / chord for a rectangle. Ellington's (1984) aspect ratio of a wing
*pair*, AR = 4R² / S_pair = 2R² / S, is twice this (hawkmoth: Ellington's 5.3, here 2.65).

Families
--------
* ``rectangle`` (span, chord): :func:`modal.outline.rectangle_outline`.
* ``tapered`` (span, root chord, taper = tip chord / root chord in (0, 1]): a trapezoid with a
  straight unswept leading edge on x = 0 and a straight trailing edge; mean chord
  c_root (1 + taper) / 2.
* ``ellington`` (span R, aspect ratio, r2): Ellington's (1984, "The aerodynamics of hovering
  insect flight. II. Morphological parameters", Phil. Trans. R. Soc. Lond. B 305) beta model of
  the chord, c(r) ∝ r^(p-1) (1 - r)^(q-1), r1 = p / (p + q),
  r2² = p (p + 1) / ((p + q)(p + q + 1)), with Ellington's relation r2 = 0.929 r1^0.732; the
  construction of the shipped insect wings (``meshes/generate.py``, whose docstring gives the
  steps): cut at ``root_offset``, leading edge straight to ``sweep_start`` R then swept back by
  ``sweep`` mean chords at the tip, area exactly S = R² / aspect_ratio and the *polygon's*
  second-moment radius sqrt(∫y² dA / (S R²)) equal to ``r2`` (Brent, xtol 1e-12 on the model's
  r2, so the achieved r2 matches to about 1e-11).

:class:`ParametricPlanform` holds a family's parameters (frozen, validated) for sweeps and the
CLI; :func:`default_element_size` is the mesh size used when none is given (mean chord / 5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .outline import Outline, rectangle_outline
from .polygon import signed_area

__all__ = ["ELLINGTON_R1_R2", "R2_RANGE", "FAMILIES", "ParametricPlanform", "beta_exponents", "default_element_size",
           "ellington", "ellington_construction", "planform_mesh", "polygon_r2", "rectangle", "tapered"]

#: Ellington (1984) II: r2 = A * r1**B for insect wings (area moments).
ELLINGTON_R1_R2 = (0.929, 0.732)

#: The r2 accepted by the ``ellington`` family. Below 0.46 the model's p < 1: the chord grows
#: without bound towards the wing base (c ∝ r^(p-1)) and the cut root chord dominates the wing;
#: above 0.66 (r1 > 0.63) the model leaves the range of insect wings Ellington's relation was fitted
#: on (his r2 span about 0.45-0.65) and the wing becomes a tip-heavy paddle.
R2_RANGE = (0.46, 0.66)

#: The ``ellington`` family's defaults for the other construction parameters: the shipped hawkmoth's.
ELLINGTON_DEFAULTS = {"root_offset": 0.02, "sweep": 0.25, "sweep_start": 0.5, "n_vertices": 72}

FamilyName = Literal["rectangle", "tapered", "ellington"]


def beta_exponents(r2: float) -> tuple[float, float, float]:
    """Beta-distribution exponents of Ellington's chord model.

    Parameters
    ----------
    r2 : float
        Nondimensional radius of the second moment of area of the model.

    Returns
    -------
    r1, p, q : float
        First-moment radius from ``r2 = 0.929 r1^0.732`` and the exponents of
        ``c(r) ∝ r^(p-1) (1-r)^(q-1)``.
    """
    a, b = ELLINGTON_R1_R2
    r1 = (r2 / a) ** (1.0 / b)
    nu = r1 * (1.0 - r1) / (r2**2 - r1**2) - 1.0
    return r1, r1 * nu, (1.0 - r1) * nu


def polygon_r2(points: np.ndarray) -> float:
    """Nondimensional second-moment radius sqrt(∫y² dA / (S R²)) of a polygon.

    Parameters
    ----------
    points : np.ndarray
        (n, 2) counter-clockwise vertices [m], root at y = 0, R = max y.
    """
    x, y = points.T
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    iyy = np.sum((x * y1 - x1 * y) * (y**2 + y * y1 + y1**2)) / 12.0
    return float(np.sqrt(iyy / (signed_area(points) * y.max() ** 2)))


def _arc_length_stations(curve: np.ndarray, eta: np.ndarray, n: int) -> np.ndarray:
    """n values of the parameter ``eta`` (m,) spaced uniformly in arc length along ``curve`` (m, 2)."""
    s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(curve, axis=0).T))]
    return np.interp(np.linspace(0.0, s[-1], n), s, eta)


@dataclass(frozen=True)
class _Beta:
    """The construction inputs of an Ellington outline (lengths [m])."""

    length: float
    mean_chord: float
    area: float
    root_offset: float
    sweep: float
    sweep_start: float
    n_vertices: int


def _outline_points(wing: _Beta, model_r2: float) -> np.ndarray:
    """Counter-clockwise outline vertices (n, 2) [m] for a given model r2.

    Vertex order: root (0, 0), trailing edge from the root chord (c0, 0) to
    the tip, leading edge from the tip back to (0, sweep_start * R).
    """
    _, p, q = beta_exponents(model_r2)

    def chord(eta: np.ndarray) -> np.ndarray:  # beta model, arbitrary scale
        r = wing.root_offset + (1.0 - wing.root_offset) * eta
        return r ** (p - 1.0) * (1.0 - r) ** (q - 1.0)

    def x_le(eta: np.ndarray) -> np.ndarray:
        bend = np.clip((eta - wing.sweep_start) / (1.0 - wing.sweep_start), 0.0, None)
        return wing.sweep * wing.mean_chord * bend**2

    # Dense stations clustered towards the tip, where c ~ sqrt(1 - eta).
    s = np.linspace(0.0, 1.0, 4001)
    eta_te = 1.0 - (1.0 - s) ** 2  # root -> tip
    eta_le = 1.0 - (1.0 - wing.sweep_start) * s**2  # tip -> sweep start
    k0 = wing.mean_chord / np.trapezoid(chord(eta_te), eta_te)
    trailing = np.column_stack([x_le(eta_te) + k0 * chord(eta_te), wing.length * eta_te])
    leading = np.column_stack([x_le(eta_le), wing.length * eta_le])
    len_te, len_le = (np.sum(np.hypot(*np.diff(c, axis=0).T)) for c in (trailing, leading))
    # n_vertices = root + n_te (root chord .. tip) + n_le (after the tip .. sweep start)
    n_te = int(round((wing.n_vertices - 1) * len_te / (len_te + len_le)))
    n_le = wing.n_vertices - 1 - n_te
    te = _arc_length_stations(trailing, eta_te, n_te)
    le = _arc_length_stations(leading, eta_le, n_le + 1)[1:]
    te[[0, -1]], le[-1] = (0.0, 1.0), wing.sweep_start  # exact end stations

    def points(k: float) -> np.ndarray:
        return np.vstack([
            [0.0, 0.0],
            np.column_stack([x_le(te) + k * chord(te), wing.length * te]),
            np.column_stack([x_le(le), wing.length * le]),
        ])

    # The area is affine in the chord scale k: solve for S exactly.
    a0, a1 = signed_area(points(0.0)), signed_area(points(1.0))
    return points((wing.area - a0) / (a1 - a0))


def ellington_construction(length: float, mean_chord: float, area: float, r2: float, root_offset: float,
                           sweep: float, sweep_start: float, n_vertices: int) -> tuple[Outline, dict]:
    """The beta-model outline of the shipped insects (``meshes/generate.py``) from its inputs.

    ``length`` R [m], ``mean_chord`` [m] and ``area`` S = R x mean chord [m²] are passed as the
    caller computed them (the shipped files are reproduced bit for bit). Returns the outline and
    the construction's values: ``model_r2``, ``model_r1``, ``beta_p``, ``beta_q``,
    ``achieved_r2``, ``root_chord``, ``area``. No range checks: see :func:`ellington`.
    """
    wing = _Beta(length, mean_chord, area, root_offset, sweep, sweep_start, n_vertices)
    from scipy.optimize import brentq  # here: importing scipy.optimize costs 0.2-0.5 s per process

    model_r2 = brentq(lambda m: polygon_r2(_outline_points(wing, m)) - r2, r2 - 0.08, r2 + 0.08, xtol=1e-12)
    points = _outline_points(wing, model_r2)
    # Leading edge: from the tip (largest y) along the swept part and x = 0 to the root.
    flags = np.zeros(len(points), dtype=bool)
    flags[int(np.argmax(points[:, 1])):] = True
    flags[0] = True
    outline = Outline(points, flags)
    r1, p, q = beta_exponents(model_r2)
    return outline, {"area": outline.area, "model_r2": model_r2, "model_r1": r1, "beta_p": p, "beta_q": q,
                     "achieved_r2": polygon_r2(outline.points), "root_chord": float(points[1, 0])}


def _check(name: str, value, ok, expected: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and ok(value)):
        raise ValueError(f"{name} must be {expected}, got {value!r}")
    return value


def _length(name: str, value) -> float:
    return _check(name, value, lambda v: v > 0, "a positive length [m]")


def _aspect_ratio(value) -> float:
    return _check("aspect_ratio", value, lambda v: v > 0, "positive (one wing's span / mean chord)")


def _taper(value) -> float:
    return _check("taper", value, lambda v: 0 < v <= 1, "in (0, 1] (tip chord / root chord)")


def _r2(value) -> float:
    lo, hi = R2_RANGE
    return _check("r2", value, lambda v: lo <= v <= hi,
                  f"in [{lo}, {hi}] (Ellington's beta model with r2 = 0.929 r1^0.732)")


def rectangle(span: float, chord: float) -> Outline:
    """Rectangle span x chord [m], leading edge on x = 0 (aspect ratio span / chord)."""
    return rectangle_outline(_length("span", span), _length("chord", chord))


def tapered(span: float, root_chord: float, taper: float) -> Outline:
    """Trapezoid: chord ``root_chord`` [m] at y = 0 falling linearly to ``taper * root_chord`` at
    y = ``span`` [m]; straight leading edge on x = 0 (clamped), straight trailing edge.

    taper : tip chord / root chord, in (0, 1] (1: the rectangle). Area = span c_root (1 + taper) / 2.
    """
    span, root_chord = _length("span", span), _length("root_chord", root_chord)
    taper = _taper(taper)
    points = [(0.0, 0.0), (root_chord, 0.0), (taper * root_chord, span), (0.0, span)]
    return Outline(np.array(points), np.array([True, False, False, True]))


def ellington(span: float, aspect_ratio: float, r2: float, *, root_offset: float = ELLINGTON_DEFAULTS["root_offset"],
              sweep: float = ELLINGTON_DEFAULTS["sweep"], sweep_start: float = ELLINGTON_DEFAULTS["sweep_start"],
              n_vertices: int = ELLINGTON_DEFAULTS["n_vertices"]) -> Outline:
    """Ellington's beta-distribution wing of span R = ``span`` [m], area R² / ``aspect_ratio``
    (one wing's R / mean chord) and second-moment radius ``r2`` (in :data:`R2_RANGE`); the other
    parameters as the shipped hawkmoth (see the module docstring)."""
    return _ellington(span, aspect_ratio, r2, root_offset, sweep, sweep_start, n_vertices)[0]


def _ellington(span, aspect_ratio, r2, root_offset, sweep, sweep_start, n_vertices) -> tuple[Outline, dict]:
    span, aspect_ratio = _length("span", span), _aspect_ratio(aspect_ratio)
    r2 = _r2(r2)
    root_offset = _check("root_offset", root_offset, lambda v: 0 < v < 0.5, "in (0, 0.5)")
    sweep = _check("sweep", sweep, lambda v: 0 <= v <= 1, "in [0, 1] mean chords")
    sweep_start = _check("sweep_start", sweep_start, lambda v: 0 < v < 1, "in (0, 1)")
    if isinstance(n_vertices, bool) or not isinstance(n_vertices, (int, np.integer)) or not 16 <= n_vertices <= 10_000:
        raise ValueError(f"n_vertices must be an integer in [16, 10000], got {n_vertices!r}")
    mean_chord = span / aspect_ratio
    return ellington_construction(span, mean_chord, span * mean_chord, r2, root_offset, sweep, sweep_start,
                                  int(n_vertices))


def default_element_size(outline: Outline) -> float:
    """Mean chord / 5 [m] (area / span): converged frequencies to < 0.05 % with Argyris (VALIDATION.md)."""
    return 0.2 * outline.area / float(np.ptp(outline.points[:, 1]))


def planform_mesh(outline: Outline, size: float):
    """The checked :class:`~modal.mesh_io.PlanarMesh` of ``outline`` meshed by gmsh
    (:func:`modal.meshing.mesh_planform`, target element ``size`` [m]), clamped along its
    flagged leading edge; no file is written."""
    from .mesh_io import planar_mesh
    from .meshing import LEADING_EDGE, mesh_planform

    mesh = mesh_planform(outline, size)
    lines = next(i for i, block in enumerate(mesh.cells) if block.type == "line")
    triangles = next(block.data for block in mesh.cells if block.type == "triangle")
    clamped = mesh.cells[lines].data[mesh.cell_data[LEADING_EDGE][lines] == 1]
    return planar_mesh(mesh.points, triangles, clamped.astype(np.int64), source="gmsh mesh of the planform")


#: Family -> (required parameters, parameters that may replace one: ``aspect_ratio`` for a chord).
FAMILIES: dict[str, tuple[str, ...]] = {
    "rectangle": ("span", "chord|aspect_ratio"),
    "tapered": ("span", "chord|aspect_ratio", "taper"),
    "ellington": ("span", "aspect_ratio", "r2"),
}
_FIELDS = ("span", "chord", "aspect_ratio", "r2", "taper")


@dataclass(frozen=True)
class ParametricPlanform:
    """A planform of one family by its parameters (SI units), validated on construction.

    family : ``"rectangle"`` (span, chord), ``"tapered"`` (span, chord = the root chord, taper)
        or ``"ellington"`` (span, aspect_ratio, r2). For a rectangle or a tapered wing,
        ``aspect_ratio`` (one wing's span / mean chord) may be given instead of ``chord``.
    A parameter the family does not take must be None.
    """

    family: FamilyName
    span: float
    chord: float | None = None          #: chord (rectangle) or root chord (tapered) [m]
    aspect_ratio: float | None = None   #: one wing's span / mean chord = span² / area [-]
    r2: float | None = None             #: nondimensional second-moment radius [-] (ellington)
    taper: float | None = None          #: tip chord / root chord [-] (tapered)

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"unknown planform family {self.family!r}; known: {', '.join(FAMILIES)}")
        takes = {n for spec in FAMILIES[self.family] for n in spec.split("|")}
        extra = [n for n in _FIELDS if n not in takes and getattr(self, n) is not None]
        if extra:
            raise ValueError(f"planform {self.family!r} takes no {', '.join(extra)} (it takes "
                             f"{', '.join(FAMILIES[self.family]).replace('|', ' or ')})")
        for spec in FAMILIES[self.family]:
            given = [n for n in spec.split("|") if getattr(self, n) is not None]
            if len(given) != 1:
                what = " or ".join(spec.split("|"))
                raise ValueError(f"planform {self.family!r} needs {'one of ' if '|' in spec else ''}{what}"
                                 f"{', not both' if len(given) > 1 else ''}")
        _length("span", self.span)
        if self.chord is not None:
            _length("chord", self.chord)
        if self.aspect_ratio is not None:
            _aspect_ratio(self.aspect_ratio)
        if self.family == "tapered":
            _taper(self.taper)
        if self.family == "ellington":
            _r2(self.r2)
        # the ellington outline's r2 solve depends on r2 alone (the chord scale and the sweep, in
        # mean chords, leave the y-moments' shape unchanged): the checks above are all it needs

    @property
    def mean_chord(self) -> float:
        """Mean chord = area / span [m], from the parameters (no outline is built)."""
        if self.aspect_ratio is not None:
            return self.span / self.aspect_ratio
        return self.chord if self.family == "rectangle" else self.chord * (1.0 + self.taper) / 2.0

    @property
    def area(self) -> float:
        """Planform area of the wing [m²], from the parameters."""
        return self.span * self.mean_chord

    def to_dict(self) -> dict:
        return {"family": self.family, **{n: getattr(self, n) for n in _FIELDS if getattr(self, n) is not None}}

    def outline(self) -> Outline:
        """The planform's outline [m] (computed once)."""
        cached = self.__dict__.get("_outline")
        if cached is None:
            cached = self._build()
            object.__setattr__(self, "_outline", cached)
        return cached

    def _build(self) -> Outline:
        if self.family == "ellington":
            return ellington(self.span, self.aspect_ratio, self.r2)
        if self.chord is not None:
            chord = self.chord
        else:  # mean chord = span / aspect ratio
            chord = self.mean_chord if self.family == "rectangle" else 2.0 * self.mean_chord / (1.0 + self.taper)
        if self.family == "rectangle":
            return rectangle(self.span, chord)
        return tapered(self.span, chord, self.taper)
