"""The 3D ring-vortex UVLM (experimental) on the paper's wings, beside the strip UVLM and DBET.

    python scripts/validation/uvlm3d_validation.py            # markdown tables on stdout (VALIDATION.md)

1. Rigid wing in hover (Table I), 3 wingbeats from rest, the third reported: convergence in the
   steps per wingbeat, the panels and the wake length, and the free wake's core radius (peak
   normal force, mean lift, the largest step-to-step second difference of F_z in it); and the
   mean lift of each of the three wingbeats of the rectangle's lattice (``wingbeat_means``).
2. The flexible, medium and stiff wings coupled to their two modes, 6 wingbeats from rest: tip
   deflection, peak F_x, F_y, F_z, mean lift and power for DBET, the strip UVLM and the 3D UVLM
   (the whole wake); and the 3D UVLM with the wake truncated to half a wingbeat, flown to a
   periodic state (``coupled_periodic``), the rigid wing with it.
3. Why the whole-wake flights are not smooth (``wake_chaos``, ``realisations``): a 1e-10 m
   perturbation of the rigid wing's wake grows by orders of magnitude per wingbeat, and the stiff
   wing's sixth-wingbeat roughness changes by orders of magnitude between flights that differ
   only by round-off (Young's modulus x (1 + k 1e-12)); with wake cores growing with age
   (``coupled_aged``, ``wake_viscosity``) the whole wake's loads are smooth.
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


def hover_case(rigid, nc: int, ns: int, n: int, rc: float = 0.2, wake_length: int | None = None) -> dict:
    r = fly(rigid, Kinematics.harmonic(), UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, core_radius=rc,
                                                           wake_length=wake_length),
            settings=FlightSettings(steps_per_wingbeat=n, wingbeats=3))
    fz = r.force_wing[:, 2]
    return {"chordwise": nc, "spanwise": ns, "steps": n, "core": rc, "wake": wake_length or "all",
            "peak_fz_mn": 1e3 * np.abs(fz).max(), "mean_lift_mn": 1e3 * r.summary()["mean_lift_n"],
            "max_second_difference_mn": 1e3 * np.abs(fz[2:] - 2 * fz[1:-1] + fz[:-2]).max()}


def hover_sensitivity(fast: bool = False) -> list[dict]:
    """Rigid wing in hover, third wingbeat from rest: time step (72, 144, 288), panels (10 x 5,
    20 x 10, 30 x 15), wake length (36, 72 rows, all) and core radius (0.1, 0.3)."""
    rigid = wing(WINGS["rigid"])
    cases = [(20, 10, 72, 0.2, None), (20, 10, 144, 0.2, None), (20, 10, 288, 0.2, None),
             (10, 5, 72, 0.2, None), (30, 15, 72, 0.2, None),
             (20, 10, 72, 0.2, 36), (20, 10, 72, 0.2, 72),
             (20, 10, 72, 0.1, None), (20, 10, 72, 0.3, None)]
    return [hover_case(rigid, *c) for c in (cases[:1] if fast else cases)]


def wingbeat_means(nc: int = 20, ns: int = 10, steps=(72, 144, 288), wingbeats: int = 3) -> list[dict]:
    """The paper's rigid rectangle in hover driven by the prescribed Table I motion
    (:func:`simulate_wing`): mean lift and peak |F_z| of each wingbeat from rest [mN]."""
    from flapwing.rom.uvlm3d import planform_lattice, simulate_wing

    kin = Kinematics.harmonic()
    lat = planform_lattice(np.linspace(0.0, 0.05, ns + 1), np.zeros(ns + 1), np.full(ns + 1, 0.02), nc)
    rows = []
    for n in steps:
        t = np.arange(n * wingbeats) * kin.period / n
        rot = kin.rotation(t)
        h = simulate_wing(lat, kin.period / n, n * wingbeats, rotation=rot, omega=kin.evaluate(t).angular_velocity,
                          params=UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns))
        lift = -np.einsum("tij,tj->ti", rot, h.force)[:, 0].reshape(wingbeats, n)
        fz = np.abs(h.force[:, 2]).reshape(wingbeats, n)
        rows.append({"chordwise": nc, "spanwise": ns, "steps": n, "mean_lift_mn": (1e3 * lift.mean(axis=1)).tolist(),
                     "peak_fz_mn": (1e3 * fz.max(axis=1)).tolist()})
    return rows


def _coupled_row(name: str, label: str, r) -> dict:
    s = r.summary()
    fz = r.force_wing[:, 2]
    return {"wing": name, "model": label, "tip_mm": 1e3 * s["tip_te_peak_deflection_m"],
            "root_mm": 1e3 * s["root_te_peak_deflection_m"],
            "second_difference_mn": 1e3 * np.abs(fz[2:] - 2 * fz[1:-1] + fz[:-2]).max(),
            "peak_f_mn": [1e3 * v for v in s["peak_wing_force_n"]], "mean_lift_mn": 1e3 * s["mean_lift_n"],
            "power_mw": 1e3 * s["mean_power_w"], "wingbeats": s["wingbeats_run"], "converged": s["converged"]}


PERIODIC_WAKE_ROWS = 36  #: half a wingbeat at 72 steps: the coupled flights then become periodic


def coupled_periodic(fast: bool = False, wake_length: int = PERIODIC_WAKE_ROWS) -> list[dict]:
    """The 3D UVLM (20 x 10, 72 steps) with the newest ``wake_length`` wake rows kept, flown to a
    periodic state (change of q per wingbeat below 1e-5): flexible, medium, stiff and rigid."""
    params = UVLM3DParameters(chordwise_panels=20, spanwise_panels=10, wake_length=wake_length)
    rows = []
    for name in (["stiff"] if fast else ["flexible", "medium", "stiff", "rigid"]):
        r = fly(wing(WINGS[name]), Kinematics.harmonic(), params,
                settings=FlightSettings(steps_per_wingbeat=72, tolerance=1e-5, max_wingbeats=40))
        rows.append(_coupled_row(name, f"uvlm3d, {wake_length} wake rows, periodic", r))
    return rows


def coupled_convergence(name: str = "flexible", lattices=((10, 5), (20, 10), (30, 15)), steps=(72, 144)) -> list[dict]:
    """One coupled wing (half a wingbeat of wake, periodic) under refinement: the lattices at 72
    steps per wingbeat, and the 20 x 10 lattice at each of ``steps``, its wake half a wingbeat long
    at every step (36 rows at 72, 72 at 144)."""
    model = wing(WINGS[name])
    cases = [(nc, ns, 72) for nc, ns in lattices] + [(20, 10, n) for n in steps if n != 72]
    rows = []
    for nc, ns, n in cases:
        params = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, wake_length=n // 2)
        r = fly(model, Kinematics.harmonic(), params,
                settings=FlightSettings(steps_per_wingbeat=n, tolerance=1e-5, max_wingbeats=40))
        rows.append({**_coupled_row(name, f"uvlm3d {nc} x {ns}, {n} steps, {n // 2} wake rows", r),
                     "chordwise": nc, "spanwise": ns, "steps": n})
    return rows


AGED_WAKE_VISCOSITY = 6e-5  #: ν_w [m²/s] of the aged-core flights (4 times the air's kinematic viscosity)


def coupled_aged(fast: bool = False, wake_viscosity: float = AGED_WAKE_VISCOSITY) -> list[dict]:
    """The 3D UVLM (20 x 10, 72 steps, the whole wake) with wake cores growing with age
    (``wake_viscosity``), 6 wingbeats from rest: flexible, medium, stiff and rigid."""
    params = UVLM3DParameters(chordwise_panels=20, spanwise_panels=10, wake_viscosity=wake_viscosity)
    return [_coupled_row(name, f"uvlm3d, whole wake, ν_w = {wake_viscosity:g}, 6 wingbeats",
                         fly(wing(WINGS[name]), Kinematics.harmonic(), params,
                             settings=FlightSettings(steps_per_wingbeat=72, wingbeats=6)))
            for name in (["stiff"] if fast else ["flexible", "medium", "stiff", "rigid"])]


def realisations(name: str = "stiff", n: int = 4, wingbeats: int = 6, wake_viscosity: float = 0.0) -> list[dict]:
    """The whole-wake flight of one wing repeated with Young's modulus x (1 + k 1e-12), k = 0..n-1
    (round-off-sized changes): the last wingbeat's largest step-to-step second difference of F_z,
    peak F_z and mean lift of each."""
    rows = []
    for k in range(n):
        m = wing(WINGS[name] * (1.0 + 1e-12 * k))
        r = fly(m, Kinematics.harmonic(), UVLM3DParameters(chordwise_panels=20, spanwise_panels=10,
                                                           wake_viscosity=wake_viscosity),
                settings=FlightSettings(steps_per_wingbeat=72, wingbeats=wingbeats))
        rows.append({"wing": name, "k": k, "wake_viscosity": wake_viscosity, **_coupled_row(name, "uvlm3d", r)})
    return rows


def wake_chaos(nc: int = 20, ns: int = 10, n: int = 72, wingbeats: int = 6, size: float = 1e-10) -> list[float]:
    """The rigid rectangle in hover (``simulate_wing``, whole free wake) twice, the second with every
    wake corner moved by ``size`` [m] (random, seed 0) at the end of the first wingbeat: the largest
    |ΔF_z| [N] in each later wingbeat (its growth is the wake's sensitivity)."""
    from flapwing.rom.uvlm3d import planform_lattice, simulate_wing

    kin = Kinematics.harmonic()
    lat = planform_lattice(np.linspace(0.0, 0.05, ns + 1), np.zeros(ns + 1), np.full(ns + 1, 0.02), nc)
    t = np.arange(n * wingbeats) * kin.period / n
    noise = np.random.default_rng(0)

    def kick(k, st):
        if k == n - 1:
            st.wake[:] += size * noise.standard_normal(st.wake.shape)

    runs = [simulate_wing(lat, kin.period / n, n * wingbeats, rotation=kin.rotation(t),
                          omega=kin.evaluate(t).angular_velocity,
                          params=UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns), callback=cb).force[:, 2]
            for cb in (None, kick)]
    diff = np.abs(runs[1] - runs[0]).reshape(wingbeats, n).max(axis=1)
    return diff[1:].tolist()


