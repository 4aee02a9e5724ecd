"""Fly the paper's flexible, medium and stiff wings with DBET or UVLM (Figs. 7-11, Sec. IV).

Modes from the shipped 5 x 2 cm mesh (E = 7.3e7, 1.365e8, 2.4e8 Pa; 2 modes retained, 5 %
damping), Table I kinematics, Table II DBET or UVLM parameters, run to a periodic steady state. Writes
the figures (deflection, wing-frame forces, moments, inertial forces, power, deflection
contours at T/8 intervals) and a table of peak deflections, peak forces, mean lift (-F_X) and
average power. For DBET also the sensitivity to where the deformation angle theta is measured and
to measuring the angle of attack from the x axis (Eq. 19 literally) instead of the deformed chord;
for UVLM the convergence under joint refinement of panels and time step, and a doubled cut-off
(a cut-off much below 0.25 c lets the free wake roll up chaotically: no periodic steady state).

    python scripts/paper/paper_flights.py --model dbet [-o paper-dbet]
    python scripts/paper/paper_flights.py --model uvlm [-o paper-uvlm]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from flapwing import meshes
from flapwing import modal
from flapwing.rom.blade_element import DBETParameters
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.uvlm2d import UVLMParameters

WINGS = {"flexible": 7.3e7, "medium": 1.365e8, "stiff": 2.4e8}


def _variants(model: str) -> dict:
    """The base parameters and the sensitivity variants of each model: {name: (params, settings)}."""
    if model == "dbet":
        return {"dbet": (DBETParameters(), FlightSettings()),
                "theta_chord": (DBETParameters(theta="chord"), FlightSettings()),
                "angle_from_x_axis": (DBETParameters(angle_reference="undeformed"), FlightSettings())}
    return {"uvlm": (UVLMParameters(), FlightSettings()),
            "uvlm_half_resolution": (UVLMParameters(n_panels=10, n_wake=50), FlightSettings(steps_per_wingbeat=100)),
            "uvlm_double_resolution": (UVLMParameters(n_panels=40, n_wake=200),
                                       FlightSettings(steps_per_wingbeat=400)),
            "uvlm_cutoff_0.5c": (UVLMParameters(cutoff=0.5), FlightSettings())}


def main(model: str = "dbet", output: str | None = None, plots: bool = True, variants: bool = True) -> dict:
    if model not in ("dbet", "uvlm"):
        raise ValueError(f"model must be 'dbet' or 'uvlm', got {model!r}")
    mesh = meshes.path()
    mesh = modal.read_mesh(mesh)
    models = {name: modal.plate_modes(mesh, modal.PlateMaterial(E, 235.5, 0.17e-3), 2) for name, E in WINGS.items()}
    kin = Kinematics.harmonic()
    cases = _variants(model)
    base, (params, settings) = next(iter(cases.items()))
    results = {name: fly(m, kin, params, settings=settings) for name, m in models.items()}
    out = {base: {name: r.summary() for name, r in results.items()}}
    for key, (p, st) in list(cases.items())[1:] if variants else []:
        out[key] = {name: fly(m, kin, p, settings=st).summary() for name, m in models.items()}
    if output is not None:
        folder = Path(output)
        folder.mkdir(parents=True, exist_ok=True)
        for name, r in results.items():
            r.save_history(folder / f"history_{name}.csv")
        if plots:
            from flapwing.rom.plots import write_flight_plots

            out["plots"] = write_flight_plots(models, results, folder)
        (folder / "summary.json").write_text(json.dumps(out, indent=2))
    return out


def _print(r: dict) -> None:
    for variant, rows in r.items():
        if variant == "plots":
            continue
        print(f"\n{variant}")
        print(f"{'wing':9s} {'tip TE':>7s} {'root TE':>7s} {'|Fx|':>6s} {'|Fz|':>6s} {'lift':>6s} {'power':>6s} {'beats':>5s}")
        print(" " * 9 + f" {'[mm]':>7s} {'[mm]':>7s} {'[mN]':>6s} {'[mN]':>6s} {'[mN]':>6s} {'[mW]':>6s}")
        for name, s in rows.items():
            print(f"{name:9s} {1e3 * s['tip_te_peak_deflection_m']:7.2f} {1e3 * s['root_te_peak_deflection_m']:7.2f} "
                  f"{1e3 * s['peak_wing_force_n'][0]:6.2f} {1e3 * s['peak_wing_force_n'][2]:6.2f} "
                  f"{1e3 * s['mean_lift_n']:6.3f} {1e3 * s['mean_power_w']:6.3f} {s['wingbeats_run']:5d}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", choices=("dbet", "uvlm"), default="dbet")
    ap.add_argument("-o", "--output", help="output folder (default paper-<model>)")
    a = ap.parse_args()
    _print(main(a.model, a.output or f"paper-{a.model}"))
