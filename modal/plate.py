"""Kirchhoff plate bending: forms, clamped leading edge, and the modal eigenproblem.

Weak forms (scikit-fem, Kirchhoff-Love plate, isotropic):

    k(w, v) = ∫ M(w) : ∇∇v dA,   M(w) = D [(1 - ν) ∇∇w + ν tr(∇∇w) I],   D = E h³ / (12 (1 - ν²))
    m(w, v) = ∫ ρ h w v dA

Orthotropic plate (:class:`~modal.material.OrthotropicPlateMaterial`): k(w, v) = ∫ κ(v)ᵀ D̄ κ(w) dA
with κ = (w_xx, w_yy, 2 w_xy) and D̄(θ) the principal stiffness turned by the principal angle θ
(:func:`~modal.material.rotated_bending_stiffness`); the isotropic D̄ gives the forms above.

The default element is the conforming C¹ quintic Argyris triangle (21 DOFs). The convergence
study (``scripts/validation/element_convergence.py``, results in ``VALIDATION.md``) shows that on the
paper's 5 x 2 cm plate it reaches f₁, f₂ within 0.05 % with about 500 DOFs, while the
non-conforming Morley triangle needs more than 10 000 DOFs for 0.15 %: both converge at about
O(h²) here, the rate being limited by the corner singularities where the clamped edge meets the
free edges, but Argyris's error constant is about 100 times smaller. Morley stays available
(``element="morley"``) as an independent check.

Numerics: the mesh is mapped to ξ = (x - x₀) / L (x₀ the centroid of the nodes, L the largest
extent) before the element is built, because scikit-fem's Argyris element inverts a quintic
Vandermonde matrix in global coordinates, which is badly conditioned for elements of a few
millimetres far from the origin. The matrices are rescaled to SI: K = K_ξ / L², M = L² M_ξ.
The derivative DOFs are therefore ξ-derivatives; :class:`modal.model.ModalModel` hides this.

Speed: the element basis (inverse Vandermonde matrices, basis values and derivatives at the
quadrature points) is built for all triangles at once by :mod:`modal.argyris`, bit-for-bit equal
to scikit-fem's per-function loops (``make_basis(..., vectorised=False)`` keeps those), and K, M
are batched element products (:func:`plate_element_matrices`). Even on the scaled mesh the power
basis cancels 5 to 8 digits in the basis values, so only the same operations in the same order
reproduce today's M to better than 1e-9: the equality is kept on purpose.

Clamped leading edge (``"rigid leading edge"`` of the paper): w = 0 and ∇w = 0 along the edge.
For Argyris this fixes w, w_x, w_y, the tangential second derivatives w_tt, w_tn at every
leading-edge vertex and the normal derivative DOF of every leading-edge facet, while w_nn stays
free (the root curvature of a cantilever is not zero). The constraint is imposed by a sparse
basis change u = T u_r for any edge direction, so a rotated mesh gives the same frequencies.
Where the polygonal leading edge has a kink (> 10°) the whole Hessian is fixed there.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp

from .material import ElementAngleField, ElementField, NodalField, OrthotropicPlateMaterial, PlateMaterial
from .mesh_io import PlanarMesh

log = logging.getLogger(__name__)

ElementName = Literal["argyris", "morley"]
KINK_ANGLE = np.deg2rad(10.0)


@dataclass(frozen=True, eq=False)
class Scaling:
    """Map between wing coordinates x [m] and the element's ξ = (x - origin) / length."""

    origin: np.ndarray  # (2,) [m]
    length: float  # [m]

    def to_reference(self, points: np.ndarray) -> np.ndarray:
        """(n, 2) wing-frame points [m] -> (n, 2) scaled points [-]."""
        return (np.asarray(points, float) - self.origin) / self.length

    @classmethod
    def of(cls, points: np.ndarray) -> "Scaling":
        return cls(np.asarray(points, float).mean(axis=0), float(np.ptp(points, axis=0).max()))


def make_element(name: ElementName, vectorised: bool = True):
    """A fresh scikit-fem element (ElementGlobal caches per-mesh data on the instance).

    ``vectorised=False`` gives scikit-fem's own classes (the reference the vectorised ones are
    tested against, bit-for-bit: :mod:`modal.argyris`)."""
    from skfem import ElementTriArgyris, ElementTriMorley

    from .argyris import ElementTriArgyrisVectorised, ElementTriMorleyVectorised

    factories = {
        True: {"argyris": ElementTriArgyrisVectorised, "morley": ElementTriMorleyVectorised},
        False: {"argyris": ElementTriArgyris, "morley": ElementTriMorley},
    }[bool(vectorised)]
    if name not in factories:
        raise ValueError(f"element must be one of {sorted(factories)}, got {name!r}")
    return factories[name]()