def coupled_wings(fast: bool = False) -> list[dict]:
    rows = []
    # the whole 3D wake: in hover the old wake stays near the wing, and dropping its oldest rings
    # (``wake_length``) changes the wing's loads abruptly (a step-to-step second difference of F_z of
    # 1.4-2.6 mN with 72 rows kept, the hover table); six wingbeats cost about 5 s per wing
    models = {"dbet": DBETParameters(), "uvlm (strip)": UVLMParameters(),
              "uvlm3d": UVLM3DParameters(chordwise_panels=20, spanwise_panels=10)}
    for name in (["flexible"] if fast else ["flexible", "medium", "stiff"]):
        m = wing(WINGS[name])
        for label, params in models.items():
            r = fly(m, Kinematics.harmonic(), params, settings=FlightSettings(wingbeats=6))
            rows.append(_coupled_row(name, label + (", whole wake, 6 wingbeats" if label == "uvlm3d" else ""), r))
    return rows


def main(fast: bool = False) -> dict:
    logging.getLogger("flapwing.rom.uvlm3d").setLevel(logging.ERROR)
    return {"hover": hover_sensitivity(fast), "wingbeats": wingbeat_means(steps=(72,) if fast else (72, 144, 288)),
            "coupled": coupled_wings(fast) + coupled_periodic(fast) + coupled_aged(fast)
            + ([] if fast else coupled_convergence()),
            "realisations": realisations(n=2 if fast else 4) + realisations(n=2 if fast else 3,
                                                                             wake_viscosity=AGED_WAKE_VISCOSITY),
            "chaos": wake_chaos(wingbeats=3 if fast else 6)}


