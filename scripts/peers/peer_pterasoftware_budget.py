"""Why our peak normal force is above PteraSoftware 5.1's on the rigid paper wing: a budget.

    python scripts/peers/peer_pterasoftware_budget.py OUT_DIR            # about 5 min on 2 cores
    python scripts/peers/peer_pterasoftware_budget.py OUT_DIR --quick    # no 288-step run, no 144-step PteraSoftware run

The case of scripts/peers/peer_pterasoftware.py (20 x 10 panels, Table I, free stream 1e-4 of the tip
speed along +X, rigid flat 5 x 2 cm rectangle). PteraSoftware 5.1's unsteady ring-vortex solver
differs from ours (rom/uvlm3d/) in three modelling choices; the first two are options of ours
(:class:`flapwing.rom.uvlm3d.UVLM3DParameters`), the third is applied post hoc to our solution (a
rigid wing's loads do not feed back into its circulation, so this is exact), one after the other:

1. **Bound core** (:data:`PTERA_BOUND_OPTIONS`): PteraSoftware gives every bound ring a core
   r_c0 = 0.03 of the standard mean chord with the algebraic kernel 1/(h² + r_c²) (its
   ``_collapsed_velocities_from_line_vortices``: ``r3_sq + r0² r_c²``); ours is 0.001 mean chords
   (``bound_core``), Vatistas n = 2. Variant: that kernel and core for our bound segments and the
   wake's newest line (which ours gives the bound core so that the two cancel at the trailing edge),
   ``bound_core=0.03, bound_core_law="algebraic"``.
2. **Wake cores** (:data:`PTERA_WAKE_OPTIONS`): PteraSoftware's wake rings start with the same 0.03
   mean chords and grow with age, r_c² = r_c0² + 4 λ (ν + a |Γ|) age (λ = 1.25643, our
   ``LAMB_OSEEN``; a = 1e-4, ν = 1.506e-5 m²/s; a row shed k steps ago has age (k + 1) dt), same
   kernel, and the wake corners are convected with each segment's own core; ours: a constant 0.2
   mean chords (Vatistas n = 2) and the wake core for every segment in the convection. Variant:
   PteraSoftware's (``core_radius=0.03, core_law="algebraic", wake_viscosity=1.506e-5,
   squire_coefficient=1e-4, core_age="ring", convection_core="own", newest_line_core="wake"``; the
   bound segments with the algebraic kernel too), with 1., and the same with the wake's newest line
   keeping the bound core (``newest_line_core="bound"``): PteraSoftware's newest ring has the core of
   a ring one step old while its front leg lies on the bound trailing-edge line (core r_c0), so the
   two coincident lines leave a residual of the whole trailing-edge circulation; ours cancels them.
   Also both at 144 steps (their smoothness).
3. **Force formula** (post hoc): PteraSoftware's unsteady term is ρ ΔS n (Γ_ij(t) - Γ_ij(t - dt))/dt
   with the ring's own strength, first order (ours: the panel mean (Γ_ij + Γ_i-1,j)/2, second-order
   backward differences), and its trailing-edge back legs carry Kutta-Joukowski forces with the
   step's change of the trailing-edge ring strength Γ_TE(t) - Γ_TE(t - dt) (the net strength of the
   trailing-edge ring line, where the newest wake ring's front leg lies) with the local velocity
   relative to the wing (ours gives that line no force). The second is a term of first order in dt
   (the net strength is Γ̇_TE dt): the dt study runs ours at 72, 144, 288 steps per wingbeat.

Also: the impulsive start (first steps, no wake yet) of PteraSoftware with both initial cores at
1/30 of its default against ours, and PteraSoftware at 144 steps. Writes budget.json and
budget.md in OUT_DIR; VALIDATION.md quotes them. PteraSoftware is needed for every run of
:func:`main` (it is imported before the first long run); :func:`run_ours` alone needs only ours.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("peer_pterasoftware", HERE / "peer_pterasoftware.py")
peer = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(peer)

from flapwing.rom.uvlm3d.standalone import simulate_wing

NC, NS, FRACTION = 20, 10, 1e-4
PTERA_CORE, PTERA_SQUIRE, PTERA_NU = peer.PTERA_BOUND_CORE, 1.0e-4, 1.506e-5  #: PteraSoftware 5.1's initial core [c̄], core growth constant a, its default ν [m²/s]
#: 1. PteraSoftware's bound core and kernel (module docstring), as options of UVLM3DParameters
PTERA_BOUND_OPTIONS = {"bound_core": PTERA_CORE, "bound_core_law": "algebraic"}
#: 2. PteraSoftware's wake cores: initial core, kernel, growth with the ring's age and strength, the
#: newest line aged one step, every segment's own core in the convection (the bound segments with
#: its kernel too)
PTERA_WAKE_OPTIONS = {"core_radius": PTERA_CORE, "core_law": "algebraic", "bound_core_law": "algebraic",
                    "wake_viscosity": PTERA_NU, "squire_coefficient": PTERA_SQUIRE, "core_age": "ring",
                    "newest_line_core": "wake", "convection_core": "own"}
#: 2. with the wake's newest line keeping the bound core (the two coincident trailing-edge lines cancel)
NEWEST_LINE_BOUND = {"newest_line_core": "bound"}


def run_ours(steps: int, wingbeats: int, options: dict | None = None, nc: int = NC, ns: int = NS) -> dict:
    """The case with ours, ``options`` (UVLM3DParameters fields, e.g. :data:`PTERA_BOUND_OPTIONS`)
    changed: force (n, 3) [N] wing frame, gamma (n, nc, ns), and what the post hoc force formulas
    need: the trailing-edge ring line's segment midpoints and vectors (n, ns, 3) [m] and the induced
    velocity there (n, ns, 3) [m/s], R, Ω, R^T V_∞, the parameters flown."""
    n, dt, _t, rot, omega, lattice, params = peer.our_case(nc, ns, steps, wingbeats, FRACTION * peer.TIP_SPEED)
    params = replace(params, **(options or {}))
    record, (te_mid, te_vec, te_vel) = peer.trailing_edge_recorder(n, nc, ns, params)
    h = simulate_wing(lattice, dt, n, rot, omega=omega, params=params, callback=record)
    return {"dt": dt, "rot": rot, "omega": omega, "force": h.force, "gamma": h.gamma, "te_mid": te_mid,
            "te_vec": te_vec, "te_vel": te_vel, "vinf": np.einsum("tji,j->ti", rot, params.freestream),
            "rho": params.air_density, "nc": nc, "ns": ns, "params": params}


def _rate(x: np.ndarray, dt: float, order: int) -> np.ndarray:
    """d/dt along axis 0 as rom.uvlm2d.backward_difference (order 2) or first-order differences."""
    r = np.empty_like(x)
    r[0], r[1] = x[0] / dt, (x[1] - x[0]) / dt
    r[2:] = (1.5 * x[2:] - 2.0 * x[1:-1] + 0.5 * x[:-2]) / dt if order == 2 else (x[2:] - x[1:-1]) / dt
    return r


def force_formulas(run: dict) -> dict:
    """Wing-frame force histories (n, 3) [N] of our solution with other load formulas (the flat rigid
    panels' normal is z): ours; + trailing-edge line KJ; unsteady term with Γ_ij, first order;
    PteraSoftware's (both); and ring areas (Γ_ij over its ring's area on the plate, the last ring
    to the trailing-edge ring line) + trailing-edge KJ, which is the force of the lattice's own
    vortex impulse."""
    g, dt, rho, nc, ns = run["gamma"], run["dt"], run["rho"], run["nc"], run["ns"]
    dc, area = peer.CHORD / nc, (peer.CHORD / nc) * (peer.SPAN / ns)
    panel_mean = 0.5 * (g + np.concatenate([np.zeros_like(g[:, :1]), g[:, :-1]], axis=1))
    ours_unsteady = rho * area * _rate(panel_mean, dt, 2).sum(axis=(1, 2))
    u = run["vinf"][:, None, :] - np.cross(run["omega"][:, None, :], run["te_mid"]) + run["te_vel"]
    previous = np.concatenate([np.zeros((1, ns)), g[:-1, -1]])
    te = rho * ((previous - g[:, -1])[..., None] * np.cross(u, run["te_vec"])).sum(axis=1)
    weight = np.ones_like(g)
    weight[:, -1] = (run["te_mid"][:, :, 0] - (peer.CHORD - 0.75 * dc)) / dc

    def with_unsteady(z, extra=0.0):
        f = run["force"].copy()
        f[:, 2] += z - ours_unsteady
        return f + extra

    return {"ours": run["force"], "+ TE line KJ": with_unsteady(ours_unsteady, te),
            "unsteady Γ_ij, 1st order": with_unsteady(rho * area * _rate(g, dt, 1).sum(axis=(1, 2))),
            "PteraSoftware's formula": with_unsteady(rho * area * _rate(g, dt, 1).sum(axis=(1, 2)), te),
            "ring areas + TE line KJ": with_unsteady(rho * area * _rate(g * weight, dt, 2).sum(axis=(1, 2)), te),
            "TE line KJ alone": te}


def per_wingbeat(force_wing: np.ndarray, rot: np.ndarray, steps: int) -> list:
    """[(mean lift -F_X [mN], peak |F_z| [mN]) per wingbeat]."""
    fi = np.einsum("tij,tj->ti", rot, force_wing)
    return [(-1e3 * fi[a:a + steps, 0].mean(), 1e3 * np.abs(force_wing[a:a + steps, 2]).max())
            for a in range(0, force_wing.shape[0], steps)]


def run_ptera(steps: int, wingbeats: int, core_factor: float = 1.0, nc: int = NC, ns: int = NS,
              wake_too: bool = True) -> dict:
    """PteraSoftware on the case, its bound core (and with ``wake_too`` its wake's initial core) times ``core_factor``: force_wing,
    rot (n, 3, 3) its wing axes, the ring strengths (n, nc, ns) (our sign), and its own
    trailing-edge back-leg KJ force (n, 3) [N] wing frame."""
    ps = peer.require_pterasoftware()
    from pterasoftware import _functions
    from pterasoftware import unsteady_ring_vortex_lattice_method as U

    rec = {"gam": [], "te": []}
    loads, collapse = _functions.process_solver_loads, U.UnsteadyRingVortexLatticeMethodSolver._collapse_geometry

    def hook(self, forces, moments):
        g = np.array(self._current_bound_vortex_strengths)
        rec["gam"].append(g)
        te = slice((nc - 1) * ns, nc * ns)
        strength = g[te] - (np.array(self._last_bound_vortex_strengths)[te] if self._current_step > 0 else 0.0)
        v = self.calculate_solution_velocity(stackP_GP1_CgP1=self.stackCblvpb_GP1_CgP1[te]) \
            + self._calculate_current_movement_velocities_at_back_leg_centers()[te]
        rec["te"].append(self.current_operating_point.rho * (strength[:, None] * np.cross(v, self.stackBbrv_GP1[te])).sum(0))
        return loads(self, forces, moments)

    def scaled(self):
        collapse(self)
        self._currentStackBoundRc0s *= core_factor
        if wake_too:
            self._currentStackWakeRc0s *= core_factor

    _functions.process_solver_loads = hook
    U.UnsteadyRingVortexLatticeMethodSolver._collapse_geometry = scaled
    try:
        problem = peer.ptera_problem(ps, nc, ns, steps, wingbeats, FRACTION * peer.TIP_SPEED)
        U.UnsteadyRingVortexLatticeMethodSolver(unsteady_problem=problem).run(
            prescribed_wake=False, calculate_streamlines=False, show_progress=False)
    finally:
        _functions.process_solver_loads = loads
        U.UnsteadyRingVortexLatticeMethodSolver._collapse_geometry = collapse
    n = steps * wingbeats
    axes = np.zeros((n, 3, 3))
    fw = np.zeros((n, 3))
    for k, sp in enumerate(problem.steady_problems):
        w = sp.airplanes[0].wings[0]
        axes[k] = np.array([w.WnX_G, w.WnY_G, w.WnZ_G])
        fw[k] = axes[k] @ np.sum([p.forces_GP1 for p in np.ravel(w.panels)], axis=0)
    return {"force_wing": fw, "rot": np.transpose(axes, (0, 2, 1)), "gamma": -np.array(rec["gam"]).reshape(n, nc, ns),
            "te_wing": np.einsum("tij,tj->ti", axes, np.array(rec["te"]))}


def static_lift_slope(bound_factor: float = 1.0, alpha_deg: float = 5.0, speed: float = 10.0, steps: int = 200) -> dict:
    """PteraSoftware on the static rectangle (NC x NS panels, no motion) at ``alpha_deg``: C_L/α [1/rad]
    of its steady ring lattice (no cores) and of its unsteady solver with its bound core times
    ``bound_factor`` (wake cores as its default), prescribed wake, each step moving the wake one panel chord, after ``steps`` steps
    (the wake 10 chords long with the defaults)."""
    ps = peer.require_pterasoftware()
    from pterasoftware import unsteady_ring_vortex_lattice_method as U

    def wing():
        af = ps.geometry.airfoil.Airfoil("naca0012")
        root = ps.geometry.wing_cross_section.WingCrossSection(airfoil=af, num_spanwise_panels=NS, chord=peer.CHORD,
                                                               spanwise_spacing="uniform")
        tip = ps.geometry.wing_cross_section.WingCrossSection(airfoil=af, num_spanwise_panels=None, chord=peer.CHORD,
                                                              Lp_Wcsp_Lpp=(0.0, peer.SPAN, 0.0))
        w = ps.geometry.wing.Wing(wing_cross_sections=[root, tip], name="w", num_chordwise_panels=NC,
                                  chordwise_spacing="uniform")
        return w, (root, tip), ps.geometry.airplane.Airplane(wings=[w], name="a")

    rho, a = peer.AIR_DENSITY, np.radians(alpha_deg)
    q = 0.5 * rho * speed**2 * peer.SPAN * peer.CHORD

    def slope(panels):  # lift: the force normal to the free stream in the geometry x-z plane
        f = np.sum([p.forces_GP1 for p in np.ravel(panels)], axis=0)
        return float((f[2] * np.cos(a) - f[0] * np.sin(a)) / q / a)

    w, _, plane = wing()
    op = ps.operating_point.OperatingPoint(rho=rho, vCg__E=speed, alpha=alpha_deg, beta=0.0)
    ps.steady_ring_vortex_lattice_method.SteadyRingVortexLatticeMethodSolver(
        steady_problem=ps.problems.SteadyProblem(airplanes=[plane], operating_point=op)).run()
    steady = slope(plane.wings[0].panels)
    w, sections, plane = wing()
    wm = ps.movements.wing_movement.WingMovement(base_wing=w, wing_cross_section_movements=[
        ps.movements.wing_cross_section_movement.WingCrossSectionMovement(base_wing_cross_section=c) for c in sections])
    op = ps.operating_point.OperatingPoint(rho=rho, vCg__E=speed, alpha=alpha_deg, beta=0.0)
    mv = ps.movements.movement.Movement(
        airplane_movements=[ps.movements.airplane_movement.AirplaneMovement(base_airplane=plane, wing_movements=[wm])],
        operating_point_movement=ps.movements.operating_point_movement.OperatingPointMovement(base_operating_point=op),
        delta_time=peer.CHORD / NC / speed, num_steps=steps)
    problem = ps.problems.UnsteadyProblem(movement=mv, only_final_results=False)
    collapse = U.UnsteadyRingVortexLatticeMethodSolver._collapse_geometry

    def scaled(self):
        collapse(self)
        self._currentStackBoundRc0s *= bound_factor

    U.UnsteadyRingVortexLatticeMethodSolver._collapse_geometry = scaled
    try:
        U.UnsteadyRingVortexLatticeMethodSolver(unsteady_problem=problem).run(prescribed_wake=True, show_progress=False)
    finally:
        U.UnsteadyRingVortexLatticeMethodSolver._collapse_geometry = collapse
    return {"steady_ring_vlm": steady, "unsteady_solver": slope(problem.steady_problems[-1].airplanes[0].wings[0].panels)}


def closure(nc: int, ns: int, steps: int, wingbeats: int) -> dict:
    """The budget's end points on a smaller case: per-wingbeat (mean lift, peak |F_z|) [mN] of
    PteraSoftware, of ours, and of ours with PteraSoftware's three choices (bound and wake cores,
    force formula)."""
    p = run_ptera(steps, wingbeats, nc=nc, ns=ns)
    base = run_ours(steps, wingbeats, nc=nc, ns=ns)
    cores = run_ours(steps, wingbeats, PTERA_BOUND_OPTIONS | PTERA_WAKE_OPTIONS, nc=nc, ns=ns)
    return {"ptera": per_wingbeat(p["force_wing"], p["rot"], steps), "ours": per_wingbeat(base["force"], base["rot"], steps),
            "ours with PteraSoftware's choices": per_wingbeat(force_formulas(cores)["PteraSoftware's formula"],
                                                              cores["rot"], steps)}


def main(out: Path, quick: bool = False) -> dict:
    import logging

    logging.getLogger("pterasoftware").setLevel(logging.ERROR)
    logging.getLogger("flapwing.rom.uvlm3d").setLevel(logging.ERROR)
    t0 = time.time()
    res = {"case": {"chordwise_panels": NC, "spanwise_panels": NS, "fraction_of_tip_speed": FRACTION},
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    p72 = run_ptera(72, 3)
    res["ptera_72"] = per_wingbeat(p72["force_wing"], p72["rot"], 72)
    base = run_ours(72, 3)
    both = PTERA_BOUND_OPTIONS | PTERA_WAKE_OPTIONS
    bound = run_ours(72, 3, PTERA_BOUND_OPTIONS)
    cores = run_ours(72, 3, both)
    wake_only = run_ours(72, 3, PTERA_WAKE_OPTIONS)  # our bound core: the trailing-edge line's two cores differ
    # the newest wake line with the bound core (the two coincident trailing-edge lines cancel)
    cancel = run_ours(72, 3, both | NEWEST_LINE_BOUND)
    newest = {}  # the newest line's core under step refinement, wingbeat 2 of 2
    for s in (72, 144):
        for aged in (True, False):
            run = run_ours(s, 2, both if aged else both | NEWEST_LINE_BOUND)
            f = run["force"][s:, 2]
            newest[f"{s} steps, newest line {'aged one step' if aged else 'with the bound core'}"] = (
                *per_wingbeat(run["force"], run["rot"], s)[1],
                1e3 * float(np.abs(np.diff(f, 2)).max()))
    res["newest_line_core"] = newest
    rows = {}
    for label, run in (("ours", base), ("ours, PteraSoftware's bound core", bound),
                       ("ours, PteraSoftware's bound and wake cores", cores),
                       ("ours, PteraSoftware's bound and wake cores, newest line with the bound core", cancel),
                       ("ours, PteraSoftware's wake cores, our bound core", wake_only)):
        for formula, f in force_formulas(run).items():
            if formula != "TE line KJ alone" and (label == "ours" or formula in ("ours", "PteraSoftware's formula")):
                rows[f"{label}; {formula}"] = per_wingbeat(f, run["rot"], 72)
    res["budget_72"] = rows
    bound_small = run_ptera(72, 3, core_factor=1.0 / 30.0, wake_too=False)
    res["ptera_72_bound_core_over_30"] = per_wingbeat(bound_small["force_wing"], bound_small["rot"], 72)
    # dt study of the force formulas on our solution, wingbeat 2 (a 2-wingbeat run's second is the 3-wingbeat run's)
    study = {72: base} | {s: run_ours(s, 2) for s in ((144,) if quick else (144, 288))}
    res["dt_study"] = {}
    for s, run in study.items():
        ff = force_formulas(run)
        k = s + np.argmax(np.abs(run["force"][s:2 * s, 2]))
        res["dt_study"][s] = {name: per_wingbeat(f, run["rot"], s)[1][1] for name, f in ff.items() if name != "TE line KJ alone"}
        # along the peak's F_z (negative: the term reduces |F_z|)
        res["dt_study"][s]["TE line KJ at our peak step [mN]"] = 1e3 * ff["TE line KJ alone"][k, 2] * np.sign(run["force"][k, 2])
        res["dt_study"][s]["mean lift, ours"] = per_wingbeat(run["force"], run["rot"], s)[1][0]
    ptera_dt = {72: p72} if quick else {72: p72, 144: run_ptera(144, 2)}
    res["ptera_dt"] = {}
    for s, p in ptera_dt.items():
        k = s + np.argmax(np.abs(p["force_wing"][s:2 * s, 2]))
        res["ptera_dt"][s] = {"wingbeat 2 mean lift, peak [mN]": per_wingbeat(p["force_wing"], p["rot"], s)[1],
                              "TE back-leg KJ at its peak step [mN]": 1e3 * p["te_wing"][k, 2] * np.sign(p["force_wing"][k, 2]),
                              "sum of TE ring strengths at its peak step [m^2/s]": float(p["gamma"][k, -1].sum())}
    k = 72 + np.argmax(np.abs(base["force"][72:144, 2]))
    res["ours_sum_te_gamma_at_peak"] = float(base["gamma"][k, -1].sum())
    # the impulsive start: PteraSoftware's first step has no motion velocity, its step k + 1 is our step k
    small = run_ptera(72, 1, core_factor=1.0 / 30.0)
    res["start"] = {f"step {k}": {"ours": float(base["gamma"][k, -1].sum()),
                                  "ptera": float(p72["gamma"][k + 1, -1].sum()),
                                  "ptera, cores / 30": float(small["gamma"][k + 1, -1].sum())} for k in range(4)}
    res["static_lift_slope"] = {"default cores": static_lift_slope(1.0),
                                "bound core / 30 (wake cores as default)": static_lift_slope(1.0 / 30.0)}
    res["seconds"] = time.time() - t0
    out.mkdir(parents=True, exist_ok=True)
    (out / "budget.json").write_text(json.dumps(res, indent=2, default=float))
    (out / "budget.md").write_text(tables(res))
    return res


def _fmt(v) -> str:
    return f"{v:.4g}" if np.isscalar(v) else ", ".join(f"{x:.3f}" for x in v)


def tables(r: dict) -> str:
    lines = ["| run (72 steps per wingbeat) | wingbeat 2: mean lift, peak F_z [mN] | wingbeat 3 | peak F_z, wingbeat 2, vs ours |",
             "|---|---|---|---|"]
    ref = r["budget_72"]["ours; ours"][1][1]
    extra = [("PteraSoftware, bound core / 30", r["ptera_72_bound_core_over_30"])] if "ptera_72_bound_core_over_30" in r else []
    for name, beats in [("PteraSoftware", r["ptera_72"])] + extra + list(r["budget_72"].items()):
        lines.append(f"| {name} | {beats[1][0]:.3f}, {beats[1][1]:.3f} | {beats[2][0]:.3f}, {beats[2][1]:.3f} | "
                     f"{100 * (beats[1][1] / ref - 1):+.1f} % |")
    if "newest_line_core" in r:
        lines += ["", "| ours with PteraSoftware's cores, wingbeat 2 | mean lift [mN] | peak F_z [mN] | "
                  "largest step-to-step 2nd difference of F_z [mN] |", "|---|---|---|---|"]
        lines += [f"| {k} | {v[0]:.3f} | {v[1]:.3f} | {v[2]:.3f} |" for k, v in r["newest_line_core"].items()]
    steps = sorted(r["dt_study"], key=int)
    lines += ["", "| wingbeat 2, our solution | " + " | ".join(f"{s} steps" for s in steps) + " |",
              "|---" * (len(steps) + 1) + "|"]
    for name in r["dt_study"][steps[0]]:
        lines.append(f"| {name} | " + " | ".join(f"{r['dt_study'][s][name]:.3f}" for s in steps) + " |")
    for s, p in r["ptera_dt"].items():
        lines.append(f"| PteraSoftware, {s} steps: " + "; ".join(f"{k} {_fmt(v)}" for k, v in p.items()) + " |")
    lines += ["", "| impulsive start: Σ Γ_TE [m²/s] | ours | PteraSoftware (its step + 1) | PteraSoftware, cores / 30 |",
              "|---|---|---|---|"]
    for k, v in r["start"].items():
        lines.append(f"| {k} | {v['ours']:.4f} | {v['ptera']:.4f} | {v['ptera, cores / 30']:.4f} |")
    if "static_lift_slope" in r:
        lines += ["", "| static rectangle, 5°, C_L/α [1/rad] | steady ring lattice (no core) | unsteady solver |", "|---|---|---|"]
        lines += [f"| PteraSoftware, {k} | {v['steady_ring_vlm']:.3f} | {v['unsteady_solver']:.3f} |"
                  for k, v in r["static_lift_slope"].items()]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--quick", action="store_true", help="no 288-step run of ours, no 144-step PteraSoftware run")
    a = ap.parse_args()
    print(tables(main(a.out, quick=a.quick)))