INTORDER = {"argyris": 10, "morley": 4}


def make_basis(mesh: PlanarMesh, element: ElementName, scaling: Scaling, vectorised: bool = True):
    """scikit-fem basis on the scaled mesh (``vectorised=False``: scikit-fem's own element)."""
    from skfem import Basis, MeshTri

    m = MeshTri(scaling.to_reference(mesh.points).T.copy(), mesh.triangles.T.copy())
    return Basis(m, make_element(element, vectorised), intorder=INTORDER[element])


def field_at_quadrature(basis, field) -> np.ndarray | float:
    """A material value (float or field) at the basis' quadrature points, (n_elem, n_qp)."""
    from skfem import Basis, ElementTriP1

    if isinstance(field, float):
        return field
    n_elem, n_nodes = basis.mesh.t.shape[1], basis.mesh.p.shape[1]
    if isinstance(field, (ElementField, ElementAngleField)):
        if field.values.size != n_elem:
            raise ValueError(f"element field has {field.values.size} values; the mesh has {n_elem} triangles")
        return np.repeat(field.values[:, None], basis.X.shape[1], axis=1)
    if isinstance(field, NodalField):
        if field.values.size != n_nodes:
            raise ValueError(f"nodal field has {field.values.size} values; the mesh has {n_nodes} nodes")
        p1 = Basis(basis.mesh, ElementTriP1(), quadrature=basis.quadrature)
        return np.asarray(p1.interpolate(field.values))
    raise TypeError(f"unsupported field {field!r}")


def check_fields(mesh: PlanarMesh, material: PlateMaterial | OrthotropicPlateMaterial) -> None:
    """Field sizes must match the mesh (checked before any assembly)."""
    for name in ("thickness", "density"):
        f = getattr(material, name)
        expected = {NodalField: mesh.n_nodes, ElementField: mesh.n_triangles}.get(type(f))
        if expected is not None and f.values.size != expected:
            where = "nodes" if isinstance(f, NodalField) else "triangles"
            raise ValueError(f"{name} field has {f.values.size} values; the mesh has {expected} {where}")
    angle = getattr(material, "principal_angle", None)
    if isinstance(angle, ElementAngleField) and angle.values.size != mesh.n_triangles:
        raise ValueError(f"principal_angle field has {angle.values.size} values; the mesh has {mesh.n_triangles} "
                         "triangles (one angle per triangle)")


@dataclass(frozen=True, eq=False)
class PlateOperators:
    """Assembled SI operators of one plate on one basis."""

    stiffness: sp.csr_matrix  # K (n_dofs, n_dofs) [N m] in ξ-DOF units
    mass: sp.csr_matrix  # M (n_dofs, n_dofs) [kg]
    areal_density: np.ndarray | float  # ρh at quadrature points [kg m^-2]


def assemble_plate(basis, material: PlateMaterial | OrthotropicPlateMaterial, scaling: Scaling,
                   vectorised: bool = True) -> PlateOperators:
    """Assemble K and M (SI) of the Kirchhoff plate on ``basis`` (scaled mesh).

    On a vectorised element's basis (:mod:`modal.argyris`) the element matrices are batched
    products over all triangles (:func:`plate_element_matrices`); otherwise, or with
    ``vectorised=False``, scikit-fem's forms below assemble them pair by pair of basis functions.
    Both give the same matrices to round-off (``tests/test_argyris_fast.py``: below 1e-15;
    orthotropic: ``tests/test_orthotropic.py``)."""
    from skfem import BilinearForm, asm
    from skfem.helpers import dd, ddot, eye, trace

    from .argyris import VectorisedGlobalElement

    h = field_at_quadrature(basis, material.thickness)
    rho = field_at_quadrature(basis, material.density)
    if isinstance(material, OrthotropicPlateMaterial):
        nu = None  # rigidity: D̄ (3, 3) or (3, 3, n_elem, n_qp) [N m]
        rigidity = material.bending_stiffness(h, field_at_quadrature(basis, material.principal_angle))
    else:
        nu = material.poisson_ratio
        rigidity = material.youngs_modulus * np.power(h, 3) / (12.0 * (1.0 - nu**2))
    areal_density = rho * h
    L = scaling.length
    if vectorised and isinstance(basis.elem, VectorisedGlobalElement):
        B = basis.elem.basis_arrays(basis.mapping, basis.X, basis.tind)
        K_e, M_e = plate_element_matrices(B, basis.dx, rigidity, areal_density, nu)
        K, M = _assemble_element_matrices(basis, K_e, M_e)
        return PlateOperators(K / L**2, M * L**2, areal_density)

    @BilinearForm
    def bending(u, v, w):
        def moment(kappa):
            return w.D * ((1.0 - nu) * kappa + nu * eye(trace(kappa), 2))

        return ddot(moment(dd(u)), dd(v))

    @BilinearForm
    def orthotropic_bending(u, v, w):
        ku, kv = dd(u), dd(v)
        eu = (ku[0, 0], ku[1, 1], 2.0 * ku[0, 1])  # κ = (w_xx, w_yy, 2 w_xy)
        ev = (kv[0, 0], kv[1, 1], 2.0 * kv[0, 1])
        return sum(ev[i] * getattr(w, f"D{i}{j}") * eu[j] for i in range(3) for j in range(3))

    @BilinearForm
    def inertia(u, v, w):
        return w.rho_h * u * v

    if nu is None:
        components = {f"D{i}{j}": rigidity[i, j] if rigidity.ndim > 2 else float(rigidity[i, j])
                      for i in range(3) for j in range(3)}
        K = asm(orthotropic_bending, basis, **components) / L**2
    else:
        K = asm(bending, basis, D=rigidity) / L**2
    M = asm(inertia, basis, rho_h=areal_density) * L**2
    return PlateOperators(K.tocsr(), M.tocsr(), areal_density)


