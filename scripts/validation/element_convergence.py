"""Element choice: convergence of f1, f2 of the paper's plate for Argyris and Morley triangles.

Nested structured meshes of the 5 x 2 cm plate (n x 2.5 n cells, two triangles each), errors
against the finest Argyris mesh, the observed rate, and the DOF count each needs. Also the
gmsh meshes at element sizes c/2 ... c/10 (what `flapwing mesh` produces), which fixes the
default size.

    python scripts/validation/element_convergence.py
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from flapwing import modal

SPAN, CHORD = 0.05, 0.02
MATERIAL = modal.PlateMaterial(7.3e7, 235.5, 0.17e-3)


def _freqs(mesh, element):
    m = modal.plate_modes(mesh, MATERIAL, 2, element=element)
    return m.frequencies_hz, m.info["n_dofs"], m.info["seconds"]


def main(fast: bool = False) -> dict:
    ref_n = 8 if fast else 16
    ref, _, _ = _freqs(modal.structured_rectangle(SPAN, CHORD, ref_n, int(2.5 * ref_n)), "argyris")
    out = {"reference_hz": ref.tolist(), "reference": f"argyris {ref_n} x {int(2.5 * ref_n)}", "structured": {}}
    levels = {"argyris": [1, 2, 4] if fast else [1, 2, 4, 8], "morley": [2, 4, 8] if fast else [2, 4, 8, 16, 32]}
    for element, ns in levels.items():
        rows = []
        for n in ns:
            f, dofs, sec = _freqs(modal.structured_rectangle(SPAN, CHORD, n, int(2.5 * n)), element)
            rows.append({"n_chord": n, "dofs": dofs, "f1_hz": f[0], "f2_hz": f[1],
                         "err1": abs(f[0] / ref[0] - 1), "err2": abs(f[1] / ref[1] - 1), "seconds": sec})
        h = 1.0 / np.array(ns)
        pick = slice(0, len(ns) - 1) if element == "argyris" and not fast else slice(None)  # finest ~ reference
        rates = [float(np.polyfit(np.log(h[pick]), np.log([r[k] for r in rows][pick]), 1)[0]) for k in ("err1", "err2")]
        out["structured"][element] = {"rows": rows, "rate_f1": rates[0], "rate_f2": rates[1]}
    from flapwing.modal.meshing import mesh_rectangle

    out["gmsh"] = []
    with tempfile.TemporaryDirectory() as tmp:
        for div in (2, 3, 5, 8) if fast else (2, 3, 5, 8, 10):
            path = Path(tmp) / f"p{div}.msh"
            mesh_rectangle(SPAN, CHORD, CHORD / div, path)
            mesh = modal.read_mesh(path)
            f, dofs, sec = _freqs(mesh, "argyris")
            out["gmsh"].append({"size": f"c/{div}", "triangles": mesh.n_triangles, "dofs": dofs,
                                "err1": abs(f[0] / ref[0] - 1), "err2": abs(f[1] / ref[1] - 1), "seconds": sec})
    return out


def _print(r: dict) -> None:
    print(f"reference ({r['reference']}): f1 = {r['reference_hz'][0]:.5f} Hz, f2 = {r['reference_hz'][1]:.5f} Hz")
    for element, d in r["structured"].items():
        print(f"\n{element}: observed rate f1 {d['rate_f1']:.2f}, f2 {d['rate_f2']:.2f} (error ~ h^rate)")
        print(f"{'n':>4s} {'dofs':>7s} {'f1 [Hz]':>10s} {'err1':>9s} {'f2 [Hz]':>10s} {'err2':>9s} {'s':>6s}")
        for row in d["rows"]:
            print(f"{row['n_chord']:4d} {row['dofs']:7d} {row['f1_hz']:10.5f} {row['err1']:9.2e} "
                  f"{row['f2_hz']:10.5f} {row['err2']:9.2e} {row['seconds']:6.3f}")
    print("\ngmsh meshes (argyris):")
    for row in r["gmsh"]:
        print(f"{row['size']:>5s} {row['triangles']:5d} tri {row['dofs']:6d} dofs  err1 {row['err1']:.2e}  "
              f"err2 {row['err2']:.2e}  {row['seconds']:.3f} s")


if __name__ == "__main__":
    res = main(fast="--fast" in sys.argv)
    print(json.dumps(res, indent=2)) if "--json" in sys.argv else _print(res)
