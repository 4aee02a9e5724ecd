"""The vectorised Argyris / Morley basis (modal/argyris.py) against scikit-fem's own element.

The fast path must change nothing but the time: the element basis bit-for-bit (the power basis in
global coordinates cancels by 5-8 digits, so only the same operations in the same order agree),
K and M to 1e-12 (they are summed in another order than scikit-fem's forms), the modes to the
round-off of K (cond(K) ~ 1e11 on the hawkmoth turns 1e-16 in K into ~1e-11 in ω).
"""

import dataclasses

import numpy as np
import pytest

from flapwing import meshes, modal
from flapwing.modal.model import _fix_signs
from flapwing.modal.plate import Scaling, assemble_plate, clamp_transform, make_basis, solve_modes

PAPER = modal.PlateMaterial(youngs_modulus=7.3e7, density=235.5, thickness=0.17e-3)


def _relative(A, B) -> float:
    """max |A - B| / max |B| over the entries (sparse or dense)."""
    return float(abs(A - B).max() / abs(B).max())


def _fields_material(mesh: modal.PlanarMesh) -> modal.PlateMaterial:
    """Thickness tapering root to tip per node, density varying per triangle."""
    y = mesh.points[:, 1]
    centroid_x = mesh.points[mesh.triangles].mean(axis=1)[:, 0]
    return modal.PlateMaterial(
        youngs_modulus=7.3e7, poisson_ratio=0.25,
        density=modal.ElementField(235.5 * (1.0 + 0.4 * centroid_x / np.ptp(mesh.points[:, 0]))),
        thickness=modal.NodalField(0.17e-3 * (1.0 - 0.3 * (y - y.min()) / np.ptp(y))),
    )


class Case:
    """A mesh with today's (scikit-fem) and the vectorised basis, built once per module."""

    def __init__(self, name: str, element: str = "argyris"):
        self.mesh = modal.read_mesh(meshes.path(name))
        self.element = element
        self.scaling = Scaling.of(self.mesh.points)
        self.reference = make_basis(self.mesh, element, self.scaling, vectorised=False)
        self.fast = make_basis(self.mesh, element, self.scaling)
        self._operators = {}

    def material(self, fields: bool) -> modal.PlateMaterial:
        return _fields_material(self.mesh) if fields else PAPER

    def reference_operators(self, fields: bool):
        """K, M as plate_modes assembled them before: scikit-fem's element and forms."""
        if fields not in self._operators:
            self._operators[fields] = assemble_plate(self.reference, self.material(fields), self.scaling)
        return self._operators[fields]


@pytest.fixture(scope="module", params=[("rectangle_50x20mm", "argyris"), ("hawkmoth", "argyris"),
                                        ("rectangle_50x20mm", "morley")], ids=lambda p: "-".join(p))
def case(request):
    return Case(*request.param)


def test_vectorised_element_is_the_vectorised_class(case):
    assert type(case.fast.elem).__name__.endswith("Vectorised")
    assert type(case.reference.elem).__module__.startswith("skfem")


def test_inverse_vandermonde_and_basis_are_bit_for_bit(case):
    assert np.array_equal(case.fast.elem.V, case.reference.elem.V)
    assert case.fast.Nbfun == case.reference.Nbfun
    for fast, ref in zip(case.fast.basis, case.reference.basis):
        (f,), (r,) = fast, ref
        assert f.shape == r.shape and f.grad.shape == r.grad.shape and f.hess.shape == r.hess.shape
        assert np.array_equal(f, r) and np.array_equal(f.grad, r.grad) and np.array_equal(f.hess, r.hess)


