"""The modal model: everything the reduced-order model needs from the finite-element step.

:func:`plate_modes` is the one entry point: a checked :class:`~modal.mesh_io.PlanarMesh` and a
:class:`~modal.material.PlateMaterial` (or :class:`~modal.material.OrthotropicPlateMaterial`) in, a
frozen :class:`ModalModel` out. It holds

* natural frequencies ω_k [rad/s] of the plate clamped along its leading edge,
* mass-normalised mode shapes (Eq. 7-8 of the paper), evaluated anywhere on the wing by
  :meth:`ModalModel.evaluate` (φ_k [kg^-1/2] and its x, y derivatives [kg^-1/2 m^-1]),
* a_k = ∫ φ_k (x e_x + y e_y) dm and b_k = ∫ φ_k (-y e_x + x e_y) dm (Eq. 10-11) [kg^1/2 m],
* the wing mass [kg], centre of mass [m] and inertia tensor I_0 about O [kg m²],
* the mesh, its leading edge, the material, and checks Φᵀ M Φ = I and Φᵀ K Φ = diag(ω²).

The plate is a surface in the wing's x-y plane (R = x e_x + y e_y + W e_z, Eq. 2): I_0 has no
thickness term, I_0 = ∫ (|r|² 1 - r rᵀ) dm with r = (x, y, 0).

:meth:`ModalModel.save` / :func:`load` use one ``.npz`` file (arrays plus a JSON header); a round
trip is bit-for-bit.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .material import MATERIALS, ElementAngleField, ElementField, NodalField, OrthotropicPlateMaterial, PlateMaterial
from .mesh_io import PlanarMesh, check_triangle_mesh
from .plate import (ElementName, Scaling, assemble_plate, check_fields, clamp_transform, make_basis,
                    n_free_dofs, solve_modes)
from .veins import Vein, check_veins, vein_operators, vein_rigid_body_integrals, veins_from_dict

log = logging.getLogger(__name__)

FORMAT = "flapwing-modal-model"
FORMAT_VERSION = 1


@dataclass(frozen=True, eq=False)
class ModeSample:
    """Mode shapes sampled at points: each array is (n_points, n_modes)."""

    phi: np.ndarray  # [kg^-1/2]
    dphi_dx: np.ndarray  # [kg^-1/2 m^-1]
    dphi_dy: np.ndarray  # [kg^-1/2 m^-1]
    #: second derivatives [kg^-1/2 m^-2], only with ``evaluate(points, second=True)`` (else None)
    d2phi_dx2: np.ndarray | None = None
    d2phi_dy2: np.ndarray | None = None
    d2phi_dxdy: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class ModalModel:
    """Clamped-leading-edge plate modes and the ROM's modal quantities (SI units).

    Attributes
    ----------
    mesh : the checked planar mesh [m] and its clamped leading edge.
    material : the plate material (:class:`PlateMaterial` or :class:`OrthotropicPlateMaterial`).
    element : ``"argyris"`` or ``"morley"``.
    scaling : origin [m] and length [m] of the element's reference coordinates.
    omega : (n_modes,) natural angular frequencies [rad/s], ascending.
    dofs : (n_dofs, n_modes) mass-normalised mode vectors in the element's DOFs.
    a, b : (n_modes, 3) Eq. 10 and Eq. 11 [kg^1/2 m].
    mass : wing mass [kg].
    center_of_mass : (3,) [m].
    inertia : (3, 3) I_0 about O [kg m²].
    orthonormality_error : max |Φᵀ M Φ - I| [-].
    stiffness_error : max |Φᵀ K Φ - diag(ω²)| / ω_max² [-].
    info : metadata (versions, timings, DOF counts).
    damping_ratios : (n_modes,) measured modal damping ratios ζ_k [-] (:mod:`modal.measured`), or
        None (an FE model: the flight's damping option applies, the paper's 5 % by default).
    veins : the :class:`~modal.veins.Vein` beams on the plate (in K, M, the mass, I_0, a_k, b_k).
    """

    mesh: PlanarMesh
    material: PlateMaterial | OrthotropicPlateMaterial
    element: ElementName
    scaling: Scaling
    omega: np.ndarray
    dofs: np.ndarray
    a: np.ndarray
    b: np.ndarray
    mass: float
    center_of_mass: np.ndarray
    inertia: np.ndarray
    orthonormality_error: float
    stiffness_error: float
    info: dict = field(default_factory=dict, compare=False)
    damping_ratios: np.ndarray | None = None
    veins: tuple[Vein, ...] = ()

    @property
    def n_modes(self) -> int:
        return self.omega.size

    @property
    def frequencies_hz(self) -> np.ndarray:
        """(n_modes,) natural frequencies [Hz]."""
        return self.omega / (2.0 * np.pi)

    @cached_property
    def basis(self):
        """scikit-fem basis on the scaled mesh (rebuilt lazily after :func:`load`)."""
        return make_basis(self.mesh, self.element, self.scaling)

    @cached_property
    def _shape_function_cache(self) -> dict:
        return {}

    def __getstate__(self) -> dict:
        """Pickle the data and the sampled shape functions, not the element set-up (rebuilt where it
        is used): a model sent to a worker process samples the mode shapes exactly as here."""
        state = self.__dict__.copy()
        state.pop("basis", None)
        return state

    def shape_function_matrices(self, points) -> tuple:
        """Sparse (n_points, n_dofs) matrices giving value, d/dx, d/dy of a DOF vector at ``points``.

        Build them once for points fixed on the wing (blade or panel points), then each
        evaluation is a sparse product: ``P @ dofs``. The matrices depend on the mesh only, so
        they are cached per point set and shared with :meth:`scaled` copies.
        """
        xy = _as_points(points)
        key = xy.tobytes()
        cache = self._shape_function_cache
        if key not in cache:
            if len(cache) > 64:
                cache.clear()
            cache[key] = self._build_shape_function_matrices(xy)
        return cache[key]

    def _build_shape_function_matrices(self, xy: np.ndarray, second: bool = False) -> tuple:
        return sample_matrices(self.basis, self.scaling, xy, second)

    def second_derivative_matrices(self, points) -> tuple:
        """Sparse (n_points, n_dofs) matrices giving ∂²/∂x², ∂²/∂y², ∂²/∂x∂y of a DOF vector at ``points``.

        The curvatures κ = ∇∇w of the plate (Kirchhoff: surface strain ε = -z κ). Argyris shapes are
        C¹ everywhere and C² at the mesh nodes (the second derivatives are nodal DOFs), so at a node
        the result does not depend on the triangle; elsewhere on an edge it is the value of one of
        the two triangles. Morley's second derivatives are constant per triangle. Cached like
        :meth:`shape_function_matrices`.
        """
        xy = _as_points(points)
        key = b"hess" + xy.tobytes()
        cache = self._shape_function_cache
        if key not in cache:
            if len(cache) > 64:
                cache.clear()
            cache[key] = self._build_shape_function_matrices(xy, second=True)
        return cache[key]

    def evaluate(self, points, second: bool = False) -> ModeSample:
        """φ_k, ∂φ_k/∂x, ∂φ_k/∂y (and with ``second=True`` ∂²φ_k/∂x², ∂²φ_k/∂y², ∂²φ_k/∂x∂y) at
        ``points`` (n, 2) [m] in the wing frame.

        Returns a :class:`ModeSample` of (n, n_modes) arrays. Points must lie on the wing.
        """
        P, Px, Py = self.shape_function_matrices(points)
        if not second:
            return ModeSample(P @ self.dofs, Px @ self.dofs, Py @ self.dofs)
        Pxx, Pyy, Pxy = self.second_derivative_matrices(points)
        return ModeSample(P @ self.dofs, Px @ self.dofs, Py @ self.dofs,
                          Pxx @ self.dofs, Pyy @ self.dofs, Pxy @ self.dofs)

    def scaled(self, frequency_factor: float = 1.0, mass_factor: float = 1.0) -> "ModalModel":
        """The same wing with every natural frequency times ``frequency_factor`` and its mass (the
        density) times ``mass_factor``, without a new finite-element solve. Exact for a plate whose
        stiffness and mass scale uniformly: ω ∝ sqrt(E / ρ), mass-normalised shapes ∝ 1/sqrt(ρ),
        a_k, b_k ∝ sqrt(ρ), mass and I_0 ∝ ρ; equivalent to modulus E s_m s_f² and density
        ρ s_m (``tests/test_sweep.py`` compares it with a fresh FE run)."""
        sf, sm = float(frequency_factor), float(mass_factor)
        for name, v in (("frequency_factor", sf), ("mass_factor", sm)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive and finite, got {v!r}")
        material = self.material.scaled(sf, sm)  # orthotropic: D (or E1, E2, G12) × s_m s_f²
        root = np.sqrt(sm)
        out = ModalModel(
            mesh=self.mesh, material=material, element=self.element, scaling=self.scaling,
            omega=self.omega * sf, dofs=self.dofs / root, a=self.a * root, b=self.b * root, mass=self.mass * sm,
            center_of_mass=self.center_of_mass, inertia=self.inertia * sm,
            orthonormality_error=self.orthonormality_error, stiffness_error=self.stiffness_error,
            info={**self.info, "scaled_from": {"frequency_factor": sf, "mass_factor": sm}},
            damping_ratios=self.damping_ratios, veins=tuple(v.scaled(sm * sf**2, sm) for v in self.veins),
        )
        # share the mesh-only caches (basis, shape-function matrices): no new element set-up
        out.__dict__["basis"] = self.basis
        out.__dict__["_shape_function_cache"] = self._shape_function_cache
        return out

    @property
    def nodal_shapes(self) -> np.ndarray:
        """(n_nodes, n_modes) φ_k at the mesh nodes [kg^-1/2] (the nodal value DOFs)."""
        return self.dofs[self.basis.nodal_dofs[0]]

    def summary(self) -> dict:
        """JSON-friendly summary (SI units)."""
        return {
            "frequencies_hz": self.frequencies_hz.tolist(),
            "mass_kg": self.mass,
            "center_of_mass_m": self.center_of_mass.tolist(),
            "a": self.a.tolist(),
            "b": self.b.tolist(),
            "inertia_tensor": self.inertia.tolist(),
            "orthonormality_error": self.orthonormality_error,
            "stiffness_error": self.stiffness_error,
            "element": self.element,
            "n_nodes": self.mesh.n_nodes,
            "n_triangles": self.mesh.n_triangles,
            "material": self.material.to_dict(),
            **{k: v for k, v in self.info.items() if k in ("n_dofs", "n_free_dofs", "seconds")},
            **({} if self.damping_ratios is None else {"damping_ratios": np.asarray(self.damping_ratios).tolist()}),
            **({"veins": [v.name for v in self.veins]} if self.veins else {}),
        }

    def save(self, path: str | os.PathLike) -> str:
        """Write the model to one ``.npz`` file (``.npz`` is appended if missing); returns the path."""
        return save(self, path)


def _as_points(points) -> np.ndarray:
    xy = np.asarray(points, dtype=float)
    if xy.ndim == 1 and xy.size == 2:
        xy = xy[None, :]
    if xy.ndim != 2 or xy.shape[1] != 2:
        raise ValueError(f"points must be an (n, 2) array of (x, y) [m], got shape {xy.shape}")
    if not np.isfinite(xy).all():
        raise ValueError("points must be finite")
    return xy


def sample_matrices(basis, scaling: Scaling, points: np.ndarray, second: bool = False) -> tuple:
    """Sparse (n_points, n_dofs) matrices of a DOF vector's value, ∂/∂x, ∂/∂y at ``points`` (n, 2) [m]
    (``second``: ∂²/∂x², ∂²/∂y², ∂²/∂x∂y instead), on ``basis`` built with ``scaling``
    (:func:`modal.plate.make_basis`); ValueError for a point outside the mesh."""
    from scipy.sparse import coo_matrix

    xy = _as_points(points)
    ref = scaling.to_reference(xy).T  # (2, n)
    cells = _find_cells(basis, ref, xy)
    X = basis.mapping.invF(ref[:, :, None], tind=cells)
    values, gx, gy = [], [], []
    for k in range(basis.Nbfun):
        f = basis.elem.gbasis(basis.mapping, X, k, tind=cells)[0]
        if second:  # (value, grad) slots reused for (xx, yy), xy of the Hessian
            values.append(f.hess[0, 0][:, 0])
            gx.append(f.hess[1, 1][:, 0])
            gy.append(f.hess[0, 1][:, 0])
            continue
        values.append(np.asarray(f)[:, 0])
        gx.append(f.grad[0][:, 0])
        gy.append(f.grad[1][:, 0])
    rows = np.tile(np.arange(len(cells)), basis.Nbfun)
    cols = basis.element_dofs[:, cells].reshape(-1)
    shape = (len(cells), basis.N)
    L = scaling.length

    def matrix(data, scale=1.0):
        return coo_matrix((np.concatenate(data) * scale, (rows, cols)), shape=shape).tocsr()

    if second:
        return matrix(values, L**-2), matrix(gx, L**-2), matrix(gy, L**-2)
    return matrix(values), matrix(gx, 1.0 / L), matrix(gy, 1.0 / L)


def _min_barycentric(p: np.ndarray, t: np.ndarray, ref: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Smallest barycentric coordinate of point i in triangle cells[i, j]: (n, k); >= 0 inside."""
    a, b, c = (p[:, t[v, cells]] for v in range(3))  # each (2, n, k)
    r = ref[:, :, None]
    det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    l1 = ((r[0] - a[0]) * (c[1] - a[1]) - (r[1] - a[1]) * (c[0] - a[0])) / det
    l2 = ((b[0] - a[0]) * (r[1] - a[1]) - (b[1] - a[1]) * (r[0] - a[0])) / det
    return np.minimum(np.minimum(l1, l2), 1.0 - l1 - l2)


