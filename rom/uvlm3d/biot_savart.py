"""Biot-Savart kernels of straight vortex segments with a core (K&P Eq. 10.115).

A segment a -> b of strength Γ induces at p, with r0 = b - a, r1 = p - a, r2 = p - b,

    v = Γ/(4π) (r1 × r2) r0·(r1/|r1| - r2/|r2|) / D,

D the core law's regularisation of |r1 × r2|² = h² |r0|² (h the perpendicular distance from the
segment's line), with c4 = (r_c |r0|)⁴ stored per segment (:func:`.segments.grid_segments`):

* ``"vatistas"``: D = sqrt(|r1 × r2|⁴ + c4), Vatistas, Kozel & Mih (1991) n = 2: the swirl of a
  line vortex Γ h / (2π sqrt(h⁴ + r_c⁴)), within 0.1 % of the Lamb-Oseen profile's far field beyond
  2 r_c;
* ``"algebraic"``: D = |r1 × r2|² + sqrt(c4), the n = 1 profile Γ h / (2π (h² + r_c²)) that
  PteraSoftware 5.1 gives its ring vortices.

Every kernel is generated from one segment formula (:func:`_segment`), for a precision and a core
law: double precision divides once, single precision takes three reciprocal square roots (which
LLVM lowers to the single-precision estimate and one Newton step, about 22 correct bits: 1.6 times
the throughput of the division form in single precision, slower in double, which has no estimate
instruction). Segment arrays ``seg`` (8, n_max): rows a_x, a_y, a_z, b_x, b_y, b_z [m], Γ [m²/s],
c4 [m⁸]; targets (n, 3) [m]; velocities (n, 3) [m/s].
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .parameters import CORE_LAWS

FOUR_PI = 4.0 * np.pi
TINY = 1e-30  #: guards |r| at a segment's end point (the numerator vanishes there)
VATISTAS, ALGEBRAIC = (CORE_LAWS.index(name) for name in ("vatistas", "algebraic"))


def _core_denominator(law: str):
    """D(|r1 × r2|², c4) of a core law (module docstring)."""
    if law == "vatistas":
        @njit(inline="always", fastmath=True)
        def core(c2, c4):
            return np.sqrt(c2 * c2 + c4)
    elif law == "algebraic":
        @njit(inline="always", fastmath=True)
        def core(c2, c4):
            return c2 + np.sqrt(c4)
    else:
        raise ValueError(f"core law must be one of {', '.join(CORE_LAWS)}, got {law!r}")
    return core


def _segment_factor(dtype, law: str):
    """The factor r0·(r1/|r1| - r2/|r2|) / D from a1 = r0·r1, a2 = r0·r2, s1 = |r1|², s2 = |r2|²,
    c2 = |r1 × r2|² and c4, in ``dtype``: one division in double precision, reciprocal square roots
    in single (module docstring)."""
    core = _core_denominator(law)
    tiny, one = dtype(TINY), dtype(1.0)
    if dtype == np.float32:
        @njit(inline="always", fastmath=True)
        def factor(a1, a2, s1, s2, c2, c4):
            return (a1 * (one / np.sqrt(s1 + tiny)) - a2 * (one / np.sqrt(s2 + tiny))) * (one / core(c2, c4))
    else:
        @njit(inline="always", fastmath=True)
        def factor(a1, a2, s1, s2, c2, c4):
            n1 = np.sqrt(s1 + tiny)
            n2 = np.sqrt(s2 + tiny)
            return (a1 * n2 - a2 * n1) / (n1 * n2 * core(c2, c4))
    return factor


def _segment(dtype, law: str):
    """segment(px, py, pz, rows, k) -> (f, r1 × r2): the velocity of segment k of ``rows`` (the seg
    rows a_x, a_y, a_z, b_x, b_y, b_z, c4) at unit strength at p is f (r1 × r2) / (4π)."""
    factor = _segment_factor(dtype, law)

    @njit(inline="always", fastmath=True)
    def segment(px, py, pz, rows, k):
        ax, ay, az, bx, by, bz, c4 = rows
        r1x, r1y, r1z = px - ax[k], py - ay[k], pz - az[k]
        r2x, r2y, r2z = px - bx[k], py - by[k], pz - bz[k]
        cx = r1y * r2z - r1z * r2y
        cy = r1z * r2x - r1x * r2z
        cz = r1x * r2y - r1y * r2x
        c2 = cx * cx + cy * cy + cz * cz
        r0x, r0y, r0z = bx[k] - ax[k], by[k] - ay[k], bz[k] - az[k]
        f = factor(r0x * r1x + r0y * r1y + r0z * r1z, r0x * r2x + r0y * r2y + r0z * r2z,
                   r1x * r1x + r1y * r1y + r1z * r1z, r2x * r2x + r2y * r2y + r2z * r2z, c2, c4[k])
        return f, cx, cy, cz
    return segment


def _make_induced(dtype, law: str, parallel: bool):
    """induced(targets, seg, n_seg, out): add the velocity induced at ``targets`` by the segments
    seg[:, :n_seg] to ``out``; parallel (or not) over the targets, SIMD over the segments."""
    segment = _segment(dtype, law)
    scale = dtype(1.0 / FOUR_PI)
    loop = prange if parallel else range  # part of the closure: each variant has its own cache entry

    def induced(targets, seg, n_seg, out):
        rows = (seg[0], seg[1], seg[2], seg[3], seg[4], seg[5], seg[7])
        gam = seg[6]
        n = targets.shape[0]
        for p in loop(n):
            px, py, pz = targets[p, 0], targets[p, 1], targets[p, 2]
            u = dtype(0.0)
            v = dtype(0.0)
            w = dtype(0.0)
            for k in range(n_seg):
                f, cx, cy, cz = segment(px, py, pz, rows, k)
                f = gam[k] * f
                u += f * cx
                v += f * cy
                w += f * cz
            out[p, 0] += u * scale
            out[p, 1] += v * scale
            out[p, 2] += w * scale
    return induced


def _make_normal_influence(law: str):
    """normal_influence(targets, normals, seg, n_seg, out): out[p, k] = n_p · (velocity at
    targets[p] of segment k at unit strength), (n, n_seg), double precision.

    A parallel loop over the targets: numba's outlined parallel body is the form whose inner loop
    over the segments LLVM vectorises (the same loop written serially stores through arrays it cannot
    prove distinct and ran 7 times slower: 1.1 against 0.16 ms for the 20 x 10 lattice)."""
    segment = _segment(np.float64, law)

    def normal_influence(targets, normals, seg, n_seg, out):
        rows = (seg[0], seg[1], seg[2], seg[3], seg[4], seg[5], seg[7])
        for p in prange(targets.shape[0]):
            px, py, pz = targets[p, 0], targets[p, 1], targets[p, 2]
            nx, ny, nz = normals[p, 0], normals[p, 1], normals[p, 2]
            row = out[p]
            for k in range(n_seg):
                f, cx, cy, cz = segment(px, py, pz, rows, k)
                row[k] = f * (cx * nx + cy * ny + cz * nz) / FOUR_PI
    return normal_influence


#: induced_velocity(targets (n, 3), seg (8, n_max), n_seg, out (n, 3)): add the velocity induced at
#: ``targets`` by segments seg[:, :n_seg] to ``out``, Vatistas cores, double precision, parallel over
#: the targets: on the wing, the bound segments' and the wake's newest line's velocities (system and
#: loads; the newest line lies on the trailing-edge ring line and must cancel the bound trailing
#: segments there).
induced_velocity = njit(cache=True, fastmath=True, parallel=True)(_make_induced(np.float64, "vatistas", True))
#: The same in single precision with reciprocal roots, for the wake's convection velocities and the
#: velocities the wake (but its newest line) induces on the wing (the bulk of the work, N_w²): 2.4
#: times the double-precision throughput on this machine (16.6 against 6.9 ms for 2 376 corners x
#: 4 955 segments); relative error of a velocity about 1e-6 (positions within 3e-9 m of 0.05 m, and
#: every segment but the newest line has the wake's core).
induced_velocity32 = njit(cache=True, fastmath=True, parallel=True)(_make_induced(np.float32, "vatistas", True))
induced_velocity_algebraic = njit(cache=True, fastmath=True, parallel=True)(
    _make_induced(np.float64, "algebraic", True))
induced_velocity32_algebraic = njit(cache=True, fastmath=True, parallel=True)(
    _make_induced(np.float32, "algebraic", True))
#: Serial variants (Vatistas) for callers with few interactions, where a parallel region's thread
#: start-up and synchronisation cost more than the sums.
induced_velocity_serial = njit(cache=True, fastmath=True)(_make_induced(np.float64, "vatistas", False))
induced_velocity32_serial = njit(cache=True, fastmath=True)(_make_induced(np.float32, "vatistas", False))
normal_influence = njit(cache=True, fastmath=True, parallel=True)(_make_normal_influence("vatistas"))
normal_influence_algebraic = njit(cache=True, fastmath=True, parallel=True)(_make_normal_influence("algebraic"))


def _make_by_law(vatistas, algebraic):
    """by_law(law, targets, seg, n_seg, out): the induced-velocity kernel ``vatistas`` or
    ``algebraic`` (one precision) by the core law's index ``law`` (:data:`.parameters.CORE_LAWS`)."""

    def by_law(law, targets, seg, n_seg, out):
        if law == VATISTAS:
            vatistas(targets, seg, n_seg, out)
        else:
            algebraic(targets, seg, n_seg, out)
    return by_law


