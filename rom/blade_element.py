"""Deformable blade element theory (DBET, paper Sec. II B 2, Eqs. 16-21, Table II).

Each of ``n_blades`` spanwise strips of the actual planform (width dy, local chord c(y) and
leading-edge position from the modal model's mesh) carries one quasi-steady force:

* velocity V of the three-quarter-chord point, including the deformation:
  V = Ω × (x e_x + y e_y + W e_z) + Ẇ e_z; the air's velocity relative to the strip is U = -V,
  taken in the strip's x-z plane (blade elements carry no spanwise flow);
* the deformed chord direction t = (cos θ, 0, sin θ), normal n = (-sin θ, 0, cos θ);
  θ = atan(∂W/∂x) at the three-quarter chord (``theta="slope"``, default) or the chord line
  θ = atan2(W_TE - W_LE, c) (``theta="chord"``);
* angle of attack A between U and the deformed chord (``angle_reference="deformed"``, default;
  ``"undeformed"`` measures it from the x axis as Eq. 19 reads literally, then rotates the
  normal and axial forces by θ), lift C_L = C_P sin A cos A normal to U and drag
  C_D = C_P sin² A + C_D0 along U (Eqs. 17-18), dF = ½ ρ |U|² C c dy (Eq. 16).

**Departure from the printed Eqs. 20-21.** As printed they give zero normal force when the plate
moves face-on (A = 90°), which contradicts Eq. 19 (NOTES.md). Resolving lift ⟂ U and drag ∥ U
onto the chord gives a normal force (C_P + C_D0) sin A and an axial force C_D0 cos A (units of
½ ρ |U|² c dy), i.e. the branch-free vector form

    dF = ½ ρ c dy |U| [ C_P (U·n) n + C_D0 U ],

a pressure part normal to the local chord and a skin-friction part along U; F·V ≤ 0 always (the
air only resists). ``tests/test_blade_element.py`` derives it from the lift/drag form.

**The printed Eqs. 20-21 as an option** (``force_resolution="printed"``; default ``"geometric"``,
the form above). Sign convention, shared by both options: the signed angle of attack A has
sin A = U·n/|U| and cos A = U·t/|U| (t, n the chord and normal the angle is measured from:
deformed, or the x and z axes with ``angle_reference="undeformed"``), so A ∈ (-π, π], equal to
Eq. 19's atan(Ṙ·e_z/Ṙ·e_x) (measured from that chord) whenever the strip moves leading edge
first (U·t > 0, as in the paper's kinematics); drag D = C_P sin² A + C_D0 acts along
Û = cos A t + sin A n, lift L = C_P sin A cos A along Û turned by +90° (from t towards n),
l̂ = cos A n - sin A t; F_N is the component along +n, F_A along +t (units ½ ρ |U|² c dy). It is
the one convention in which the geometric resolution reads exactly as Eqs. 20-21 with sin and cos
exchanged,

    geometric:  F_N = D sin A + L cos A = (C_P + C_D0) sin A,   F_A = D cos A - L sin A = C_D0 cos A,
    printed:    F_N = D cos A + L sin A = cos A (2 C_P sin² A + C_D0),
                F_A = -D sin A + L cos A = sin A (C_P cos 2A - C_D0),

so the option differs from the default in nothing but the rotation (a test checks the geometric
line against the kernel). Printed, F = D l̂ + L Û: drag across the relative velocity and lift
along it, the roles exchanged; |F| is unchanged, but the normal force vanishes face-on
(A = ±90°) and is even in A (it does not reverse with the angle of attack), and F·Û = C_P sin A
cos A, so the air does work on the wing (F·V > 0) whenever sin A cos A < 0. The option exists
only to test whether the paper's DBET used it (VALIDATION.md, "The printed Eqs. 20-21 and the
lift trend"; ``scripts/paper/dbet_printed_equations.py``).

Forces act at the quarter-chord point R_qc = (x_qc, y, W_qc); they give Q_k = Σ F_z φ_k(qc)
(Eq. 12) and M_aero = Σ R_qc × F (:mod:`rom.loads`). Arrays: (n_blades, 3) with wing-frame
components last. The loads are re-evaluated at every Runge-Kutta stage of the coupled integrator
(:mod:`rom.integrator`): one monolithic explicit scheme, no added mass (M_a = 0).
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numba import njit

from .aero import AIR_DENSITY, AeroModel, LoadDistribution, Prepared
from .loads import generalized_force, resultant
from .memo import per_mesh
from .resolution import MemoryEstimate, sample_bytes, section_bytes

THETA_MODES = {"slope": 0, "chord": 1}
REFERENCES = {"deformed": 0, "undeformed": 1}
RESOLUTIONS = {"geometric": 0, "printed": 1}


@dataclass(frozen=True)
class DBETParameters:
    """Table II defaults. Air density [kg m^-3]; coefficients [-]."""

    pressure_coefficient: float = 2.9  #: C_P
    drag_coefficient: float = 0.1  #: C_D0
    n_blades: int = 10
    air_density: float = AIR_DENSITY
    theta: Literal["slope", "chord"] = "slope"
    angle_reference: Literal["deformed", "undeformed"] = "deformed"
    #: lift ⟂ U and drag ∥ U resolved geometrically (default), or by the printed Eqs. 20-21
    force_resolution: Literal["geometric", "printed"] = "geometric"

    def __post_init__(self) -> None:
        if isinstance(self.n_blades, bool) or int(self.n_blades) != self.n_blades or self.n_blades < 1:
            raise ValueError(f"n_blades must be a positive integer, got {self.n_blades!r}")
        for name in ("pressure_coefficient", "drag_coefficient", "air_density"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        if self.theta not in THETA_MODES:
            raise ValueError(f"theta must be one of {sorted(THETA_MODES)}, got {self.theta!r}")
        if self.angle_reference not in REFERENCES:
            raise ValueError(f"angle_reference must be one of {sorted(REFERENCES)}, got {self.angle_reference!r}")
        if self.force_resolution not in RESOLUTIONS:
            raise ValueError(f"force_resolution must be one of {sorted(RESOLUTIONS)}, "
                             f"got {self.force_resolution!r}")


@dataclass(frozen=True, eq=False)
class BladeGeometry:
    """Blade strips cut across the planform, with the mode shapes sampled on them.

    y, width, chord, x_le : (n_b,) [m]. phi_qc, phi_tqc, dphi_dx_tqc, phi_le, phi_te :
    (n_b, n_modes) mode shapes [kg^-1/2] (and slope [kg^-1/2 m^-1]) at the quarter chord,
    three-quarter chord, leading and trailing edge of each strip's mid-line.
    """

    y: np.ndarray
    width: np.ndarray
    chord: np.ndarray
    x_le: np.ndarray
    phi_qc: np.ndarray
    phi_tqc: np.ndarray
    dphi_dx_tqc: np.ndarray
    phi_le: np.ndarray
    phi_te: np.ndarray

    @property
    def x_qc(self) -> np.ndarray:
        return self.x_le + 0.25 * self.chord

    @property
    def x_tqc(self) -> np.ndarray:
        return self.x_le + 0.75 * self.chord

    @property
    def n_blades(self) -> int:
        return self.y.size


def blade_strips(model, n_blades: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``n_blades`` equal-width spanwise strips of a modal model's planform: mid-line y, width,
    leading-edge x and chord, each (n_blades,) [m] (from the mesh boundary, any planform).
    Read-only arrays, remembered per mesh (the scaled wings of a sweep share theirs)."""
    return per_mesh(model.mesh, ("blade_strips", n_blades), lambda mesh: _blade_strips(mesh, n_blades))


