"""One output step of the lattice (:func:`lattice_step`) and the model's step hook.

The step is a sequence of stages, each a compiled function: the frame at t_n; the deformed lattice
and its trailing-edge ring line; the wake in the wing frame and its segments; the wake's velocities
on the wing; the solve (non-penetration) and the bound segments; the bound velocities at the load
points; the wake's convection velocities; the loads; convect and shed (the package docstring).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from ..loads import generalized_force, resultant
from ..uvlm2d import backward_difference
from .biot_savart import block_velocities32, velocities, velocities32
from .lattice import Lattice, air_velocity, deformed_lattice, load_point_values, trailing_edge_ring_line
from .parameters import (CONVECTION_CORES, CORE_AGES, CORE_LAWS, LAMB_OSEEN, NEWEST_LINE_CORES,
                         UVLM3DParameters)
from .segments import (age_cores, chordwise_segment, core_term, grid_segments, ring_matrix, segment_count,
                       spanwise_segment, squared_length, wake_segment_count)

NEWEST_BOUND = NEWEST_LINE_CORES.index("bound")
CONVECTION_WAKE = CONVECTION_CORES.index("wake")

#: Constant inputs: corners (2, nc + 1, ns + 1, 2 + n_modes) (Lattice); load_phi (n_load, n_modes);
#: frame (n_frame, 4, 3): rows 0-2 R (wing -> inertial) and row 3 V_∞ [m/s] (inertial) at the output
#: steps, indexed by step % n_frame; rho [kg m^-3]; rc the wake's core radius, rc_bound the bound
#: segments' [m]; dt [s]; free_wake 1/0; added_mass M_a (n_modes, n_modes); core_growth [m²] and
#: core_squire [s]: a wake core's r_c² grows by core_growth + core_squire |Γ| per step of age
#: (4 λ ν_w dt and 4 λ a dt, :class:`UVLM3DParameters`); core_law, bound_core_law, newest_line,
#: newest_line_law, convection_core, core_age: the indices of those options
#: (:class:`UVLM3DParameters`) in :data:`.parameters.CORE_LAWS`, ``NEWEST_LINE_CORES``,
#: ``CONVECTION_CORES``, ``CORE_AGES``.
Lattice3DKernel = namedtuple("Lattice3DKernel", ["corners", "load_phi", "frame", "rho", "rc", "rc_bound", "dt",
                                                 "free_wake", "added_mass", "core_growth", "core_squire",
                                                 "core_law", "bound_core_law", "newest_line", "newest_line_law",
                                                 "convection_core", "core_age"])
#: The lattice's state: wake (n_max + 1, ns + 1, 3) corner lines in the inertial frame [m], newest
#: first; wake_gamma (n_max, ns) ring strengths [m²/s]; count (3,) int64: rings in use, rings ever
#: shed, segments of the last solve in use; seg (8, n_seg_max) those segments (wake then bound, wing
#: frame at the last step's t_n, :mod:`.segments`); gamma (3, nc, ns) bound ring strengths now, one
#: and two steps ago; forces, points (n_load, 3) load-point forces [N] and positions [m], wing frame;
#: panel (nc, ns, 3) the same forces per panel [N]; dq_hist (2, n_modes) q̇ one and two steps ago.
Lattice3DState = namedtuple("Lattice3DState", ["wake", "wake_gamma", "count", "seg", "gamma", "forces", "points",
                                               "panel", "dq_hist"])


def new_state(lattice: Lattice, n_wake_max: int, n_modes: int) -> Lattice3DState:
    """The state of a lattice at rest with room for ``n_wake_max`` wake rings per column."""
    nc, ns = lattice.shape
    n_load = lattice.load_phi.shape[0]
    n_seg = segment_count(n_wake_max, ns) + segment_count(nc, ns)
    return Lattice3DState(np.zeros((n_wake_max + 1, ns + 1, 3)), np.zeros((n_wake_max, ns)), np.zeros(3, np.int64),
                          np.zeros((8, n_seg)), np.zeros((3, nc, ns)), np.zeros((n_load, 3)), np.zeros((n_load, 3)),
                          np.zeros((nc, ns, 3)), np.zeros((2, n_modes)))


def make_kernel(lattice: Lattice, frame: np.ndarray, params: UVLM3DParameters, dt: float,
                added: np.ndarray) -> Lattice3DKernel:
    """The compiled lattice's constant inputs: ``frame`` (n_frame, 4, 3) (:data:`Lattice3DKernel`),
    the options of ``params`` (cores as fractions of the lattice's mean chord), step dt [s], M_a
    ``added`` (n_modes, n_modes)."""
    return Lattice3DKernel(lattice.corners, lattice.load_phi, np.ascontiguousarray(frame, dtype=float),
                           float(params.air_density), float(params.core_radius * lattice.mean_chord),
                           float(params.bound_core * lattice.mean_chord), float(dt), int(bool(params.free_wake)),
                           np.ascontiguousarray(added, dtype=float),
                           float(4.0 * LAMB_OSEEN * params.wake_viscosity * dt),
                           float(4.0 * LAMB_OSEEN * params.squire_coefficient * dt), CORE_LAWS.index(params.core_law),
                           CORE_LAWS.index(params.bound_core_law), NEWEST_LINE_CORES.index(params.newest_line_core),
                           CORE_LAWS.index(params.newest_line_law), CONVECTION_CORES.index(params.convection_core),
                           CORE_AGES.index(params.core_age))


@njit(cache=True)
def frame_at(frame, step):
    """The frame of the step, f (4, 3) (rows R wing -> inertial, then V_∞), and R^T V_∞ (3,) [m/s]."""
    f = frame[step % frame.shape[0]]
    rot = f[:3]
    vinf = np.empty(3)
    for c in range(3):
        vinf[c] = rot[0, c] * f[3, 0] + rot[1, c] * f[3, 1] + rot[2, c] * f[3, 2]
    return f, vinf


@njit(cache=True)
def wake_in_wing_frame(wake, nw, rot, te_line):
    """Make the trailing-edge ring line te_line (ns + 1, 3) (wing frame) the newest line of ``wake``
    (inertial) and return the wake's nw + 1 lines in the wing frame (nw + 1, ns + 1, 3) [m]."""
    ns = te_line.shape[0] - 1
    for j in range(ns + 1):
        for c in range(3):
            wake[0, j, c] = rot[c, 0] * te_line[j, 0] + rot[c, 1] * te_line[j, 1] + rot[c, 2] * te_line[j, 2]
    wk = np.empty((nw + 1, ns + 1, 3))
    for k in range(nw + 1):
        for j in range(ns + 1):
            for c in range(3):
                wk[k, j, c] = rot[0, c] * wake[k, j, 0] + rot[1, c] * wake[k, j, 1] + rot[2, c] * wake[k, j, 2]
    return wk


@njit(cache=True)
def wake_segments(g, st, wk):
    """The wake's segments (wing frame ``wk``) into st.seg[:, :n_wseg], their cores grown with age;
    returns n_wseg."""
    nw = st.count[0]
    wake_gamma, seg = st.wake_gamma, st.seg
    n_wseg = wake_segment_count(nw, wake_gamma.shape[1])
    if nw > 0:
        rc_first = g.rc_bound if g.newest_line == NEWEST_BOUND else g.rc
        grid_segments(wk, wake_gamma, nw, seg, 0, g.rc, rc_first)
        if g.core_growth > 0.0 or g.core_squire > 0.0:
            age_cores(g, seg, wake_gamma, nw)
    return n_wseg


@njit(cache=True)
def wake_velocities_on_wing(g, seg, n_wseg, ns, wing, s32):
    """The wake's velocities (n, 3) [m/s] at the wing targets (n, 3): its newest line's (on the
    trailing-edge ring line, where it must cancel the bound trailing segments) in double precision,
    the rest of the wake's (every segment with at least the wake's core) in single precision. Copies
    those segments into s32[:, :n_far], where the wake's convection velocities use them again."""
    n_far = n_wseg - ns if n_wseg > 0 else 0
    for k in range(n_far):
        for r in range(8):
            s32[r, k] = seg[r, ns + k]
    vwing = np.zeros((wing.shape[0], 3))
    if n_wseg > 0:
        velocities(g.newest_line_law, wing, seg, ns, vwing)
        v32 = np.zeros((wing.shape[0], 3), np.float32)
        velocities32(g.core_law, wing.astype(np.float32), s32, n_far, v32)
        for p in range(wing.shape[0]):
            for c in range(3):
                vwing[p, c] += v32[p, c]
    return vwing


@njit(cache=True)
def solve(g, st, deformed, motion, vwing, n_wseg):
    """Non-penetration at the collocation points, A Γ = -(u_kin + v_wake) · n: the bound ring
    strengths into st.gamma[0] (returned, (nc, ns) [m²/s]) and the bound segments into
    st.seg[:, n_wseg:]. deformed: :func:`.lattice.deformed_lattice`'s arrays (the ring corners with
    the trailing-edge ring line); motion: (R^T V_∞ (3,), Ω (3,)); vwing: the wake's velocities."""
    pos, _, col, vcol, nrm, _ = deformed
    vinf, om = motion
    nc, ns = col.shape[0], col.shape[1]
    rhs = np.empty(nc * ns)
    for i in range(nc):
        for j in range(ns):
            p = i * ns + j
            ux, uy, uz = air_velocity(vinf, om, col[i, j, 0], col[i, j, 1], col[i, j, 2], vcol[i, j])
            ux += vwing[p, 0]
            uy += vwing[p, 1]
            uz += vwing[p, 2]
            rhs[p] = -(ux * nrm[i, j, 0] + uy * nrm[i, j, 1] + uz * nrm[i, j, 2])
    ring = pos[1]
    a = ring_matrix(col, nrm, ring, g.rc_bound, g.bound_core_law)
    sol = np.linalg.solve(a, rhs)
    gam = st.gamma[0]
    for i in range(nc):
        for j in range(ns):
            gam[i, j] = sol[i * ns + j]
    grid_segments(ring, gam, nc, st.seg, n_wseg, g.rc_bound, g.rc_bound)
    return gam


@njit(cache=True)
def load_point_velocities(g, seg, n_wseg, n_all, load, vload):
    """Add the velocities of the bound segments seg[:, n_wseg:n_all] at the load points (n_load, 3)
    to vload (the wake's there)."""
    velocities(g.bound_core_law, load, np.ascontiguousarray(seg[:, n_wseg:n_all]), n_all - n_wseg, vload)


@njit(cache=True)
def convection_velocities(g, seg, wk, s32, n_wseg):
    """The velocities (n_wp, 3) float32 [m/s] at the wake's corners wk (nw + 1, ns + 1, 3), line by
    line, from every segment in single precision: the wake's (s32[:, :n_far], copied by
    :func:`wake_velocities_on_wing`), then its newest line and the bound segments, copied here with
    the wake's core and law (``convection_core`` "wake") or their own. Empty for a prescribed wake."""
    nw, ns = wk.shape[0] - 1, wk.shape[1] - 1
    n_all = s32.shape[1]
    n_far = n_wseg - ns if n_wseg > 0 else 0
    n_wp = (nw + 1) * (ns + 1) if g.free_wake else 0
    vcorner = np.zeros((n_wp, 3), np.float32)
    if n_wp == 0:
        return vcorner
    own = g.convection_core != CONVECTION_WAKE
    rc4 = g.rc ** 4
    for k in range(n_far, n_all):
        kk = k - n_far if k < n_wseg else k  # the newest line, then the bound block
        for r in range(7):
            s32[r, k] = seg[r, kk]
        s32[7, k] = seg[7, kk] if own else core_term(rc4, squared_length(seg, kk))
    corners32 = np.empty((n_wp, 3), np.float32)
    for k in range(n_wp):
        kk, j = k // (ns + 1), k % (ns + 1)
        for c in range(3):
            corners32[k, c] = wk[kk, j, c]
    laws = (g.core_law, g.newest_line_law, g.bound_core_law) if own else (g.core_law, g.core_law, g.core_law)
    block_velocities32(laws, (n_far, n_wseg, n_all), corners32, s32, vcorner)
    return vcorner


@njit(cache=True)
def aerodynamic_loads(g, st, deformed, motion, at_loads, n_wseg, step):
    """Kutta-Joukowski on the bound segments, F = ρ Γ_s (V × l) with V the air's velocity relative to
    the segment's midpoint, plus the unsteady pressure term ρ ΔS n dΦ/dt per panel, into st.forces,
    st.points (n_load, 3) and st.panel (nc, ns, 3) (wing frame). at_loads: the load points and the
    air's induced velocities there, (n_load, 3) each."""
    rho, dt = g.rho, g.dt
    seg, gamma, forces, points, panel = st.seg, st.gamma, st.forces, st.points, st.panel
    _, vel, _, _, nrm, area = deformed
    vinf, om = motion
    load, vload = at_loads
    nc, ns = gamma.shape[1], gamma.shape[2]
    n_span = nc * ns
    for m in range(forces.shape[0]):
        x, y, z = load[m, 0], load[m, 1], load[m, 2]
        # the segment, and the deformation velocity at its midpoint: mean of its ring corners'
        if m < n_span:
            i, j = m // ns, m % ns
            k = spanwise_segment(n_wseg, ns, i, j)
            dw = 0.5 * (vel[1, i, j] + vel[1, i, j + 1])
        else:
            j, i = (m - n_span) // nc, (m - n_span) % nc
            k = chordwise_segment(n_wseg, nc, ns, i, j)
            dw = 0.5 * (vel[1, i, j] + vel[1, i + 1, j])
        ux, uy, uz = air_velocity(vinf, om, x, y, z, dw)
        ux += vload[m, 0]
        uy += vload[m, 1]
        uz += vload[m, 2]
        lx, ly, lz = seg[3, k] - seg[0, k], seg[4, k] - seg[1, k], seg[5, k] - seg[2, k]
        s = rho * seg[6, k]
        forces[m, 0] = s * (uy * lz - uz * ly)
        forces[m, 1] = s * (uz * lx - ux * lz)
        forces[m, 2] = s * (ux * ly - uy * lx)
        points[m, 0] = x
        points[m, 1] = y
        points[m, 2] = z
    gam, g1, g2 = gamma[0], gamma[1], gamma[2]
    for i in range(nc):
        for j in range(ns):
            mid = 0.5 * (gam[i, j] + (gam[i - 1, j] if i > 0 else 0.0))
            mid1 = 0.5 * (g1[i, j] + (g1[i - 1, j] if i > 0 else 0.0))
            mid2 = 0.5 * (g2[i, j] + (g2[i - 1, j] if i > 0 else 0.0))
            dphi = backward_difference(mid, mid1, mid2, step, dt)
            m = i * ns + j
            for c in range(3):
                forces[m, c] += rho * area[i, j] * dphi * nrm[i, j, c]
    for i in range(nc):
        for j in range(ns):
            for c in range(3):
                panel[i, j, c] = forces[i * ns + j, c]
    for j in range(ns + 1):  # a chordwise segment's force shared by the panels on its two sides
        for i in range(nc):
            m = n_span + j * nc + i
            share = 1.0 if (j == 0 or j == ns) else 0.5
            for c in range(3):
                if j > 0:
                    panel[i, j - 1, c] += share * forces[m, c]
                if j < ns:
                    panel[i, j, c] += share * forces[m, c]


@njit(cache=True)
def convect_and_shed(g, st, f, vcorner):
    """Move every wake line with the local velocity in the inertial frame, X <- X + dt (R v + V_∞)
    (f: the step's frame, :func:`frame_at`), shed the trailing-edge rings (the newest wake ring takes
    their strengths), drop the oldest ring beyond the wake's length, and age the bound strengths."""
    wake, wake_gamma, count, gamma = st.wake, st.wake_gamma, st.count, st.gamma
    dt, free_wake = g.dt, g.free_wake
    rot = f[:3]
    nc, ns = gamma.shape[1], gamma.shape[2]
    nw, n_max = count[0], wake_gamma.shape[0]
    n_new = nw + 1 if nw + 1 <= n_max else n_max
    for k in range(n_new, 0, -1):  # line k-1 moves to line k, oldest first so nothing is overwritten
        for j in range(ns + 1):
            vx, vy, vz = f[3, 0], f[3, 1], f[3, 2]
            if free_wake:
                u = vcorner[(k - 1) * (ns + 1) + j]
                vx += rot[0, 0] * u[0] + rot[0, 1] * u[1] + rot[0, 2] * u[2]
                vy += rot[1, 0] * u[0] + rot[1, 1] * u[1] + rot[1, 2] * u[2]
                vz += rot[2, 0] * u[0] + rot[2, 1] * u[1] + rot[2, 2] * u[2]
            wake[k, j, 0] = wake[k - 1, j, 0] + dt * vx
            wake[k, j, 1] = wake[k - 1, j, 1] + dt * vy
            wake[k, j, 2] = wake[k - 1, j, 2] + dt * vz
    for k in range(n_new - 1, 0, -1):
        for j in range(ns):
            wake_gamma[k, j] = wake_gamma[k - 1, j]
    gam, g1, g2 = gamma[0], gamma[1], gamma[2]
    for j in range(ns):
        wake_gamma[0, j] = gam[nc - 1, j]
    count[0] = n_new
    count[1] += 1
    for i in range(nc):
        for j in range(ns):
            g2[i, j] = g1[i, j]
            g1[i, j] = gam[i, j]


@njit(cache=True)
def lattice_step(g, st, q, dq, om, step, Q, total):
    """Advance the lattice once at t_n = step dt: solve, loads, convect and shed (package docstring).

    Q (n_modes,) Eq. 12 and total (6,) force [N] and moment about O [N m], wing frame (both
    overwritten). om = (Ω_x, Ω_y, Ω_z) [rad/s], wing frame.
    """
    f, vinf = frame_at(g.frame, step)
    motion = (vinf, om)
    deformed = deformed_lattice(g.corners, q, dq)
    pos, vel = deformed[0], deformed[1]
    nc, ns = pos.shape[1] - 1, pos.shape[2] - 1
    npan = nc * ns
    ring = pos[1]
    trailing_edge_ring_line(pos[0, nc], vel[0, nc], vinf, om, g.dt, ring[nc])
    wk = wake_in_wing_frame(st.wake, st.count[0], f[:3], ring[nc])
    n_wseg = wake_segments(g, st, wk)
    n_all = n_wseg + segment_count(nc, ns)
    st.count[2] = n_all

    # wing targets: the collocation points, then the load points (:func:`.lattice.load_point_values`)
    n_load = st.forces.shape[0]
    wing = np.empty((npan + n_load, 3))
    wing[:npan] = deformed[2].reshape(npan, 3)
    wing[npan:] = load_point_values(ring)
    s32 = np.empty((8, n_all), np.float32)
    vwing = wake_velocities_on_wing(g, st.seg, n_wseg, ns, wing, s32)
    solve(g, st, deformed, motion, vwing, n_wseg)
    load, vload = wing[npan:], vwing[npan:]
    load_point_velocities(g, st.seg, n_wseg, n_all, load, vload)
    vcorner = convection_velocities(g, st.seg, wk, s32, n_wseg)
    aerodynamic_loads(g, st, deformed, motion, (load, vload), n_wseg, step)
    for m in range(Q.size):
        Q[m] = 0.0
    for k in range(6):
        total[k] = 0.0
    generalized_force(st.forces, g.load_phi, Q)
    resultant(st.points, st.forces, total)
    convect_and_shed(g, st, f, vcorner)


@njit(cache=True)
def uvlm3d_step_load(g, st, q, dq, om, step, G, loads):
    """Step hook (rom.aero): advance the lattice once; G = Q + M_a q̈_lag (as rom.uvlm)."""
    nm = q.size
    Q = np.zeros(nm)
    lattice_step(g, st, q, dq, om, step, Q, loads)
    added, hist, dt = g.added_mass, st.dq_hist, g.dt
    lag = np.empty(nm)
    for m in range(nm):
        lag[m] = backward_difference(dq[m], hist[0, m], hist[1, m], step, dt)
    for m in range(nm):
        gm = Q[m]
        for j in range(nm):
            gm += added[m, j] * lag[j]
        G[m] += gm
    for m in range(nm):
        hist[1, m] = hist[0, m]
        hist[0, m] = dq[m]
