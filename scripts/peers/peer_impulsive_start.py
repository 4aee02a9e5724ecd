"""Impulsively started flat rectangular wing: lift build-up C_L(s) of the 3D ring-vortex UVLM
(rom/uvlm3d/) beside PteraSoftware 5.1 ("lift build-up against Katz & Plotkin's 3D
example"; K&P's figure values are not available to us in a citable form, PteraSoftware's native
case is this one).

    python scripts/peers/peer_impulsive_start.py OUT_DIR            # AR 4 and 8, 30 chords, about 75 s
    python scripts/peers/peer_impulsive_start.py OUT_DIR --fast     # AR 4 only, 10 chords, 4 x 8 panels

Run in the ``peers`` environment (``pip install -e ".[peers]"``, PteraSoftware >= 5.1).

The case: a flat rectangle of chord c = 1 m and span AR c (leading edge on x = 0, both tips free;
no symmetry plane), at α = 5° in a free stream of U = 10 m/s started impulsively at t = 0, ρ =
rom.aero.AIR_DENSITY. The same lattice in both codes: ``nc`` uniform chordwise x ``ns`` uniform
spanwise panels (PteraSoftware's ``spanwise_spacing="uniform"``, ``chordwise_spacing="uniform"``;
the two codes' panel corners are compared, ``geometry_max_m``), the same step U dt = c / nc (the
wake ring a panel chord long, PteraSoftware's own default), a free wake in both (``--prescribed``:
convected with U only in both). PteraSoftware's wing is fixed and the air comes at α
(``OperatingPoint(alpha=5)``), ours the same (``freestream=(cos α, 0, sin α)``); lift is the force
normal to the free stream in the x-z plane, C_L = (F_z cos α - F_x sin α) / (½ ρ U² S). Step k is
at s = k U dt / c chords travelled (step 0: the first solve, no wake yet, s = 0+).

Also PteraSoftware with both of its initial cores (bound rings and newest wake rings, 0.03 c̄ by
default) cut 30-fold (``--core-factor``, a monkey patch of its ``_collapse_geometry``, as
scripts/peers/peer_pterasoftware_budget.py does), to isolate the bound-core difference (ours: 0.001 c̄),
and the steady C_L of an independent horseshoe lattice on the same panels
(``horseshoe_vlm`` of tests/test_uvlm3d.py). Writes cl_history.csv, cl_history.png and
summary.json in OUT_DIR; prints the table of VALIDATION.md.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import functools
import importlib.util
import json
import logging
import time
from pathlib import Path

import numpy as np
from flapwing.rom.aero import AIR_DENSITY
from flapwing.rom.uvlm3d import UVLM3DParameters, planform_lattice, simulate_wing

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]  # the repository root (this file is scripts/peers/peer_impulsive_start.py)
_spec = importlib.util.spec_from_file_location("peer_pterasoftware", HERE / "peer_pterasoftware.py")
peer = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(peer)

CHORD, SPEED = 1.0, 10.0  #: [m], [m/s]
#: the stations s [chords travelled] of the report (besides the first step and the last)
REPORT_S = (1.0, 2.0, 5.0)


def _check(aspect_ratio: float, nc: int, ns: int, chords: float, alpha_deg: float) -> int:
    for name, v in (("chordwise_panels", nc), ("spanwise_panels", ns)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    if not (np.isfinite(aspect_ratio) and aspect_ratio > 0):
        raise ValueError(f"aspect_ratio must be positive, got {aspect_ratio!r}")
    if not (np.isfinite(chords) and chords * nc >= 1):
        raise ValueError(f"chords travelled must give at least one step (chords * nc >= 1), got {chords!r}")
    if not (np.isfinite(alpha_deg) and 0 < abs(alpha_deg) < 30):
        raise ValueError(f"alpha_deg must be non-zero and below 30 degrees, got {alpha_deg!r}")
    return round(chords * nc)


def lift_coefficient(force: np.ndarray, alpha: float, area: float) -> np.ndarray:
    """C_L (n,) from forces (n, 3) [N] in the wing's x-z axes, the air at α [rad] in the x-z plane."""
    return (force[:, 2] * np.cos(alpha) - force[:, 0] * np.sin(alpha)) / (0.5 * AIR_DENSITY * SPEED**2 * area)


