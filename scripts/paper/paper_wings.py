"""Regenerate the paper's flexible / medium / stiff wings (Table I) from their moduli.

Meshes the 5 x 2 cm plate with gmsh (the shipped default element size, mean chord / 5), computes
the clamped-leading-edge modes for E = 7.3e7, 1.365e8 and 2.4e8 Pa (nu = 0.3), and prints f1, f2
beside the paper's Abaqus values, and the wing mass beside 40.0 mg.

    python scripts/paper/paper_wings.py            # table on stdout
    python scripts/paper/paper_wings.py --json     # the same as JSON
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from flapwing import modal
from flapwing.modal.meshing import mesh_rectangle

SPAN, CHORD, THICKNESS, DENSITY, NU = 0.05, 0.02, 0.17e-3, 235.5, 0.3
ELEMENT_SIZE = CHORD / 5  # the default of `flapwing mesh` (mean chord / 5)
#: Paper, Sec. III and Fig. 6 (Abaqus S4R): f1, f2 [Hz]. The flexible f2 = 52.2 Hz is
#: inconsistent with sqrt(E) scaling of the other two (NOTES.md: it should be about 54.5 Hz).
PAPER = {
    "flexible": {"modulus_pa": 7.3e7, "f1_hz": 40.0, "f2_hz": 52.2},
    "medium": {"modulus_pa": 1.365e8, "f1_hz": 55.0, "f2_hz": 74.6},
    "stiff": {"modulus_pa": 2.4e8, "f1_hz": 73.0, "f2_hz": 99.0},
}
PAPER_MASS_KG = 40.0e-6


def main(n_modes: int = 2) -> dict:
    """Modes of the three wings; returns {wing: {f1_hz, f2_hz, paper values, errors}, mass_kg}."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "plate.msh"
        mesh_rectangle(SPAN, CHORD, ELEMENT_SIZE, path)
        mesh = modal.read_mesh(path)
    results = {"n_triangles": mesh.n_triangles, "element_size_m": ELEMENT_SIZE, "wings": {}}
    for name, ref in PAPER.items():
        material = modal.PlateMaterial(ref["modulus_pa"], DENSITY, THICKNESS, poisson_ratio=NU)
        model = modal.plate_modes(mesh, material, n_modes)
        f1, f2 = model.frequencies_hz[:2]
        results["wings"][name] = {
            **ref, "f1_model_hz": float(f1), "f2_model_hz": float(f2),
            "f1_error": float(f1 / ref["f1_hz"] - 1), "f2_error": float(f2 / ref["f2_hz"] - 1),
        }
        results["mass_kg"] = model.mass
    results["mass_error"] = results["mass_kg"] / PAPER_MASS_KG - 1
    return results


def _table(r: dict) -> str:
    lines = [f"5 x 2 cm plate, {r['n_triangles']} Argyris triangles (size {r['element_size_m'] * 1e3:.1f} mm)",
             f"{'wing':9s} {'E [Pa]':>9s} {'f1':>7s} {'paper':>6s} {'err':>7s} {'f2':>7s} {'paper':>6s} {'err':>7s}"]
    for name, w in r["wings"].items():
        lines.append(f"{name:9s} {w['modulus_pa']:9.3g} {w['f1_model_hz']:7.2f} {w['f1_hz']:6.1f} "
                     f"{100 * w['f1_error']:+6.2f}% {w['f2_model_hz']:7.2f} {w['f2_hz']:6.1f} {100 * w['f2_error']:+6.2f}%")
    lines.append(f"mass {r['mass_kg'] * 1e6:.3f} mg (paper 40.0 mg, {100 * r['mass_error']:+.2f}%)")
    return "\n".join(lines)


if __name__ == "__main__":
    res = main()
    print(json.dumps(res, indent=2) if "--json" in sys.argv else _table(res))
