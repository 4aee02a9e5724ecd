"""The lattice's geometry: the planform's panels and rings, their deformation, the trailing-edge ring line.

Panel (i, j) lies between spanwise stations j, j + 1 and chordwise lines i, i + 1 (equally spaced
between the leading- and trailing-edge curves); ring vortex (i, j) has its leading segment at the
quarter chord of panel (i, j) and its trailing segment at the quarter chord of panel (i + 1, j), on
the trailing-edge ring line for the last row (:func:`trailing_edge_ring_line`); the collocation
point is the panel's three-quarter chord at mid-span, the normal n = A1 x A2 / |A1 x A2| of the
panel diagonals (K&P Fig. 12.23). Arrays: components last, lattice axes (chordwise i, spanwise j).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .parameters import SHED_FRACTION, UVLM3DParameters


@dataclass(frozen=True, eq=False)
class Lattice:
    """The undeformed lattice: corners (2, nc + 1, ns + 1, 2 + n_modes), [0] panel corners, [1] ring
    corners, last axis (x, y [m], φ_1..φ_n [kg^-1/2]); load_phi (n_load, n_modes) φ at the load points
    (the midpoints of the spanwise bound segments of rows 0..nc-1, then of the chordwise ones);
    mean_chord [m]; stations (ns + 1,) [m]."""

    corners: np.ndarray
    load_phi: np.ndarray
    mean_chord: float
    stations: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.corners.shape[1] - 1, self.corners.shape[2] - 1


def ring_corners(panel: np.ndarray) -> np.ndarray:
    """Ring corners (nc + 1, ns + 1, m) from panel corners (same shape, any trailing axis, linear in
    it): a quarter panel aft of each chordwise line, the last a quarter panel behind the trailing edge
    (where the modes are sampled for the last row's chordwise load points; each step moves that line
    to the trailing-edge ring line, :func:`trailing_edge_ring_line`)."""
    ring = np.empty_like(panel)
    ring[:-1] = panel[:-1] + 0.25 * (panel[1:] - panel[:-1])
    ring[-1] = panel[-1] + 0.25 * (panel[-1] - panel[-2])
    return ring


@njit(cache=True)
def load_point_values(ring: np.ndarray) -> np.ndarray:
    """Values at the load points (n_load, m) from ring-corner values (nc + 1, ns + 1, m): spanwise
    segment midpoints of rows 0..nc-1 (i, j order), then chordwise segment midpoints (j, i order),
    the order of :func:`.segments.grid_segments` (the lattice's load_phi and the step's load points)."""
    m = ring.shape[2]
    span = 0.5 * (ring[:-1, :-1] + ring[:-1, 1:])  # (nc, ns, m)
    chord = 0.5 * (ring[:-1, :] + ring[1:, :])  # (nc, ns + 1, m)
    return np.concatenate((span.reshape(-1, m), np.ascontiguousarray(chord.transpose(1, 0, 2)).reshape(-1, m)))


def planform_lattice(y: np.ndarray, x_le: np.ndarray, x_te: np.ndarray, chordwise_panels: int,
                     phi: np.ndarray | None = None) -> Lattice:
    """A lattice on the planform x_le(y) <= x <= x_te(y) at stations y (ns + 1,) [m]; ``phi``
    (nc + 1, ns + 1, n_modes) the modes at the panel corners (None: one zero mode, a rigid wing)."""
    y, x_le, x_te = (np.asarray(v, float) for v in (y, x_le, x_te))
    chord = x_te - x_le
    if np.any(chord <= 0):
        raise ValueError("the planform must have a positive chord at every spanwise station of the lattice")
    frac = np.linspace(0.0, 1.0, chordwise_panels + 1)
    x = x_le[None, :] + frac[:, None] * chord[None, :]
    yy = np.broadcast_to(y[None, :], x.shape)
    if phi is None:
        phi = np.zeros(x.shape + (1,))
    panel = np.concatenate([x[..., None], yy[..., None], phi], axis=2)
    ring = ring_corners(panel)
    mean_chord = float(np.trapezoid(chord, y) / (y[-1] - y[0])) if y.size > 1 else float(chord[0])
    return Lattice(np.ascontiguousarray(np.stack([panel, ring])), np.ascontiguousarray(load_point_values(ring)[:, 2:]),
                   mean_chord, y)


def wing_lattice(model, params: UVLM3DParameters, n_modes: int) -> Lattice:
    """The lattice of a :class:`modal.ModalModel`'s planform with its first ``n_modes`` modes
    sampled at the panel corners (once)."""
    nc, ns = params.chordwise_panels, params.spanwise_panels
    pts = model.mesh.points
    y0, y1 = float(pts[:, 1].min()), float(pts[:, 1].max())
    y = np.linspace(y0, y1, ns + 1)
    x_le, x_te = model.mesh.chord_sections(y)
    frac = np.linspace(0.0, 1.0, nc + 1)
    x = x_le[None, :] + frac[:, None] * (x_te - x_le)[None, :]
    sample = np.column_stack([x.ravel(), np.broadcast_to(y[None, :], x.shape).ravel()])
    phi = model.evaluate(sample).phi[:, :n_modes].reshape(nc + 1, ns + 1, n_modes)
    return planform_lattice(y, x_le, x_te, nc, phi)


@njit(cache=True)
def deformed_lattice(corners, q, dq):
    """Deformed panel and ring corners (2, nc + 1, ns + 1, 3) [m] and their z velocities (2, nc + 1,
    ns + 1) [m/s]; collocation points, normals (nc, ns, 3), panel areas (nc, ns) [m²]."""
    _, n1, n2, width = corners.shape
    nm = q.size
    pos = np.empty((2, n1, n2, 3))
    vel = np.empty((2, n1, n2))
    for s in range(2):
        for i in range(n1):
            for j in range(n2):
                w = 0.0
                dw = 0.0
                for m in range(nm):
                    w += corners[s, i, j, 2 + m] * q[m]
                    dw += corners[s, i, j, 2 + m] * dq[m]
                pos[s, i, j, 0] = corners[s, i, j, 0]
                pos[s, i, j, 1] = corners[s, i, j, 1]
                pos[s, i, j, 2] = w
                vel[s, i, j] = dw
    nc, ns = n1 - 1, n2 - 1
    col = np.empty((nc, ns, 3))
    vcol = np.empty((nc, ns))
    nrm = np.empty((nc, ns, 3))
    area = np.empty((nc, ns))
    for i in range(nc):
        for j in range(ns):
            for c in range(3):
                col[i, j, c] = 0.5 * (0.25 * (pos[0, i, j, c] + pos[0, i, j + 1, c])
                                      + 0.75 * (pos[0, i + 1, j, c] + pos[0, i + 1, j + 1, c]))
            vcol[i, j] = 0.5 * (0.25 * (vel[0, i, j] + vel[0, i, j + 1]) + 0.75 * (vel[0, i + 1, j] + vel[0, i + 1, j + 1]))
            a1x = pos[0, i + 1, j + 1, 0] - pos[0, i, j, 0]
            a1y = pos[0, i + 1, j + 1, 1] - pos[0, i, j, 1]
            a1z = pos[0, i + 1, j + 1, 2] - pos[0, i, j, 2]
            a2x = pos[0, i, j + 1, 0] - pos[0, i + 1, j, 0]
            a2y = pos[0, i, j + 1, 1] - pos[0, i + 1, j, 1]
            a2z = pos[0, i, j + 1, 2] - pos[0, i + 1, j, 2]
            nx = a1y * a2z - a1z * a2y
            ny = a1z * a2x - a1x * a2z
            nz = a1x * a2y - a1y * a2x
            ln = np.sqrt(nx * nx + ny * ny + nz * nz)
            nrm[i, j, 0] = nx / ln
            nrm[i, j, 1] = ny / ln
            nrm[i, j, 2] = nz / ln
            area[i, j] = 0.5 * ln
    return pos, vel, col, vcol, nrm, area


@njit(inline="always")
def air_velocity(vinf, om, x, y, z, w_dot):
    """The air's velocity (3-tuple) [m/s] relative to the wing's point (x, y, z) [m] that moves with
    the frame's Ω = om (3,) [rad/s] and the deformation velocity Ẇ = w_dot [m/s] along z:
    R^T V_∞ - Ω × r - Ẇ e_z, wing frame (vinf (3,) R^T V_∞); the induced velocity is added to it."""
    return (vinf[0] - (om[1] * z - om[2] * y), vinf[1] - (om[2] * x - om[0] * z),
            vinf[2] - (om[0] * y - om[1] * x) - w_dot)


@njit(cache=True)
def trailing_edge_ring_line(te, te_velocity, vinf, om, dt, out):
    """The trailing-edge ring line (ns + 1, 3) into ``out``: each trailing-edge corner te (ns + 1, 3)
    [m] (z velocity te_velocity (ns + 1,) [m/s]) moved SHED_FRACTION of its step's travel relative
    to the air, dt (R^T V_∞ - Ω × r - Ẇ e_z), downstream, its chordwise part clipped at zero (at a
    stroke reversal the air can pass the trailing edge forwards: the ring stays behind its
    collocation point). Wing frame; vinf (3,) R^T V_∞, om (Ω_x, Ω_y, Ω_z)."""
    for j in range(te.shape[0]):
        x, y, z = te[j, 0], te[j, 1], te[j, 2]
        ux, uy, uz = air_velocity(vinf, om, x, y, z, te_velocity[j])
        out[j, 0] = x + SHED_FRACTION * dt * max(ux, 0.0)
        out[j, 1] = y + SHED_FRACTION * dt * uy
        out[j, 2] = z + SHED_FRACTION * dt * uz


def trailing_edge_air_velocity(lattice: Lattice, kinematics, params: UVLM3DParameters) -> np.ndarray:
    """The air's velocity relative to the undeformed trailing-edge corners, R^T V_∞ - Ω × r, over one
    wingbeat of the rigid motion (256 samples): (256, ns + 1, 3) [m/s], wing frame."""
    t = np.linspace(0.0, kinematics.period, 256, endpoint=False)
    om = kinematics.evaluate(t).angular_velocity  # (n_t, 3)
    vinf = np.einsum("tji,j->ti", kinematics.rotation(t), params.freestream)  # R^T V_∞ (n_t, 3)
    panel = lattice.corners[0]
    te = np.column_stack([panel[-1, :, 0], panel[-1, :, 1], np.zeros(panel.shape[1])])  # (ns + 1, 3)
    return vinf[:, None, :] - np.cross(om[:, None, :], te[None, :, :])
