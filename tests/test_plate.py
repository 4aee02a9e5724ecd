"""Physics of the clamped Kirchhoff plate: closed forms, published values, convergence, invariants."""

import numpy as np
import pytest

from flapwing import modal
from quadrature import duffy_rule
from flapwing.modal.plate import Scaling, assemble_plate, clamp_transform, make_basis, n_free_dofs

NU = 0.3
UNIT = modal.PlateMaterial(youngs_modulus=1e9, density=1000.0, thickness=1e-3, poisson_ratio=NU)
PAPER = modal.PlateMaterial(youngs_modulus=7.3e7, density=235.5, thickness=0.17e-3, poisson_ratio=NU)
SPAN, CHORD = 0.05, 0.02


def rigidity(m: modal.PlateMaterial) -> float:
    return m.youngs_modulus * m.thickness**3 / (12 * (1 - m.poisson_ratio**2))


def lambdas(model: modal.ModalModel, chord: float) -> np.ndarray:
    """λ = ω c² sqrt(ρh / D), the frequency parameter of a plate clamped along one edge."""
    m = model.material
    return model.omega * chord**2 * np.sqrt(m.density * m.thickness / rigidity(m))


@pytest.fixture(scope="module")
def paper_model():
    return modal.plate_modes(modal.structured_rectangle(SPAN, CHORD, 4, 10), PAPER, 6)


def test_square_cantilever_plate_matches_leissa():
    """Barton (1951), J. Appl. Mech. 18:129-134, as tabulated by Leissa (1969, NASA SP-160) and
    used as reference by Code_Aster's SDLS01 case: CFFF square, nu = 0.3, λ = 3.492, 8.525,
    21.43, 27.33, 31.11 (Ritz, upper bounds). Our converged values lie 0.5-0.7 % below them."""
    model = modal.plate_modes(modal.structured_rectangle(1.0, 1.0, 8, 8), UNIT, 5)
    lam = lambdas(model, 1.0)
    leissa = np.array([3.492, 8.525, 21.43, 27.33, 31.11])
    assert lam == pytest.approx(leissa, rel=1e-2)
    assert np.all(lam < leissa)  # Ritz values are upper bounds; a converged FE sits below
    # regression pin (update deliberately)
    assert lam == pytest.approx([3.471527, 8.508120, 21.288195, 27.199137, 30.961350], rel=1e-5)


def test_wide_plate_tends_to_the_cantilever_beam():
    """A plate clamped along a long edge tends to the Euler-Bernoulli cantilever in cylindrical
    bending, λ₁ → 1.87510² = 3.5160, as the span grows; the deficit falls like chord / span."""
    aspect = np.array([2.5, 5.0, 10.0])
    lam1 = np.array([
        lambdas(modal.plate_modes(modal.structured_rectangle(a, 1.0, 4, int(4 * a)), UNIT, 1), 1.0)[0]
        for a in aspect
    ])
    beam = 1.8751040687**2
    deficit = beam - lam1
    assert np.all(deficit > 0) and np.all(np.diff(deficit) < 0)
    rate = -np.polyfit(np.log(aspect), np.log(deficit), 1)[0]
    assert 0.9 < rate < 1.1
    assert lam1[-1] == pytest.approx(beam, rel=1.5e-3)


def test_paper_plate_frequency_parameter(paper_model):
    """NOTES.md: a converged Kirchhoff model gives λ₁ = 3.497 for the 5 x 2 cm plate."""
    assert lambdas(paper_model, CHORD)[0] == pytest.approx(3.497, rel=1e-3)


@pytest.fixture(scope="module")
def reference_hz():
    """f₁, f₂ of the paper's plate on a fine Argyris mesh (16 x 40 cells, 7 000 DOFs)."""
    return modal.plate_modes(modal.structured_rectangle(SPAN, CHORD, 16, 40), PAPER, 2).frequencies_hz


