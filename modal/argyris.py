"""Vectorised scikit-fem global-DOF plate elements: Argyris (default) and Morley.

scikit-fem's :class:`~skfem.element.ElementGlobal` builds each triangle's basis from the power
basis p_k = x^a y^b (a + b <= deg) in global coordinates:

    φ_i(x) = Σ_k C[e, k, i] p_k(x),   C[e] = V[e]⁻¹,   V[e, j, k] = ℓ_j(p_k) on triangle e,

with ℓ_j the DOF functionals (values, derivatives at the vertices, normal derivatives at the edge
midpoints). It evaluates V with N² Python calls of ``gdof`` (441 for Argyris), and φ_i, ∇φ_i,
∇∇φ_i with a Python loop over monomials and derivatives once per basis function: 82 % of the
modal analysis. Here both are single passes over all triangles (and, at the quadrature points,
all basis functions at once).

Bit-for-bit equal to scikit-fem: every floating-point operation is kept, in order. The
power basis in global coordinates cancels badly (on the hawkmoth mesh, coefficients of 1e10 for
values of order 1: 5 to 8 digits lost), so a sum in another order (a BLAS matmul over k) moves
the mass matrix by 1e-9 relative, far more than round-off elsewhere. Kept are the monomial
evaluation ``c * x**a * y**b`` (numpy's own power, on contiguous arrays as there), the
boundary-normal sign fix (through a P1 :class:`~skfem.FacetBasis`, as there), the batched
inverse, and the sum over k = 0, 1, ... accumulated term by term with separate multiply and add
(no fused multiply-add, no pairwise summation); terms with a zero monomial derivative are skipped,
which is exact. ``tests/test_argyris_fast.py`` checks the equality.

:meth:`VectorisedGlobalElement.basis_arrays` hands the stacked (n_basis, 7, n_elem, n_qp)
array to kernels that want every basis function at once (:func:`modal.plate.assemble_plate`).
"""

from __future__ import annotations

import numpy as np
from skfem import ElementTriArgyris, ElementTriMorley
from skfem.element.discrete_field import DiscreteField

#: derivative orders (d/dx, d/dy) of the stacked basis arrays' slots 0..6
#: value, ∂x, ∂y, ∂xx, ∂xy, ∂yx, ∂yy (∂yx is a copy of ∂xy, as scikit-fem's hess is a full 2 x 2)
SLOTS = ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (1, 1), (0, 2))
#: the DOF functional at a vertex, by derivative order, in scikit-fem's ``gdof`` order
VERTEX_FUNCTIONALS = {
    "u": (0, 0), "u_x": (1, 0), "u_y": (0, 1), "u_xx": (2, 0), "u_xy": (1, 1), "u_yy": (0, 2),
}


def monomial_exponents(degree: int) -> np.ndarray:
    """(n, 2) exponents (a, b) of x^a y^b, a + b <= degree, in scikit-fem's ``_pbasis`` order."""
    return np.array([(a, b) for a in range(degree + 1) for b in range(degree + 1) if a + b <= degree])


def _falling(n: int, order: int) -> int:
    """n (n - 1) ... (n - order + 1): the coefficient of d^order/dx^order x^n (0 if order > n)."""
    c = 1
    for m in range(order):
        c *= n - m
    return c


def _monomial_derivatives(exponents: np.ndarray, order: tuple[int, int]) -> list[tuple[int, int, int]]:
    """(c, a', b') with ∂^order (x^a y^b) = c x^a' y^b' for every monomial (c = 0 kept)."""
    dx, dy = order
    return [(_falling(int(a), dx) * _falling(int(b), dy), max(int(a) - dx, 0), max(int(b) - dy, 0))
            for a, b in exponents]


def _powers(x: np.ndarray, degree: int) -> list[np.ndarray]:
    """[x**0, ..., x**degree]: numpy's power with a Python int exponent, as scikit-fem's lambdas."""
    x = np.ascontiguousarray(x)
    return [x**a for a in range(degree + 1)]


