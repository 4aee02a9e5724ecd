"""The 3D ring-vortex UVLM (experimental) on the paper's wings, beside the strip UVLM and DBET.

    python scripts/uvlm3d_validation.py            # markdown tables on stdout (VALIDATION.md)

1. Rigid wing in hover (Table I): sensitivity to the panels, the steps per wingbeat and the free
   wake's core radius (peak normal force, mean lift, the largest step-to-step second difference).
2. The flexible, medium and stiff wings coupled to their two modes, 6 wingbeats from rest: tip
   deflection, peak F_x, F_y, F_z, mean lift and power for DBET, the strip UVLM and the 3D UVLM.
"""

from __future__ import annotations

import logging

import numpy as np

from flapwing import meshes, modal
from flapwing.rom.blade_element import DBETParameters
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.uvlm2d import UVLMParameters
from flapwing.rom.uvlm3d import UVLM3DParameters

WINGS = {"flexible": 7.3e7, "medium": 1.365e8, "stiff": 2.4e8, "rigid": 7.3e11}


def wing(E):
    return modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(E, 235.5, 0.17e-3), 2)


def hover_sensitivity(fast: bool = False) -> list[dict]:
    rigid = wing(WINGS["rigid"])
    rows = []
    cases = [(20, 10, 72, 0.2), (10, 20, 72, 0.2), (20, 10, 144, 0.2), (20, 10, 72, 0.1), (20, 10, 72, 0.3)]
    for nc, ns, n, rc in cases[:2] if fast else cases:
        r = fly(rigid, Kinematics.harmonic(), UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, core_radius=rc),
                settings=FlightSettings(steps_per_wingbeat=n, wingbeats=3))
        fz = r.force_wing[:, 2]
        rows.append({"chordwise": nc, "spanwise": ns, "steps": n, "core": rc, "peak_fz_mn": 1e3 * np.abs(fz).max(),
                     "mean_lift_mn": 1e3 * r.summary()["mean_lift_n"],
                     "max_second_difference_mn": 1e3 * np.abs(fz[2:] - 2 * fz[1:-1] + fz[:-2]).max()})
    return rows


def coupled_wings(fast: bool = False) -> list[dict]:
    rows = []
    # the 3D wake truncated to two wingbeats (144 rows): flights to a steady state run 7 or more
    # wingbeats, and the whole wake's cost grows as the square of its length
    models = {"dbet": DBETParameters(), "uvlm (strip)": UVLMParameters(),
              "uvlm3d": UVLM3DParameters(chordwise_panels=20, spanwise_panels=10, wake_length=144)}
    for name in (["flexible"] if fast else ["flexible", "medium", "stiff"]):
        m = wing(WINGS[name])
        for label, params in models.items():
            r = fly(m, Kinematics.harmonic(), params, settings=FlightSettings(wingbeats=6))
            s = r.summary()
            rows.append({"wing": name, "model": label, "tip_mm": 1e3 * s["tip_te_peak_deflection_m"],
                         "peak_f_mn": [1e3 * v for v in s["peak_wing_force_n"]], "mean_lift_mn": 1e3 * s["mean_lift_n"],
                         "power_mw": 1e3 * s["mean_power_w"], "wingbeats": s["wingbeats_run"]})
    return rows


def main(fast: bool = False) -> dict:
    logging.getLogger("flapwing.rom.uvlm3d").setLevel(logging.ERROR)
    return {"hover": hover_sensitivity(fast), "coupled": coupled_wings(fast)}


def tables(r: dict) -> str:
    out = ["| chordwise x spanwise | steps | core [c̄] | peak F_z [mN] | mean lift [mN] | max step-to-step 2nd difference of F_z [mN] |",
           "|---|---|---|---|---|---|"]
    for h in r["hover"]:
        out.append(f"| {h['chordwise']} x {h['spanwise']} | {h['steps']} | {h['core']:g} | {h['peak_fz_mn']:.2f} | "
                   f"{h['mean_lift_mn']:.3f} | {h['max_second_difference_mn']:.3f} |")
    out += ["", "| wing | model | tip TE deflection [mm] | peak F_x, F_y, F_z [mN] | mean lift [mN] | mean power [mW] | wingbeats |",
            "|---|---|---|---|---|---|---|"]
    for c in r["coupled"]:
        f = ", ".join(f"{v:.2f}" for v in c["peak_f_mn"])
        out.append(f"| {c['wing']} | {c['model']} | {c['tip_mm']:.2f} | {f} | {c['mean_lift_mn']:.3f} | "
                   f"{c['power_mw']:.3f} | {c['wingbeats']} |")
    return "\n".join(out)


if __name__ == "__main__":
    print(tables(main()))
