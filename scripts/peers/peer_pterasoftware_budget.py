"""Why our peak normal force is above PteraSoftware 5.1's on the rigid paper wing (issue 9): a budget.

    python scripts/peers/peer_pterasoftware_budget.py OUT_DIR            # about 5 min on 2 cores
    python scripts/peers/peer_pterasoftware_budget.py OUT_DIR --quick    # no 288-step run, no 144-step PteraSoftware run

The case of scripts/peers/peer_pterasoftware.py (20 x 10 panels, Table I, free stream 1e-4 of the tip
speed along +X, rigid flat 5 x 2 cm rectangle). PteraSoftware 5.1's unsteady ring-vortex solver
differs from rom/uvlm3d.py in three modelling choices; each is put into a patched copy of our
lattice (built here from rom/uvlm3d.py's source; the committed module is not changed) or applied
post hoc to our solution (a rigid wing's loads do not feed back into its circulation, so this is
exact), one after the other:

1. **Bound core**: PteraSoftware gives every bound ring a core r_c0 = 0.03 of the standard mean
   chord with the algebraic kernel 1/(h² + r_c²) (its ``_collapsed_velocities_from_line_vortices``:
   ``r3_sq + r0² r_c²``); ours is 0.001 mean chords (rom.uvlm3d.BOUND_CORE), Vatistas n = 2.
   Variant: that kernel and core for our bound segments and the wake's newest line (which ours
   gives the bound core so that the two cancel at the trailing edge).
2. **Wake cores**: PteraSoftware's wake rings start with the same 0.03 mean chords and grow with
   age, r_c² = r_c0² + 4 λ (ν + a |Γ|) age (λ = 1.25643, a = 1e-4, ν = 1.506e-5 m²/s, a row shed k
   steps ago has age (k + 1) dt), same kernel, and the wake corners are convected with each
   segment's own core; ours: a constant 0.2 mean chords (Vatistas n = 2) and the wake core for
   every segment in the convection. Variant: PteraSoftware's (with 1.), and the same with the
   wake's newest line keeping the bound core: PteraSoftware's newest ring has the core of a ring
   one step old while its front leg lies on the bound trailing-edge line (core r_c0), so the two
   coincident lines leave a residual of the whole trailing-edge circulation; ours cancels them.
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
budget.md in OUT_DIR; VALIDATION.md quotes them.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("peer_pterasoftware", HERE / "peer_pterasoftware.py")
peer = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(peer)

from flapwing.rom import uvlm3d

NC, NS, FRACTION = 20, 10, 1e-4
PTERA_LAMB, PTERA_SQUIRE, PTERA_NU = 1.25643, 1.0e-4, 1.506e-5  #: PteraSoftware 5.1's core growth constants, its default ν [m²/s]
#: segments with a core below this fraction of the mean chord get PteraSoftware's kernel (bound: 0.03; our wake: 0.2)
KERNEL_SPLIT = 0.1


def _replace(source: str, old: str, new: str) -> str:
    if source.count(old) != 1:
        raise RuntimeError(f"rom/uvlm3d.py changed: cannot patch {old.strip()[:60]!r} (found {source.count(old)} times)")
    return source.replace(old, new)


def variant_module(wake_cores: bool, dt: float, mean_chord: float, folder: Path, newest_aged: bool = True):
    """A copy of rom.uvlm3d with PteraSoftware's kernel 1/(h² + r_c²) for segments whose core is below
    KERNEL_SPLIT mean chords (bound, and the wake's newest line) and, with ``wake_cores``, its
    age-grown wake cores (module docstring, 2.) for time step dt [s]. ``newest_aged``: the wake's
    newest line (on the bound trailing-edge ring line) with the core of a ring one step old, as
    PteraSoftware's newest ring (so the two coincident lines have different cores); False: the bound
    core, so that they cancel but for the shed strength (as ours)."""
    s = Path(uvlm3d.__file__).read_text()
    # the copy lives outside the package: its relative imports become absolute
    s = re.sub(r"^(\s*)from \.(\w+) import", r"\1from flapwing.rom.\2 import", s, flags=re.M)
    # the segment factor of every kernel (induced velocities and the influence matrix)
    den = "((c2 + np.sqrt(abs(c4))) if c4 < 0 else np.sqrt(c2 * c2 + abs(c4)))"
    s = _replace(s, "    return (a1 * n2 - a2 * n1) / (n1 * n2 * np.sqrt(c2 * c2 + c4))",
                 f"    return (a1 * n2 - a2 * n1) / (n1 * n2 * {den})")
    s = _replace(s, "* (one / np.sqrt(c2 * c2 + c4))", f"* (one / {den})")
    # a negative c4 = -(r_c² |r0|²)² selects the algebraic kernel (c2 + r_c² |r0|²)
    s = _replace(s, "        seg[7, m] = r ** 4 * l2 * l2",
                 "        seg[7, m] = -(r ** 4 * l2 * l2) if r < SPLIT else r ** 4 * l2 * l2")
    consts = (f"SPLIT = {KERNEL_SPLIT * mean_chord!r}\nAGE_CORE = {bool(wake_cores)!r}\nRC0 = {0.03 * mean_chord!r}\n"
              f"LAMB = {PTERA_LAMB!r}\nSQUIRE = {PTERA_SQUIRE!r}\nNU = {PTERA_NU!r}\nDT_AGE = {float(dt)!r}\n"
              f"NEWEST_AGED = {bool(newest_aged)!r}\n")
    s = _replace(s, "log = logging.getLogger(__name__)", consts + "log = logging.getLogger(__name__)")
    if wake_cores:
        old = ("    for m in range(offset, k):\n"
               "        l2 = (seg[3, m] - seg[0, m]) ** 2 + (seg[4, m] - seg[1, m]) ** 2 + (seg[5, m] - seg[2, m]) ** 2\n")
        new = ("    if offset == 0 and rc != rc_first and AGE_CORE:  # the wake block (the only call with two cores)\n"
               "        m = 0\n"
               "        for i in range(n_rows + 1):\n"
               "            for j in range(ns):\n"
               "                ii = i if i < n_rows else n_rows - 1\n"
               "                r2 = RC0 ** 2 + 4.0 * LAMB * (NU + SQUIRE * abs(gam[ii, j])) * (ii + 1) * DT_AGE \\\n"
               "                    if i > 0 or NEWEST_AGED else RC0 ** 2\n"
               "                l2 = (seg[3, m] - seg[0, m]) ** 2 + (seg[4, m] - seg[1, m]) ** 2 + (seg[5, m] - seg[2, m]) ** 2\n"
               "                seg[7, m] = -(r2 * l2) ** 2\n"
               "                m += 1\n"
               "        for j in range(ns + 1):\n"
               "            for i in range(n_rows):\n"
               "                a = abs(gam[i, j - 1]) if j > 0 else abs(gam[i, j])\n"
               "                b = abs(gam[i, j]) if j < ns else abs(gam[i, j - 1])\n"
               "                r2 = RC0 ** 2 + 4.0 * LAMB * (NU + SQUIRE * 0.5 * (a + b)) * (i + 1) * DT_AGE\n"
               "                l2 = (seg[3, m] - seg[0, m]) ** 2 + (seg[4, m] - seg[1, m]) ** 2 + (seg[5, m] - seg[2, m]) ** 2\n"
               "                seg[7, m] = -(r2 * l2) ** 2\n"
               "                m += 1\n"
               "        return k\n") + old
        s = _replace(s, old, new)
        s = _replace(s, "            s32[7, k] = rc4 * l2 * l2",
                     "            s32[7, k] = seg[7, kk]  # each segment's own core")
    name = f"uvlm3d_ptera_{'cores' if wake_cores else 'bound'}{'' if newest_aged else '_newest_bound'}_{round(1 / dt)}"
    path = folder / f"{name}.py"
    path.write_text(s)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def run_ours(module, steps: int, wingbeats: int, bound_core: float | None = None, nc: int = NC, ns: int = NS) -> dict:
    """The case in ``module`` (rom.uvlm3d or a variant): force (n, 3) [N] wing frame, gamma (n, nc, ns),
    and what the post hoc force formulas need: the trailing-edge ring line's segment midpoints and
    vectors (n, ns, 3) [m] and the induced velocity there (n, ns, 3) [m/s], R, Ω, R^T V_∞."""
    n, dt, _t, rot, omega, lattice, params = peer.our_case(nc, ns, steps, wingbeats, FRACTION * peer.TIP_SPEED)
    te_mid, te_vec, te_vel = (np.zeros((n, ns, 3)) for _ in range(3))

    def record(k, st):
        nw = int(st.count[0]) - 1  # wake rings at this step's solve
        first = ((nw + 1) * ns + nw * (ns + 1) if nw > 0 else 0) + nc * ns  # the bound trailing-edge line's segments
        a, b = st.seg[:3, first:first + ns].T, st.seg[3:6, first:first + ns].T
        te_mid[k], te_vec[k] = 0.5 * (a + b), b - a
        te_vel[k] = module.velocity_field(st, te_mid[k])

    saved = module.BOUND_CORE
    try:
        if bound_core is not None:
            module.BOUND_CORE = bound_core
        h = module.simulate_wing(lattice, dt, n, rot, omega=omega, params=params, callback=record)
    finally:
        module.BOUND_CORE = saved
    return {"dt": dt, "rot": rot, "omega": omega, "force": h.force, "gamma": h.gamma, "te_mid": te_mid,
            "te_vec": te_vec, "te_vel": te_vel, "vinf": np.einsum("tji,j->ti", rot, params.freestream),
            "rho": params.air_density, "nc": nc, "ns": ns}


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
    base = run_ours(uvlm3d, steps, wingbeats, nc=nc, ns=ns)
    with tempfile.TemporaryDirectory() as tmp:
        module = variant_module(True, base["dt"], peer.CHORD, Path(tmp))
        cores = run_ours(module, steps, wingbeats, bound_core=0.03, nc=nc, ns=ns)
    return {"ptera": per_wingbeat(p["force_wing"], p["rot"], steps), "ours": per_wingbeat(base["force"], base["rot"], steps),
            "ours with PteraSoftware's choices": per_wingbeat(force_formulas(cores)["PteraSoftware's formula"],
                                                              cores["rot"], steps)}


def main(out: Path, quick: bool = False) -> dict:
    import logging

    logging.getLogger("pterasoftware").setLevel(logging.ERROR)
    logging.getLogger("flapwing.rom.uvlm3d").setLevel(logging.ERROR)
    t0 = time.time()
    mean_chord = peer.CHORD
    res = {"case": {"chordwise_panels": NC, "spanwise_panels": NS, "fraction_of_tip_speed": FRACTION},
           "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    p72 = run_ptera(72, 3)
    res["ptera_72"] = per_wingbeat(p72["force_wing"], p72["rot"], 72)
    base = run_ours(uvlm3d, 72, 3)
    with tempfile.TemporaryDirectory() as tmp:
        bound = run_ours(variant_module(False, base["dt"], mean_chord, Path(tmp)), 72, 3, bound_core=0.03)
        module = variant_module(True, base["dt"], mean_chord, Path(tmp))
        cores = run_ours(module, 72, 3, bound_core=0.03)
        wake_only = run_ours(module, 72, 3)  # our bound core: the trailing-edge line's two cores differ
        # the newest wake line with the bound core (the two coincident trailing-edge lines cancel)
        cancel = run_ours(variant_module(True, base["dt"], mean_chord, Path(tmp), newest_aged=False), 72, 3,
                          bound_core=0.03)
        newest = {}  # the newest line's core under step refinement, wingbeat 2 of 2
        for s in (72, 144):
            dt = 1.0 / (s * peer.FREQUENCY_HZ)
            for aged in (True, False):
                run = run_ours(variant_module(True, dt, mean_chord, Path(tmp), newest_aged=aged), s, 2, bound_core=0.03)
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
    study = {72: base} | {s: run_ours(uvlm3d, s, 2) for s in ((144,) if quick else (144, 288))}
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
