"""Regenerate the shipped planform files in this folder.

Run from the repository root::

    python -m meshes.generate

It writes ``rectangle_50x20mm.msh``, ``hawkmoth.json``, ``hawkmoth.msh``,
``fruitfly.json`` and ``fruitfly.msh`` (all coordinates in metres, leading edge
in the physical group ``leading_edge``).  The construction is deterministic:
running it again reproduces the same files.

Insect outlines
---------------
The planforms are *models*, not digitised wings.  The chord distribution is
Ellington's (1984, "The aerodynamics of hovering insect flight. II.
Morphological parameters", Phil. Trans. R. Soc. Lond. B 305) beta-distribution
model of the wing-area distribution along the span::

    c(r) ∝ r^(p-1) (1 - r)^(q-1),   r = distance from the wing base / R

with ``p`` and ``q`` set by the first and second moments of area,
``r1 = p / (p + q)`` and ``r2² = p (p + 1) / ((p + q)(p + q + 1))``, and
Ellington's empirical relation between them, ``r2 = 0.929 r1^0.732``.

The construction steps (function :func:`insect_outline`):

1. The beta model is cut at ``r = root_offset`` so the root has a finite
   chord (a short straight root edge at y = 0), and the remaining part is
   mapped onto ``0 <= y <= R`` (``r = root_offset + (1 - root_offset) y / R``).
2. The leading edge is straight on x = 0 from the root to
   ``y = sweep_start * R`` and then sweeps back smoothly (quadratically) by
   ``sweep * mean chord`` at the tip, which rounds the tip; the trailing edge
   is ``x = x_LE(y) + c(y)``.  Since ``q - 1 ≈ 0.5``, the chord vanishes like a
   square root at the tip, i.e. the tip is elliptical.
3. The trailing edge (root to tip) and the curved part of the leading edge
   (tip to ``sweep_start``) are sampled uniformly in arc length (vertices
   lie exactly on the model curves); the polygon has ``n_vertices``
   vertices: the root (0, 0), the root chord end, the tip (largest y) and the
   start of the sweep (0, sweep_start R) among them.
4. The chord is scaled so that the polygon area is exactly
   ``S = R² / (R / mean chord)``.
5. The model's ``r2`` parameter is solved (Brent) so that the *polygon's*
   nondimensional second-moment radius ``sqrt(∫y² dA / (S R²))`` equals the
   target; the published value is thus met by the shipped outline (and mesh)
   despite the root cut.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from flapwing.modal.meshing import mesh_planform, mesh_rectangle
from flapwing.modal.outline import Outline
from flapwing.modal.outline_io import write_outline
from flapwing.modal.polygon import signed_area

logger = logging.getLogger(__name__)

HERE = Path(__file__).resolve().parent

#: Ellington (1984) II: r2 = A * r1**B for insect wings (area moments).
ELLINGTON_R1_R2 = (0.929, 0.732)

#: The default rectangular wing: span [m], chord [m], element size [m].
RECTANGLE = {"name": "rectangle_50x20mm", "span": 0.05, "chord": 0.02, "size": 0.004}


@dataclass(frozen=True)
class InsectWing:
    """Parameters of a model insect wing planform (lengths in metres).

    Attributes
    ----------
    name : str
        File stem in ``meshes/``.
    species : str
        Species the parameters stand for.
    length : float
        Wing length R [m] (root to tip, y direction).
    length_to_mean_chord : float
        R / mean chord; the area is S = R² / this.
    r2 : float
        Target nondimensional radius of the second moment of area.
    root_offset : float
        Fraction of the beta-model span cut off at the root.
    sweep : float
        Leading-edge set-back at the tip, in units of the mean chord.
    sweep_start : float
        Fraction of R where the leading edge starts to sweep back.
    n_vertices : int
        Number of outline vertices.
    size_per_mean_chord : float
        Element size as a fraction of the mean chord.
    notes : str
        Where the numbers come from.
    """

    name: str
    species: str
    length: float
    length_to_mean_chord: float
    r2: float
    root_offset: float
    sweep: float
    sweep_start: float
    n_vertices: int
    size_per_mean_chord: float
    notes: str

    @property
    def mean_chord(self) -> float:
        """Mean chord [m]."""
        return self.length / self.length_to_mean_chord

    @property
    def area(self) -> float:
        """Planform area S [m^2] of one wing."""
        return self.length * self.mean_chord

    @property
    def element_size(self) -> float:
        """Target element size [m]."""
        return self.size_per_mean_chord * self.mean_chord


INSECTS = (
    InsectWing(
        name="hawkmoth",
        species="Manduca sexta (forewing)",
        length=48.5e-3,
        # Ellington's aspect ratio AR = 4 R^2 / S_pair = 5.3 for Manduca, S_pair
        # being the area of the wing pair; for one wing R^2 / S = R / mean chord
        # = AR / 2 = 2.65 (mean chord 18.3 mm).
        length_to_mean_chord=5.3 / 2,
        r2=0.51,
        root_offset=0.02,
        sweep=0.25,
        sweep_start=0.5,
        n_vertices=72,
        size_per_mean_chord=0.2,
        notes=(
            "R = 48.5 mm (within the 48-50 mm reported for Manduca sexta forewings); "
            "the published aspect ratio 5.3 is taken as Ellington's AR = 4R^2/S with S the "
            "area of the wing pair, i.e. R/mean chord = R^2/S_one_wing = 2.65; r2 = 0.51"
        ),
    ),
    InsectWing(
        name="fruitfly",
        species="Drosophila melanogaster",
        length=2.5e-3,
        length_to_mean_chord=3.0,
        r2=0.57,
        root_offset=0.02,
        sweep=0.15,
        sweep_start=0.6,
        n_vertices=72,
        size_per_mean_chord=0.2,
        notes=(
            "R = 2.5 mm, R/mean chord = 3.0 (published 2.9-3.1), "
            "r2 = 0.57 (published 0.55-0.59)"
        ),
    ),
)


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


def _outline_points(wing: InsectWing, model_r2: float) -> np.ndarray:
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


def insect_outline(wing: InsectWing) -> tuple[Outline, dict]:
    """Build the model outline of ``wing`` (see the module docstring).

    Returns
    -------
    outline : Outline
        Counter-clockwise outline [m]; leading edge from the root (0, 0) along
        x = 0 and the swept part to the tip.
    info : dict
        Construction parameters and achieved values (for the JSON metadata).
    """
    model_r2 = brentq(
        lambda r2: polygon_r2(_outline_points(wing, r2)) - wing.r2,
        wing.r2 - 0.08, wing.r2 + 0.08, xtol=1e-12,
    )
    points = _outline_points(wing, model_r2)
    # Leading edge: from the tip (largest y) along the swept part and x = 0 to the root.
    flags = np.zeros(len(points), dtype=bool)
    flags[int(np.argmax(points[:, 1])):] = True
    flags[0] = True
    outline = Outline(points, flags)
    r1, p, q = beta_exponents(model_r2)
    info = {
        **asdict(wing),
        "mean_chord": wing.mean_chord,
        "area": outline.area,
        "element_size": wing.element_size,
        "model_r2": model_r2,
        "model_r1": r1,
        "beta_p": p,
        "beta_q": q,
        "achieved_r2": polygon_r2(outline.points),
        "root_chord": float(points[1, 0]),
    }
    return outline, info


def _source_text(wing: InsectWing, info: dict) -> str:
    return (
        f"Model planform of {wing.species}, not a digitised wing. Chord distribution from "
        "Ellington (1984, Phil. Trans. R. Soc. Lond. B 305, 'The aerodynamics of hovering "
        "insect flight. II. Morphological parameters') beta model c(r) ~ r^(p-1) (1-r)^(q-1) "
        f"with p = {info['beta_p']:.4f}, q = {info['beta_q']:.4f} (from model r2 = "
        f"{info['model_r2']:.4f} and r2 = 0.929 r1^0.732), cut at r = {wing.root_offset} for a "
        f"finite root chord ({info['root_chord'] * 1e3:.2f} mm) and mapped onto 0 <= y <= R. "
        f"Leading edge on x = 0 up to y = {wing.sweep_start} R, then swept back quadratically "
        f"by {wing.sweep} mean chords at the tip; trailing edge x = x_LE(y) + c(y). "
        f"{wing.notes}. Achieved: R = {wing.length * 1e3:g} mm, S = {info['area'] * 1e6:.2f} mm^2, "
        f"mean chord = {wing.mean_chord * 1e3:.3f} mm, r2 = {info['achieved_r2']:.4f}; "
        f"{wing.n_vertices} vertices, sampled uniformly in arc length. Generated by "
        "meshes/generate.py."
    )


def generate(folder: Path = HERE) -> list[Path]:
    """Write all shipped planform files into ``folder``; return their paths."""
    written = []
    rect = folder / f"{RECTANGLE['name']}.msh"
    mesh_rectangle(RECTANGLE["span"], RECTANGLE["chord"], RECTANGLE["size"], rect)
    written.append(rect)
    for wing in INSECTS:
        outline, info = insect_outline(wing)
        written.append(
            write_outline(
                outline, folder / f"{wing.name}.json",
                source=_source_text(wing, info), metadata=info,
            )
        )
        msh = folder / f"{wing.name}.msh"
        mesh_planform(outline, wing.element_size, msh)
        written.append(msh)
    return written


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    for path in generate():
        logger.info("written %s", path)
