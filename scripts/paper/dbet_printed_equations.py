"""Does the paper's lift trend come from its printed Eqs. 20-21?  DBET with both force resolutions.

The paper finds less mean lift (-F_X) for more flexible wings in all its models (Sec. IV, Fig. 12);
our DBET, with lift ⟂ U and drag ∥ U resolved geometrically, gives slightly more. This flies the
paper's flexible, medium and stiff wings (E = 7.3e7, 1.365e8, 2.4e8 Pa; f1 = 40, 55, 73 Hz) and a
rigid one (E = 7.3e13 Pa, 10⁶ times the flexible: deflections ~1e-6 of it) with
``DBETParameters(force_resolution="geometric")`` (the default) and ``"printed"`` (Eqs. 20-21 as
printed, :mod:`rom.blade_element`), shipped 5 x 2 cm mesh, 2 modes, ζ = 5 %, Table I kinematics,
Table II DBET, to a periodic steady state; and, with ``--sweep``, the 40 mg wing at first
frequencies 30-100 Hz (E scaled as f1², as the sweeps' f1_hz). Prints a table of tip deflection,
peak normal force |F_z| (wing frame), mean lift and mean power, and writes it as JSON with -o.
Also, one way (not coupled), the mean lift of a third reading: the printed magnitudes with the
normal force turned to follow the flow (:func:`signed_printed_lift`).

    python scripts/paper/dbet_printed_equations.py [--sweep] [-o dbet-printed.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

WINGS = {"flexible": 7.3e7, "medium": 1.365e8, "stiff": 2.4e8, "rigid": 7.3e13}
RESOLUTIONS = ("geometric", "printed")
SWEEP_F1_HZ = (30.0, 35.0, 40.0, 47.5, 55.0, 64.0, 73.0, 85.0, 100.0)


def _row(result) -> dict:
    s = result.summary()
    return {"tip_te_mm": 1e3 * s["tip_te_peak_deflection_m"], "peak_fz_mn": 1e3 * s["peak_wing_force_n"][2],
            "peak_fx_mn": 1e3 * s["peak_wing_force_n"][0], "mean_lift_mn": 1e3 * s["mean_lift_n"],
            "mean_power_mw": 1e3 * s["mean_power_w"], "wingbeats": s["wingbeats_run"],
            "summary_force_resolution": s.get("force_resolution"),
            "fz_range_mn": [1e3 * float(result.force_wing[:, 2].min()), 1e3 * float(result.force_wing[:, 2].max())]}


def signed_printed_lift(model, kin, result) -> float:
    """Mean lift -F_X [N] of a third reading, one way: Eqs. 20-21's magnitudes with the normal force
    turned to follow the flow (F_N → sign(U·n) |F_N|, which the printed F_N, even in A, never does),
    evaluated post hoc on ``result``'s deformation (a geometric flight; not coupled)."""
    import numpy as np

    from flapwing.rom.blade_element import DBETParameters, blade_geometry, dbet_forces

    geom = blade_geometry(model, DBETParameters.n_blades, result.q.shape[1])
    args = (result.omega_wing, result.q, result.dq)
    printed = dbet_forces(geom, DBETParameters(force_resolution="printed"), *args)[..., [0, 2]]
    geometric = dbet_forces(geom, DBETParameters(), *args)[..., [0, 2]]
    theta = np.arctan(result.q @ geom.dphi_dx_tqc.T)  # the default θ (slope at 3/4 chord)
    n = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
    f_n = np.einsum("tbi,tbi->tb", printed, n)
    turned = printed + ((np.sign(np.einsum("tbi,tbi->tb", geometric, n)) * np.abs(f_n) - f_n)[..., None] * n)
    wing = np.zeros((len(result.time), 3))
    wing[:, [0, 2]] = turned.sum(axis=1)
    inertial = np.einsum("tij,tj->ti", kin.rotation(result.time), wing)
    return float(-inertial[:, 0].mean())


def main(sweep: bool = False) -> dict:
    from flapwing import meshes, modal
    from flapwing.rom.blade_element import DBETParameters
    from flapwing.rom.flight import fly
    from flapwing.rom.kinematics import Kinematics

    mesh = modal.read_mesh(meshes.path())
    kin = Kinematics.harmonic()
    material = lambda E: modal.PlateMaterial(E, 235.5, 0.17e-3)
    models = {name: modal.plate_modes(mesh, material(E), 2) for name, E in WINGS.items()}
    out: dict = {"wings": {}, "f1_hz": {}}

    def both(m) -> dict:
        rows = {}
        for res in RESOLUTIONS:
            r = fly(m, kin, DBETParameters(force_resolution=res))
            rows[res] = _row(r)
            if res == "geometric":
                rows["signed_printed_one_way_lift_mn"] = 1e3 * signed_printed_lift(m, kin, r)
        return rows

    for name, m in models.items():
        out["wings"][name] = {"f1_hz": float(m.frequencies_hz[0]), **both(m)}
    if sweep:
        f_flex = float(models["flexible"].frequencies_hz[0])
        for f1 in SWEEP_F1_HZ:
            m = modal.plate_modes(mesh, material(WINGS["flexible"] * (f1 / f_flex) ** 2), 2)
            out["f1_hz"][f"{f1:g}"] = both(m)
    return out


def _print(r: dict) -> None:
    head = (f"{'':10s} {'f1':>6s} {'resolution':10s} {'tip TE':>7s} {'|Fz|':>6s} {'|Fx|':>6s} {'lift':>7s} "
            f"{'power':>6s} {'beats':>5s} {'Fz range':>13s}\n"
            f"{'':10s} {'[Hz]':>6s} {'':10s} {'[mm]':>7s} {'[mN]':>6s} {'[mN]':>6s} {'[mN]':>7s} {'[mW]':>6s}")
    print(head)
    rows = [(n, w["f1_hz"], w) for n, w in r["wings"].items()]
    rows += [(f"f1={k}", float(k), w) for k, w in r["f1_hz"].items()]
    for name, f1, w in rows:
        for res in RESOLUTIONS:
            s = w[res]
            print(f"{name:10s} {f1:6.1f} {res:10s} {s['tip_te_mm']:7.3f} {s['peak_fz_mn']:6.2f} "
                  f"{s['peak_fx_mn']:6.2f} {s['mean_lift_mn']:7.4f} {s['mean_power_mw']:6.3f} {s['wingbeats']:5d} "
                  f"{s['fz_range_mn'][0]:6.2f},{s['fz_range_mn'][1]:5.2f}")
        signed = w["signed_printed_one_way_lift_mn"]
        print(f"{name:10s} {f1:6.1f} {'signed*':10s} {'':7s} {'':6s} {'':6s} {signed:7.4f}")
    print("* printed magnitudes, F_N following the flow, one way on the geometric flight's deformation")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", action="store_true", help="also the 40 mg wing at f1 = 30-100 Hz")
    ap.add_argument("-o", "--output", help="write the numbers as JSON")
    a = ap.parse_args()
    res = main(a.sweep)
    _print(res)
    if a.output:
        Path(a.output).write_text(json.dumps(res, indent=2))