@pytest.mark.parametrize("element, low, high", [("argyris", 1.4, 2.6), ("morley", 1.7, 2.3)])
def test_mesh_convergence_rate(reference_hz, element, low, high):
    """f₁, f₂ converge under uniform refinement at an observed rate (about 2: limited by the
    corner singularities where the clamped edge meets the free edges), to the same limit for
    the conforming Argyris and the non-conforming Morley element."""
    ref = reference_hz
    levels = [2, 4, 8] if element == "argyris" else [4, 8, 16]
    f = np.array([modal.plate_modes(modal.structured_rectangle(SPAN, CHORD, n, int(2.5 * n)), PAPER, 2,
                                    element=element).frequencies_hz for n in levels])
    err = np.abs(f - ref) / ref  # (levels, 2)
    for k in range(2):
        rate = np.polyfit(np.log(1.0 / np.array(levels)), np.log(err[:, k]), 1)[0]  # err ∝ h^rate
        assert low < rate < high, (element, k, err[:, k], rate)
    if element == "argyris":
        assert err[-1].max() < 3e-4
    else:
        morley_fine = modal.plate_modes(modal.structured_rectangle(SPAN, CHORD, 32, 80), PAPER, 2,
                                        element="morley").frequencies_hz
        assert morley_fine == pytest.approx(ref, rel=4e-3)


def test_frequency_scaling_laws(paper_model):
    """f ∝ sqrt(E), f ∝ h (D ∝ h³, ρh ∝ h), f ∝ 1/sqrt(ρ)."""
    mesh = paper_model.mesh
    f0 = paper_model.frequencies_hz
    cases = [
        (modal.PlateMaterial(4 * PAPER.youngs_modulus, PAPER.density, PAPER.thickness), 2.0),
        (modal.PlateMaterial(PAPER.youngs_modulus, PAPER.density, 3 * PAPER.thickness), 3.0),
        (modal.PlateMaterial(PAPER.youngs_modulus, 9 * PAPER.density, PAPER.thickness), 1.0 / 3.0),
    ]
    for mat, factor in cases:
        assert modal.plate_modes(mesh, mat, 6).frequencies_hz == pytest.approx(factor * f0, rel=1e-9)


@pytest.mark.parametrize("rotation, translation", [(0.0, (0.13, -0.4)), (0.7, (0.0, 0.0)), (-2.1, (1.0, 2.0))])
def test_frequencies_invariant_under_rigid_motions(paper_model, rotation, translation):
    moved = modal.plate_modes(paper_model.mesh.transformed(rotation, translation), PAPER, 6)
    assert moved.frequencies_hz == pytest.approx(paper_model.frequencies_hz, rel=1e-8)
    assert moved.mass == pytest.approx(paper_model.mass, rel=1e-12)


def test_modes_are_mass_and_stiffness_orthogonal(paper_model):
    """Eq. 7-8: Φᵀ M Φ = I, Φᵀ K Φ = diag(ω²), with K, M re-assembled independently."""
    m = paper_model
    basis = make_basis(m.mesh, m.element, m.scaling)
    ops = assemble_plate(basis, m.material, m.scaling)
    phi = m.dofs
    assert np.abs(phi.T @ ops.mass @ phi - np.eye(m.n_modes)).max() < 1e-10
    gram_k = phi.T @ ops.stiffness @ phi
    assert np.abs(gram_k - np.diag(m.omega**2)).max() < 1e-8 * m.omega.max() ** 2
    assert m.orthonormality_error < 1e-10 and m.stiffness_error < 1e-8


def test_clamp_holds_on_the_leading_edge(paper_model):
    """w = 0 and ∂w/∂x = 0 along x = 0; the root curvature is free (not zero)."""
    y = np.linspace(0, SPAN, 37)
    edge = paper_model.evaluate(np.column_stack([np.zeros_like(y), y]))
    scale = np.abs(paper_model.nodal_shapes).max()
    assert np.abs(edge.phi).max() < 1e-10 * scale
    assert np.abs(edge.dphi_dx).max() < 1e-10 * scale / CHORD
    # near the clamp w ≈ ½ w_xx x²: the root curvature of mode 1 is that of a cantilever beam,
    # w_xx(0) / w(c) = β₁² / c² with β₁ = 1.8751 (within 10 %: the plate is not a beam)
    x = 1e-4
    near, tip = paper_model.evaluate([[x, SPAN / 2], [CHORD, SPAN / 2]]).phi[:, 0]
    assert 2 * near / x**2 / tip == pytest.approx(1.8751**2 / CHORD**2, rel=0.1)


