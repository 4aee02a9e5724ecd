"""Validation numbers of the vein beams on the Argyris plate (VALIDATION.md, "Veins").

``python scripts/validation/vein_validation.py`` (about 30 s on one core, from any folder). The
independent models (Ritz, composite beam, constrained plate) are those of ``tests/test_veins_fe.py``,
which checks the same numbers with tolerances; this script prints them in full.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

from flapwing import modal
from flapwing.modal.vein_lines import VeinLine
from flapwing.modal.veins import BeamSection, Vein


def _tests():
    path = Path(__file__).resolve().parents[2] / "tests" / "test_veins_fe.py"
    spec = importlib.util.spec_from_file_location("test_veins_fe", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> dict:
    t = _tests()
    out: dict = {}
    # 1. tapered EI, GJ, m on the free trailing edge: FE on nested meshes against Ritz
    ritz = t.ritz_hz(t.CHORD, t.SPAN, [t.trailing_edge_line(t.STRONG)])
    ritz_plain = t.ritz_hz(t.CHORD, t.SPAN)
    fe = {n: modal.plate_modes(modal.structured_rectangle(t.SPAN, t.CHORD, n, int(2.5 * n)), t.PAPER, 6,
                               veins=[Vein(t.TRAILING_EDGE, t.STRONG)]).frequencies_hz for n in (2, 4, 8, 16)}
    plain8 = modal.plate_modes(modal.structured_rectangle(t.SPAN, t.CHORD, 8, 20), t.PAPER, 6).frequencies_hz
    err = np.array([np.abs(fe[n] / fe[16] - 1).max() for n in (2, 4, 8)])
    out["trailing_edge"] = {
        "ritz_hz": ritz.tolist(), "ritz_plain_hz": ritz_plain.tolist(), "fe_8x20_hz": fe[8].tolist(),
        "fe_vs_ritz": (fe[8] / ritz - 1).tolist(),
        "shift_fe_vs_ritz": ((fe[8] - plain8) / (ritz - ritz_plain) - 1).tolist(),
        "convergence_max_error_vs_16x40": {"2x5": err[0], "4x10": err[1], "8x20": err[2]},
        "convergence_rate": float(np.polyfit(np.log([1.0, 0.5, 0.25]), np.log(err), 1)[0]),
    }
    # 2. torsion only
    gj = BeamSection(0.0, 1e-6, 0.0)
    f_gj = modal.plate_modes(modal.structured_rectangle(t.SPAN, t.CHORD, 8, 20), t.PAPER, 4,
                             veins=[Vein(t.TRAILING_EDGE, gj)]).frequencies_hz
    r_gj = t.ritz_hz(t.CHORD, t.SPAN, [t.trailing_edge_line(gj)], n_modes=4)
    out["torsion_only"] = {"GJ": 1e-6, "fe_hz": f_gj.tolist(), "fe_vs_ritz": (f_gj / r_gj - 1).tolist(),
                           "ritz_shift": (r_gj / ritz_plain[:4] - 1).tolist()}
    # 3. narrow strip = composite beam (nu = 0)
    length, rigidity = 0.05, t.E * t.H**3 / 12
    material = modal.PlateMaterial(youngs_modulus=t.E, density=t.RHO, thickness=t.H, poisson_ratio=0.0)
    beta = np.array([1.8751040687, 4.6940911330])
    strip = {}
    for ratio in (0.1, 0.05):
        width = ratio * length
        section = BeamSection(rigidity * width, 0.0, 0.25 * t.RHO * t.H * width)
        veins = [Vein(VeinLine("a", [[0, 0], [length, 0]]), section),
                 Vein(VeinLine("b", [[0, width], [length, width]]), section)]
        f = modal.plate_modes(modal.structured_rectangle(width, length, 20, 2), material, 2, veins=veins).frequencies_hz
        beam = beta**2 / (2 * np.pi * length**2) * np.sqrt(3 * rigidity / (1.5 * t.RHO * t.H))
        strip[f"b/L={ratio}"] = {"fe_hz": f.tolist(), "beam_hz": beam.tolist(), "deviation": (f / beam - 1).tolist()}
    out["composite_beam"] = strip
    # 4. a very stiff vein across the span: the rigid line; 5. rotary inertia of an insect tube
    out["rigid_line"] = t.rigid_line_study()
    out["rotary_inertia"] = t.rotary_inertia_study()
    # 6. vanishing vein, and a vein on the clamped leading edge
    mesh = modal.structured_rectangle(t.SPAN, t.CHORD, 4, 10)
    plain = modal.plate_modes(mesh, t.PAPER, 6).frequencies_hz
    tiny = modal.plate_modes(mesh, t.PAPER, 6, veins=[Vein(t.TRAILING_EDGE, BeamSection(1e-30, 1e-30, 1e-30))])
    clamped = modal.plate_modes(mesh, t.PAPER, 6, veins=[Vein(t.LEADING_EDGE, t.TUBE)])
    out["invariance"] = {"vanishing_vein": float(np.abs(tiny.frequencies_hz / plain - 1).max()),
                         "leading_edge_vein": float(np.abs(clamped.frequencies_hz / plain - 1).max())}
    out["interior_vein_convergence"] = interior_vein_convergence(t)
    return out


def interior_vein_convergence(t, ns=(2, 4, 8, 16, 32)) -> dict:
    """Why veined wings converge at first order: a vein along mid-chord (EI 2e-5 N m², m 1e-3 kg/m)
    from the root to the tip ("through") or to mid-span ("ends inside"), with and without torsional
    stiffness GJ (1e-5 N m²), on nested n x 2n meshes against the finest: the largest relative error
    of the six frequencies and of f1 per mesh, and the observed orders between successive meshes.
    A torsion-stiff vein inside the plate puts a jump of w_nn across its line (its torsion moment
    balances the jump of the plate's bending moment M_n), which the Argyris element, C² at its
    vertices, cannot represent; a vein's end inside the membrane concentrates the stress."""
    out = {}
    for name, end in (("through", t.SPAN), ("ends inside", 0.5 * t.SPAN)):
        for gj in (0.0, 1e-5):
            vein = Vein(VeinLine("v", [[0.5 * t.CHORD, 0.0], [0.5 * t.CHORD, end]]), BeamSection(2e-5, gj, 1e-3))
            f = {n: modal.plate_modes(modal.structured_rectangle(t.SPAN, t.CHORD, n, 2 * n), t.PAPER, 6,
                                      veins=[vein]).frequencies_hz for n in ns}
            err = np.array([np.abs(f[n] / f[ns[-1]] - 1).max() for n in ns[:-1]])
            err1 = np.array([abs(f[n][0] / f[ns[-1]][0] - 1) for n in ns[:-1]])
            out[f"{name}, GJ = {gj:g}"] = {
                "finest_hz": f[ns[-1]].tolist(), "meshes": [f"{n} x {2 * n}" for n in ns[:-1]],
                "max_error": err.tolist(), "max_error_orders": np.log2(err[:-1] / err[1:]).tolist(),
                "f1_error": err1.tolist(), "f1_orders": np.log2(err1[:-1] / err1[1:]).tolist()}
    return out


if __name__ == "__main__":
    print(json.dumps(main(), indent=2))