def circulation_coefficient(gamma: np.ndarray, aspect_ratio: float) -> np.ndarray:
    """C_Γ = 2 Σ_j Γ_TE,j Δy / (U S) (n,): the Kutta-Joukowski lift of the bound circulation alone (no
    dΓ/dt term), from the ring strengths (n, nc, ns) [m²/s] (our sign), uniform spanwise strips."""
    ns = gamma.shape[2]
    return 2.0 * gamma[:, -1, :].sum(axis=1) * (aspect_ratio * CHORD / ns) / (SPEED * aspect_ratio * CHORD**2)


@contextlib.contextmanager
def ptera_cores(factor: float):
    """PteraSoftware's initial core radii of the bound rings and of the wake rings times ``factor``
    for the duration (1: unchanged)."""
    from pterasoftware import unsteady_ring_vortex_lattice_method as U

    collapse = U.UnsteadyRingVortexLatticeMethodSolver._collapse_geometry

    def scaled(self):
        collapse(self)
        self._currentStackBoundRc0s *= factor
        self._currentStackWakeRc0s *= factor

    if factor != 1.0:
        U.UnsteadyRingVortexLatticeMethodSolver._collapse_geometry = scaled
    try:
        yield
    finally:
        U.UnsteadyRingVortexLatticeMethodSolver._collapse_geometry = collapse


def ptera_impulsive(aspect_ratio: float, nc: int, ns: int, chords: float, alpha_deg: float = 5.0,
                    free_wake: bool = True, core_factor: float = 1.0) -> dict:
    """PteraSoftware's impulsively started rectangle (module docstring): s (n,), cl (n,), corners
    (nc + 1, ns + 1, 3) [m] of its first step, run_s [s]."""
    n = _check(aspect_ratio, nc, ns, chords, alpha_deg)
    ps = peer.require_pterasoftware()
    logging.getLogger("pterasoftware").setLevel(logging.ERROR)
    af = ps.geometry.airfoil.Airfoil("naca0012")  # only its (flat) mean camber line is meshed
    root = ps.geometry.wing_cross_section.WingCrossSection(airfoil=af, num_spanwise_panels=ns, chord=CHORD,
                                                           spanwise_spacing="uniform")
    tip = ps.geometry.wing_cross_section.WingCrossSection(airfoil=af, num_spanwise_panels=None, chord=CHORD,
                                                          Lp_Wcsp_Lpp=(0.0, aspect_ratio * CHORD, 0.0))
    wing = ps.geometry.wing.Wing(wing_cross_sections=[root, tip], name="rectangle", num_chordwise_panels=nc,
                                 chordwise_spacing="uniform")
    plane = ps.geometry.airplane.Airplane(wings=[wing], name="rectangle")
    wm = ps.movements.wing_movement.WingMovement(base_wing=wing, wing_cross_section_movements=[
        ps.movements.wing_cross_section_movement.WingCrossSectionMovement(base_wing_cross_section=c) for c in (root, tip)])
    op = ps.operating_point.OperatingPoint(rho=AIR_DENSITY, vCg__E=SPEED, alpha=alpha_deg, beta=0.0)
    mv = ps.movements.movement.Movement(
        airplane_movements=[ps.movements.airplane_movement.AirplaneMovement(base_airplane=plane, wing_movements=[wm])],
        operating_point_movement=ps.movements.operating_point_movement.OperatingPointMovement(base_operating_point=op),
        delta_time=CHORD / (nc * SPEED), num_steps=n)
    problem = ps.problems.UnsteadyProblem(movement=mv, only_final_results=False)
    solver = ps.unsteady_ring_vortex_lattice_method.UnsteadyRingVortexLatticeMethodSolver(unsteady_problem=problem)
    from pterasoftware import _functions

    rings, loads = [], _functions.process_solver_loads

    def record(self, forces, moments):  # the bound ring strengths of each step (its sign is opposite to ours)
        rings.append(-np.array(self._current_bound_vortex_strengths))
        return loads(self, forces, moments)

    _functions.process_solver_loads = record
    t0 = time.perf_counter()
    try:
        with ptera_cores(core_factor):
            solver.run(prescribed_wake=not free_wake, calculate_streamlines=False, show_progress=False)
    finally:
        _functions.process_solver_loads = loads
    run_s = time.perf_counter() - t0
    gamma = np.array(rings).reshape(n, nc, ns)
    force = np.array([np.sum([p.forces_GP1 for p in np.ravel(sp.airplanes[0].wings[0].panels)], axis=0)
                      for sp in problem.steady_problems])
    return {"s": np.arange(n) / nc, "cl": lift_coefficient(force, np.radians(alpha_deg), aspect_ratio * CHORD**2),
            "cgamma": circulation_coefficient(gamma, aspect_ratio),
            "corners": peer.panel_corner_grid(problem.steady_problems[0].airplanes[0].wings[0].panels), "run_s": run_s}


