"""Aerodynamic loads on the modal wing: the generalised force (Eq. 12) and the resultant about O.

Every aerodynamic model reduces its point loads (blade or panel forces F_p at wing-frame points
r_p, components last) with these two functions, so Eq. 12 and the moment about O are written once:

    Q_k = Σ_p F_z,p φ_k(r_p)                     (Eq. 12, the discrete form of ∫ dF_z φ_k)
    F = Σ_p F_p,   M_aero = Σ_p r_p × F_p        (moment about the wing root O)

Both add into their output, so a model can accumulate blade by blade. Compiled (numba).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def generalized_force(forces, phi, out):
    """Add Q_k = Σ_p F_z,p φ_k(r_p) (Eq. 12) to ``out`` (n_modes,).

    forces (n_p, 3) point loads, wing frame [N] (only F_z works on the modes); phi (n_p, n_modes)
    the mass-normalised modes at the load points [kg^-1/2]; out [N kg^-1/2].
    """
    for m in range(out.size):
        s = 0.0
        for p in range(forces.shape[0]):
            s += forces[p, 2] * phi[p, m]
        out[m] += s


@njit(cache=True)
def resultant(points, forces, out):
    """Add the resultant force Σ F_p and its moment about O, Σ r_p × F_p, to ``out`` (6,).

    points, forces (n_p, 3) wing frame [m], [N]; out[:3] force [N], out[3:] moment [N m].
    """
    f0 = f1 = f2 = m0 = m1 = m2 = 0.0
    for p in range(points.shape[0]):
        rx, ry, rz = points[p, 0], points[p, 1], points[p, 2]
        fx, fy, fz = forces[p, 0], forces[p, 1], forces[p, 2]
        f0 += fx
        f1 += fy
        f2 += fz
        m0 += ry * fz - rz * fy
        m1 += rz * fx - rx * fz
        m2 += rx * fy - ry * fx
    out[0] += f0
    out[1] += f1
    out[2] += f2
    out[3] += m0
    out[4] += m1
    out[5] += m2
