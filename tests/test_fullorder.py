"""The modal ROM in vacuum against a full-order finite-element transient of the same plate.

Full-order model. In the wing frame, which rotates with the prescribed Ω(t) about the fixed
origin O, a plate point R = (x, y, W) has the inertial acceleration
R̈ + 2 Ω × Ṙ + dΩ/dt × R + Ω × (Ω × R). Its z component (the Coriolis term has none, because Ṙ
is along e_z) is Ẅ + (Ω̇_x y - Ω̇_y x) + Ω_z (Ω_x x + Ω_y y) - (Ω_x² + Ω_y²) W, so the weak form
∫ ρh (that) v dA + k(W, v) = 0 on the clamped DOFs u = T u_r (in-plane motion neglected) is

    M_r ü + C_r u̇ + (K_r - (Ω_x² + Ω_y²) M_r) u = -(Ω̇_x f_y - Ω̇_y f_x) - Ω_z (Ω_x f_x + Ω_y f_y),

f_x = Tᵀ ∫ ρh x v dA, f_y = Tᵀ ∫ ρh y v dA, C_r = α M_r + β K_r (Rayleigh). K, M and T come from
``modal.plate``; f_x, f_y are built here as M times the Argyris interpolant of x and y (exact: the
element contains the linear functions), independently of ``modal.model._rigid_body_integrals``.
It is integrated in the physical DOFs, with no modal truncation, by Newmark's average
acceleration rule (:func:`full_order_transient`).

Projected onto mass-normalised modes, u = Φ q, this is Eq. 9 of ``rom/structure.py`` with
a_k = Φ_kᵀ (f_x, f_y, 0) and b_k = Φ_kᵀ (-f_y, f_x, 0), and ζ_k = α / (2 ω_k) + β ω_k / 2. Since
Rayleigh damping and the centrifugal softening (a multiple of M) are diagonal in the modes, the
full-order system decouples exactly: the ROM's modal coordinates must equal those of the FE
solution whatever the number of retained modes, and the ROM's deflection differs from the FE
deflection only by the truncated modes (plus time discretisation).

Case: the paper's flexible material on a 5 x 2 cm plate (3 x 6 cells, 190 free DOFs), the
paper's kinematics (10 Hz, roll 60°, pitch 45° with 90° phase), Rayleigh damping with ζ = 0.05
at modes 1 and 2 (so ζ_k rises to 0.53 at mode 20 and to ζ ≈ β ω_k / 2 >> 1 for the stiffest
FE modes), 4 wingbeats from rest, compared over the last wingbeat at the ROM's 100
output samples. The tip trailing-edge deflection peaks at about 4.5 mm, the root one at 2.3 mm.
"""

import numpy as np
import pytest
import scipy.sparse as sp

from flapwing import modal
from flapwing.modal.model import _rigid_body_integrals
from flapwing.modal.plate import assemble_plate, clamp_transform, make_basis
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.structure import ModalStructure, modal_acceleration

SPAN, CHORD = 0.05, 0.02
MATERIAL = modal.PlateMaterial(7.3e7, 235.5, 0.17e-3)  # paper's flexible wing
N_MODES_ALL = 20  # modes in the ROM's model ("all modes retained")
WINGBEATS = 4
ROM_STEPS = 100  # ROM output samples per wingbeat (its RK4 sub-steps resolve ω_max)
FE_STEPS = 3200  # full-order Newmark steps per wingbeat (halving checked against 1600)
ZETA_12 = 0.05  # Rayleigh damping ratio at modes 1 and 2
SWEEPS = 3  # fixed-point sweeps per Newmark step (see full_order_transient)

# Tolerances on max |W_ROM - W_FE| over the last wingbeat, relative to the FE peak |W| at the
# same point. Measured (tip, root): all 20 modes 1.5e-4, 3.1e-5 (truncation of modes 21..190;
# the FE time-step error is about 1e-5); the paper's 2 modes 4.6e-3, 1.9e-3.
TOL_ALL = 5e-4
TOL_TWO = 1e-2