def test_free_dof_count_matches_constraint_basis(paper_model):
    m = paper_model
    T = clamp_transform(make_basis(m.mesh, "argyris", m.scaling), m.mesh, "argyris")
    assert T.shape[1] == n_free_dofs(m.mesh, "argyris")
    Tm = clamp_transform(make_basis(m.mesh, "morley", m.scaling), m.mesh, "morley")
    assert Tm.shape[1] == n_free_dofs(m.mesh, "morley")


def test_first_modes_are_chordwise_bending_then_torsion(paper_model):
    """Fig. 6: mode 1 bends the chord (symmetric in y), mode 2 twists it (antisymmetric)."""
    pts = np.array([[CHORD, 0.1 * SPAN], [CHORD, 0.9 * SPAN]])
    phi = paper_model.evaluate(pts).phi
    # the structured mesh's diagonals break the y-symmetry at the level of the discretisation error
    assert phi[0, 0] == pytest.approx(phi[1, 0], rel=2e-3)
    assert phi[0, 1] == pytest.approx(-phi[1, 1], rel=2e-3)


def test_paper_wing_mass(paper_model):
    """Table I: 5 cm x 2 cm x 0.17 mm at 235.5 kg/m³ is 40.0 mg."""
    assert paper_model.mass == pytest.approx(SPAN * CHORD * 0.17e-3 * 235.5, rel=1e-12)
    assert paper_model.mass == pytest.approx(40.0e-6, rel=5e-3)


def test_inertia_tensor_of_rectangle_matches_closed_form(paper_model):
    m = paper_model.mass
    L, c = SPAN, CHORD
    expected = np.array([[m * L**2 / 3, -m * c * L / 4, 0], [-m * c * L / 4, m * c**2 / 3, 0],
                         [0, 0, m * (L**2 + c**2) / 3]])
    assert paper_model.inertia == pytest.approx(expected, rel=1e-12, abs=1e-20)
    assert paper_model.center_of_mass == pytest.approx([c / 2, L / 2, 0], rel=1e-12, abs=1e-15)


def test_a_and_b_match_independent_quadrature(paper_model):
    """Eq. 10-11 against a collapsed Gauss rule on every triangle and the model's point evaluation."""
    m = paper_model
    pts, w = duffy_rule(m.mesh.points, m.mesh.triangles)
    phi = m.evaluate(pts).phi  # (q, n_modes)
    rho_h = PAPER.density * PAPER.thickness
    ax = (rho_h * w * pts[:, 0]) @ phi
    ay = (rho_h * w * pts[:, 1]) @ phi
    scale = np.abs(m.a).max()
    assert np.abs(m.a[:, 0] - ax).max() < 1e-9 * scale
    assert np.abs(m.a[:, 1] - ay).max() < 1e-9 * scale
    assert np.abs(m.b[:, 0] + ay).max() < 1e-9 * scale
    assert np.abs(m.b[:, 1] - ax).max() < 1e-9 * scale
    assert np.all(m.a[:, 2] == 0) and np.all(m.b[:, 2] == 0)
    # and ∫ φ_k φ_r dm = δ_kr (Eq. 7) by the same independent rule
    gram = (phi * (rho_h * w)[:, None]).T @ phi
    assert np.abs(gram - np.eye(m.n_modes)).max() < 1e-9


def test_gradient_evaluation_matches_finite_differences(paper_model):
    pts = np.array([[0.007, 0.013], [0.015, 0.041], [0.019, 0.001]])
    s = paper_model.evaluate(pts)
    h = 1e-7
    fx = (paper_model.evaluate(pts + [h, 0]).phi - paper_model.evaluate(pts - [h, 0]).phi) / (2 * h)
    fy = (paper_model.evaluate(pts + [0, h]).phi - paper_model.evaluate(pts - [0, h]).phi) / (2 * h)
    assert s.dphi_dx == pytest.approx(fx, rel=1e-5, abs=1e-6 * np.abs(fx).max())
    assert s.dphi_dy == pytest.approx(fy, rel=1e-5, abs=1e-6 * np.abs(fy).max())


