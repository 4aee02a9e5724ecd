"""Three-dimensional unsteady ring-vortex lattice (UVLM) on the deforming modal wing.

**Experimental.** Validated (``tests/test_uvlm3d.py``, VALIDATION.md): the steady
lift slope of rectangles AR 1-20 (an independent horseshoe lattice, Helmbold), the near-field
induced drag against the Trefftz-plane drag of the same span loading, the impulsively started
high-aspect-ratio wing's mid-span section against Wagner and the 2D solver, the impulsively
started AR 8 rectangle against Katz & Plotkin's own Program 16 (within 0.6 % from one chord of
travel), its harmonic plunge
against Theodorsen, Kelvin's theorem, the added mass against a finite-difference linearisation of
the lattice step, the coupled loads (replay, power, the implicit added mass's work), the hover
force history of the paper's rigid wing (smooth over three wingbeats at 20 x 10 panels and 72
steps; the second wingbeat's mean lift and peak F_z within 0.5 % from 72 to 144 steps). Open: the
first wingbeat's mean lift still gains about 2 % per halving of the step, and after the wing has
met its own wake (third wingbeat) mean lift moves by up to 7 % with the step (the wake
encounter is sensitive to any small change); the span efficiency of coarse lattices is above 1;
the peak normal force in hover is 7-8 % above PteraSoftware 5.1's (``scripts/peers/peer_pterasoftware.py``,
its cause in ``scripts/peers/peer_pterasoftware_budget.py``; mean lift within 3 %). ``prepare`` logs a
warning once its inputs are checked.

Katz & Plotkin, *Low-Speed Aerodynamics*, 2nd ed., Sec. 13.12, on the actual planform and the
deformed mid-surface of a :class:`modal.ModalModel`, in the wing frame (x chordwise from the
leading edge, y spanwise from the root, z the plate normal; origin O fixed in the inertial frame).

**Lattice.** ``chordwise_panels`` x ``spanwise_panels`` panels between equally spaced spanwise
stations (root to tip of the mesh) and equally spaced chordwise lines between the leading- and
trailing-edge curves (``mesh.chord_sections``). Panel corners deform with W = Σ φ_k q_k (the modes
sampled at the corners once). Ring vortex (i, j) has its leading segment at the quarter chord of
panel (i, j) and its trailing segment at the quarter chord of panel (i + 1, j) (on the
trailing-edge ring line for the last row, step 2 below); the collocation point is the panel's three-quarter
chord at mid-span, the normal n = A1 x A2 / |A1 x A2| of the panel diagonals (K&P Fig. 12.23).
Unique segments are used throughout (a segment shared by two rings carries the difference of
their strengths), so no segment is evaluated twice.

**Each output step** (time t_n, rotation R_n wing -> inertial, Ω, q, q̇):

1. non-penetration at every collocation point,
   (u_kin + v_wake + v_bound) · n = 0 with u_kin = R_nᵀ V_∞ - Ω × r - Ẇ e_z
   (air at rest in the inertial frame plus an optional uniform V_∞ given there; the frame's
   rigid-body velocity Ω × r; the deformation velocity);
2. Kutta condition by shedding: the trailing-edge rings end on the **trailing-edge ring line**, a
   quarter of the step's travel of the trailing edge relative to the air behind it
   (:data:`SHED_FRACTION`, :func:`trailing_edge_ring_line`; K&P Sec. 13.12 recommend 0.2-0.3;
   the 2D solver's ``shed_fraction`` rule, so the high-aspect-ratio mid-span section is the 2D
   solver's). The wake's newest ring spans that line and where the previous step's line was
   convected to, and carries the trailing-edge ring strengths of the previous step; every ring
   keeps its strength (Kelvin: each ring is closed, so bound plus wake circulation on any
   spanwise section is conserved exactly, checked in the tests). Before, the line lay a quarter
   *panel* behind the trailing edge, which is the same only when the trailing edge travels one
   panel per step (the steady and Wagner tests); in hover the tip's trailing edge travels about 5
   panels per step at 72 steps and the root's almost none, and a harmonic plunge at half that
   step was 4 % above Theodorsen (now 2 %, the 2D solver 1.3 %). (An implicit newest ring, with
   the strength of the same step, was tried: it is 15 % high on Wagner after a chord and 10 % on
   Theodorsen, VALIDATION.md);
3. loads (below);
4. **free wake**: every wake corner (and the trailing-edge line, which becomes the newest wake
   line) moves with the local velocity. The wake is stored and convected **in the inertial
   frame**, X <- X + dt (R_n v_ind + V_∞), with v_ind computed in the wing frame from all bound
   and wake segments: convecting in the rotating wing frame with -Ω × r by explicit Euler would
   spiral wake points outwards by (1 + (Ω dt)²)^(1/2) per step (0.4 % per step at 72 steps per
   wingbeat of the paper's kinematics). The convection velocities take **every** segment, bound
   ones included, with the wake's core r_c: with the bound segments' tiny core a wake corner that
   passes within 0.02 mm of one after stroke reversal is kicked by millimetres in one step, and
   the force then jumps (the "sawtooth" of the third wingbeat: step-to-step second difference of
   F_z 1.3 mN at 144 steps, 0.06 mN with the wake's core). Optional truncation by age keeps the
   newest ``wake_length`` rings (closed rings: dropping one leaves Kelvin intact).

**Biot-Savart kernel** (K&P Eq. 10.115) with a **Vatistas n = 2 core** (Vatistas, Kozel &
Mih 1991): for a straight segment r0 = b - a with r1 = p - a, r2 = p - b,

    v = Γ/(4π) (r1 × r2) r0·(r1/|r1| - r2/|r2|) / sqrt(|r1 × r2|⁴ + (r_c |r0|)⁴),

i.e. the singular 1/h² of the perpendicular distance h = |r1 × r2| / |r0| replaced by
1/sqrt(h⁴ + r_c⁴) (the swirl of a line vortex Γ h / (2π sqrt(h⁴ + r_c⁴)), within 0.1 % of the
Lamb-Oseen profile's far field beyond 2 r_c). ``core_radius`` r_c (a fraction of the mean chord,
default 0.2) applies to the free wake, whose roll-up and passage close to the wing (stroke
reversal in hover) it regularises. **Why 0.2**: the discrete wake is a sheet of ring segments
spaced by the trailing edge's travel per step (about 0.24 mean chords at the tip of the paper's
wing at 72 steps per wingbeat); a core much smaller than that spacing lets single segments pass
within a core of the collocation points after stroke reversal, and the normal force then
alternates from step to step (paper's rigid wing, 20 chordwise x 10 spanwise panels, 72 steps,
two wingbeats: step-to-step second difference 1.1 mN with r_c = 0.1, 0.08 mN with 0.2 and 0.3;
with 144 steps and r_c = 0.05 the peak doubles to 6.8 mN), while 0.2 and 0.3 give peak F_z 3.77
and 3.88 mN and mean lift 1.76 and 1.81 mN (before the trailing-edge ring line followed the travel;
VALIDATION.md has the current table). The bound segments (and the wake's newest line, which lies
on the trailing-edge line) take a core of :data:`BOUND_CORE` = 0.001 mean chords for the velocities
on the wing, which only keeps points on a segment finite (as :mod:`rom.uvlm2d`, where a core on the plate made results drift
with dt). Optionally (``wake_viscosity`` ν_w > 0) the wake's cores grow with age as Lamb-Oseen
vortices', r_c² = r_c0² + 4 λ ν_w t_age (:func:`age_cores`), which calms a hovering wing's old
wake (VALIDATION.md).

**Loads** (an equivalent force method to K&P's pressure jump, as PteraSoftware's, validated against the
lift slope, the Trefftz-plane drag and Wagner in ``tests/test_uvlm3d.py``): the steady part is
Kutta-Joukowski on every bound segment, F = ρ Γ_s (V × l) with V the air's velocity relative to
the segment at its midpoint (kinematic + all induced), which keeps the leading-edge suction and so
the induced drag and the spanwise force (a normal-pressure-only force would give D = L tan α); the
unsteady part is the pressure term ρ ΔS n dΦ/dt per panel, Φ = (Γ_ij + Γ_{i-1,j}) / 2 the
potential jump averaged over the panel (the same panel-mean rule as :mod:`rom.uvlm2d`, not K&P's
Γ_ij, which over-counts the added mass), second-order backward differences
(:func:`rom.uvlm2d.backward_difference`), applied at the quarter chord. Trailing-edge line
segments carry no force (their net strength is the shed wake vorticity). All three force
components, the moment about O and Q_k = Σ F_z φ_k (:mod:`rom.loads`).

**Coupling.** As the strip model (:mod:`rom.uvlm`): the lattice is advanced once per output step
(``step_load``), with an implicit modal added mass M_a (:func:`added_mass`, the lattice linearised
in q̇ at rest), G = Q + M_a q̈_lag. It is stable down to an added-mass ratio of 4 (the light-wing
test). In hover the whole free wake is chaotic once the wing meets the wake of its previous
wingbeat (a 1e-10 m perturbation grows about 10³ per wingbeat, rigid wing too), so coupled flights
then have no periodic state and rough loads; with ``wake_length`` half a wingbeat (36 rows at 72
steps) they converge to one, and aged wake cores (``wake_viscosity``) make the whole wake's loads
smooth again (VALIDATION.md; a per-step M_a from the current lattice, or a strongly coupled step,
measured no better).

**Precision and speed.** The sums are direct, over unique segments (shared ring edges counted
once), parallel over the targets and vectorised over the segments. The wake's convection
velocities and the velocities that the wake, but for its newest line, induces on the wing are
summed in single precision with reciprocal square roots (:data:`induced_velocity32`): every such
segment has at least the wake's core, so position rounding (3e-9 m) moves a velocity by about 1e-6
of itself. On the wing this leaves a non-penetration residual of about 3e-8 of the wing's speed
(``tests/test_lattice_vtk.py``) and moved a periodic coupled flight's forces by 2.5e-7; in the
chaotic whole hovering wake it is one more perturbation that the wake amplifies (VALIDATION.md).
A treecode was tried for the far wake and dropped: after a wingbeat of hover the wake's segments
are 3-10 cm long (the wing's span is 5 cm), so no cluster of them is small against its distance
(BENCHMARKS.md).

Arrays: components last; lattice axes (chordwise i, spanwise j), wake axes (age k, spanwise j).
"""