def ours_lattice(aspect_ratio: float, nc: int, ns: int):
    y = np.linspace(0.0, aspect_ratio * CHORD, ns + 1)
    return planform_lattice(y, np.zeros_like(y), np.full_like(y, CHORD), nc)


def ours_impulsive(aspect_ratio: float, nc: int, ns: int, chords: float, alpha_deg: float = 5.0,
                   free_wake: bool = True, core_radius: float = 0.2) -> dict:
    """Ours on the same case (``simulate_wing``, wake core ``core_radius`` mean chords): s (n,), cl (n,),
    corners (nc + 1, ns + 1, 3) [m], run_s [s] (compiled kernels loaded by a short warm-up)."""
    n = _check(aspect_ratio, nc, ns, chords, alpha_deg)
    a = np.radians(alpha_deg)
    lat = ours_lattice(aspect_ratio, nc, ns)
    p = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, core_radius=core_radius, free_wake=free_wake,
                         air_density=AIR_DENSITY)
    v = SPEED * np.array([np.cos(a), 0.0, np.sin(a)])
    simulate_wing(lat, CHORD / (nc * SPEED), 2, freestream=v, params=p)
    t0 = time.perf_counter()
    h = simulate_wing(lat, CHORD / (nc * SPEED), n, freestream=v, params=p)
    run_s = time.perf_counter() - t0
    corners = np.concatenate([lat.corners[0, :, :, :2], np.zeros((nc + 1, ns + 1, 1))], axis=2)
    return {"s": np.arange(n) / nc, "cl": lift_coefficient(h.force, a, aspect_ratio * CHORD**2),
            "cgamma": circulation_coefficient(h.gamma, aspect_ratio),
            "corners": corners, "run_s": run_s}