def test_uniform_fields_equal_scalars_and_varying_thickness_mass(paper_model):
    mesh = paper_model.mesh
    nodal = modal.PlateMaterial(PAPER.youngs_modulus, modal.ElementField(np.full(mesh.n_triangles, PAPER.density)),
                                modal.NodalField(np.full(mesh.n_nodes, PAPER.thickness)))
    same = modal.plate_modes(mesh, nodal, 6)
    assert same.frequencies_hz == pytest.approx(paper_model.frequencies_hz, rel=1e-8)  # solver round-off
    # thickness tapering linearly from root to tip: mass = ρ c ∫ h(y) dy exactly
    h0, h1 = 0.2e-3, 0.1e-3
    taper = h0 + (h1 - h0) * mesh.points[:, 1] / SPAN
    tapered = modal.plate_modes(mesh, modal.PlateMaterial(PAPER.youngs_modulus, PAPER.density,
                                                          modal.NodalField(taper)), 4)
    assert tapered.mass == pytest.approx(PAPER.density * CHORD * SPAN * (h0 + h1) / 2, rel=1e-12)
    # a thinner tip moves the torsion mode relative to bending; every frequency lies between the
    # uniform plates of the extreme thicknesses (f ∝ h)
    f_uniform = paper_model.frequencies_hz[:4] / PAPER.thickness
    assert np.all(tapered.frequencies_hz > f_uniform * h1) and np.all(tapered.frequencies_hz < f_uniform * h0)


def test_more_modes_than_free_dofs_is_refused():
    mesh = modal.structured_rectangle(SPAN, CHORD, 1, 1)
    n = n_free_dofs(mesh)
    assert modal.plate_modes(mesh, PAPER, n).n_modes == n  # all of them: the dense path
    with pytest.raises(ValueError, match=f"only {n} free DOFs"):
        modal.plate_modes(mesh, PAPER, n + 1)


@pytest.mark.parametrize("bad, match", [(0, "positive integer"), (2.5, "positive integer"), ("3", "positive integer")])
def test_bad_mode_count(paper_model, bad, match):
    with pytest.raises(ValueError, match=match):
        modal.plate_modes(paper_model.mesh, PAPER, bad)


def test_scaling_roundtrip():
    s = Scaling.of(np.array([[0.0, 0.0], [2.0, 1.0]]))
    assert s.length == 2.0 and np.allclose(s.to_reference([[2.0, 1.0]]), [[0.5, 0.25]])


@pytest.mark.slow
def test_refined_benchmarks_slow():
    """`pytest -m slow`: finer meshes of the square plate and a span / chord = 20 plate."""
    lam = lambdas(modal.plate_modes(modal.structured_rectangle(1.0, 1.0, 16, 16), UNIT, 5), 1.0)
    coarse = lambdas(modal.plate_modes(modal.structured_rectangle(1.0, 1.0, 8, 8), UNIT, 5), 1.0)
    assert np.all(lam <= coarse * (1 + 1e-9))  # conforming element: monotone from above
    assert lam == pytest.approx(coarse, rel=5e-4)
    assert lam == pytest.approx([3.492, 8.525, 21.43, 27.33, 31.11], rel=1e-2)
    wide = lambdas(modal.plate_modes(modal.structured_rectangle(20.0, 1.0, 4, 80), UNIT, 1), 1.0)[0]
    assert wide == pytest.approx(1.8751040687**2, rel=1e-3)


def test_repeated_solves_are_bit_for_bit_equal():
    """The sparse eigen-solver starts from a fixed vector: the same inputs give the same modes,
    so sweeps, caches and workers reproduce each other exactly."""
    mesh = modal.structured_rectangle(SPAN, CHORD, 8, 20)  # large enough for the sparse (ARPACK) path
    a, b = (modal.plate_modes(mesh, PAPER, 4) for _ in range(2))
    assert a.info["n_free_dofs"] > 400
    assert np.array_equal(a.dofs, b.dofs) and np.array_equal(a.omega, b.omega)