def test_point_basis_is_bit_for_bit(case):
    """gbasis at per-triangle points (what ModalModel.evaluate and second derivatives use)."""
    rng = np.random.default_rng(0)
    cells = rng.integers(0, case.mesh.n_triangles, 200)
    bary = rng.dirichlet(np.ones(3), 200)  # (n, 3)
    corners = case.fast.mesh.p[:, case.fast.mesh.t[:, cells]]  # (2, 3, n)
    points = np.einsum("nk,dkn->dn", bary, corners)[:, :, None]  # (2, n, 1) scaled coordinates
    X = case.fast.mapping.invF(points, tind=cells)
    for k in range(case.fast.Nbfun):
        (f,) = case.fast.elem.gbasis(case.fast.mapping, X, k, tind=cells)
        (r,) = case.reference.elem.gbasis(case.reference.mapping, X, k, tind=cells)
        assert np.array_equal(f, r) and np.array_equal(f.grad, r.grad) and np.array_equal(f.hess, r.hess)


@pytest.mark.parametrize("fields", [False, True], ids=["uniform", "fields"])
def test_stiffness_and_mass_match_scikit_fem_forms(case, fields):
    material = case.material(fields)
    ref = case.reference_operators(fields)
    fast = assemble_plate(case.fast, material, case.scaling)
    assert _relative(fast.stiffness, ref.stiffness) < 1e-12
    assert _relative(fast.mass, ref.mass) < 1e-12
    # scikit-fem's own forms on the vectorised basis: the same basis, so the same bits
    forms = assemble_plate(case.fast, material, case.scaling, vectorised=False)
    assert abs(forms.stiffness - ref.stiffness).max() == 0.0 and abs(forms.mass - ref.mass).max() == 0.0
    assert np.array_equal(np.asarray(fast.areal_density), np.asarray(ref.areal_density))


def _reference_model(case, fields: bool, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """ω and DOFs the way plate_modes made them before the vectorised path (scikit-fem's
    element and forms, eigsh's own factorisation)."""
    ops = case.reference_operators(fields)
    T = clamp_transform(case.reference, case.mesh, case.element)
    lam, dofs = solve_modes(ops.stiffness, ops.mass, T, n_modes, factorisation="scipy")
    return np.sqrt(lam), _fix_signs(dofs, case.reference.nodal_dofs[0])


@pytest.mark.parametrize("fields", [False, True], ids=["uniform", "fields"])
def test_modes_and_their_evaluation_match_the_reference(case, fields):
    model = modal.plate_modes(case.mesh, case.material(fields), 6, element=case.element)
    omega, dofs = _reference_model(case, fields, 6)
    assert model.omega == pytest.approx(omega, rel=1e-9)  # observed <= 1e-11 (Morley: dense eigh, K and M alone)
    points = np.concatenate([case.mesh.points, case.mesh.points[case.mesh.triangles].mean(axis=1)])
    fast = model.evaluate(points)
    # the same DOFs through scikit-fem's element: point evaluation is bit-for-bit
    slow_model = dataclasses.replace(model)
    slow_model.__dict__["basis"] = case.reference
    slow = slow_model.evaluate(points)
    for name in ("phi", "dphi_dx", "dphi_dy"):
        assert np.array_equal(getattr(fast, name), getattr(slow, name))
    # the reference modes, evaluated: equal to the round-off of the eigen-solve
    old = dataclasses.replace(model, omega=omega, dofs=dofs)
    old.__dict__["basis"] = case.reference
    reference = old.evaluate(points)
    for name in ("phi", "dphi_dx", "dphi_dy"):
        assert _relative(getattr(fast, name), getattr(reference, name)) < 1e-8  # observed <= 2e-10


def test_repeated_basis_calls_are_served_from_the_cache(case):
    """CellBasis asks gbasis once per basis function: one vectorised evaluation serves all."""
    elem, basis = case.fast.elem, case.fast
    first = elem.gbasis(basis.mapping, basis.X, 0, tind=basis.tind)[0]
    assert first is basis.basis[0][0]
    assert elem.basis_arrays(basis.mapping, basis.X, basis.tind).shape == (
        basis.Nbfun, 7, case.mesh.n_triangles, basis.X.shape[1])