#: velocities(law, targets, seg, n_seg, out): the double-precision kernel of the core law of index
#: ``law``; velocities32: the single-precision one
velocities = njit(cache=True)(_make_by_law(induced_velocity, induced_velocity_algebraic))
velocities32 = njit(cache=True)(_make_by_law(induced_velocity32, induced_velocity32_algebraic))


@njit(cache=True)
def normal_influences(law, targets, normals, seg, n_seg, out):
    """normal_influence with the core law of index ``law``."""
    if law == VATISTAS:
        normal_influence(targets, normals, seg, n_seg, out)
    else:
        normal_influence_algebraic(targets, normals, seg, n_seg, out)


def _make_block_velocities(kernel):
    """block_velocities(laws, ends, targets, seg, out): add to ``out`` the velocities at ``targets``
    of the consecutive blocks seg[:, ends[b - 1]:ends[b]] (ends[-1] = 0) of segments, block b with
    the core law of index laws[b]; one call over all of them when the laws are the same."""

    def block_velocities(laws, ends, targets, seg, out):
        if laws[0] == laws[1] and laws[1] == laws[2]:
            kernel(laws[0], targets, seg, ends[2], out)
            return
        start = 0
        for b in range(3):
            if ends[b] > start:
                kernel(laws[b], targets, np.ascontiguousarray(seg[:, start:ends[b]]), ends[b] - start, out)
            start = ends[b]
    return block_velocities


#: the velocities of the three blocks of a segment table (wake, its newest line, bound) in double
#: and in single precision (:func:`_make_block_velocities`)
block_velocities = njit(cache=True)(_make_block_velocities(velocities))
block_velocities32 = njit(cache=True)(_make_block_velocities(velocities32))
