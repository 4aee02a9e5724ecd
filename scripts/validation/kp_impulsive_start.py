"""Katz & Plotkin's own 3D example against rom/uvlm3d/: the impulsively started rectangular wing of
their Program 16.

    python scripts/validation/kp_impulsive_start.py OUT_DIR [--free-wake]

Katz & Plotkin, *Low-Speed Aerodynamics*, 2nd ed., Program 16 "Unsteady rectangular lifting surface
(VLM)" (Joe Katz, 1975), with the inputs as printed: aspect ratio 8 (semi-span 4 chords, its half
wing mirrored), α = 5°, 4 chordwise x 13 spanwise panels per half (uniform), U dt = c/16 (a quarter
panel per step), 160 steps (10 chords of travel), no ground (clearance 10 000 chords), the shed
vortex 0.3 of the step's travel behind the trailing edge, the 5 newest wake rows free, older ones
left where they were shed. Its C_L history is :data:`KP_CL` (the program's printed output, as
transcribed with the program's source in github.com/cibinjoseph/KatzPlotkin, ``p16/p16.log``; the
program's code is not copied here, the numbers are its output).

Ours: the same 4 x 26 lattice of the whole span, flat, the free stream at 5°, ``simulate_wing``, ρ =
U = c = 1; its step k is Program 16's step k + 1 (both solve first with no wake). Ours sheds at
0.25 of the step's travel (``rom.uvlm3d.SHED_FRACTION``) and either keeps its whole wake prescribed
(the default here: nearest to Program 16, whose old rows do not move) or free (``--free-wake``).
The force formula is the same in both (the pressure jump with the panel-mean potential's
derivative, K&P Sec. 13.12; first order in time in Program 16, second order in ours). Writes summary.json
and cl_history.csv; VALIDATION.md quotes them.
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from flapwing.rom.uvlm3d import UVLM3DParameters, planform_lattice, simulate_wing

ASPECT_RATIO, ALPHA, NC, NS, STEPS_PER_CHORD, N_STEPS = 8.0, np.radians(5.0), 4, 26, 16, 160
#: Program 16's printed C_L at its steps 1-12 and every 16th step (its step k: the k-th solve)
KP_CL = {1: 2.1928, 2: 0.3327, 3: 0.3129, 4: 0.3080, 5: 0.3075, 6: 0.3087, 7: 0.3112, 8: 0.3130, 9: 0.3156,
         10: 0.3183, 11: 0.3210, 12: 0.3237, 16: 0.3338, 32: 0.3620, 48: 0.3777, 64: 0.3870, 80: 0.3929,
         96: 0.3967, 112: 0.3993, 128: 0.4011, 144: 0.4024, 160: 0.4034}
#: its normalisation, the lifting-line slope 2π α / (1 + 2/AR): L/L(∞) in its output
KP_CL_INF = 2 * np.pi * ALPHA / (1 + 2 / ASPECT_RATIO)


def ours(free_wake: bool = False, n_steps: int = N_STEPS, core_radius: float = 0.05) -> np.ndarray:
    """Our C_L (n_steps,) on Program 16's case (module docstring); core_radius as a fraction of the
    chord (small: the prescribed wake's legs leave along the tips, as tests/test_uvlm3d.py's steady case)."""
    y = np.linspace(0.0, ASPECT_RATIO, NS + 1)
    lat = planform_lattice(y, np.zeros(NS + 1), np.ones(NS + 1), NC)
    p = UVLM3DParameters(chordwise_panels=NC, spanwise_panels=NS, free_wake=free_wake, air_density=1.0,
                         core_radius=core_radius)
    h = simulate_wing(lat, 1.0 / STEPS_PER_CHORD, n_steps, freestream=(np.cos(ALPHA), 0.0, np.sin(ALPHA)), params=p)
    f = h.force
    lift = f[:, 2] * np.cos(ALPHA) - f[:, 0] * np.sin(ALPHA)
    return lift / (0.5 * ASPECT_RATIO)


def compare(cl: np.ndarray) -> dict:
    """Ours against Program 16 at its printed steps: {step: (ours, K&P, ours / K&P - 1)}."""
    return {k: (float(cl[k - 1]), v, float(cl[k - 1] / v - 1.0)) for k, v in KP_CL.items() if k <= cl.size}


def main(out: str | Path, free_wake: bool = False) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = {"prescribed": ours(False)}
    if free_wake:
        runs["free"] = ours(True, core_radius=0.2)
    res = {name: compare(cl) for name, cl in runs.items()}
    res["kp_cl_inf"] = KP_CL_INF
    with open(out / "cl_history.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["step", "s_chords"] + [f"ours_{n}" for n in runs] + ["katz_plotkin_program16"])
        for k in range(1, N_STEPS + 1):
            w.writerow([k, (k - 1) / STEPS_PER_CHORD] + [f"{runs[n][k - 1]:.6f}" for n in runs] + [KP_CL.get(k, "")])
    (out / "summary.json").write_text(json.dumps(res, indent=2))
    for name in runs:
        print(f"\n{name} wake: step, s [chords], ours, Program 16, ours / Program 16 - 1")
        for k, (a, b, d) in res[name].items():
            print(f"{k:4d} {(k - 1) / STEPS_PER_CHORD:6.3f} {a:8.4f} {b:8.4f} {100 * d:+6.2f} %")
    return res


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out")
    ap.add_argument("--free-wake", action="store_true", help="also fly ours with its free wake (core 0.2 c)")
    a = ap.parse_args()
    main(a.out, free_wake=a.free_wake)