from __future__ import annotations

import logging

from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ..aero import AIR_DENSITY, AeroModel, Prepared, no_stage_load
from ..loads import generalized_force, resultant
from ..resolution import MemoryEstimate, sample_bytes, section_bytes
from ..uvlm2d import backward_difference

FOUR_PI = 4.0 * np.pi
TINY = 1e-30  #: guards |r| at a segment's end point (the numerator vanishes there)
#: Core radius of the bound segments (and the wake's trailing-edge line) as a fraction of the mean chord:
#: only to keep points on a segment finite; it changes the nearest bound influence (half a panel away
#: with 20 chordwise panels) by 3e-7.
BOUND_CORE = 1e-3
#: The trailing-edge ring line lies this fraction of the step's travel of the trailing edge relative
#: to the air behind the trailing edge (K&P Sec. 13.12: 0.2-0.3; rom.uvlm2d's shed_fraction)
SHED_FRACTION = 0.25
#: Lamb-Oseen core: r_c² = 4 λ ν t for the radius of the largest swirl (λ = 1.25643; Ramasamy & Leishman)
LAMB_OSEEN = 1.25643

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class UVLM3DParameters:
    """Options of the 3D ring-vortex UVLM. SI units, angles [rad].

    chordwise_panels, spanwise_panels : lattice size; core_radius : Vatistas core r_c as a
    fraction of the mean chord, of the wake's segments and of every segment's velocity at the wake's
    corners; wake_length : wake rings kept per spanwise column, newest first
    (None: all); freestream_speed [m/s] and freestream_direction (3,) the air's velocity direction
    in the inertial frame (normalised); air_density [kg m^-3]; free_wake : False convects the wake
    with V_∞ only (a prescribed wake, for steady validation); implicit_added_mass : as rom.uvlm;
    wake_viscosity ν_w [m² s⁻¹]: the wake's cores grow with age as Lamb-Oseen vortices,
    r_c² = r_c0² + 4 λ ν_w t_age (λ = :data:`LAMB_OSEEN`; 0, the default: a fixed core). In hover
    the whole wake with a fixed core is chaotic from the third wingbeat; 6e-5 (4 times the air's
    kinematic viscosity) cuts the roughness of the paper's coupled wings' loads by an order of
    magnitude, without making their flights periodic (VALIDATION.md).
    """

    chordwise_panels: int = 8
    spanwise_panels: int = 10
    core_radius: float = 0.2
    wake_length: int | None = None
    freestream_speed: float = 0.0
    freestream_direction: tuple = (0.0, 1.0, 0.0)
    air_density: float = AIR_DENSITY
    free_wake: bool = True
    implicit_added_mass: bool = True
    wake_viscosity: float = 0.0

    def __post_init__(self) -> None:
        for name in ("chordwise_panels", "spanwise_panels"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if self.wake_length is not None and (isinstance(self.wake_length, bool) or
                                             not isinstance(self.wake_length, (int, np.integer)) or
                                             self.wake_length < 1):
            raise ValueError(f"wake_length must be a positive integer or None (all), got {self.wake_length!r}")
        if not (isinstance(self.core_radius, (int, float)) and np.isfinite(self.core_radius) and self.core_radius > 0):
            raise ValueError(f"core_radius must be a positive fraction of the mean chord, got {self.core_radius!r}")
        if not (np.isfinite(self.freestream_speed) and self.freestream_speed >= 0):
            raise ValueError(f"freestream_speed must be finite and >= 0, got {self.freestream_speed!r}")
        d = np.asarray(self.freestream_direction, float)
        if d.shape != (3,) or not np.isfinite(d).all() or np.linalg.norm(d) == 0:
            raise ValueError(f"freestream_direction must be a non-zero 3-vector, got {self.freestream_direction!r}")
        if not (np.isfinite(self.air_density) and self.air_density >= 0):
            raise ValueError(f"air_density must be finite and >= 0, got {self.air_density!r}")
        if isinstance(self.wake_viscosity, bool) or not (isinstance(self.wake_viscosity, (int, float)) and
                                                         np.isfinite(self.wake_viscosity) and self.wake_viscosity >= 0):
            raise ValueError(f"wake_viscosity must be finite and >= 0 [m^2/s], got {self.wake_viscosity!r}")

    @property
    def freestream(self) -> np.ndarray:
        """V_∞ (3,) [m/s], the air's velocity in the inertial frame."""
        d = np.asarray(self.freestream_direction, float)
        return self.freestream_speed * d / np.linalg.norm(d)


def freestream_direction(azimuth: float, elevation: float) -> tuple:
    """Unit vector of the air's velocity in the inertial frame from two angles [rad]: ``azimuth``
    in the inertial Y-Z plane (the stroke plane of Table I) from +Y towards +Z, ``elevation``
    towards +X (lift is -F_X, so elevation > 0 is air coming from above: climb)."""
    ce = np.cos(elevation)
    return (float(np.sin(elevation)), float(ce * np.cos(azimuth)), float(ce * np.sin(azimuth)))


# --------------------------------------------------------------------------- geometry (Python, once)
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
    the order of :func:`grid_segments` (the lattice's load_phi and :func:`lattice_step`'s load points)."""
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


# --------------------------------------------------------------------------- compiled kernels
@njit(inline="always", fastmath=True)
def _factor_divide(a1, a2, s1, s2, c2, c4, tiny, one):
    """The segment's Biot-Savart factor (a1/|r1| - a2/|r2|) / sqrt(|r1×r2|⁴ + c4), a = r0·r, s = |r|²,
    with 3 square roots and one division (double precision: no fast reciprocal root); tiny, one of
    the kernel's precision."""
    n1 = np.sqrt(s1 + tiny)
    n2 = np.sqrt(s2 + tiny)
    return (a1 * n2 - a2 * n1) / (n1 * n2 * np.sqrt(c2 * c2 + c4))


@njit(inline="always", fastmath=True)
def _factor_reciprocal_root(a1, a2, s1, s2, c2, c4, tiny, one):
    """The same factor from three reciprocal square roots, which LLVM lowers to the single-precision
    estimate and one Newton step (about 22 correct bits): 1.6 times the throughput of the division
    form in single precision, slower in double (where there is no estimate instruction)."""
    return (a1 * (one / np.sqrt(s1 + tiny)) - a2 * (one / np.sqrt(s2 + tiny))) * (one / np.sqrt(c2 * c2 + c4))


def _make_induced(dtype):
    tiny = dtype(TINY)
    one = dtype(1.0)
    scale = dtype(1.0 / FOUR_PI)
    factor = _factor_reciprocal_root if dtype == np.float32 else _factor_divide

    def induced(targets, seg, n_seg, out):
        ax, ay, az, bx, by, bz, gam, c4 = seg[0], seg[1], seg[2], seg[3], seg[4], seg[5], seg[6], seg[7]
        n = targets.shape[0]
        for p in prange(n):
            px, py, pz = targets[p, 0], targets[p, 1], targets[p, 2]
            u = dtype(0.0)
            v = dtype(0.0)
            w = dtype(0.0)
            for k in range(n_seg):
                r1x, r1y, r1z = px - ax[k], py - ay[k], pz - az[k]
                r2x, r2y, r2z = px - bx[k], py - by[k], pz - bz[k]
                cx = r1y * r2z - r1z * r2y
                cy = r1z * r2x - r1x * r2z
                cz = r1x * r2y - r1y * r2x
                c2 = cx * cx + cy * cy + cz * cz
                r0x, r0y, r0z = bx[k] - ax[k], by[k] - ay[k], bz[k] - az[k]
                f = gam[k] * factor(r0x * r1x + r0y * r1y + r0z * r1z, r0x * r2x + r0y * r2y + r0z * r2z,
                                    r1x * r1x + r1y * r1y + r1z * r1z, r2x * r2x + r2y * r2y + r2z * r2z,
                                    c2, c4[k], tiny, one)
                u += f * cx
                v += f * cy
                w += f * cz
            out[p, 0] += u * scale
            out[p, 1] += v * scale
            out[p, 2] += w * scale
    return induced


#: induced_velocity(targets (n, 3), seg (8, n_max), n_seg, out (n, 3)): add the velocity induced at
#: ``targets`` by segments seg[:, :n_seg] to ``out``. seg rows: a_x, a_y, a_z, b_x, b_y, b_z [m],
#: Γ [m²/s], (r_c |b - a|)⁴ [m⁸]; Vatistas n = 2 Biot-Savart (module docstring). Parallel over
#: targets, SIMD over segments. Double precision: on the wing, the bound segments' and the wake's
#: newest line's velocities (system and loads; the newest line lies on the trailing-edge ring line
#: and must cancel the bound trailing segments there).
induced_velocity = njit(cache=True, fastmath=True, parallel=True)(_make_induced(np.float64))
#: The same in single precision with reciprocal roots (:func:`_factor_reciprocal_root`), for the
#: wake's convection velocities and the velocities the wake (but its newest line) induces on the wing
#: (the bulk of the work, N_w²): 2.4 times the double-precision throughput on this machine (16.6
#: against 6.9 ms for 2 376 corners x 4 955 segments); relative error of a velocity about 1e-6
#: (positions within 3e-9 m of 0.05 m, and every segment but the newest line has the wake's core).
induced_velocity32 = njit(cache=True, fastmath=True, parallel=True)(_make_induced(np.float32))
#: Serial variants for small interaction counts: a parallel region costs thread start-up and
#: synchronisation (milliseconds when the cores are shared), more than a few 10⁵ interactions.
induced_velocity_serial = njit(cache=True, fastmath=True)(_make_induced(np.float64))
induced_velocity32_serial = njit(cache=True, fastmath=True)(_make_induced(np.float32))
PARALLEL_PAIRS = 400_000  #: interactions per call from which the parallel kernels are used


@njit(cache=True)
def velocities(targets, seg, n_seg, out):
    """induced_velocity, serial below PARALLEL_PAIRS interactions."""
    if targets.shape[0] * n_seg >= PARALLEL_PAIRS:
        induced_velocity(targets, seg, n_seg, out)
    else:
        induced_velocity_serial(targets, seg, n_seg, out)


@njit(cache=True)
def velocities32(targets, seg, n_seg, out):
    """induced_velocity32, serial below PARALLEL_PAIRS interactions."""
    if targets.shape[0] * n_seg >= PARALLEL_PAIRS:
        induced_velocity32(targets, seg, n_seg, out)
    else:
        induced_velocity32_serial(targets, seg, n_seg, out)


@njit(cache=True, fastmath=True, parallel=True)
def normal_influence(targets, normals, seg, n_seg, out):
    """out[p, k] = n_p · (velocity at targets[p] of segment k at unit strength), (n, n_seg).

    A parallel loop over the targets: numba's outlined parallel body is the form whose inner loop
    over the segments LLVM vectorises (the same loop written serially stores through arrays it cannot
    prove distinct and ran 7 times slower: 1.1 against 0.16 ms for the 20 x 10 lattice)."""
    ax, ay, az, bx, by, bz, c4 = seg[0], seg[1], seg[2], seg[3], seg[4], seg[5], seg[7]
    for p in prange(targets.shape[0]):
        px, py, pz = targets[p, 0], targets[p, 1], targets[p, 2]
        nx, ny, nz = normals[p, 0], normals[p, 1], normals[p, 2]
        row = out[p]
        for k in range(n_seg):
            r1x, r1y, r1z = px - ax[k], py - ay[k], pz - az[k]
            r2x, r2y, r2z = px - bx[k], py - by[k], pz - bz[k]
            cx = r1y * r2z - r1z * r2y
            cy = r1z * r2x - r1x * r2z
            cz = r1x * r2y - r1y * r2x
            r0x, r0y, r0z = bx[k] - ax[k], by[k] - ay[k], bz[k] - az[k]
            f = _factor_divide(r0x * r1x + r0y * r1y + r0z * r1z, r0x * r2x + r0y * r2y + r0z * r2z,
                               r1x * r1x + r1y * r1y + r1z * r1z, r2x * r2x + r2y * r2y + r2z * r2z,
                               cx * cx + cy * cy + cz * cz, c4[k], TINY, 1.0)
            row[k] = f * (cx * nx + cy * ny + cz * nz) / FOUR_PI


@njit(cache=True)
def grid_segments(pts, gam, n_rows, seg, offset, rc, rc_first):
    """Write the unique segments of a ring grid into seg[:, offset:] and return the new offset.

    pts (≥ n_rows + 1, ns + 1, 3) ring corner lines; gam (≥ n_rows, ns) ring strengths; rows
    0..n_rows-1 used. Spanwise segment on line i (i = 0..n_rows, +y): Γ_ij - Γ_{i-1,j}; chordwise
    segment of row i on column j (line i -> i + 1): Γ_{i,j-1} - Γ_ij (Γ = 0 outside the grid).
    Order: spanwise (i, j), then chordwise (j, i), as :func:`load_point_values`. Core radius rc,
    rc_first for the spanwise segments of line 0 (the wake's newest line lies on the bound lattice's
    trailing-edge line and takes the bound core, so that the two cancel in a steady wake).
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
        l2 = (seg[3, m] - seg[0, m]) ** 2 + (seg[4, m] - seg[1, m]) ** 2 + (seg[5, m] - seg[2, m]) ** 2
        r = rc_first if m < offset + ns else rc
        seg[7, m] = r ** 4 * l2 * l2
    return k


@njit(cache=True)
def age_cores(seg, nw, ns, rc, growth):
    """Give the wake's segments seg[:, :n_wseg] (:func:`grid_segments` order, line i and row i of
    age i steps, i + 1/2 for a row's chordwise segments) the core r_c² = rc² + growth · age;
    the newest line (age 0) keeps its bound core."""
    for i in range(1, nw + 1):
        r2 = rc * rc + growth * i
        for j in range(ns):
            k = i * ns + j
            l2 = (seg[3, k] - seg[0, k]) ** 2 + (seg[4, k] - seg[1, k]) ** 2 + (seg[5, k] - seg[2, k]) ** 2
            seg[7, k] = r2 * r2 * l2 * l2
    c0 = (nw + 1) * ns
    for j in range(ns + 1):
        for i in range(nw):
            k = c0 + j * nw + i
            r2 = rc * rc + growth * (i + 0.5)
            l2 = (seg[3, k] - seg[0, k]) ** 2 + (seg[4, k] - seg[1, k]) ** 2 + (seg[5, k] - seg[2, k]) ** 2
            seg[7, k] = r2 * r2 * l2 * l2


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


@njit(cache=True, parallel=True)
def ring_matrix(col, nrm, ring, rc):
    """The influence matrix A (nc ns, nc ns): normal velocity at collocation point (i, j) of ring
    (k, l) at unit strength, from the unique bound segments (ring = S_kl - S_k+1,l + C_k,l+1 - C_kl)."""
    nc, ns = col.shape[0], col.shape[1]
    npan = nc * ns
    nseg = (nc + 1) * ns + nc * (ns + 1)
    seg = np.zeros((8, nseg))
    unit = np.ones((nc, ns))
    # strengths are irrelevant here (unit influences); the grid gives positions and cores
    grid_segments(ring, unit, nc, seg, 0, rc, rc)
    t = col.reshape(npan, 3)
    nn = nrm.reshape(npan, 3)
    infl = np.empty((npan, nseg))
    normal_influence(t, nn, seg, nseg, infl)
    a = np.empty((npan, npan))
    c0 = (nc + 1) * ns
    for p in prange(npan):
        for k in range(nc):
            for l in range(ns):
                a[p, k * ns + l] = (infl[p, k * ns + l] - infl[p, (k + 1) * ns + l]
                                    + infl[p, c0 + (l + 1) * nc + k] - infl[p, c0 + l * nc + k])
    return a


@njit(cache=True)
def trailing_edge_ring_line(te, te_velocity, vinf, om, dt, out):
    """The trailing-edge ring line (ns + 1, 3) into ``out``: each trailing-edge corner te (ns + 1, 3)
    [m] (z velocity te_velocity (ns + 1,) [m/s]) moved SHED_FRACTION of its step's travel relative
    to the air, dt (R^T V_∞ - Ω × r - Ẇ e_z), downstream, its chordwise part clipped at zero (at a
    stroke reversal the air can pass the trailing edge forwards: the ring stays behind its
    collocation point). Wing frame; vinf (3,) R^T V_∞, om (Ω_x, Ω_y, Ω_z)."""
    o0, o1, o2 = om[0], om[1], om[2]
    for j in range(te.shape[0]):
        x, y, z = te[j, 0], te[j, 1], te[j, 2]
        ux = vinf[0] - (o1 * z - o2 * y)
        uy = vinf[1] - (o2 * x - o0 * z)
        uz = vinf[2] - (o0 * y - o1 * x) - te_velocity[j]
        out[j, 0] = x + SHED_FRACTION * dt * max(ux, 0.0)
        out[j, 1] = y + SHED_FRACTION * dt * uy
        out[j, 2] = z + SHED_FRACTION * dt * uz


#: Constant inputs: corners (2, nc + 1, ns + 1, 2 + n_modes) (Lattice); load_phi (n_load, n_modes);
#: frame (n_frame, 4, 3): rows 0-2 R (wing -> inertial) and row 3 V_∞ [m/s] (inertial) at the output
#: steps, indexed by step % n_frame; rho [kg m^-3]; rc the wake's core radius, rc_bound the bound
#: segments' [m]; dt [s]; free_wake 1/0;
#: added_mass M_a (n_modes, n_modes); core_growth [m²] the growth of a wake core's r_c² per step of
#: age (4 λ ν_w dt, :class:`UVLM3DParameters`).
Lattice3DKernel = namedtuple("Lattice3DKernel", ["corners", "load_phi", "frame", "rho", "rc", "rc_bound", "dt",
                                                 "free_wake", "added_mass", "core_growth"])
#: The lattice's state: wake (n_max + 1, ns + 1, 3) corner lines in the inertial frame [m], newest
#: first; wake_gamma (n_max, ns) ring strengths [m²/s]; count (3,) int64: rings in use, rings ever
#: shed, segments of the last solve in use; seg (8, n_seg_max) those segments (wake then bound, wing
#: frame at the last step's t_n, rows as :func:`induced_velocity`); gamma (3, nc, ns) bound ring strengths now, one and two steps ago; forces, points (n_load,
#: 3) load-point forces [N] and positions [m], wing frame; panel (nc, ns, 3) the same forces per
#: panel [N]; dq_hist (2, n_modes) q̇ one and two steps ago.
Lattice3DState = namedtuple("Lattice3DState", ["wake", "wake_gamma", "count", "seg", "gamma", "forces", "points",
                                               "panel", "dq_hist"])


@njit(cache=True)
def lattice_step(g, st, q, dq, om, step, Q, total):
    """Advance the lattice once at t_n = step dt: solve, loads, convect and shed (module docstring).

    Q (n_modes,) Eq. 12 and total (6,) force [N] and moment about O [N m], wing frame (both
    overwritten). om = (Ω_x, Ω_y, Ω_z) [rad/s], wing frame.
    """
    corners, load_phi, frame, rho, dt, free_wake = g.corners, g.load_phi, g.frame, g.rho, g.dt, g.free_wake
    rc, rc_bound = g.rc, g.rc_bound
    wake, wake_gamma, count, seg, gamma, forces, points, panel = st.wake, st.wake_gamma, st.count, st.seg, st.gamma, \
        st.forces, st.points, st.panel
    nc, ns = corners.shape[1] - 1, corners.shape[2] - 1
    npan = nc * ns
    n_max = wake_gamma.shape[0]
    nw = count[0]
    f = frame[step % frame.shape[0]]
    rot = f[:3]
    vinf = np.empty(3)  # V_∞ in the wing frame, R^T V_∞
    for c in range(3):
        vinf[c] = rot[0, c] * f[3, 0] + rot[1, c] * f[3, 1] + rot[2, c] * f[3, 2]
    o0, o1, o2 = om[0], om[1], om[2]

    pos, vel, col, vcol, nrm, area = deformed_lattice(corners, q, dq)
    ring = pos[1]
    trailing_edge_ring_line(pos[0, nc], vel[0, nc], vinf, om, dt, ring[nc])
    # the trailing-edge ring line is the wake's newest line (inertial), then the wake in the wing frame
    for j in range(ns + 1):
        for c in range(3):
            wake[0, j, c] = rot[c, 0] * ring[nc, j, 0] + rot[c, 1] * ring[nc, j, 1] + rot[c, 2] * ring[nc, j, 2]
    wk = np.empty((nw + 1, ns + 1, 3))
    for k in range(nw + 1):
        for j in range(ns + 1):
            for c in range(3):
                wk[k, j, c] = rot[0, c] * wake[k, j, 0] + rot[1, c] * wake[k, j, 1] + rot[2, c] * wake[k, j, 2]
    n_wseg = (nw + 1) * ns + nw * (ns + 1) if nw > 0 else 0
    n_bseg = (nc + 1) * ns + nc * (ns + 1)
    count[2] = n_wseg + n_bseg
    if nw > 0:
        grid_segments(wk, wake_gamma, nw, seg, 0, rc, rc_bound)
        if g.core_growth > 0.0:
            age_cores(seg, nw, ns, rc, g.core_growth)

    # wing targets: the collocation points, then the load points (midpoints of the bound segments of
    # rows 0..nc-1, :func:`load_point_values`)
    n_load = forces.shape[0]
    n_span = nc * ns
    n_wing = npan + n_load
    wing = np.empty((n_wing, 3))
    wing[:npan] = col.reshape(npan, 3)
    wing[npan:] = load_point_values(ring)
    # the wake's velocities on the wing: its newest line (the bound core, on the trailing-edge ring
    # line, where it must cancel the bound trailing segments) in double precision, the rest of the
    # wake (every segment with at least the wake's core) in single precision; the same single-precision
    # copy of the wake's segments serves the wake's convection below (with the bound block appended)
    n_all = n_wseg + n_bseg
    n_far = n_wseg - ns if nw > 0 else 0
    s32 = np.empty((8, n_all), np.float32)
    for k in range(n_far):
        for r in range(8):
            s32[r, k] = seg[r, ns + k]
    vwing = np.zeros((n_wing, 3))
    if nw > 0:
        velocities(wing, seg, ns, vwing)
        v32 = np.zeros((n_wing, 3), np.float32)
        velocities32(wing.astype(np.float32), s32, n_far, v32)
        for p in range(n_wing):
            for c in range(3):
                vwing[p, c] += v32[p, c]

    # 1. non-penetration: A Γ = -(u_kin + v_wake) · n
    rhs = np.empty(npan)
    for i in range(nc):
        for j in range(ns):
            p = i * ns + j
            x, y, z = col[i, j, 0], col[i, j, 1], col[i, j, 2]
            ux = vinf[0] - (o1 * z - o2 * y) + vwing[p, 0]
            uy = vinf[1] - (o2 * x - o0 * z) + vwing[p, 1]
            uz = vinf[2] - (o0 * y - o1 * x) - vcol[i, j] + vwing[p, 2]
            rhs[p] = -(ux * nrm[i, j, 0] + uy * nrm[i, j, 1] + uz * nrm[i, j, 2])
    a = ring_matrix(col, nrm, ring, rc_bound)
    sol = np.linalg.solve(a, rhs)
    gam = gamma[0]
    for i in range(nc):
        for j in range(ns):
            gam[i, j] = sol[i * ns + j]
    grid_segments(ring, gam, nc, seg, n_wseg, rc_bound, rc_bound)

    # 2. velocities at the load points (the wake's from above plus the bound segments') and at the
    # wake corners (single precision, every segment)
    load, vload = wing[npan:], vwing[npan:]
    bound = np.ascontiguousarray(seg[:, n_wseg:n_all])
    velocities(load, bound, n_bseg, vload)
    c0 = n_wseg + (nc + 1) * ns
    n_wp = (nw + 1) * (ns + 1) if free_wake else 0
    vcorner = np.zeros((n_wp, 3), np.float32)
    if n_wp > 0:
        # every segment with the wake's core: the bound segments' small core would kick a wake corner
        # passing within a core of one by millimetres in a step (hover, stroke reversal)
        rc4 = rc ** 4
        for k in range(n_far, n_all):
            kk = k - n_far if k < n_wseg else k  # the newest line, then the bound block
            for r in range(7):
                s32[r, k] = seg[r, kk]
            l2 = (seg[3, kk] - seg[0, kk]) ** 2 + (seg[4, kk] - seg[1, kk]) ** 2 + (seg[5, kk] - seg[2, kk]) ** 2
            s32[7, k] = rc4 * l2 * l2
        corners32 = np.empty((n_wp, 3), np.float32)
        for k in range(n_wp):
            kk, j = k // (ns + 1), k % (ns + 1)
            for c in range(3):
                corners32[k, c] = wk[kk, j, c]
        velocities32(corners32, s32, n_all, vcorner)

    # 3. loads: Kutta-Joukowski on the bound segments + the unsteady pressure term per panel
    for m in range(n_load):
        k = n_wseg + m if m < n_span else c0 + m - n_span
        x, y, z = load[m, 0], load[m, 1], load[m, 2]
        # deformation velocity at the midpoint: mean of the segment's ring corners
        if m < n_span:
            i, j = m // ns, m % ns
            dw = 0.5 * (vel[1, i, j] + vel[1, i, j + 1])
        else:
            j, i = (m - n_span) // nc, (m - n_span) % nc
            dw = 0.5 * (vel[1, i, j] + vel[1, i + 1, j])
        ux = vinf[0] - (o1 * z - o2 * y) + vload[m, 0]
        uy = vinf[1] - (o2 * x - o0 * z) + vload[m, 1]
        uz = vinf[2] - (o0 * y - o1 * x) - dw + vload[m, 2]
        lx, ly, lz = seg[3, k] - seg[0, k], seg[4, k] - seg[1, k], seg[5, k] - seg[2, k]
        s = rho * seg[6, k]
        forces[m, 0] = s * (uy * lz - uz * ly)
        forces[m, 1] = s * (uz * lx - ux * lz)
        forces[m, 2] = s * (ux * ly - uy * lx)
        points[m, 0] = x
        points[m, 1] = y
        points[m, 2] = z
    g1, g2 = gamma[1], gamma[2]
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
    for m in range(Q.size):
        Q[m] = 0.0
    for k in range(6):
        total[k] = 0.0
    generalized_force(forces, load_phi, Q)
    resultant(points, forces, total)

    # 4. convect (inertial frame), shed the trailing-edge rings, truncate by age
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
    for j in range(ns):
        wake_gamma[0, j] = gam[nc - 1, j]
    count[0] = n_new
    count[1] += 1
    for i in range(nc):
        for j in range(ns):
            g2[i, j] = g1[i, j]
            g1[i, j] = gam[i, j]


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


@njit(cache=True)
def added_mass(corners, load_phi, rho, rc, te_offset):
    """Modal added-mass matrix M_a (n_m, n_m) of the undeformed lattice: Q = -M_a q̈ is the part of
    the load that the unsteady pressure term gives for a modal acceleration, from the same ring
    system (no wake: the trailing-edge ring segments are the starting vortex) linearised in q̇:
    ∂Γ/∂q̇_m = A⁻¹ φ_m(collocation) · n_z, M_a[k, m] = -ρ Σ_p ΔS_p n_z,p φ_k(p) ∂Φ_p/∂q̇_m, with the
    trailing-edge ring line at the trailing edge plus te_offset (ns + 1, 3) [m]: zero is the lattice
    at rest (the first step of a flight); :func:`prepare` passes the wingbeat's mean offset
    (:func:`mean_trailing_edge_offset`), since M_a grows with the trailing-edge ring's length (20 x 10
    panels, paper's wing: 0.29 at zero length, 0.37 at one panel) and an M_a 20 % short of the
    lattice's leaves a lagged added mass that made the flexible wing's coupling diverge slowly."""
    nc, ns = corners.shape[1] - 1, corners.shape[2] - 1
    nm = corners.shape[3] - 2
    zero = np.zeros(nm)
    pos, vel, col, vcol, nrm, area = deformed_lattice(corners, zero, zero)
    ring = pos[1]
    for j in range(ns + 1):
        for c in range(3):
            ring[nc, j, c] = pos[0, nc, j, c] + te_offset[j, c]
    a = ring_matrix(col, nrm, ring, rc)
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


# --------------------------------------------------------------------------- Python side
def new_state(lattice: Lattice, n_wake_max: int, n_modes: int) -> tuple:
    nc, ns = lattice.shape
    n_load = lattice.load_phi.shape[0]
    n_seg = (n_wake_max + 1) * ns + n_wake_max * (ns + 1) + (nc + 1) * ns + nc * (ns + 1)
    return Lattice3DState(np.zeros((n_wake_max + 1, ns + 1, 3)), np.zeros((n_wake_max, ns)), np.zeros(3, np.int64),
                          np.zeros((8, n_seg)), np.zeros((3, nc, ns)), np.zeros((n_load, 3)), np.zeros((n_load, 3)), np.zeros((nc, ns, 3)),
                          np.zeros((2, n_modes)))


def make_kernel(lattice: Lattice, frame: np.ndarray, rho: float, core_radius: float, dt: float, free_wake: bool,
                added: np.ndarray, wake_viscosity: float = 0.0) -> tuple:
    """The compiled lattice's constant inputs; core_radius as a fraction of the mean chord,
    wake_viscosity [m² s⁻¹] (:class:`UVLM3DParameters`)."""
    return Lattice3DKernel(lattice.corners, lattice.load_phi, np.ascontiguousarray(frame, dtype=float), float(rho),
                           float(core_radius * lattice.mean_chord), float(BOUND_CORE * lattice.mean_chord), float(dt),
                           int(bool(free_wake)),
                           np.ascontiguousarray(added, dtype=float), float(4.0 * LAMB_OSEEN * wake_viscosity * dt))


@dataclass(frozen=True, eq=False)
class WingHistory:
    """Standalone results (:func:`simulate_wing`): time (n_t,) [s]; force (n_t, 3) [N] and moment
    about O (n_t, 3) [N m], wing frame; panel (n_t, nc, ns, 3) panel forces [N], wing frame; gamma
    (n_t, nc, ns) bound ring strengths [m²/s]; shed (n_t, ns) the strength of the ring shed at each
    step; state: the lattice state after the last step (its ``seg`` are the segments of the last
    solve, wing frame at the last t_n: :func:`velocity_field`)."""

    time: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    panel: np.ndarray
    gamma: np.ndarray
    shed: np.ndarray
    state: tuple


def simulate_wing(lattice: Lattice, dt: float, n_steps: int, rotation=None, freestream=None, omega=None,
                  params: UVLM3DParameters = UVLM3DParameters(), q=None, dq=None, callback=None) -> WingHistory:
    """Drive the lattice with prescribed motion (rigid unless q, q̇ (n_t, n_modes) are given).

    rotation (n_t, 3, 3) wing -> inertial (None: identity); freestream (n_t, 3) or (3,) the air's
    velocity in the inertial frame [m/s] (None: params.freestream; a time-varying uniform stream is a
    plunge); omega (n_t, 3) [rad/s] wing frame (None: 0). Uses params' core radius, wake length, air
    density and free_wake. ``callback(k, state)`` after every step (diagnostics).
    """
    n_steps = int(n_steps)
    rotation = np.broadcast_to(np.eye(3), (n_steps, 3, 3)) if rotation is None else np.asarray(rotation, float)
    v = params.freestream if freestream is None else np.asarray(freestream, float)
    v = np.broadcast_to(v, (n_steps, 3))
    frame = np.concatenate([rotation, v[:, None, :]], axis=1)
    nm = lattice.corners.shape[3] - 2
    om = np.zeros((n_steps, 3)) if omega is None else np.asarray(omega, float)
    q = np.zeros((n_steps, nm)) if q is None else np.asarray(q, float)
    dq = np.zeros((n_steps, nm)) if dq is None else np.asarray(dq, float)
    n_max = n_steps if params.wake_length is None else int(params.wake_length)
    kernel = make_kernel(lattice, frame, params.air_density, params.core_radius, dt, params.free_wake,
                         np.zeros((nm, nm)), params.wake_viscosity)
    st = new_state(lattice, n_max, nm)
    nc, ns = lattice.shape
    force, moment = np.zeros((n_steps, 3)), np.zeros((n_steps, 3))
    panel, gamma, shed = np.zeros((n_steps, nc, ns, 3)), np.zeros((n_steps, nc, ns)), np.zeros((n_steps, ns))
    Q, total = np.zeros(nm), np.zeros(6)
    for k in range(n_steps):
        lattice_step(kernel, st, np.ascontiguousarray(q[k]), np.ascontiguousarray(dq[k]),
                     (float(om[k, 0]), float(om[k, 1]), float(om[k, 2])), k, Q, total)
        force[k], moment[k] = total[:3], total[3:]
        panel[k], gamma[k], shed[k] = st.panel, st.gamma[1], st.wake_gamma[0]
        if callback is not None:
            callback(k, st)
    return WingHistory(np.arange(n_steps) * dt, force, moment, panel, gamma, shed, st)


def velocity_field(state, points) -> np.ndarray:
    """Velocity (n, 3) [m/s] induced at ``points`` (n, 3) [m] by the bound and wake segments of the
    state's last solve, wing frame at that step's time (before the wake was convected)."""
    pts = np.ascontiguousarray(points, dtype=float)
    out = np.zeros_like(pts)
    induced_velocity(pts, state.seg, int(state.count[2]), out)
    return out


# --------------------------------------------------------------------------- the AeroModel
def trailing_edge_air_velocity(lattice: Lattice, kinematics, params: UVLM3DParameters) -> np.ndarray:
    """The air's velocity relative to the undeformed trailing-edge corners, R^T V_∞ - Ω × r, over one
    wingbeat of the rigid motion (256 samples): (256, ns + 1, 3) [m/s], wing frame."""
    t = np.linspace(0.0, kinematics.period, 256, endpoint=False)
    om = kinematics.evaluate(t).angular_velocity  # (n_t, 3)
    vinf = np.einsum("tji,j->ti", kinematics.rotation(t), params.freestream)  # R^T V_∞ (n_t, 3)
    panel = lattice.corners[0]
    te = np.column_stack([panel[-1, :, 0], panel[-1, :, 1], np.zeros(panel.shape[1])])  # (ns + 1, 3)
    return vinf[:, None, :] - np.cross(om[:, None, :], te[None, :, :])


def check_time_step(lattice: Lattice, kinematics, params: UVLM3DParameters, dt: float) -> float:
    """Refuse a step in which the trailing edge moves more than its local chord relative to the air
    (a shed ring would then reach across the whole wing); returns the largest travel per step in
    trailing-edge panel lengths (reported in the flight's info)."""
    panel = lattice.corners[0]
    rel = trailing_edge_air_velocity(lattice, kinematics, params)  # (n_t, ns + 1, 3)
    travel = np.linalg.norm(rel, axis=2).max(axis=0) * dt  # (ns + 1,) [m]
    chord = panel[-1, :, 0] - panel[0, :, 0]
    worst = float((travel / chord).max())
    if worst >= 1.0:
        raise ValueError(f"steps_per_wingbeat is too small for uvlm3d: the trailing edge moves {worst:.3g} chords "
                         "relative to the air in one step, so a shed wake ring would reach across the wing; "
                         "use more steps per wingbeat")
    te_panel = (panel[-1, :, 0] - panel[-2, :, 0])
    return float((travel / te_panel).max())


def mean_trailing_edge_offset(lattice: Lattice, kinematics, params: UVLM3DParameters, dt: float) -> np.ndarray:
    """The trailing-edge ring line's offset from the trailing edge (ns + 1, 3) [m] averaged over a
    wingbeat of the rigid motion: SHED_FRACTION dt max(u_x, 0) along x (:func:`trailing_edge_ring_line`;
    its z part changes sign over the wingbeat and is left out)."""
    rel = trailing_edge_air_velocity(lattice, kinematics, params)  # (n_t, ns + 1, 3)
    out = np.zeros(rel.shape[1:])
    out[:, 0] = SHED_FRACTION * dt * np.maximum(rel[..., 0], 0.0).mean(axis=0)
    return out


def wake_rows(params: UVLM3DParameters, setup) -> tuple[int, int]:
    """(rows allocated, rows a flight can fill) of the wake: ``wake_length``, or every step of
    ``setup.max_wb`` wingbeats when it is None; the rows filled are at most the steps flown."""
    steps = setup.max_wb * setup.n_steps
    n_max = int(params.wake_length) if params.wake_length is not None else steps
    return n_max, min(n_max, steps)


def memory_estimate(model, params: UVLM3DParameters, setup) -> MemoryEstimate:
    """Bytes a flight of this lattice allocates at most (rom.aero), from sizes only (floats: any size).

    With P = nc ns panels, S = (nc + 1) ns + nc (ns + 1) bound segments and N_w wake rows: the
    influence matrix A (P, P) and, while :func:`ring_matrix` assembles it, the normal influence of
    every bound segment (P, S > P; A's LU copy in ``np.linalg.solve``, (P, P), is made after that
    is freed), in :func:`added_mass` and at every step; the wake: the state's corner
    lines, strengths and segment table (rows allocated, :func:`new_state`) and each step's wing-frame
    copy, single-precision segments and corner velocities (rows filled); the lattice: corners,
    load points and their modes, each step's deformed lattice, targets and velocities, the
    rotations of the output steps; the modes sampled at the (nc + 1)(ns + 1) corners and the chord
    sections of the ns + 1 stations (:func:`rom.resolution.sample_bytes`, ``section_bytes``).
    """
    nc, ns = float(params.chordwise_panels), float(params.spanwise_panels)
    nm = float(setup.structure.n_modes)
    n_max, n_fill = (float(n) for n in wake_rows(params, setup))
    npan = nc * ns
    n_corner = (nc + 1.0) * (ns + 1.0)
    n_load = nc * ns + nc * (ns + 1.0)
    n_bseg = (nc + 1.0) * ns + nc * (ns + 1.0)
    n_wing = npan + n_load
    matrix = 8.0 * npan * npan
    table = 8.0 * npan * n_bseg
    wake_segments = lambda rows: (rows + 1.0) * ns + rows * (ns + 1.0)  # noqa: E731
    wake = (8.0 * (3.0 * (n_max + 1.0) * (ns + 1.0) + n_max * ns + 8.0 * (wake_segments(n_max) + n_bseg))
            + 48.0 * (n_fill + 1.0) * (ns + 1.0) + 32.0 * (wake_segments(n_fill) + n_bseg))
    lattice = (8.0 * (n_corner * (6.0 * (2.0 + nm) + 8.0) + 16.0 * npan + 12.0 * n_wing + n_load * (nm + 15.0)
                      + 24.0 * n_bseg + 4.0 * npan * nm + 24.0 * setup.n_steps + 4.0 * 256.0 * 3.0 * (ns + 1.0)))
    modes = sample_bytes(model, n_corner) + section_bytes(model, ns + 1.0)
    return MemoryEstimate(f"uvlm3d lattice {params.chordwise_panels} x {params.spanwise_panels} panels", (
        ("influence matrix", matrix), ("segment influences", table),
        ("wake", wake), ("lattice", lattice), ("sampled modes", modes)),
        "use fewer panels, a shorter --wake-length")


def prepare(model, params: UVLM3DParameters, setup) -> Prepared:
    """The lattice of the planform with the retained modes at its corners, the rotation and free
    stream at the output steps, the time-step check and M_a (rom.aero); the flight's memory was
    checked before (:func:`memory_estimate`). Logs the model's experimental status once every input
    is checked, just before the flight runs."""
    nm = setup.structure.n_modes
    lattice = wing_lattice(model, params, nm)
    panels_per_step = check_time_step(lattice, setup.kinematics, params, setup.dt)
    t = np.arange(setup.n_steps) * setup.dt
    rot = setup.kinematics.rotation(t)
    frame = np.concatenate([rot, np.broadcast_to(params.freestream, (setup.n_steps, 1, 3))], axis=1)
    n_max = wake_rows(params, setup)[0]
    nc, ns = lattice.shape
    offset = mean_trailing_edge_offset(lattice, setup.kinematics, params, setup.dt)
    ma = added_mass(lattice.corners, lattice.load_phi, float(params.air_density), BOUND_CORE * lattice.mean_chord,
                    offset) if params.implicit_added_mass else np.zeros((nm, nm))
    kernel = make_kernel(lattice, frame, params.air_density, params.core_radius, setup.dt, params.free_wake, ma,
                         params.wake_viscosity)
    state = new_state(lattice, n_max, nm)
    if params.wake_length is None and params.wake_viscosity == 0.0 and params.freestream_speed == 0.0:
        log.warning("uvlm3d is experimental: in hover its whole free wake turns chaotic once the wing meets the "
                    "wake of its previous wingbeat, so the loads get rough and no periodic state exists; use "
                    "--wake-length 36 (half a wingbeat at 72 steps) or --wake-viscosity 6e-5 (VALIDATION.md)")
    else:
        log.warning("uvlm3d is experimental: validated against PteraSoftware in hover and after an impulsive "
                    "start; see VALIDATION.md for its limits")
    return Prepared(kernel, state, ma, {
        "n_blades": ns, "chordwise_panels": nc, "spanwise_panels": ns, "core_radius": params.core_radius,
        "wake_length": params.wake_length, "freestream_mps": params.freestream.tolist(),
        "wake_panels_per_step": panels_per_step, "added_mass_diagonal": np.diag(ma).tolist()})


def from_config(config) -> UVLM3DParameters:
    return UVLM3DParameters(chordwise_panels=config.chordwise_panels, spanwise_panels=config.spanwise_panels,
                            core_radius=config.core_radius, wake_length=config.wake_length,
                            freestream_speed=config.freestream_speed,
                            freestream_direction=freestream_direction(np.radians(config.freestream_azimuth_deg),
                                                                      np.radians(config.freestream_elevation_deg)),
                            air_density=config.air_density, wake_viscosity=float(config.wake_viscosity))


MODEL = AeroModel("uvlm3d", UVLM3DParameters, 72, Lattice3DKernel, prepare, uvlm3d_step_load, no_stage_load,
                  from_config, "EXPERIMENTAL 3D unsteady ring-vortex lattice with a free wake (Katz & Plotkin 13.12; "
                  "in hover use --wake-length 36, VALIDATION.md)", memory_estimate=memory_estimate)
