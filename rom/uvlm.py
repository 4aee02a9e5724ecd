"""Quasi-3D UVLM flight: one 2D vortex lattice per spanwise blade, coupled to the modal structure.

Each of ``n_blades`` equal-width strips of the actual planform (chord and leading edge from the
modal model's mesh) is a 2D problem of :mod:`rom.uvlm2d` in its own x-z plane, fixed in the wing
frame at y = y_b. The section's frame moves relative to the still air with the rigid-body
velocity of the rotating wing, Ω × (x, y_b, z) projected onto the plane,

    V_f(x, z) = (Ω_y z - Ω_z y_b,  Ω_x y_b - Ω_y x)      (V0 = (-Ω_z y_b, Ω_x y_b), w = Ω_y),

and the plate's camber line is the deformed chord, nodes (x_i, W(x_i, y_b)) moving with
(0, Ẇ) relative to the frame (W = Σ φ_k q_k). No spanwise flow (as in the paper). Panel forces
per unit span times the strip width act at the panel vortex points; they give Q_k = Σ F_z φ_k
(Eq. 12), the wing-frame force and the aerodynamic moment about O.

**Coupling.** Staggered with an implicit added mass. At t_n the UVLM is solved with the
structure state (q_n, q̇_n), giving the load Q_n, whose dΓ/dt term (second-order backward
differences) holds the fluid's added mass as a function of the *past* accelerations. Used as is
over the next step (plain explicit staggering) that lag makes the coupling unstable once the
added mass approaches the structure's: the paper's 40 mg wing survives, a 17 mg wing of the same
f₁ diverges within ten steps (VALIDATION.md). We therefore linearise the lumped-vortex system in
q̇ once for the undeformed blades, giving a modal added-mass matrix M_a (:func:`added_mass`),
and advance the structure with

    (1 + M_a) q̈ = [Eq. 9 terms] + Q_n + M_a q̈_lag,

q̈_lag the acceleration implied by the same backward difference: the lagged added mass inside Q_n
is replaced by an implicit one, exact where the linearisation holds and first-order consistent in
dt where it does not (large deflection, the shed vortex's position). No sub-iterations are needed,
so a step costs one UVLM solve; RK4 sub-steps keep ω_max h <= 0.3.

The lattice is the ``step_load`` of the coupled integrator (:mod:`rom.integrator`, advanced once
per output step); the blades of one step are advanced in parallel threads.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from .aero import AeroModel, LoadDistribution, Prepared, no_stage_load
from .blade_element import blade_strips
from .kinematics import Kinematics
from .loads import generalized_force, resultant
from .resolution import MemoryEstimate, sample_bytes, section_bytes
from .uvlm2d import PlateParams, UVLMParameters, backward_difference, plate_step


@dataclass(frozen=True, eq=False)
class UVLMGeometry:
    """Blades, panel nodes and the mode shapes sampled on them.

    y, width, chord, x_le : (n_b,) [m]; x_nodes : (n_b, N_p + 1) [m]; phi_nodes : (n_b, N_p + 1,
    n_modes) φ at the nodes; phi_vortex : (n_b, N_p, n_modes) φ at the panel vortex points.
    """

    y: np.ndarray
    width: np.ndarray
    chord: np.ndarray
    x_le: np.ndarray
    x_nodes: np.ndarray
    phi_nodes: np.ndarray
    phi_vortex: np.ndarray


def uvlm_geometry(model, params: UVLMParameters, n_modes: int) -> UVLMGeometry:
    """Cut the planform of a :class:`modal.ModalModel` into blades and panels."""
    nb, npan = params.n_blades, params.n_panels
    y, width, x_le, chord = blade_strips(model, nb)
    frac = np.linspace(0.0, 1.0, npan + 1)
    x_nodes = x_le[:, None] + chord[:, None] * frac[None, :]
    x_vortex = x_nodes[:, :-1] + 0.25 * np.diff(x_nodes, axis=1)
    sample = np.concatenate([
        np.column_stack([x_nodes.ravel(), np.repeat(y, npan + 1)]),
        np.column_stack([x_vortex.ravel(), np.repeat(y, npan)]),
    ])
    phi = model.evaluate(sample).phi[:, :n_modes]
    n_nodes = nb * (npan + 1)
    return UVLMGeometry(y, width, chord, x_le, x_nodes,
                        phi[:n_nodes].reshape(nb, npan + 1, n_modes).copy(),
                        phi[n_nodes:].reshape(nb, npan, n_modes).copy())


#: Constant inputs of the compiled strip UVLM: blades y, width (n_b,) [m]; x_nodes (n_b, N_p + 1) [m];
#: phi_nodes (n_b, N_p + 1, n_modes), phi_vortex (n_b, N_p, n_modes); rco (n_b,) cut-off radii [m];
#: rho [kg m^-3]; shed_fraction [-]; dt the output step [s]; added_mass M_a (n_modes, n_modes).
StripKernel = namedtuple("StripKernel", ["y", "width", "x_nodes", "phi_nodes", "phi_vortex", "rco", "rho",
                                         "shed_fraction", "dt", "added_mass"])
#: The lattice's state: wake (n_b, n_wake, 3) (x, z, Γ) per blade, n_wake (n_b,) in use; gam,
#: gprev, gprev2 (n_b, N_p) bound strengths now, one and two steps ago; force, points (n_b, N_p, 2)
#: panel forces per unit span [N/m] and their points; dq1, dq2 (n_modes,) q̇ one and two steps ago;
#: scratch (n_b, 2, N_p, 3) each blade's panel forces and points in 3D, for Eq. 12 and the moment;
#: history (n_steps, n_b, N_p, 2) the panel forces (x, z) [N] (per unit span times the strip width)
#: of output step ``step % n_steps``: after the run, the last wingbeat's (the load distribution).
StripState = namedtuple("StripState", ["wake", "n_wake", "gam", "gprev", "gprev2", "force", "points", "dq1", "dq2",
                                       "scratch", "history"])


@njit(cache=True, parallel=True)
def strip_step(g, st, q, dq, om, step, Q, total):
    """Solve every blade's UVLM at one instant; Q (n_m,) Eq. 12, total (6,) force (3) and moment (3)
    about O (both overwritten)."""
    # locals, not tuple attributes, inside the parallel loop: numba's parfors drop writes made
    # through a named tuple's array attributes
    y, width, x_nodes, phi_nodes, phi_vortex, rco = g.y, g.width, g.x_nodes, g.phi_nodes, g.phi_vortex, g.rco
    dt, rho, shed_fraction = g.dt, g.rho, g.shed_fraction
    wake, n_wakes, gam, gprev, gprev2, force, points = st.wake, st.n_wake, st.gam, st.gprev, st.gprev2, st.force, \
        st.points
    scratch = st.scratch
    nb, nn = x_nodes.shape
    nm = q.size
    blade_q = np.zeros((nb, nm))
    blade_total = np.zeros((nb, 6))
    for b in prange(nb):
        nodes = np.empty((nn, 2))
        vdef = np.zeros((nn, 2))
        for i in range(nn):
            w = 0.0
            dw = 0.0
            for m in range(nm):
                w += phi_nodes[b, i, m] * q[m]
                dw += phi_nodes[b, i, m] * dq[m]
            nodes[i, 0] = x_nodes[b, i]
            nodes[i, 1] = w
            vdef[i, 1] = dw
        par = PlateParams(dt, rho, rco[b], shed_fraction)
        n_wake, _ = plate_step((nodes, vdef), (-om[2] * y[b], om[0] * y[b], om[1]), par, wake[b],
                               n_wakes[b], (gam[b], gprev[b], gprev2[b]), step, (force[b], points[b]))
        n_wakes[b] = n_wake
        # the panel forces (fx, 0, fz) of the strip at (px, y_b, pz)
        f3, r3 = scratch[b, 0], scratch[b, 1]
        for i in range(nn - 1):
            f3[i, 0] = force[b, i, 0] * width[b]
            f3[i, 1] = 0.0
            f3[i, 2] = force[b, i, 1] * width[b]
            r3[i, 0] = points[b, i, 0]
            r3[i, 1] = y[b]
            r3[i, 2] = points[b, i, 1]
        resultant(r3, f3, blade_total[b])
        generalized_force(f3, phi_vortex[b], blade_q[b])
        for i in range(nn - 1):
            gprev2[b, i] = gprev[b, i]
            gprev[b, i] = gam[b, i]
    for m in range(nm):
        Q[m] = 0.0
    for k in range(6):
        total[k] = 0.0
    for b in range(nb):
        for m in range(nm):
            Q[m] += blade_q[b, m]
        for k in range(6):
            total[k] += blade_total[b, k]


@njit(cache=True)
def added_mass(x_nodes, phi_nodes, phi_vortex, width, rho, shed_fraction):
    """Modal added-mass matrix M_a (n_m, n_m) of the undeformed blades: Q = -M_a q̈ is the part of
    the UVLM load that the pressure's dΓ/dt term gives for a modal acceleration, from the same
    lumped-vortex system (bound vortices, a shed vortex a ``shed_fraction`` of a panel behind the
    trailing edge, Kelvin) linearised in q̇."""
    nb, nn = x_nodes.shape
    npan = nn - 1
    nm = phi_nodes.shape[2]
    ma = np.zeros((nm, nm))
    for b in range(nb):
        x = x_nodes[b]
        px = x[:-1] + 0.25 * (x[1:] - x[:-1])
        cx = x[:-1] + 0.75 * (x[1:] - x[:-1])
        ds = x[1:] - x[:-1]
        sx = x[npan] + shed_fraction * ds[npan - 1]
        A = np.zeros((npan + 1, npan + 1))
        B = np.zeros((npan + 1, nm))
        for i in range(npan):
            for j in range(npan):
                A[i, j] = -1.0 / (2.0 * np.pi * (cx[i] - px[j]))
            A[i, npan] = -1.0 / (2.0 * np.pi * (cx[i] - sx))
            for m in range(nm):  # rhs gains + (deformation velocity at the control point) · n
                B[i, m] = 0.25 * phi_nodes[b, i, m] + 0.75 * phi_nodes[b, i + 1, m]
        for j in range(npan + 1):
            A[npan, j] = 1.0
        dgam = np.linalg.solve(A, B)  # ∂Γ/∂q̇ (npan + 1, nm)
        cum = np.zeros(nm)
        for i in range(npan):
            for k in range(nm):
                for m in range(nm):  # the same potential jump as plate_step: Σ_{j<i} + half of panel i
                    ma[k, m] -= rho * width[b] * ds[i] * phi_vortex[b, i, k] * (cum[m] + 0.5 * dgam[i, m])
            for m in range(nm):
                cum[m] += dgam[i, m]
    return ma


@njit(cache=True)
def strip_step_load(g, st, q, dq, om, step, G, loads):
    """Step hook (rom.aero): advance the lattice once and hold its load over the step, with the
    implicit added mass: G = Q + M_a q̈_lag, where -M_a q̈_lag is the added-mass part Q already holds
    (q̈_lag: the acceleration implied by the fluid's backward difference of Γ at this step)."""
    nm = q.size
    Q = np.zeros(nm)
    strip_step(g, st, q, dq, om, step, Q, loads)
    force, width, history = st.force, g.width, st.history
    row = step % history.shape[0]
    for b in range(force.shape[0]):  # the same products strip_step summed
        for i in range(force.shape[1]):
            history[row, b, i, 0] = force[b, i, 0] * width[b]
            history[row, b, i, 1] = force[b, i, 1] * width[b]
    lag = np.empty(nm)
    for m in range(nm):
        lag[m] = backward_difference(dq[m], st.dq1[m], st.dq2[m], step, g.dt)
    for m in range(nm):
        gm = Q[m]
        for j in range(nm):
            gm += g.added_mass[m, j] * lag[j]
        G[m] += gm
    for m in range(nm):
        st.dq2[m] = st.dq1[m]
        st.dq1[m] = dq[m]


def check_time_step(geom: UVLMGeometry, kinematics: Kinematics, dt: float) -> None:
    """Refuse a step in which the air crosses a blade's chord (a shed vortex would jump the plate)."""
    t = np.linspace(0.0, kinematics.period, 256, endpoint=False)
    om = kinematics.evaluate(t).angular_velocity  # (n_t, 3)
    # largest frame speed over each blade's chord: at its leading or trailing edge
    worst = 0.0
    for x in (geom.x_le, geom.x_le + geom.chord):
        vx = -om[:, 2:3] * geom.y[None, :]
        vz = om[:, 0:1] * geom.y[None, :] - om[:, 1:2] * x[None, :]
        worst = max(worst, float((np.hypot(vx, vz) * dt / geom.chord[None, :]).max()))
    if worst >= 1.0:
        raise ValueError(f"the time step is too large: the air crosses {worst:.3g} chords of a blade per step, so a "
                         "shed wake vortex would cross the plate in one step; use more steps per wingbeat")


def prepare(model, params: UVLMParameters, setup) -> Prepared:
    """Blades, panels, the modes sampled on them, the time-step check and M_a (rom.aero)."""
    nm = setup.structure.n_modes
    geom = uvlm_geometry(model, params, nm)
    if np.any(geom.chord <= 0):
        raise ValueError("a blade has zero chord: the planform must have a positive chord at every station")
    check_time_step(geom, setup.kinematics, setup.dt)
    ma = added_mass(geom.x_nodes, geom.phi_nodes, geom.phi_vortex, geom.width, params.air_density,
                    params.shed_fraction) if params.implicit_added_mass else np.zeros((nm, nm))
    nb, npan = params.n_blades, params.n_panels
    kernel = StripKernel(geom.y, geom.width, geom.x_nodes, geom.phi_nodes, geom.phi_vortex, params.cutoff * geom.chord,
                         float(params.air_density), float(params.shed_fraction), float(setup.dt), ma)
    state = StripState(np.zeros((nb, params.n_wake, 3)), np.zeros(nb, np.int64), np.zeros((nb, npan)),
                       np.zeros((nb, npan)), np.zeros((nb, npan)), np.zeros((nb, npan, 2)), np.zeros((nb, npan, 2)),
                       np.zeros(nm), np.zeros(nm), np.zeros((nb, 2, npan, 3)),
                       np.zeros((setup.n_steps, nb, npan, 2)))
    return Prepared(kernel, state, ma, {"n_blades": params.n_blades, "n_panels": params.n_panels,
                                        "n_wake": params.n_wake, "cutoff": params.cutoff,
                                        "added_mass_diagonal": np.diag(ma).tolist()})


def load_distribution(prepared: Prepared, setup, result) -> LoadDistribution:
    """The panel forces of the last wingbeat (rom.aero), recorded by the step hook: at each panel's
    vortex point (undeformed x, the blade's y); each panel's cell is its blade's band y ± dy/2 and
    its equal share of the local chord."""
    g, history = prepared.kernel, prepared.state.history  # (n_steps, n_b, N_p, 2)
    nb, npan = history.shape[1:3]
    x = g.x_nodes[:, :-1] + 0.25 * np.diff(g.x_nodes, axis=1)  # (n_b, N_p) vortex points [m]
    points = np.column_stack([x.ravel(), np.repeat(g.y, npan)])
    loads = np.zeros((history.shape[0], nb * npan, 3))
    loads[..., 0] = history[..., 0].reshape(-1, nb * npan)
    loads[..., 2] = history[..., 1].reshape(-1, nb * npan)
    half = np.repeat(0.5 * g.width, npan)
    frac = np.tile(np.arange(npan), nb) / npan
    cells = np.column_stack([points[:, 1] - half, points[:, 1] + half, frac, frac + 1.0 / npan])
    return LoadDistribution(points, loads, cells)


def memory_estimate(model, params: UVLMParameters, setup) -> MemoryEstimate:
    """Bytes a strip-UVLM flight allocates at most (rom.aero), from sizes only: the modes sampled at
    the n_b (2 N_p + 1) nodes and vortex points and the chord sections of the blades
    (:func:`rom.resolution.sample_bytes`, ``section_bytes``), the blades' geometry and scratch, the
    wakes (n_b, n_wake, 3), the panel-force history (n_steps, n_b, N_p, 2) with the final state's copy
    of it and the state, and the load distribution made from it (n_steps, n_b N_p, 3)."""
    nb, npan, nm = float(params.n_blades), float(params.n_panels), float(setup.structure.n_modes)
    panels = nb * npan
    modes = sample_bytes(model, nb * (2.0 * npan + 1.0)) + section_bytes(model, nb)
    blades = 8.0 * (panels * (6.0 * nm + 45.0) + nb * (12.0 * 256.0 + 8.0 * nm + 20.0))
    wake = 2.0 * 8.0 * 3.0 * nb * params.n_wake
    history = 8.0 * setup.n_steps * panels * (2.0 * 2.0 + 3.0 + 1.0)
    return MemoryEstimate(f"uvlm {params.n_blades} blades x {params.n_panels} panels", (
        ("sampled modes", modes), ("blades", blades), ("wakes", wake), ("load history", history)),
        "use fewer --blades, --panels or --wake-vortices")


def from_config(config) -> UVLMParameters:
    return UVLMParameters(n_panels=config.panels, n_wake=config.wake_vortices, cutoff=config.cutoff,
                          n_blades=config.blades or UVLMParameters.n_blades, air_density=config.air_density)


MODEL = AeroModel("uvlm", UVLMParameters, 200, StripKernel, prepare, strip_step_load, no_stage_load, from_config,
                  "quasi-3D unsteady vortex lattice (a 2D lattice with a free wake per blade, Sec. II B 3)",
                  load_distribution=load_distribution, warm_start=True, memory_estimate=memory_estimate)