class VectorisedGlobalElement:
    """Mixin for a 2D scikit-fem :class:`~skfem.element.ElementGlobal` with vertex and
    edge-normal DOFs: vectorised ``V`` and ``gbasis``, bit-for-bit equal to scikit-fem's.

    ``gbasis(mapping, X, i, tind)`` evaluates every basis function on the first call for a given
    (mapping, X, tind) and serves the others from a cache (the last quadrature-point and the last
    per-triangle point set), so scikit-fem's per-function loops (``CellBasis``, ``probes``,
    :meth:`modal.ModalModel.evaluate`) cost one vectorised pass.
    """

    vertex_functionals: tuple[str, ...] = ()

    # ---- the inverse Vandermonde matrices, all triangles at once

    def vandermonde(self, mesh) -> np.ndarray:
        """V (n_elem, n_dofs, n_monomials): DOF functional j of monomial k on each triangle."""
        p, t = mesh.p, mesh.t
        exponents = monomial_exponents(self.maxdeg)
        n_mono, n_elem = len(exponents), t.shape[1]
        vertices = np.array([p[:, t[k]] for k in range(3)])  # (3, 2, n_elem)
        midpoints = np.array([0.5 * (vertices[k] + vertices[(k + 1) % 3]) for k in range(3)])
        normals = _edge_normals(mesh, vertices)
        V = np.zeros((n_elem, 3 * len(self.vertex_functionals) + 3, n_mono))

        def table(point, order):  # (n_mono, n_elem): ∂^order p_k at one point per triangle
            xp, yp = _powers(point[0], self.maxdeg), _powers(point[1], self.maxdeg)
            return np.array([[c * xp[a] * yp[b] for c, a, b in _monomial_derivatives(exponents, o)]
                             for o in order])

        row = 0
        vertex_orders = [VERTEX_FUNCTIONALS[name] for name in self.vertex_functionals]
        for k in range(3):
            V[:, row:row + len(vertex_orders), :] = table(vertices[k], vertex_orders).transpose(2, 0, 1)
            row += len(vertex_orders)
        for k in range(3):
            dx, dy = table(midpoints[k], [(1, 0), (0, 1)])
            V[:, row, :] = (dx * normals[k, 0] + dy * normals[k, 1]).T
            row += 1
        return V

    def _inverse_vandermonde(self, mesh) -> np.ndarray:
        if self.V is None:
            self.V = np.linalg.inv(self.vandermonde(mesh))
        return self.V

    # ---- the basis at points

    def basis_arrays(self, mapping, X: np.ndarray, tind: np.ndarray | None = None) -> np.ndarray:
        """φ_i and its derivatives at the reference points ``X`` of triangles ``tind``.

        X: (2, n_qp) shared by all triangles, or (2, n_elem, n_qp) per triangle (scikit-fem's
        conventions). Returns (n_basis, 7, n_elem, n_qp) in the slot order of :data:`SLOTS`
        (value, ∂x, ∂y, ∂xx, ∂xy, ∂yx, ∂yy), global derivatives of the (scaled) mesh.
        """
        return self._evaluate(mapping, X, tind)[0]

    def gbasis_all(self, mapping, X: np.ndarray, tind: np.ndarray | None = None) -> list[DiscreteField]:
        """Every basis function as scikit-fem's ``gbasis`` returns it (views of basis_arrays)."""
        return self._evaluate(mapping, X, tind)[1]

    def gbasis(self, mapping, X, i, tind=None):
        return (self.gbasis_all(mapping, X, tind)[i],)

    def _evaluate(self, mapping, X, tind):
        # one slot per kind of X: the shared quadrature points (2, n_qp) of a CellBasis, and
        # per-triangle points (2, n, k) of a point evaluation, so neither evicts the other
        X = np.asarray(X)
        cache = self.__dict__.setdefault("_flapwing_cache", {})
        entry = cache.get(X.ndim)
        if entry is not None:
            m, cX, ct, result = entry
            if (m is mapping and cX.shape == X.shape and np.array_equal(cX, X)
                    and (ct is None) == (tind is None) and (ct is None or np.array_equal(ct, tind))):
                return result
        result = self._compute(mapping, X, tind)
        cache[X.ndim] = (mapping, X.copy(), None if tind is None else np.array(tind), result)
        return result

    def _compute(self, mapping, X, tind):
        if self.derivatives != 2 or self.dim != 2:
            raise NotImplementedError("vectorised basis: 2D elements with second derivatives only")
        if tind is None:
            tind = np.arange(mapping.mesh.t.shape[1])
        C = self._inverse_vandermonde(mapping.mesh)[tind]  # (n_elem, n_mono, n_basis)
        Ct = np.ascontiguousarray(C.transpose(1, 2, 0))  # (n_mono, n_basis, n_elem)
        x = mapping.F(X, tind=tind)  # (2, n_elem, n_qp)
        # accumulate with the triangles innermost (long contiguous loops, 2x faster than
        # broadcasting over n_qp), then store (n_basis, slot, n_elem, n_qp): elementwise
        # operations, so the layout changes no bit
        xt = np.ascontiguousarray(x.transpose(0, 2, 1))  # (2, n_qp, n_elem)
        exponents = monomial_exponents(self.maxdeg)
        xp, yp = _powers(xt[0], self.maxdeg), _powers(xt[1], self.maxdeg)
        n_basis = Ct.shape[1]
        B = np.empty((n_basis, len(SLOTS)) + x[0].shape)
        out = np.empty((n_basis,) + xt[0].shape)
        term = np.empty_like(out)
        for slot, order in enumerate(SLOTS):
            if slot == 5:  # ∂yx = ∂xy
                B[:, 5] = B[:, 4]
                continue
            out[...] = 0.0
            for k, (c, a, b) in enumerate(_monomial_derivatives(exponents, order)):
                if c == 0:  # adds ±0 exactly: skipped
                    continue
                np.multiply(Ct[k][:, None, :], c * xp[a] * yp[b], out=term)
                out += term
            B[:, slot] = out.transpose(0, 2, 1)
        shape = x[0].shape
        fields = [DiscreteField(value=B[i, 0], grad=B[i, 1:3], hess=B[i, 3:7].reshape((2, 2) + shape))
                  for i in range(n_basis)]
        return B, fields