def _blade_strips(mesh, n_blades: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    pts = mesh.points
    y0, y1 = float(pts[:, 1].min()), float(pts[:, 1].max())
    width = (y1 - y0) / n_blades
    y = y0 + (np.arange(n_blades) + 0.5) * width
    x_le, x_te = mesh.chord_sections(y)
    out = (y, np.full(n_blades, width), x_le, x_te - x_le)
    for a in out:
        a.setflags(write=False)
    return out


def blade_geometry(model, n_blades: int, n_modes: int) -> BladeGeometry:
    """Cut ``n_blades`` equal-width strips across the planform of a :class:`modal.ModalModel`."""
    y, width, x_le, chord = blade_strips(model, n_blades)
    x_te = x_le + chord
    sample = np.concatenate([
        np.column_stack([x_le + 0.25 * chord, y]), np.column_stack([x_le + 0.75 * chord, y]),
        np.column_stack([x_le, y]), np.column_stack([x_te, y]),
    ])
    s = model.evaluate(sample)
    phi = s.phi[:, :n_modes].reshape(4, n_blades, n_modes)
    dphi = s.dphi_dx[:, :n_modes].reshape(4, n_blades, n_modes)
    return BladeGeometry(y, width, chord, x_le, phi[0].copy(), phi[1].copy(),
                         dphi[1].copy(), phi[2].copy(), phi[3].copy())


#: Columns of DBETKernel.strips (n_b, 5): mid-line y, quarter- and three-quarter-chord x, chord,
#: width [m]; and rows of DBETKernel.shapes (5, n_b, n_modes): φ at the quarter chord, φ and ∂φ/∂x at
#: the three-quarter chord, φ at the leading and trailing edge (BladeGeometry).
Y, X_QC, X_TQC, CHORD, WIDTH = range(5)
PHI_QC, PHI_TQC, DPHI_DX_TQC, PHI_LE, PHI_TE = range(5)
#: The compiled DBET's constant inputs: strips, shapes (above); rho [kg m^-3], cp, cd0 [-]; theta_mode,
#: reference and resolution the integer codes of THETA_MODES, REFERENCES and RESOLUTIONS. Two arrays
#: with named axes rather than ten: compiled code pays a reference count for every array it takes out
#: of a tuple, and the blade forces are evaluated at every Runge-Kutta stage.
DBETKernel = namedtuple("DBETKernel", ["strips", "shapes", "rho", "cp", "cd0", "theta_mode", "reference",
                                       "resolution"])
#: Scratch: forces, points (n_b, 3) the blade forces [N] and their quarter-chord points [m].
DBETState = namedtuple("DBETState", ["forces", "points"])


def dbet_kernel(geom: BladeGeometry, params: DBETParameters) -> DBETKernel:
    strips = np.column_stack([geom.y, geom.x_qc, geom.x_tqc, geom.chord, geom.width])
    shapes = np.stack([geom.phi_qc, geom.phi_tqc, geom.dphi_dx_tqc, geom.phi_le, geom.phi_te])
    return DBETKernel(np.ascontiguousarray(strips), np.ascontiguousarray(shapes), float(params.air_density),
                      float(params.pressure_coefficient), float(params.drag_coefficient), THETA_MODES[params.theta],
                      REFERENCES[params.angle_reference], RESOLUTIONS[params.force_resolution])


@njit(cache=True, inline='always')
def blade_forces(g, omega, q, dq, out):
    """DBET forces (n_b, 3) [N] in the wing frame, written into ``out``; returns the number of blades.

    g : DBETKernel (``resolution`` 1: the printed Eqs. 20-21, module docstring); omega (3,) Ω [rad/s];
    q, dq (n_m,) modal coordinates and rates.
    """
    strips, shapes, rho, cp, cd0, theta_mode, reference = g.strips, g.shapes, g.rho, g.cp, g.cd0, g.theta_mode, \
        g.reference
    printed = g.resolution == 1
    nb, nm = shapes.shape[1], shapes.shape[2]
    for j in range(nb):
        w = 0.0
        dw = 0.0
        for k in range(nm):
            w += shapes[PHI_TQC, j, k] * q[k]
            dw += shapes[PHI_TQC, j, k] * dq[k]
        x = strips[j, X_TQC]
        yy = strips[j, Y]
        chord = strips[j, CHORD]
        # V = Ω × (x, y, w) + dw e_z ; only the x and z components enter a blade element
        vx = omega[1] * w - omega[2] * yy
        vz = omega[0] * yy - omega[1] * x + dw
        if theta_mode == 0:
            slope = 0.0
            for k in range(nm):
                slope += shapes[DPHI_DX_TQC, j, k] * q[k]
            theta = np.arctan(slope)
        else:
            rise = 0.0
            for k in range(nm):
                rise += (shapes[PHI_TE, j, k] - shapes[PHI_LE, j, k]) * q[k]
            theta = np.arctan2(rise, chord)
        nx = -np.sin(theta)
        nz = np.cos(theta)
        ux = -vx
        uz = -vz
        speed = np.sqrt(ux * ux + uz * uz)
        kq = 0.5 * rho * chord * strips[j, WIDTH] * speed
        if printed:  # Eqs. 20-21 as printed (module docstring): F = kq |U| (F_N n + F_A t)
            if reference == 0:
                un, ut = ux * nx + uz * nz, ux * nz - uz * nx  # U·n, U·t of the deformed chord
            else:
                un, ut = uz, ux  # from the x axis; F_N, F_A then along the θ-rotated z, x axes: n, t
            sin_a = un / speed if speed > 0.0 else 0.0
            cos_a = ut / speed if speed > 0.0 else 0.0
            lift = cp * sin_a * cos_a
            drag = cp * sin_a * sin_a + cd0
            f_n = kq * speed * (drag * cos_a + lift * sin_a)
            f_a = kq * speed * (-drag * sin_a + lift * cos_a)
            out[j, 0] = f_n * nx + f_a * nz
            out[j, 1] = 0.0
            out[j, 2] = f_n * nz - f_a * nx
            continue
        if reference == 0:
            un = ux * nx + uz * nz
            fx, fz = ux, uz
        else:  # angle of attack from the undeformed x axis (Eq. 19 literally), forces rotated by θ
            un = uz
            fx, fz = ux * nz + uz * nx, uz * nz - ux * nx
        out[j, 0] = kq * (cp * un * nx + cd0 * fx)
        out[j, 1] = 0.0
        out[j, 2] = kq * (cp * un * nz + cd0 * fz)
    return nb


@njit(cache=True)
def dbet_step_load(g, state, q, dq, omega, step, G, loads):
    """Step hook (rom.aero): the wing's force and moment about O at the step's start; G unchanged."""
    forces, points, strips, shapes = state.forces, state.points, g.strips, g.shapes
    blade_forces(g, omega, q, dq, forces)
    nb, nm = shapes.shape[1], shapes.shape[2]
    for j in range(nb):
        w = 0.0
        for k in range(nm):
            w += shapes[PHI_QC, j, k] * q[k]
        points[j, 0] = strips[j, X_QC]
        points[j, 1] = strips[j, Y]
        points[j, 2] = w
    for k in range(6):
        loads[k] = 0.0
    resultant(points, forces, loads)


@njit(cache=True, inline='always')
def dbet_stage_load(g, state, q, dq, omega, out):
    """Stage hook (rom.aero): Q_k of the blade forces at their quarter-chord points (Eq. 12)."""
    forces = state.forces
    blade_forces(g, omega, q, dq, forces)
    generalized_force(forces, g.shapes[PHI_QC], out)


@njit(cache=True)
def _force_history(g, om, q, dq):
    n_t = q.shape[0]
    out = np.zeros((n_t, g.strips.shape[0], 3))
    for i in range(n_t):
        blade_forces(g, om[i], q[i], dq[i], out[i])
    return out


def dbet_forces(geom: BladeGeometry, params: DBETParameters, omega_wing, q, dq) -> np.ndarray:
    """Blade forces (n_t, n_b, 3) [N], wing frame, for Ω (n_t, 3) and q, q̇ (n_t, n_modes)."""
    c = lambda v: np.ascontiguousarray(v, dtype=float)  # noqa: E731
    return _force_history(dbet_kernel(geom, params), c(omega_wing), c(q), c(dq))


def prepare(model, params: DBETParameters, setup) -> Prepared:
    """Blade strips of the planform with the retained modes sampled on them (rom.aero)."""
    geom = blade_geometry(model, params.n_blades, setup.structure.n_modes)
    nm = setup.structure.n_modes
    info = {"n_blades": params.n_blades}
    if params.force_resolution != DBETParameters.force_resolution:  # flagged in the summary; default unchanged
        info["force_resolution"] = params.force_resolution
    return Prepared(dbet_kernel(geom, params), DBETState(np.zeros((geom.n_blades, 3)), np.zeros((geom.n_blades, 3))),
                    np.zeros((nm, nm)), info)


def load_distribution(prepared: Prepared, setup, result) -> LoadDistribution:
    """The blade forces of the last wingbeat (rom.aero): recomputed post hoc at the output steps from
    the flight's q, q̇ and the loop's own Ω samples (:func:`dbet_forces` on the prepared kernel, so
    exactly the forces whose resultant the step hook recorded), at the strips' quarter-chord points;
    each strip's cell is its band y ± dy/2 over the whole local chord."""
    g = prepared.kernel
    omega = setup.kin_half.angular_velocity[::2 * setup.n_sub][:setup.n_steps]  # Ω(t_i), as the loop
    c = lambda v: np.ascontiguousarray(v, dtype=float)  # noqa: E731
    loads = _force_history(g, c(omega), c(result.q), c(result.dq))  # (n_t, n_b, 3) [N]
    y, half = g.strips[:, Y], 0.5 * g.strips[:, WIDTH]
    cells = np.column_stack([y - half, y + half, np.zeros_like(y), np.ones_like(y)])
    return LoadDistribution(np.column_stack([g.strips[:, X_QC], y]), loads, cells)


def memory_estimate(model, params: DBETParameters, setup) -> MemoryEstimate:
    """Bytes a DBET flight allocates at most (rom.aero), from sizes only: the modes sampled at four
    points of each of the n_b strips and the chord sections of their mid-lines
    (:func:`rom.resolution.sample_bytes`, ``section_bytes``), the strips' geometry, kernel and state
    (and the final state's copy), and the load distribution of the last wingbeat (n_steps, n_b, 3)."""
    nb, nm = float(params.n_blades), float(setup.structure.n_modes)
    modes = sample_bytes(model, 4.0 * nb) + section_bytes(model, nb)
    strips = 8.0 * nb * (40.0 + 20.0 * nm)
    loads = 8.0 * nb * (3.0 * setup.n_steps + 6.0)
    return MemoryEstimate(f"dbet {params.n_blades} blades", (("sampled modes", modes), ("strips", strips),
                                                            ("load distribution", loads)), "use fewer --blades")


def from_config(config) -> DBETParameters:
    return DBETParameters(pressure_coefficient=config.cp, drag_coefficient=config.cd0,
                          n_blades=config.blades or DBETParameters.n_blades, air_density=config.air_density,
                          theta=config.theta, angle_reference=config.angle_reference,
                          force_resolution=config.force_resolution)


MODEL = AeroModel("dbet", DBETParameters, 100, DBETKernel, prepare, dbet_step_load, dbet_stage_load, from_config,
                  "deformable blade element theory (quasi-steady strips, Sec. II B 2)",
                  load_distribution=load_distribution, warm_start=True, memory_estimate=memory_estimate)
