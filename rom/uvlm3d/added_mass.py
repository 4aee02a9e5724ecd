"""The lattice's modal added mass M_a, the implicit part of the coupling (:mod:`rom.uvlm` does the same)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .biot_savart import VATISTAS
from .lattice import Lattice, deformed_lattice, trailing_edge_air_velocity
from .parameters import SHED_FRACTION, UVLM3DParameters
from .segments import ring_matrix


@njit(cache=True)
def added_mass(corners, load_phi, rho, rc, te_offset, law=VATISTAS):
    """Modal added-mass matrix M_a (n_m, n_m) of the undeformed lattice: Q = -M_a q̈ is the part of
    the load that the unsteady pressure term gives for a modal acceleration, from the same ring
    system (no wake: the trailing-edge ring segments are the starting vortex) linearised in q̇:
    ∂Γ/∂q̇_m = A⁻¹ φ_m(collocation) · n_z, M_a[k, m] = -ρ Σ_p ΔS_p n_z,p φ_k(p) ∂Φ_p/∂q̇_m, with the
    bound core rc [m] and core law of index ``law`` and the trailing-edge ring line at the trailing
    edge plus te_offset (ns + 1, 3) [m]: zero is the lattice at rest (the first step of a flight);
    :func:`.model.prepare` passes the wingbeat's mean offset (:func:`mean_trailing_edge_offset`),
    since M_a grows with the trailing-edge ring's length (20 x 10 panels, paper's wing: 0.29 at zero
    length, 0.37 at one panel) and an M_a 20 % short of the lattice's leaves a lagged added mass that
    made the flexible wing's coupling diverge slowly."""
    nc, ns = corners.shape[1] - 1, corners.shape[2] - 1
    nm = corners.shape[3] - 2
    zero = np.zeros(nm)
    pos, vel, col, vcol, nrm, area = deformed_lattice(corners, zero, zero)
    ring = pos[1]
    for j in range(ns + 1):
        for c in range(3):
            ring[nc, j, c] = pos[0, nc, j, c] + te_offset[j, c]
    a = ring_matrix(col, nrm, ring, rc, law)
    b = np.zeros((nc * ns, nm))
    for i in range(nc):
        for j in range(ns):
            for m in range(nm):  # Ẇ of mode m at the collocation point (bilinear, as deformed_lattice)
                b[i * ns + j, m] = nrm[i, j, 2] * 0.5 * (
                    0.25 * (corners[0, i, j, 2 + m] + corners[0, i, j + 1, 2 + m])
                    + 0.75 * (corners[0, i + 1, j, 2 + m] + corners[0, i + 1, j + 1, 2 + m]))
    dg = np.linalg.solve(a, b)
    ma = np.zeros((nm, nm))
    for i in range(nc):
        for j in range(ns):
            p = i * ns + j
            for m in range(nm):
                dmid = 0.5 * (dg[p, m] + (dg[p - ns, m] if i > 0 else 0.0))
                for k in range(nm):
                    ma[k, m] -= rho * area[i, j] * nrm[i, j, 2] * load_phi[p, k] * dmid
    return ma


def mean_trailing_edge_offset(lattice: Lattice, kinematics, params: UVLM3DParameters, dt: float) -> np.ndarray:
    """The trailing-edge ring line's offset from the trailing edge (ns + 1, 3) [m] averaged over a
    wingbeat of the rigid motion: SHED_FRACTION dt max(u_x, 0) along x (:func:`.lattice.trailing_edge_ring_line`;
    its z part changes sign over the wingbeat and is left out)."""
    rel = trailing_edge_air_velocity(lattice, kinematics, params)  # (n_t, ns + 1, 3)
    out = np.zeros(rel.shape[1:])
    out[:, 0] = SHED_FRACTION * dt * np.maximum(rel[..., 0], 0.0).mean(axis=0)
    return out