@functools.cache
def _reference():
    """tests/test_uvlm3d.py as a module: its independent horseshoe lattice and Jones's Wagner function."""
    spec = importlib.util.spec_from_file_location("test_uvlm3d", ROOT / "tests" / "test_uvlm3d.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def horseshoe_cl(aspect_ratio: float, nc: int, ns: int, alpha_deg: float = 5.0) -> float:
    """Steady C_L of the independent horseshoe lattice of tests/test_uvlm3d.py on the same panels."""
    return float(_reference().horseshoe_vlm(aspect_ratio, nc, ns, np.radians(alpha_deg)))


def wagner(s_chords: float) -> float:
    """2D Wagner φ at s chords travelled (Jones's approximation, tests/test_uvlm3d.py)."""
    return float(_reference().wagner(2.0 * s_chords))


def at(run: dict, s: float) -> float:
    """C_L at the step nearest s chords travelled."""
    return float(run["cl"][int(np.argmin(np.abs(run["s"] - s)))])


def points(run: dict) -> dict:
    """C_L at s = 0+ (step 0), the REPORT_S stations and the last step."""
    d = {"0+": float(run["cl"][0])}
    d.update({f"{s:g}": at(run, s) for s in REPORT_S if s <= run["s"][-1] + 1e-12})
    d["final"] = float(run["cl"][-1])
    d["C_Gamma 0+"] = float(run["cgamma"][0])
    return d


def compare(aspect_ratio: float, nc: int, ns: int, chords: float, alpha_deg: float = 5.0, free_wake: bool = True,
            core_factors=(1.0 / 30.0,), steady: bool = True) -> dict:
    """Both codes on one wing; ``core_factors``: extra PteraSoftware runs with its initial cores scaled.
    Our wake core: 0.2 c̄ (the default) for a free wake, 0.05 c̄ for a prescribed one (as the steady
    tests: its trailing legs leave along the side edges, where 0.2 would smear the tip loading).
    Returns runs {label: run} and the summary (points, ours / Ptera - 1, largest |ΔC_L| from s >= 1
    relative to PteraSoftware's final C_L, geometry difference, horseshoe C_L)."""
    runs = {"ptera": ptera_impulsive(aspect_ratio, nc, ns, chords, alpha_deg, free_wake),
            "ours": ours_impulsive(aspect_ratio, nc, ns, chords, alpha_deg, free_wake, 0.2 if free_wake else 0.05)}
    for f in core_factors:
        runs[f"ptera, cores x {f:.3g}"] = ptera_impulsive(aspect_ratio, nc, ns, chords, alpha_deg, free_wake, f)
    pts = {k: points(r) for k, r in runs.items()}
    o, p = runs["ours"]["cl"], runs["ptera"]["cl"]
    late = runs["ours"]["s"] >= 1.0
    res = {"case": {"aspect_ratio": aspect_ratio, "chordwise_panels": nc, "spanwise_panels": ns, "chords": chords,
                    "alpha_deg": alpha_deg, "free_wake": free_wake, "steps": int(o.size)},
           "points": pts,
           "ours_vs_ptera": {k: pts["ours"][k] / pts["ptera"][k] - 1.0 for k in pts["ours"]},
           "max_rel_diff_from_s1": float(np.abs(o[late] - p[late]).max() / abs(p[-1])),
           "geometry_max_m": float(np.abs(runs["ptera"]["corners"] - runs["ours"]["corners"]).max()),
           "seconds": {k: r["run_s"] for k, r in runs.items()}}
    for f in core_factors:
        q = runs[f"ptera, cores x {f:.3g}"]["cl"]
        res[f"ours_vs_ptera_cores_x_{f:.3g}"] = {k: pts["ours"][k] / pts[f"ptera, cores x {f:.3g}"][k] - 1.0
                                                  for k in pts["ours"]}
        res[f"max_rel_diff_from_s1_cores_x_{f:.3g}"] = float(np.abs(o[late] - q[late]).max() / abs(q[-1]))
    if steady:
        res["horseshoe_cl"] = horseshoe_cl(aspect_ratio, nc, ns, alpha_deg)
    # the build-up as a fraction of each code's last value, beside 2D Wagner (φ(0+) = 0.5)
    res["fraction_of_final"] = {k: {s: pts[k][s] / pts[k]["final"] for s in [f"{x:g}" for x in REPORT_S] if s in pts[k]}
                                for k in ("ours", "ptera")}
    res["fraction_of_final"]["wagner 2D"] = {f"{x:g}": wagner(x) for x in REPORT_S if x <= chords}
    return {"runs": runs, "summary": res}


def main(out: str | Path | None = None, fast: bool = False, free_wake: bool = True) -> dict:
    """AR 4 (4 x 16 panels) and AR 8 (4 x 32), 30 chords, free wake; ``fast``: AR 4, 4 x 8, 10 chords.
    Returns {"AR 4": summary, ...}; with ``out`` writes cl_history.csv, cl_history.png, summary.json."""
    cases = [(4.0, 4, 8, 10.0)] if fast else [(4.0, 4, 16, 30.0), (8.0, 4, 32, 30.0)]
    peer.require_pterasoftware()
    ptera_impulsive(1.0, 2, 2, 1.0)  # warm-up: PteraSoftware's numba kernels compile untimed
    results, histories = {}, {}
    for ar, nc, ns, chords in cases:
        r = compare(ar, nc, ns, chords, free_wake=free_wake)
        results[f"AR {ar:g}"] = r["summary"]
        histories[f"AR {ar:g}"] = r["runs"]
    import os

    results["provenance"] = {"uvlm3d_sha256": peer.uvlm3d_sha256(),
                             "pterasoftware": peer._version("pterasoftware"),
                             "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                             "load_average": os.getloadavg()[0]}
    if out is not None:
        write_outputs(Path(out), histories, results)
    return results


def write_outputs(out: Path, histories: dict, results: dict) -> None:
    """cl_history.csv (s and every run's C_L, one column per wing and run), summary.json, cl_history.png."""
    out.mkdir(parents=True, exist_ok=True)
    cols = [(f"{w} {k}", r) for w, runs in histories.items() for k, r in runs.items()]
    n = max(r["s"].size for _, r in cols)
    with open(out / "cl_history.csv", "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["s_chords"] + [f"cl [{name}]" for name, _ in cols])
        s = next(r["s"] for _, r in cols if r["s"].size == n)
        for i in range(n):
            wr.writerow([f"{s[i]:.4f}"] + [f"{r['cl'][i]:.6e}" if i < r["cl"].size else "" for _, r in cols])
    (out / "summary.json").write_text(json.dumps(results, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for n_w, (w, runs) in enumerate(histories.items()):
        c = colours[n_w % 10]
        for k, style in (("ptera", "-"), ("ours", "--")):
            ax.plot(runs[k]["s"], runs[k]["cl"], ls=style, color=c, lw=1.2,
                    label=f"{w}, {'PteraSoftware 5.1' if k == 'ptera' else 'ours (rom/uvlm3d/)'}")
        for k in runs:
            if k.startswith("ptera, cores"):
                ax.plot(runs[k]["s"], runs[k]["cl"], ls=":", color=c, lw=1, label=f"{w}, PteraSoftware, {k[7:]}")
        hs = results[w].get("horseshoe_cl")
        if hs is not None:
            ax.axhline(hs, color=c, lw=0.6, alpha=0.6)
    ax.set_xlabel("s, chords travelled")
    ax.set_ylabel("C_L")
    case = next(iter(results.values()))["case"]
    ax.set_title(f"impulsively started flat rectangle, α = {case['alpha_deg']:g}°, U dt = c/{case['chordwise_panels']}, "
                 f"{'free' if case['free_wake'] else 'prescribed'} wake\nthin lines: steady horseshoe lattice, same panels",
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "cl_history.png", dpi=110)
    plt.close(fig)


def table(results: dict) -> str:
    """The Markdown table of VALIDATION.md."""
    keys = ("0+", "C_Gamma 0+", "1", "2", "5", "final")
    rows = [("| wing, lattice, chords | run | C_L at s = 0+ (step 0) | C_Γ at 0+ | s = 1 | s = 2 | s = 5 | final "
             "| horseshoe (steady) |"), "|---|---|---|---|---|---|---|---|---|"]
    for w, r in results.items():
        if w == "provenance":
            continue
        c = r["case"]
        label = f"{w}, {c['chordwise_panels']} x {c['spanwise_panels']}, {c['chords']:g}"
        for k, p in r["points"].items():
            vals = " | ".join(f"{p[s]:.4f}" if s in p else "-" for s in keys)
            rows.append(f"| {label} | {k} | {vals} | {r['horseshoe_cl']:.4f} |")
        for key in [k for k in r if k.startswith("ours_vs_ptera")]:
            q = r[key]
            vals = " | ".join(f"{100 * q[s]:+.2f} %" if s in q else "-" for s in keys)
            hs = f"{100 * (r['points']['ours']['final'] / r['horseshoe_cl'] - 1):+.2f} % (ours)" if key == "ours_vs_ptera" else ""
            rows.append(f"| {label} | {key.replace('_', ' ')} | {vals} | {hs} |")
        f = r["fraction_of_final"]
        rows.append(f"| {label} | C_L / final C_L at s = 1, 2, 5: ours; PteraSoftware; 2D Wagner φ | "
                    + " | ".join(["-", "-"] + [f"{f['ours'][s]:.3f}; {f['ptera'][s]:.3f}; {f['wagner 2D'][s]:.3f}"
                                              if s in f["ours"] else "-" for s in ("1", "2", "5")]) + " | - | - |")
    return "\n".join(rows)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", help="folder for cl_history.csv, cl_history.png, summary.json")
    ap.add_argument("--fast", action="store_true", help="AR 4 only, 4 x 8 panels, 10 chords")
    ap.add_argument("--prescribed", action="store_true", help="prescribed wake (convected with U) in both codes")
    a = ap.parse_args()
    res = main(a.out, fast=a.fast, free_wake=not a.prescribed)
    print(table(res))
    print(json.dumps({w: {k: v for k, v in r.items() if k not in ("points",)} for w, r in res.items()}, indent=1))
