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

The construction steps (function :func:`insect_outline`, built by
:func:`flapwing.modal.planforms.ellington_construction`, which the parametric
``ellington`` planform family of sweeps and ``flapwing mesh ellington`` shares):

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

from flapwing.modal.meshing import mesh_planform, mesh_rectangle
from flapwing.modal.outline import Outline
from flapwing.modal.outline_io import write_outline
from flapwing.modal.planforms import ELLINGTON_R1_R2, beta_exponents, ellington_construction, polygon_r2

__all__ = ["ELLINGTON_R1_R2", "INSECTS", "InsectWing", "RECTANGLE", "beta_exponents", "generate", "insect_outline",
           "polygon_r2"]  # the beta-model helpers live in flapwing.modal.planforms, re-exported here

logger = logging.getLogger(__name__)

HERE = Path(__file__).resolve().parent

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
    outline, built = ellington_construction(
        wing.length, wing.mean_chord, wing.area, wing.r2, wing.root_offset, wing.sweep, wing.sweep_start,
        wing.n_vertices,
    )
    info = {
        **asdict(wing),
        "mean_chord": wing.mean_chord,
        "area": built["area"],
        "element_size": wing.element_size,
        **{k: built[k] for k in ("model_r2", "model_r1", "beta_p", "beta_q", "achieved_r2", "root_chord")},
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