def tables(r: dict) -> str:
    out = ["| chordwise x spanwise | steps | core [c̄] | wake rows | peak F_z [mN] | mean lift [mN] | max step-to-step 2nd difference of F_z [mN] |",
           "|---|---|---|---|---|---|---|"]
    for h in r["hover"]:
        out.append(f"| {h['chordwise']} x {h['spanwise']} | {h['steps']} | {h['core']:g} | {h['wake']} | {h['peak_fz_mn']:.2f} | "
                   f"{h['mean_lift_mn']:.3f} | {h['max_second_difference_mn']:.3f} |")
    out += ["", "| lattice | steps | mean lift, wingbeats 1, 2, 3 [mN] | peak F_z, wingbeats 2, 3 [mN] |", "|---|---|---|---|"]
    for w in r["wingbeats"]:
        lift = ", ".join(f"{v:.3f}" for v in w["mean_lift_mn"])
        peak = ", ".join(f"{v:.2f}" for v in w["peak_fz_mn"][1:])
        out.append(f"| {w['chordwise']} x {w['spanwise']} | {w['steps']} | {lift} | {peak} |")
    out += ["", ("| wing | model | tip, root TE deflection [mm] | peak F_x, F_y, F_z [mN] | mean lift [mN] | "
                 "mean power [mW] | max 2nd difference of F_z [mN] |"), "|---|---|---|---|---|---|---|"]
    for c in r["coupled"]:
        f = ", ".join(f"{v:.2f}" for v in c["peak_f_mn"])
        out.append(f"| {c['wing']} | {c['model']} | {c['tip_mm']:.2f}, {c['root_mm']:.2f} | {f} | {c['mean_lift_mn']:.3f} | "
                   f"{c['power_mw']:.3f} | {c['second_difference_mn']:.3f} |")
    out += ["", ("| wing | ν_w [m²/s] | E x (1 + k 1e-12), k | tip TE deflection [mm] | max 2nd difference of F_z, "
                 "wingbeat 6 [mN] | peak F_z [mN] | mean lift [mN] |"), "|---|---|---|---|---|---|---|"]
    for c in r["realisations"]:
        out.append(f"| {c['wing']} | {c['wake_viscosity']:g} | {c['k']} | {c['tip_mm']:.2f} | {c['second_difference_mn']:.3f} | "
                   f"{c['peak_f_mn'][2]:.2f} | {c['mean_lift_mn']:.3f} |")
    out += ["", "rigid wing, a 1e-10 m wake perturbation after wingbeat 1: largest |ΔF_z| in wingbeats 2.. [N]: "
            + ", ".join(f"{v:.2g}" for v in r["chaos"])]
    return "\n".join(out)


if __name__ == "__main__":
    print(tables(main()))