def _edge_normals(mesh, vertices: np.ndarray) -> np.ndarray:
    """(3, 2, n_elem) unit edge normals of each triangle, as ``ElementGlobal._eval_dofs`` makes
    them: orientation from the sorted vertex order (shared edges agree), boundary edges made to
    agree with :class:`~skfem.FacetBasis`'s outward normals (multiplied by their dot product
    with them, a ±1 up to round-off, exactly as scikit-fem does)."""
    from skfem.assembly import FacetBasis

    n = np.array([vertices[k] - vertices[(k + 1) % 3] for k in range(3)])
    n[2] = -n[2]
    for k in range(3):
        n[k] = np.array([n[k, 1, :], -n[k, 0, :]])
        n[k] /= np.linalg.norm(n[k], axis=0)
    fb = FacetBasis(mesh, mesh.elem(), intorder=0)
    on_boundary = np.isin(mesh.t2f, mesh.boundary_facets())
    order = np.argsort(mesh.t2f[on_boundary])
    ours = np.vstack((n[:, 0, :][on_boundary][order], n[:, 1, :][on_boundary][order]))
    signs = np.diag(ours.T @ fb.normals[:, :, 0])  # the full product, as scikit-fem (round-off)
    unsorted = signs.copy()
    unsorted[order] = signs
    n[:, 0, :][on_boundary] *= unsorted
    n[:, 1, :][on_boundary] *= unsorted
    return n


class ElementTriArgyrisVectorised(VectorisedGlobalElement, ElementTriArgyris):
    """scikit-fem's quintic C¹ Argyris triangle, vectorised (bit-for-bit equal)."""

    vertex_functionals = ("u", "u_x", "u_y", "u_xx", "u_xy", "u_yy")


class ElementTriMorleyVectorised(VectorisedGlobalElement, ElementTriMorley):
    """scikit-fem's quadratic Morley triangle, vectorised (bit-for-bit equal)."""

    vertex_functionals = ("u",)