def full_order_transient(K_r, M_r, f_x, f_y, kinematics: Kinematics, alpha: float, beta: float,
                         wingbeats: int, steps_per_wingbeat: int):
    """Full-order plate transient in the rotating wing frame, from rest, Newmark average acceleration.

    Solves M ü + (α M + β K) u̇ + (K - s(t) M) u = F(t), s = Ω_x² + Ω_y² and
    F = -(Ω̇_x f_y - Ω̇_y f_x) - Ω_z (Ω_x f_x + Ω_y f_y), with u(0) = u̇(0) = 0 and the consistent
    ü(0) = M⁻¹ F(0). Each step solves the equation at t_{n+1} with
    u_{n+1} = u_n + h u̇_n + h²/4 (ü_n + ü_{n+1}) and u̇_{n+1} = u̇_n + h/2 (ü_n + ü_{n+1}):
    unconditionally stable, second order, no numerical damping. The step's matrix
    A - s_{n+1} M, A = K + (4/h²) M + (2/h) C, changes with time; rather than refactorising it,
    one sparse LU of A is iterated, u ← A⁻¹ (r + s_{n+1} M u). In the M-norm this contracts by
    s ||A⁻¹ M|| <= s h²/4 (K, C >= 0), below 1e-6 here, so SWEEPS = 3 sweeps from u_n solve the
    implicit equation to round-off (checked: the contraction bound must be below 1e-3).

    Parameters
    ----------
    K_r, M_r : (n_r, n_r) sparse stiffness [N/m] and mass [kg] on the clamped DOFs (Tᵀ K T,
        Tᵀ M T from ``modal.plate``). Every DOF is in metres: W and its derivatives with respect
        to the dimensionless ξ = (x - x₀) / L of ``modal.plate.Scaling``.
    f_x, f_y : (n_r,) Tᵀ ∫ ρh x v dA, Tᵀ ∫ ρh y v dA [kg m].
    kinematics : prescribed wing kinematics (Ω [rad/s], dΩ/dt [rad/s²] in the wing frame).
    alpha [1/s], beta [s] : Rayleigh damping C = α M + β K.
    wingbeats, steps_per_wingbeat : duration and step h = T / steps_per_wingbeat [s].

    Returns
    -------
    t : (n + 1,) times [s], n = wingbeats * steps_per_wingbeat.
    U : (n + 1, n_r) clamped DOFs u_r(t) [m]; u = T u_r gives all DOFs of the basis.
    """
    from scipy.sparse.linalg import splu

    K_r, M_r = sp.csc_matrix(K_r), sp.csc_matrix(M_r)
    h = kinematics.period / steps_per_wingbeat
    n = wingbeats * steps_per_wingbeat
    t = np.arange(n + 1) * h
    kin = kinematics.evaluate(t)
    Om, dOm = kin.angular_velocity, kin.angular_acceleration  # (n + 1, 3)
    soft = Om[:, 0] ** 2 + Om[:, 1] ** 2  # (n + 1,) [rad² s⁻²]

    def load(i):  # F(t_i) (n_r,) [N]
        return -(dOm[i, 0] * f_y - dOm[i, 1] * f_x) - Om[i, 2] * (Om[i, 0] * f_x + Om[i, 1] * f_y)

    if soft.max() * h**2 / 4.0 > 1e-3:
        raise ValueError(f"step {h:.3g} s too large for the fixed-point solve of the softened system")
    C = (alpha * M_r + beta * K_r).tocsc()
    c0, c1 = 4.0 / h**2, 2.0 / h
    lu = splu((K_r + c0 * M_r + c1 * C).tocsc())
    u = np.zeros(M_r.shape[0])
    v = np.zeros_like(u)
    a = splu(M_r).solve(load(0))
    U = np.empty((n + 1, u.size))
    U[0] = u
    for i in range(n):
        r = load(i + 1) + M_r @ (c0 * u + 2.0 * c1 * v + a) + C @ (c1 * u + v)
        u_new = u
        for _ in range(SWEEPS):
            u_new = lu.solve(r + soft[i + 1] * (M_r @ u_new))
        a_new = c0 * (u_new - u - h * v) - a
        v = v + 0.5 * h * (a + a_new)
        u, a = u_new, a_new
        U[i + 1] = u
    return t, U


