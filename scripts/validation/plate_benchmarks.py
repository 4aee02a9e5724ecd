"""Closed-form and published plate benchmarks for the modal stage (numbers for VALIDATION.md).

* square cantilever plate (CFFF, nu = 0.3) against Leissa (1973) and Gorman's converged values;
* wide-plate beam limit: lambda_1 -> 1.87510^2 = 3.5160 as span / chord grows.

    python scripts/validation/plate_benchmarks.py
"""

from __future__ import annotations

import json
import sys

import numpy as np

from flapwing import modal

UNIT = modal.PlateMaterial(youngs_modulus=1e9, density=1000.0, thickness=1e-3, poisson_ratio=0.3)
LEISSA = [3.492, 8.525, 21.43, 27.33, 31.11]
BEAM = 1.8751040687**2


def frequency_parameter(span: float, chord: float, n_chord: int, n_modes: int) -> np.ndarray:
    """λ = ω c² sqrt(ρh/D) of the plate clamped along its edge of length ``span``."""
    model = modal.plate_modes(modal.structured_rectangle(span, chord, n_chord, int(round(n_chord * span / chord))),
                              UNIT, n_modes)
    D = UNIT.youngs_modulus * UNIT.thickness**3 / (12 * (1 - UNIT.poisson_ratio**2))
    return model.omega * chord**2 * np.sqrt(UNIT.density * UNIT.thickness / D)


def main(fast: bool = False) -> dict:
    square = {n: frequency_parameter(1.0, 1.0, n, 5).tolist() for n in ((4, 8) if fast else (4, 8, 12))}
    aspects = (2.5, 5.0, 10.0) if fast else (2.5, 5.0, 10.0, 20.0)
    beam = {a: float(frequency_parameter(a, 1.0, 4, 1)[0]) for a in aspects}
    return {"square": square, "leissa": LEISSA, "beam_limit": BEAM, "wide_plate": beam}


if __name__ == "__main__":
    r = main(fast="--fast" in sys.argv)
    if "--json" in sys.argv:
        print(json.dumps(r, indent=2))
    else:
        print("square CFFF plate, lambda_1..5 (Leissa 1973:", r["leissa"], ")")
        for n, lam in r["square"].items():
            print(f"  {n:2d} x {n:2d} cells: " + "  ".join(f"{v:8.4f}" for v in lam))
        print(f"wide plate, lambda_1 (beam limit {r['beam_limit']:.4f}):")
        for a, lam in r["wide_plate"].items():
            print(f"  span/chord {a:5.1f}: {lam:.4f}  deficit {r['beam_limit'] - lam:.4f}  x aspect {a * (r['beam_limit'] - lam):.4f}")
