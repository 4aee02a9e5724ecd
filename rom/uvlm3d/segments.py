"""The unique vortex segments of a grid of rings: their layout, strengths and cores, and the
influence matrix of the bound rings.

A grid of n_rows x ns rings on (n_rows + 1, ns + 1) corner lines (the bound lattice: n_rows = nc;
the wake: n_rows = rings per spanwise column, line 0 the newest) has n_rows + 1 spanwise lines of
ns segments (+y), then ns + 1 chordwise columns of n_rows segments (line i -> i + 1): a segment
shared by two rings carries the difference of their strengths, so none is evaluated twice. Spanwise
segment (i, j) is ``spanwise_segment``, chordwise segment (row i, column j) ``chordwise_segment``;
:func:`.lattice.load_point_values` orders the load points the same way. A segment table ``seg``
(8, n): rows a_x, a_y, a_z, b_x, b_y, b_z [m], Γ [m²/s], c4 = (r_c |b - a|)⁴ [m⁸]
(:mod:`.biot_savart`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from numba.extending import register_jitable

from .biot_savart import VATISTAS, normal_influences
from .parameters import CORE_AGES, NEWEST_LINE_CORES

RING_AGE = CORE_AGES.index("ring")
NEWEST_WAKE = NEWEST_LINE_CORES.index("wake")


@register_jitable
def segment_count(n_rows, ns):
    """Unique segments of a grid of n_rows x ns rings (module docstring)."""
    return (n_rows + 1) * ns + n_rows * (ns + 1)


@register_jitable
def wake_segment_count(n_rows, ns):
    """Segments of a wake of n_rows rings per column: none before the first ring is shed."""
    return segment_count(n_rows, ns) if n_rows > 0 else 0


@register_jitable
def spanwise_segment(offset, ns, i, j):
    """Index of the spanwise segment of line i, column j of the grid starting at ``offset``."""
    return offset + i * ns + j


@register_jitable
def chordwise_segment(offset, n_rows, ns, i, j):
    """Index of the chordwise segment of row i on column j of the grid of n_rows rows at ``offset``."""
    return offset + (n_rows + 1) * ns + j * n_rows + i


@register_jitable
def squared_length(seg, k):
    """|b - a|² [m²] of segment k."""
    return (seg[3, k] - seg[0, k]) ** 2 + (seg[4, k] - seg[1, k]) ** 2 + (seg[5, k] - seg[2, k]) ** 2


@register_jitable
def core_term(r4, l2):
    """c4 = (r_c |b - a|)⁴ from r_c⁴ [m⁴] and |b - a|² [m²]."""
    return r4 * l2 * l2


@njit(cache=True)
def grid_segments(pts, gam, n_rows, seg, offset, rc, rc_first):
    """Write the unique segments of a ring grid into seg[:, offset:] and return the new offset.

    pts (≥ n_rows + 1, ns + 1, 3) ring corner lines; gam (≥ n_rows, ns) ring strengths; rows
    0..n_rows-1 used. Spanwise segment on line i (i = 0..n_rows, +y): Γ_ij - Γ_{i-1,j}; chordwise
    segment of row i on column j (line i -> i + 1): Γ_{i,j-1} - Γ_ij (Γ = 0 outside the grid).
    Core radius rc [m], rc_first for the spanwise segments of line 0 (the wake's newest line lies on
    the bound lattice's trailing-edge line and takes the bound core, so that the two cancel in a
    steady wake).
    """
    ns = pts.shape[1] - 1
    k = offset
    for i in range(n_rows + 1):
        for j in range(ns):
            g = (gam[i, j] if i < n_rows else 0.0) - (gam[i - 1, j] if i > 0 else 0.0)
            for c in range(3):
                seg[c, k] = pts[i, j, c]
                seg[3 + c, k] = pts[i, j + 1, c]
            seg[6, k] = g
            k += 1
    for j in range(ns + 1):
        for i in range(n_rows):
            g = (gam[i, j - 1] if j > 0 else 0.0) - (gam[i, j] if j < ns else 0.0)
            for c in range(3):
                seg[c, k] = pts[i, j, c]
                seg[3 + c, k] = pts[i + 1, j, c]
            seg[6, k] = g
            k += 1
    for m in range(offset, k):
        r = rc_first if m < offset + ns else rc
        seg[7, m] = core_term(r ** 4, squared_length(seg, m))
    return k


@njit(cache=True)
def age_cores(g, seg, gam, nw):
    """Grow the cores of the wake's segments seg[:, :n_wseg] (:func:`grid_segments` order, nw rings
    per column of strengths gam (≥ nw, ns)) with their age: r_c² = rc² + (growth + squire |Γ|) age,
    with the kernel ``g``'s wake core rc [m], growth [m²] and squire [s] per step of age
    (:func:`.step.make_kernel`; :class:`.parameters.UVLM3DParameters` for |Γ| and the age of each
    segment). The newest line keeps the bound core unless ``g.newest_line`` is the wake's."""
    rc, growth, squire = g.rc, g.core_growth, g.core_squire
    by_ring = g.core_age == RING_AGE
    first = 0 if g.newest_line == NEWEST_WAKE else 1
    ns = gam.shape[1]
    for i in range(first, nw + 1):
        r = min(i, nw - 1)
        age = r + 1.0 if by_ring else float(i)
        for j in range(ns):
            k = spanwise_segment(0, ns, i, j)
            r2 = rc * rc + (growth + squire * abs(gam[r, j])) * age
            seg[7, k] = core_term(r2 * r2, squared_length(seg, k))
    for j in range(ns + 1):
        for i in range(nw):
            k = chordwise_segment(0, nw, ns, i, j)
            age = i + 1.0 if by_ring else i + 0.5
            mean = 0.5 * ((abs(gam[i, j - 1]) if j > 0 else abs(gam[i, j]))
                          + (abs(gam[i, j]) if j < ns else abs(gam[i, j - 1])))
            r2 = rc * rc + (growth + squire * mean) * age
            seg[7, k] = core_term(r2 * r2, squared_length(seg, k))


@njit(cache=True, parallel=True)
def ring_matrix(col, nrm, ring, rc, law=VATISTAS):
    """The influence matrix A (nc ns, nc ns): normal velocity at collocation point (i, j) of ring
    (k, l) at unit strength, from the unique bound segments (ring = S_kl - S_k+1,l + C_k,l+1 - C_kl),
    core rc [m] and core law of index ``law`` (:data:`.parameters.CORE_LAWS`)."""
    nc, ns = col.shape[0], col.shape[1]
    npan = nc * ns
    nseg = segment_count(nc, ns)
    seg = np.zeros((8, nseg))
    unit = np.ones((nc, ns))
    # strengths are irrelevant here (unit influences); the grid gives positions and cores
    grid_segments(ring, unit, nc, seg, 0, rc, rc)
    t = col.reshape(npan, 3)
    nn = nrm.reshape(npan, 3)
    infl = np.empty((npan, nseg))
    normal_influences(law, t, nn, seg, nseg, infl)
    a = np.empty((npan, npan))
    for p in prange(npan):
        for k in range(nc):
            for l in range(ns):
                a[p, k * ns + l] = (infl[p, spanwise_segment(0, ns, k, l)] - infl[p, spanwise_segment(0, ns, k + 1, l)]
                                    + infl[p, chordwise_segment(0, nc, ns, k, l + 1)]
                                    - infl[p, chordwise_segment(0, nc, ns, k, l)])
    return a