def plate_element_matrices(B: np.ndarray, dx: np.ndarray, rigidity, areal_density, nu: float | None):
    """Element stiffness and mass matrices of the Kirchhoff plate, all triangles at once.

    k_e(φ_j, φ_i) = Σ_q dx_q D_q [κ_j : κ_i (1 - ν) + ν tr κ_j tr κ_i],   κ = ∇∇φ,
    m_e(φ_j, φ_i) = Σ_q dx_q (ρh)_q φ_j φ_i: the forms of :func:`assemble_plate`, written with
    κ = ((a, b), (b, c)) as a_j (a_i + ν c_i) + c_j (c_i + ν a_i) + 2 (1 - ν) b_j b_i.
    Orthotropic (``nu=None``): k_e(φ_j, φ_i) = Σ_q dx_q (a_i, c_i, 2 b_i) D̄_q (a_j, c_j, 2 b_j)ᵀ.

    B (n_basis, 7, n_elem, n_qp) stacked basis (:data:`modal.argyris.SLOTS`); dx (n_elem, n_qp)
    quadrature weights times |det J|; areal density ρh a float or (n_elem, n_qp); rigidity the
    isotropic D (a float or (n_elem, n_qp)) with Poisson's ratio ``nu``, or with ``nu=None`` the
    bending stiffness D̄ (3, 3) or (3, 3, n_elem, n_qp) of M = D̄ (w_xx, w_yy, 2 w_xy) [N m].
    Returns K_e, M_e (n_elem, n_basis, n_basis), [e, j, i] = form(φ_j, φ_i) on triangle e.
    Summed in another order than scikit-fem's forms: equal to round-off (1e-16 relative).
    """
    n_basis, _, n_elem, n_qp = B.shape
    wm = np.broadcast_to(areal_density * dx, (n_elem, n_qp))[:, None, :]
    kappa = np.empty((n_elem, n_basis, 3, n_qp))  # (a, c, b) per basis function
    moment = np.empty_like(kappa)  # weighted (a + ν c, c + ν a, 2 (1 - ν) b), or the orthotropic ones
    for s, slot in enumerate((3, 6, 4)):
        kappa[:, :, s] = B[:, slot].transpose(1, 0, 2)
    a, c, b = kappa[:, :, 0], kappa[:, :, 1], kappa[:, :, 2]
    if nu is None:
        # dx D̄ as (3, 3, n_elem, 1, n_qp); moment = (M_xx, M_yy, 2 M_xy) with M = D̄ (a, c, 2 b): κ holds b, not 2 b
        Dw = np.broadcast_to(np.asarray(rigidity).reshape(3, 3, -1, n_qp) if np.ndim(rigidity) > 2 else
                             np.asarray(rigidity)[:, :, None, None], (3, 3, n_elem, n_qp)) * dx
        Dw = Dw[:, :, :, None, :]
        for r, factor in enumerate((1.0, 1.0, 2.0)):
            np.multiply(factor, Dw[r, 0] * a + Dw[r, 1] * c + 2.0 * Dw[r, 2] * b, out=moment[:, :, r])
    else:
        wk = np.broadcast_to(rigidity * dx, (n_elem, n_qp))[:, None, :]
        np.multiply(a + nu * c, wk, out=moment[:, :, 0])
        np.multiply(c + nu * a, wk, out=moment[:, :, 1])
        np.multiply(2.0 * (1.0 - nu) * b, wk, out=moment[:, :, 2])
    shape = (n_elem, n_basis, 3 * n_qp)
    K_e = np.matmul(kappa.reshape(shape), moment.reshape(shape).transpose(0, 2, 1))
    phi = np.ascontiguousarray(B[:, 0].transpose(1, 0, 2))  # (n_elem, n_basis, n_qp)
    M_e = np.matmul(phi, (phi * wm).transpose(0, 2, 1))
    return K_e, M_e