@pytest.fixture(scope="module")
def case():
    mesh = modal.structured_rectangle(SPAN, CHORD, 3, 6)
    model = modal.plate_modes(mesh, MATERIAL, N_MODES_ALL)
    basis = make_basis(mesh, "argyris", model.scaling)
    ops = assemble_plate(basis, MATERIAL, model.scaling)
    T = clamp_transform(basis, mesh, "argyris")
    L, (x0, y0) = model.scaling.length, model.scaling.origin
    # DOF vectors of the functions x and y (basis on ξ = (x - x0) / L): exact in the Argyris space
    ix = basis.project(lambda xi: x0 + L * xi[0])
    iy = basis.project(lambda xi: y0 + L * xi[1])
    fx, fy = ops.mass @ ix, ops.mass @ iy  # ∫ ρh x v dA, ∫ ρh y v dA [kg m]
    K_r = (T.T @ ops.stiffness @ T).tocsc()
    M_r = (T.T @ ops.mass @ T).tocsc()
    w1, w2 = model.omega[:2]
    beta = 2.0 * ZETA_12 / (w1 + w2)
    alpha = beta * w1 * w2
    zeta = alpha / (2.0 * model.omega) + beta * model.omega / 2.0
    kin = Kinematics.harmonic()

    def node(x, y):
        i = np.flatnonzero(np.isclose(mesh.points[:, 0], x) & np.isclose(mesh.points[:, 1], y))
        assert i.size == 1
        return int(basis.nodal_dofs[0, i[0]])

    te_dofs = np.array([node(CHORD, 0.0), node(CHORD, SPAN)])  # value DOFs: root, tip trailing edge

    def fe_run(steps):
        t, U = full_order_transient(K_r, M_r, T.T @ fx, T.T @ fy, kin, alpha, beta, WINGBEATS, steps)
        sl = slice((WINGBEATS - 1) * steps, WINGBEATS * steps, steps // ROM_STEPS)
        return t[sl], U[sl]

    t_fe, U_fe = fe_run(FE_STEPS)
    _, U_half = fe_run(FE_STEPS // 2)
    return dict(mesh=mesh, model=model, basis=basis, ops=ops, T=T, fx=fx, fy=fy, alpha=alpha, beta=beta,
                zeta=zeta, kin=kin, te_dofs=te_dofs, t_fe=t_fe, U_fe=U_fe, U_half=U_half)


def _fe_deflection(case, U):
    """(n_t, 2) trailing-edge W at root and tip [m] of clamped-DOF histories (n_t, n_r)."""
    return (case["T"] @ U.T).T[:, case["te_dofs"]]


def _rom(case, n_modes):
    """The ROM in vacuum, ``n_modes`` modes with their Rayleigh-equivalent ζ_k, WINGBEATS from rest."""
    return fly(case["model"], case["kin"], None, n_modes=n_modes, damping=case["zeta"][:n_modes],
               settings=FlightSettings(wingbeats=WINGBEATS, steps_per_wingbeat=ROM_STEPS))


def _errors(case, res) -> np.ndarray:
    """(2,) max |W_ROM - W_FE| over the last wingbeat / FE peak |W|, at root and tip trailing edge."""
    fe = _fe_deflection(case, case["U_fe"])
    rom = np.column_stack([res.deflection_te_root, res.deflection_te_tip])
    return np.abs(rom - fe).max(axis=0) / np.abs(fe).max(axis=0)


def test_projected_full_order_system_is_eq9(case):
    """Signs and factors: Φᵀ (F - C u̇ - (K - s M) u) with u = Φ q equals Eq. 9's q̈ (Rayleigh ζ_k)."""
    model, ops = case["model"], case["ops"]
    rigid = _rigid_body_integrals(case["basis"], ops.areal_density, model.scaling)["moment_vectors"]
    for mine, theirs in zip((case["fx"], case["fy"]), rigid):
        assert np.abs(mine - theirs).max() < 1e-12 * np.abs(theirs).max()
    Phi = model.dofs  # (n_dofs, n_modes), full DOFs
    px, py = Phi.T @ case["fx"], Phi.T @ case["fy"]
    assert np.allclose(model.a, np.column_stack([px, py, 0 * px]), rtol=1e-10, atol=1e-12 * np.abs(px).max())
    assert np.allclose(model.b, np.column_stack([-py, px, 0 * px]), rtol=1e-10, atol=1e-12 * np.abs(px).max())

    rng = np.random.default_rng(3)
    n_t, nm = 5, model.n_modes
    Om, dOm = rng.normal(0, 60, (n_t, 3)), rng.normal(0, 4e3, (n_t, 3))
    q, dq = rng.normal(0, 1e-3, (n_t, nm)), rng.normal(0, 1e-1, (n_t, nm))
    K, M = ops.stiffness, ops.mass
    C = case["alpha"] * M + case["beta"] * K
    u, du = q @ Phi.T, dq @ Phi.T  # (n_t, n_dofs)
    F = (-(dOm[:, 0:1] * case["fy"] - dOm[:, 1:2] * case["fx"])
         - Om[:, 2:3] * (Om[:, 0:1] * case["fx"] + Om[:, 1:2] * case["fy"]))
    soft = (Om[:, 0] ** 2 + Om[:, 1] ** 2)[:, None]
    rhs = F - (C @ du.T).T - (K @ u.T).T + soft * (M @ u.T).T
    projected = rhs @ Phi  # Φᵀ M Φ = I: this is q̈
    structure = ModalStructure.from_model(model, None, case["zeta"])
    eq9 = modal_acceleration(structure, Om, dOm, q, dq)
    assert np.abs(projected - eq9).max() < 1e-8 * np.abs(eq9).max()


def test_full_order_time_step_is_converged(case):
    """Halving the Newmark step changes the compared deflections by far less than TOL_ALL."""
    fine, coarse = _fe_deflection(case, case["U_fe"]), _fe_deflection(case, case["U_half"])
    change = np.abs(fine - coarse).max(axis=0) / np.abs(fine).max(axis=0)
    assert change.max() < 0.1 * TOL_ALL  # measured 2.7e-5 (root), 1.3e-5 (tip); second order, so
    # the fine run's own error is about a third of that, < 2 % of TOL_ALL
    peak = np.abs(fine).max(axis=0)
    assert 1e-3 < peak[1] < 1e-2 and 1e-3 < peak[0] < peak[1]  # millimetres, tip > root


def test_rom_modal_coordinates_equal_full_order_projection(case):
    """No truncation in modal coordinates: q_k(ROM) = Φ_kᵀ M u(FE) for every retained k."""
    res = _rom(case, N_MODES_ALL)
    assert np.allclose(res.time, case["t_fe"], rtol=0, atol=1e-12)
    q_fe = case["U_fe"] @ (case["T"].T @ (case["ops"].mass @ case["model"].dofs))  # (n_t, n_modes)
    err = np.abs(res.q - q_fe).max(axis=0) / np.abs(q_fe).max(axis=0)
    assert err.max() < 5e-5  # measured 6e-6 (mode 1, Newmark's step error), < 1e-6 for the others


def test_all_modes_match_full_order(case):
    """All 20 modes of the model: error < TOL_ALL (0.05 %) of the peak, at tip and root.

    What remains is the truncation of FE modes 21..190 (their quasi-static response), measured
    1.5e-4 at the tip and 3.1e-5 at the root.
    """
    err = _errors(case, _rom(case, N_MODES_ALL))
    assert err.max() < TOL_ALL, err


def test_paper_two_modes_match_full_order_within_truncation(case):
    """The paper's 2 modes: error < TOL_TWO (1 %) of the peak, at tip and root.

    Truncation: the FE solution is Σ_k φ_k q_k over all 190 modes and the ROM keeps k <= 2. The
    modes k > 2 respond almost quasi-statically (ω_3 / 2π = 92 Hz, far above the 10 Hz wingbeat
    and its first harmonics) with q_k ≈ (dΩ/dt · b_k - Ω_z Ω · a_k) / ω_k², so what is lost is
    a small static correction: 0.46 % of the tip peak and 0.19 % of the root peak here.
    """
    err = _errors(case, _rom(case, 2))
    assert err.max() < TOL_TWO, err
    assert err.max() > TOL_ALL  # truncation is visible: this comparison can tell 2 modes from all


def test_error_decreases_with_more_modes(case):
    """The whole-plate error falls with every added mode; the trailing-edge error from 1 to 2 to 20.

    Field error: the RMS over the last wingbeat of ||u_FE - Φ_n q_n||_M (mass norm, i.e. the
    mass-weighted deflection over the whole plate), relative to that of u_FE. By M-orthogonality
    of the FE modes, ||u_FE - Φ_n q_n||_M² = Σ_{k<=n} δq_k² + Σ_{k>n} q_k², δq_k the ROM's
    modal-coordinate error (measured < 1e-5 relative, see above): adding mode n + 1 lowers it by
    q_{n+1}² - δq_{n+1}² > 0, so it must decrease strictly for every n (measured 0.23 with one
    mode, 1.2e-2 with 2, 1.6e-4 with 20).

    The pointwise trailing-edge error need not be monotone mode by mode: the truncated tail
    Σ_{k>n} φ_k(x_te) q_k has terms of both signs (at the tip 0.46 % with 2 modes, 1.3 % with 4,
    0.06 % with 8, 0.11 % with 12, 0.015 % with 20). For it we check the cases the ROM is run
    with: 1, 2 and all 20 modes, each at least 3x better than the previous (measured tip 29 %,
    0.46 %, 0.015 %; root 57 %, 0.19 %, 0.003 %).
    """
    T, M = case["T"], case["ops"].mass
    u_fe = (T @ case["U_fe"].T).T  # (n_t, n_dofs)

    def m_norm(e):  # RMS over the last wingbeat of the mass norm of e(t) (n_t, n_dofs)
        return np.sqrt(np.einsum("ti,ti->t", e, (M @ e.T).T).mean())

    reference = m_norm(u_fe)
    field_err, te_err = [], {}
    for n in range(1, N_MODES_ALL + 1):
        res = _rom(case, n)
        field_err.append(m_norm(u_fe - res.q @ case["model"].dofs[:, :n].T) / reference)
        if n in (1, 2, N_MODES_ALL):
            te_err[n] = _errors(case, res)
    field_err = np.array(field_err)
    assert np.all(np.diff(field_err) < 0), field_err
    assert field_err[-1] < TOL_ALL
    te = np.array(list(te_err.values()))  # (3, 2): 1, 2, 20 modes x root, tip
    assert np.all(te[1:] < te[:-1] / 3), te_err