def _find_cells(basis, ref: np.ndarray, xy: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Triangle index (n,) containing each scaled point (2, n); points less than ``tol`` (relative
    to the wing size) outside the mesh are taken by the nearest triangle (boundary round-off)."""
    from scipy.spatial import cKDTree

    p, t = basis.mesh.p, basis.mesh.t
    tree = basis.__dict__.setdefault("_flapwing_tree", cKDTree(p[:, t].mean(axis=1).T))
    k = min(8, t.shape[1])
    near = tree.query(ref.T, k=k)[1].reshape(ref.shape[1], k)
    score = _min_barycentric(p, t, ref, near)
    rows = np.arange(ref.shape[1])
    best = np.argmax(score, axis=1)
    cells, inside = near[rows, best], score[rows, best] >= -tol
    if not inside.all():  # rare: the containing triangle is not among the nearest centroids
        idx = np.flatnonzero(~inside)
        every = np.broadcast_to(np.arange(t.shape[1]), (len(idx), t.shape[1]))
        full = _min_barycentric(p, t, ref[:, idx], every)
        cells[idx] = np.argmax(full, axis=1)
        outside = idx[full.max(axis=1) < -tol]
        if len(outside):
            raise ValueError(
                f"{len(outside)} of {ref.shape[1]} points lie outside the wing mesh, e.g. point "
                f"{outside[0]} at {xy[outside[0]].tolist()} m"
            )
    return cells


#: Memory of a modal analysis per triangle [bytes]: 75 kB measured (tracemalloc peak of
#: plate_modes, Argyris, 6 modes, 172 to 8 000 triangles, linear in the count), with a margin for
#: the sparse factorisation's fill-in, which tracemalloc does not see.
BYTES_PER_TRIANGLE = 100e3


def memory_estimate(mesh: PlanarMesh) -> float:
    """Bytes :func:`plate_modes` needs for ``mesh`` (:data:`BYTES_PER_TRIANGLE` per triangle)."""
    return BYTES_PER_TRIANGLE * mesh.n_triangles


def plate_modes(mesh: PlanarMesh, material: PlateMaterial | OrthotropicPlateMaterial, n_modes: int = 6,
                element: ElementName = "argyris", max_memory_gb: float = 4.0, veins=()) -> ModalModel:
    """Mass-normalised modes of the plate clamped along its leading edge.

    Parameters
    ----------
    mesh : checked planar mesh [m] with its leading edge (:func:`modal.read_mesh`).
    material : isotropic :class:`PlateMaterial` or :class:`OrthotropicPlateMaterial` (bending rigidities
        or engineering constants, principal angle constant or per triangle); thickness/density may
        be fields over the mesh.
    n_modes : number of lowest modes, 1 <= n_modes <= free DOFs.
    element : ``"argyris"`` (default, conforming C¹ quintic) or ``"morley"``.
    max_memory_gb : refuse, before assembling, a mesh whose :func:`memory_estimate` exceeds this [GiB].
    veins : :class:`~modal.veins.Vein` beams along mesh edges (:func:`modal.veins.read_veins`), Argyris
        only; ValueError, before assembling, for a vein that does not follow mesh edges.
    """
    if not isinstance(mesh, PlanarMesh):
        raise TypeError(f"mesh must be a PlanarMesh (see modal.read_mesh), got {type(mesh).__name__}")
    if not isinstance(material, MATERIALS):
        raise TypeError("material must be a PlateMaterial or an OrthotropicPlateMaterial, got "
                        f"{type(material).__name__}")
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
        raise ValueError(f"n_modes must be a positive integer, got {n_modes!r}")
    if element not in ("argyris", "morley"):
        raise ValueError(f"element must be 'argyris' or 'morley', got {element!r}")
    check_fields(mesh, material)
    if isinstance(max_memory_gb, bool) or not isinstance(max_memory_gb, (int, float, np.integer, np.floating)) \
            or not (np.isfinite(max_memory_gb) and max_memory_gb > 0):
        raise ValueError(f"max_memory_gb must be a positive number [GiB], got {max_memory_gb!r}")
    need = memory_estimate(mesh)
    if need > max_memory_gb * 2.0**30:
        raise ValueError(f"the modal analysis of {mesh.n_triangles} triangles would need about {need / 2.0**30:.3g} GiB, "
                         f"above the limit of {max_memory_gb:g} GiB (--max-memory-gb): use a coarser mesh "
                         "(--size) or raise the limit")
    n_free = n_free_dofs(mesh, element)
    if n_modes > n_free:
        raise ValueError(
            f"asked for {n_modes} modes but the clamped mesh has only {n_free} free DOFs "
            f"({element} element, {mesh.n_triangles} triangles): refine the mesh or ask fewer"
        )
    veins = check_veins(veins, mesh.points, mesh.triangles)
    if veins and element != "argyris":
        raise ValueError(f"veins need the C1 Argyris element (element='argyris'), got {element!r}")
    t0 = time.perf_counter()
    log.info("modal analysis: %d modes of %d triangles (%s)", n_modes, mesh.n_triangles, element)
    fe = plate_operators(mesh, material, element, veins)
    lam, dofs = solve_modes(fe.ops.stiffness, fe.ops.mass, fe.clamp, int(n_modes))
    info = {"n_dofs": int(fe.basis.N), "n_free_dofs": int(fe.clamp.shape[1]),
            "skfem_element": type(fe.basis.elem).__name__}
    model = model_from_dofs(fe, np.sqrt(lam), dofs, info)
    seconds = time.perf_counter() - t0
    model.info["seconds"] = seconds
    log.info("%d modes, %s, %d DOFs, %.3f s", n_modes, element, fe.basis.N, seconds)
    return model


@dataclass(frozen=True, eq=False)
class PlateOperatorsOnMesh:
    """The finite-element set-up of a clamped plate: what :func:`plate_modes` solves and
    :mod:`modal.measured` fits into (K, M, the clamp u = T u_r, the basis and its scaling)."""

    mesh: PlanarMesh
    material: PlateMaterial
    element: ElementName
    scaling: Scaling
    basis: object
    ops: object  # modal.plate.PlateOperators: K, M (n_dofs, n_dofs), ρh at the quadrature points
    clamp: object  # T (n_dofs, n_free) sparse
    veins: tuple[Vein, ...] = ()  # beams whose K, M are in ``ops`` (modal.veins)


def plate_operators(mesh: PlanarMesh, material: PlateMaterial, element: ElementName = "argyris",
                    veins: tuple[Vein, ...] = ()) -> PlateOperatorsOnMesh:
    """Assemble the clamped plate's K, M on ``mesh``, veins included (inputs checked by the caller)."""
    import dataclasses

    scaling = Scaling.of(mesh.points)
    basis = make_basis(mesh, element, scaling)
    ops = assemble_plate(basis, material, scaling)
    if veins:
        K_v, M_v = vein_operators(basis, mesh, veins, scaling)
        ops = dataclasses.replace(ops, stiffness=ops.stiffness + K_v, mass=ops.mass + M_v)
    return PlateOperatorsOnMesh(mesh, material, element, scaling, basis, ops, clamp_transform(basis, mesh, element),
                                tuple(veins))


def model_from_dofs(fe: PlateOperatorsOnMesh, omega: np.ndarray, dofs: np.ndarray, info: dict,
                    damping_ratios: np.ndarray | None = None) -> ModalModel:
    """The :class:`ModalModel` of mass-normalised mode vectors ``dofs`` (n_dofs, n_modes) with natural
    frequencies ``omega`` (n_modes,) [rad/s]: signs fixed (largest nodal deflection positive), a_k,
    b_k, mass, centre of mass and I_0 from the mesh's mass model, and the checks Φᵀ M Φ = I,
    Φᵀ K Φ = diag(ω²) (for FE modes round-off; for measured modes how far the plate's K is from the
    measured frequencies)."""
    n_modes = omega.size
    dofs = _fix_signs(dofs, fe.basis.nodal_dofs[0])
    lines = vein_rigid_body_integrals(fe.basis, fe.mesh, fe.veins, fe.scaling)
    rigid = _rigid_body_integrals(fe.basis, fe.ops.areal_density, fe.scaling, lines)
    moments = rigid["moment_vectors"] @ dofs  # (2, n_modes): ∫ x φ dm, ∫ y φ dm
    zeros = np.zeros(n_modes)
    a = np.stack([moments[0], moments[1], zeros], axis=1)
    b = np.stack([-moments[1], moments[0], zeros], axis=1)
    lam = omega**2
    gram_m = dofs.T @ (fe.ops.mass @ dofs)
    gram_k = dofs.T @ (fe.ops.stiffness @ dofs)
    return ModalModel(
        mesh=fe.mesh, material=fe.material, element=fe.element, scaling=fe.scaling,
        omega=omega, dofs=dofs, a=a, b=b, mass=rigid["mass"],
        center_of_mass=rigid["center_of_mass"], inertia=rigid["inertia"],
        orthonormality_error=float(np.abs(gram_m - np.eye(n_modes)).max()),
        stiffness_error=float(np.abs(gram_k - np.diag(lam)).max() / lam.max()),
        info=dict(info), damping_ratios=damping_ratios, veins=fe.veins,
    )


def _fix_signs(dofs: np.ndarray, value_dofs: np.ndarray) -> np.ndarray:
    """Make each mode's largest nodal deflection positive (a reproducible sign convention)."""
    nodal = dofs[value_dofs]
    idx = np.argmax(np.abs(nodal), axis=0)
    signs = np.sign(nodal[idx, np.arange(dofs.shape[1])])
    signs[signs == 0] = 1.0
    return dofs * signs


def _rigid_body_integrals(basis, areal_density, scaling: Scaling, lines: dict | None = None) -> dict:
    """Mass, centre of mass, I_0 about O, and the load vectors of ∫ x v dm, ∫ y v dm; ``lines`` adds the
    veins' line integrals (:func:`modal.veins.vein_rigid_body_integrals`)."""
    from skfem import Functional, LinearForm, asm

    L, (x0, y0) = scaling.length, scaling.origin

    def wing_xy(w):
        return x0 + L * w.x[0], y0 + L * w.x[1]

    def functional(expr):
        @Functional
        def form(w):
            x, y = wing_xy(w)
            return w.rho_h * expr(x, y)

        return float(asm(form, basis, rho_h=areal_density)) * L**2

    mass = functional(lambda x, y: 1.0 + 0.0 * x)
    sx = functional(lambda x, y: x)
    sy = functional(lambda x, y: y)
    ixx = functional(lambda x, y: y * y)  # ∫ y² dm
    iyy = functional(lambda x, y: x * x)  # ∫ x² dm
    ixy = functional(lambda x, y: x * y)
    if lines is not None:
        mass, (sx, sy), (ixx, iyy, ixy) = (mass + lines["mass"], np.add((sx, sy), lines["first_moments"]),
                                           np.add((ixx, iyy, ixy), lines["second_moments"]))
    inertia = np.array([[ixx, -ixy, 0.0], [-ixy, iyy, 0.0], [0.0, 0.0, ixx + iyy]])

    def moment_vector(component):
        @LinearForm
        def form(v, w):
            return w.rho_h * wing_xy(w)[component] * v

        return asm(form, basis, rho_h=areal_density) * L**2

    return {
        "mass": mass,
        "center_of_mass": np.array([sx / mass, sy / mass, 0.0]),
        "inertia": inertia,
        "moment_vectors": np.stack([moment_vector(0), moment_vector(1)])
        + (0.0 if lines is None else lines["moment_vectors"]),
    }


# ---------------------------------------------------------------------------------------------
# save / load

def _field_arrays(name: str, value) -> tuple[dict, dict]:
    if isinstance(value, float):
        return {name: value}, {}
    kind = "nodal" if isinstance(value, NodalField) else "element"
    return {name: {"field": kind}}, {f"material_{name}": value.values}


def _material_header(mat) -> tuple[dict, dict]:
    """The header entry and arrays of a material. Isotropic: as in every file so far (no "kind");
    orthotropic: "kind": "orthotropic", its rigidities or engineering constants and principal angle
    (a number [rad], or per triangle in the array ``material_principal_angle``)."""
    header_t, arrays_t = _field_arrays("thickness", mat.thickness)
    header_r, arrays_r = _field_arrays("density", mat.density)
    if isinstance(mat, OrthotropicPlateMaterial):
        header_a, arrays_a = _field_arrays("principal_angle", mat.principal_angle)
        law = {"kind": "orthotropic", "rigidities": mat.rigidities and list(mat.rigidities),
               "engineering_constants": mat.engineering_constants and list(mat.engineering_constants), **header_a}
    else:
        law, arrays_a = {"youngs_modulus": mat.youngs_modulus, "poisson_ratio": mat.poisson_ratio}, {}
    return {**law, **header_t, **header_r}, {**arrays_t, **arrays_r, **arrays_a}


def save(model: ModalModel, path: str | os.PathLike) -> str:
    """Write ``model`` to one ``.npz`` file; returns the path written."""
    path = os.fspath(path)
    if not path.endswith(".npz"):
        path += ".npz"
    header_m, arrays_m = _material_header(model.material)
    header = {
        "format": FORMAT, "version": FORMAT_VERSION, "element": model.element, "material": header_m,
        "mass": model.mass, "orthonormality_error": model.orthonormality_error,
        "stiffness_error": model.stiffness_error, "scaling_length": model.scaling.length,
        "info": model.info,
        **({"veins": [v.to_dict() for v in model.veins]} if model.veins else {}),
    }
    if os.path.isdir(path):
        raise ValueError(f"cannot write the modal model to {path!r}: it is a folder")
    optional = {} if model.damping_ratios is None else {"damping_ratios": np.asarray(model.damping_ratios, float)}
    tmp = path + ".tmp.npz"
    try:
        np.savez(
            tmp, header=np.array(json.dumps(header)), points=model.mesh.points,
            triangles=model.mesh.triangles, leading_edge=model.mesh.leading_edge,
            scaling_origin=model.scaling.origin, omega=model.omega, dofs=model.dofs, a=model.a, b=model.b,
            center_of_mass=model.center_of_mass, inertia=model.inertia, **arrays_m, **optional,
        )
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise
    return path


#: The arrays every modal model file holds: name -> (number of dimensions, size of each axis: an int,
#: a name bound by the first array that has it, or None for any).
_ARRAYS = {
    "points": (2, ("n_nodes", 2)), "triangles": (2, ("n_triangles", 3)), "leading_edge": (2, (None, 2)),
    "scaling_origin": (1, (2,)), "omega": (1, ("n_modes",)), "dofs": (2, ("n_dofs", "n_modes")),
    "a": (2, ("n_modes", 3)), "b": (2, ("n_modes", 3)), "center_of_mass": (1, (3,)), "inertia": (2, (3, 3)),
}
#: The header entries: name -> what it must be.
_HEADER = {"element": "'argyris' or 'morley'", "material": "an object", "mass": "a positive number",
           "orthonormality_error": "a number", "stiffness_error": "a number",
           "scaling_length": "a positive number", "info": "an object"}


def _n_dofs(mesh: PlanarMesh, element: str) -> int:
    """DOFs of the element on the mesh: Argyris 6 per node + 1 per edge, Morley 1 per node + 1 per edge."""
    n_edges = len(np.unique(np.sort(mesh.triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0))
    return (6 if element == "argyris" else 1) * mesh.n_nodes + n_edges


def _read_npz(path: str) -> dict:
    """The arrays of an ``.npz`` file, or ValueError in our words (numpy's can quote the file)."""
    import zipfile

    with open(path, "rb") as f:
        magic = f.read(6)
    if magic.startswith(b"\x93NUMPY"):
        raise ValueError("it is a single NumPy array (.npy), not an .npz archive")
    if not magic.startswith((b"PK\x03\x04", b"PK\x05\x06")):
        raise ValueError("it is not an .npz archive (no zip signature)")
    try:
        f = np.load(path, allow_pickle=False)
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        raise ValueError(f"a damaged .npz archive ({type(exc).__name__})") from None
    data = {}
    with f:
        for name in f.files:
            try:
                data[name] = f[name]
            except MemoryError:
                raise ValueError(f"array {name!r} is larger than the memory") from None
            except Exception as exc:  # zipfile, zlib and numpy's header parser raise many types
                raise ValueError(f"array {name!r} cannot be read ({type(exc).__name__})") from None
    return data


def _checked_arrays(data: dict) -> dict:
    """The model's arrays with their shapes and types checked against each other (ValueError)."""
    sizes: dict[str, int] = {}
    out = {}
    for name, (ndim, axes) in _ARRAYS.items():
        if name not in data:
            raise ValueError(f"the array {name!r} is missing")
        arr = data[name]
        integer = name in ("triangles", "leading_edge")
        kinds = "iu" if integer else "iuf"
        if arr.dtype.kind not in kinds or arr.ndim != ndim:
            raise ValueError(f"the array {name!r} must be {ndim}-D {'integer' if integer else 'real'}, got a "
                             f"{arr.ndim}-D array of {arr.dtype}")
        for axis, (size, expected) in enumerate(zip(arr.shape, axes)):
            if isinstance(expected, str):
                expected = sizes.setdefault(expected, size)
            if expected is not None and size != expected:
                raise ValueError(f"the array {name!r} has shape {arr.shape}: axis {axis} must have {expected} "
                                 "entries to match the other arrays")
        if not integer and not np.isfinite(arr).all():
            raise ValueError(f"the array {name!r} has non-finite values")
        out[name] = arr
    if sizes["n_modes"] < 1 or np.any(out["omega"] <= 0):
        raise ValueError("the natural frequencies ('omega') must be positive")
    if "damping_ratios" in data:  # optional (measured modes); files without it are FE models
        zeta = data["damping_ratios"]
        if zeta.dtype.kind not in "iuf" or zeta.shape != (sizes["n_modes"],) or not np.isfinite(zeta).all() \
                or np.any(zeta < 0) or np.any(zeta >= 1):
            raise ValueError(f"the array 'damping_ratios' must hold {sizes['n_modes']} ratios in [0, 1), got shape "
                             f"{zeta.shape}")
        out["damping_ratios"] = zeta.astype(float)
    return out


def load(path: str | os.PathLike) -> ModalModel:
    """Read a model written by :func:`save`.

    Raises ValueError, one line naming the file, for a missing file, a file of another kind, or a
    model file that is incomplete or inconsistent (checked before anything uses it); the message
    never repeats the file's content.
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        raise ValueError(f"{path!r} is a folder, not a modal model file")
    if not os.path.isfile(path):
        raise ValueError(f"modal model file not found: {path!r}")
    try:
        data = _read_npz(path)
    except ValueError as exc:
        raise ValueError(f"{path!r} is not a flapwing modal model file: {exc}") from None
    except MemoryError:
        raise ValueError(f"{path!r} is not a flapwing modal model file: it is larger than the memory") from None
    header = data.get("header")
    if header is None or header.dtype.kind != "U" or header.ndim != 0:
        raise ValueError(f"{path!r} is not a flapwing modal model file (no header)")
    try:
        header = json.loads(str(header))
    except (ValueError, RecursionError):
        raise ValueError(f"{path!r} is not a flapwing modal model file (its header is not JSON)") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        found = header.get("format") if isinstance(header, dict) else None
        raise ValueError(f"{path!r} is not a flapwing modal model file (format {str(found)[:40]!r})")
    if header.get("version") != FORMAT_VERSION:
        raise ValueError(f"{path!r}: unsupported modal model version {str(header.get('version'))[:20]!r}, "
                         f"expected {FORMAT_VERSION}")
    try:
        return _model_from(data, header)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{path!r}: damaged or incomplete modal model file: {exc}") from None


def _model_from(data: dict, header: dict) -> ModalModel:
    for name in _HEADER:
        if name not in header:
            raise ValueError(f"the header has no {name!r}")
    element, mat, info = header["element"], header["material"], header["info"]
    if element not in ("argyris", "morley"):
        raise ValueError(f"the header's 'element' must be 'argyris' or 'morley', got {str(element)[:40]!r}")
    if not isinstance(mat, dict) or not isinstance(info, dict):
        raise ValueError("the header's 'material' and 'info' must be objects")
    scalars = {}
    for name in ("mass", "orthonormality_error", "stiffness_error", "scaling_length"):
        v = header[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or \
                (name in ("mass", "scaling_length") and v <= 0):
            raise ValueError(f"the header's {name!r} must be {_HEADER[name]}, got {str(v)[:40]!r}")
        scalars[name] = v
    arrays = _checked_arrays(data)
    law_kind = mat.get("kind", "isotropic")  # files before orthotropy have no "kind"
    if law_kind not in ("isotropic", "orthotropic"):
        raise ValueError(f"the header's material kind must be 'isotropic' or 'orthotropic', got {str(law_kind)[:20]!r}")
    law = ("youngs_modulus", "poisson_ratio") if law_kind == "isotropic" else \
        ("rigidities", "engineering_constants", "principal_angle")
    for name in (*law, "thickness", "density"):
        if name not in mat:
            raise ValueError(f"the header's 'material' has no {name!r}")
    mesh = PlanarMesh(arrays["points"], arrays["triangles"], arrays["leading_edge"])
    check_triangle_mesh(mesh.points, mesh.triangles, source="the mesh")
    le = mesh.leading_edge
    if len(le) == 0 or le.min() < 0 or le.max() >= mesh.n_nodes:
        raise ValueError(f"the leading edge must be node pairs in [0, {mesh.n_nodes - 1}]")
    n_dofs = _n_dofs(mesh, element)
    if arrays["dofs"].shape[0] != n_dofs:
        raise ValueError(f"the mode shapes ('dofs') have {arrays['dofs'].shape[0]} rows; the {element} element on "
                         f"this mesh has {n_dofs} DOFs")

    def material_value(name):
        v = mat[name]
        if isinstance(v, dict):
            kind, key = v.get("field"), f"material_{name}"
            if kind not in ("nodal", "element") or key not in data:
                raise ValueError(f"the {name} field is incomplete (kind {str(kind)[:20]!r}, array {key!r})")
            cls = ElementAngleField if name == "principal_angle" else NodalField if kind == "nodal" else ElementField
            if cls is ElementAngleField and kind != "element":
                raise ValueError(f"the principal_angle field must be per element, got {str(kind)[:20]!r}")
            field_ = cls(data[key])
            expected = mesh.n_nodes if kind == "nodal" else mesh.n_triangles
            if field_.values.size != expected:
                raise ValueError(f"the {name} field has {field_.values.size} values for {expected} "
                                 f"{'nodes' if kind == 'nodal' else 'triangles'}")
            return field_
        return v

    if law_kind == "orthotropic":
        material = OrthotropicPlateMaterial(
            rigidities=mat["rigidities"], engineering_constants=mat["engineering_constants"],
            principal_angle=material_value("principal_angle"),
            thickness=material_value("thickness"), density=material_value("density"))
    else:
        material = PlateMaterial(
            youngs_modulus=mat["youngs_modulus"], poisson_ratio=mat["poisson_ratio"],
            thickness=material_value("thickness"), density=material_value("density"),
        )
    return ModalModel(
        mesh=mesh, material=material, element=element,
        scaling=Scaling(arrays["scaling_origin"], scalars["scaling_length"]),
        omega=arrays["omega"], dofs=arrays["dofs"], a=arrays["a"], b=arrays["b"], mass=scalars["mass"],
        center_of_mass=arrays["center_of_mass"], inertia=arrays["inertia"],
        orthonormality_error=scalars["orthonormality_error"], stiffness_error=scalars["stiffness_error"],
        info=info, damping_ratios=arrays.get("damping_ratios"),
        veins=veins_from_dict({"veins": header["veins"]}, "the header's veins") if "veins" in header else (),
    )