def _assemble_element_matrices(basis, *element_matrices: np.ndarray) -> list[sp.csr_matrix]:
    """Global CSR matrices from (n_elem, n_basis, n_basis) element matrices, with the entry
    layout of scikit-fem's ``BilinearForm.assemble`` (so duplicates sum in the same order)."""
    dofs = basis.element_dofs  # (n_basis, n_elem)
    n_basis, n_elem = dofs.shape
    rows = np.broadcast_to(dofs[None, :, :], (n_basis, n_basis, n_elem)).ravel()  # [j, i, e] -> dof i
    cols = np.broadcast_to(dofs[:, None, :], (n_basis, n_basis, n_elem)).ravel()  # [j, i, e] -> dof j
    out = []
    for A_e in element_matrices:
        A = sp.coo_matrix((A_e.transpose(1, 2, 0).ravel(), (rows, cols)), shape=(basis.N, basis.N))
        A.eliminate_zeros()
        out.append(A.tocsr())
    return out


def _vertex_normals(mesh: PlanarMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Leading-edge vertices, their unit in-plane normals (n, 2), and a kink flag (n,)."""
    nodes = mesh.leading_edge_nodes
    p = mesh.points
    tangents = np.zeros((len(nodes), 2))
    first = np.full((len(nodes), 2), np.nan)
    kink = np.zeros(len(nodes), bool)
    index = {int(n): i for i, n in enumerate(nodes)}
    for a, b in mesh.leading_edge:
        d = p[b] - p[a]
        d = d / np.linalg.norm(d)
        for n in (a, b):
            i = index[int(n)]
            # orient consistently with the first edge seen at this vertex
            if np.isnan(first[i, 0]):
                first[i] = d
            s = 1.0 if d @ first[i] >= 0 else -1.0
            if abs(d @ first[i]) < np.cos(KINK_ANGLE):
                kink[i] = True
            tangents[i] += s * d
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normals = np.stack([-tangents[:, 1], tangents[:, 0]], axis=1)
    return nodes, normals, kink


def clamp_transform(basis, mesh: PlanarMesh, element: ElementName) -> sp.csr_matrix:
    """Sparse T (n_dofs, n_free) with u = T u_r satisfying the clamped leading edge exactly."""
    n = basis.N
    fixed = np.zeros(n, bool)
    le_nodes, normals, kink = _vertex_normals(mesh)
    nodal = basis.nodal_dofs  # (dofs per node, n_nodes)
    facets = _leading_edge_facets(basis, mesh)
    extra_cols = []
    if element == "argyris":
        fixed[nodal[:6, le_nodes].reshape(-1)] = True
        # w_nn stays free where the edge is smooth: (w_xx, w_xy, w_yy) = s (nx², nx ny, ny²)
        smooth = ~kink
        hess = nodal[3:6, le_nodes[smooth]]  # (3, n_smooth)
        nx, ny = normals[smooth, 0], normals[smooth, 1]
        extra_cols = [(hess, np.stack([nx * nx, nx * ny, ny * ny]))]
        fixed[basis.facet_dofs[0, facets]] = True
    else:  # morley: w at vertices, w_n at facet midpoints
        fixed[nodal[0, le_nodes]] = True
        fixed[basis.facet_dofs[0, facets]] = True
    free = np.flatnonzero(~fixed)
    rows = [free]
    cols = [np.arange(len(free))]
    vals = [np.ones(len(free))]
    n_cols = len(free)
    for dofs, coeff in extra_cols:
        k = dofs.shape[1]
        rows.append(dofs.T.reshape(-1))
        cols.append(np.repeat(np.arange(n_cols, n_cols + k), 3))
        vals.append(coeff.T.reshape(-1))
        n_cols += k
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n_cols)
    )


def _leading_edge_facets(basis, mesh: PlanarMesh) -> np.ndarray:
    """Indices of scikit-fem facets matching the leading-edge node pairs."""
    facets = np.sort(basis.mesh.facets, axis=0).T  # (n_facets, 2)
    key = facets[:, 0].astype(np.int64) * mesh.n_nodes + facets[:, 1]
    le = np.sort(mesh.leading_edge, axis=1)
    want = le[:, 0] * mesh.n_nodes + le[:, 1]
    order = np.argsort(key)
    pos = np.searchsorted(key[order], want)
    return order[pos]


def n_free_dofs(mesh: PlanarMesh, element: ElementName = "argyris") -> int:
    """Number of unconstrained DOFs of the clamped plate (the most modes it has)."""
    n_nodes = mesh.n_nodes
    n_edges = len(np.unique(np.sort(np.concatenate(
        [mesh.triangles[:, [0, 1]], mesh.triangles[:, [1, 2]], mesh.triangles[:, [2, 0]]]), axis=1), axis=0))
    le_nodes, _, kink = _vertex_normals(mesh)
    n_le_edges = len(mesh.leading_edge)
    if element == "argyris":
        return 6 * n_nodes + n_edges - 6 * len(le_nodes) + int((~kink).sum()) - n_le_edges
    return n_nodes + n_edges - len(le_nodes) - n_le_edges


def solve_modes(K: sp.spmatrix, M: sp.spmatrix, T: sp.spmatrix, n_modes: int,
                factorisation: Literal["symmetric", "scipy"] = "symmetric") -> tuple[np.ndarray, np.ndarray]:
    """Lowest ``n_modes`` of K x = ω² M x under u = T u_r.

    Returns ω² (n_modes,) [rad² s⁻²] ascending and mass-normalised modes (n_dofs, n_modes)
    with Φᵀ M Φ = I (Eq. 7) and Φᵀ K Φ = diag(ω²) (Eq. 8). ``factorisation`` of the reduced K
    for shift-invert on the sparse path: ``"symmetric"`` (:func:`_spd_inverse`) or ``"scipy"``
    (eigsh's own); they agree to the round-off of K (about 1e-11 relative in ω on the hawkmoth).
    """
    if factorisation not in ("symmetric", "scipy"):
        raise ValueError(f"factorisation must be 'symmetric' or 'scipy', got {factorisation!r}")
    from scipy.linalg import eigh
    from scipy.sparse.linalg import eigsh

    Kr = (T.T @ K @ T).tocsc()
    Mr = (T.T @ M @ T).tocsc()
    n_r = Kr.shape[0]
    if n_modes > n_r:
        raise ValueError(f"asked for {n_modes} modes but the clamped mesh has only {n_r} free DOFs")
    if n_modes >= n_r - 1 or n_r <= 400:
        lam, X = eigh(Kr.toarray(), Mr.toarray(), subset_by_index=[0, n_modes - 1])
    else:
        # sigma = 0: the clamped plate is positive definite; shift-invert finds the lowest modes.
        # A fixed start vector (ARPACK's default is random) makes repeated runs bit-for-bit equal.
        lam, X = eigsh(Kr, k=n_modes, M=Mr, sigma=0.0, which="LM", v0=np.full(n_r, 1.0 / np.sqrt(n_r)),
                       OPinv=_spd_inverse(Kr) if factorisation == "symmetric" else None)
    order = np.argsort(lam)
    lam, X = lam[order], X[:, order]
    if np.any(lam <= 0):
        raise ValueError(f"non-positive eigenvalue {lam.min():.3g}: the plate is not properly clamped")
    X = X / np.sqrt(np.einsum("ik,ik->k", X, Mr @ X))
    return lam, T @ X


def _spd_inverse(A: sp.csc_matrix):
    """x -> A⁻¹ x for the clamped stiffness (symmetric positive definite), for shift-invert at 0.

    SuperLU in symmetric mode: minimum degree on Aᵀ + A and diagonal pivots (no pivoting is
    needed for a positive definite matrix), 20 % less fill and half the time of scipy's default
    (COLAMD with partial pivoting) on the plate matrices. If a zero pivot stops it (a singular
    matrix: a plate that is not clamped), the default factorisation takes over and reports as
    before; an indefinite K shows up as a non-positive eigenvalue in :func:`solve_modes`.
    """
    from scipy.sparse.linalg import LinearOperator

    return LinearOperator(A.shape, matvec=spd_factor(A).solve, dtype=A.dtype)


def spd_factor(A: sp.csc_matrix):
    """SuperLU factorisation of a symmetric positive definite A in symmetric mode (see
    :func:`_spd_inverse`); ``.solve(b)`` solves for a vector b."""
    from scipy.sparse.linalg import splu

    try:
        return splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    except RuntimeError:
        return splu(A)
