"""Eq. 9 and Eqs. 14-15 against direct integration of the rotating-frame mechanics over the mesh."""

import numpy as np
import pytest

from flapwing import modal
from quadrature import duffy_rule
from flapwing.rom.structure import ModalStructure, angular_momentum, inertial_moment, mean_power, modal_acceleration

MAT = modal.PlateMaterial(7.3e7, 235.5, 0.17e-3)
RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def wing():
    model = modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 3, 7), MAT, 3)
    pts, w = duffy_rule(model.mesh.points, model.mesh.triangles)
    phi = model.evaluate(pts).phi
    dm = w * MAT.density * MAT.thickness  # (q,) [kg]
    return model, ModalStructure.from_model(model, None, 0.0), pts, phi, dm


def _fields(pts, phi, q, dq, ddq):
    """R, the relative velocity and acceleration W e_z of every quadrature point: (q, 3) each."""
    R = np.column_stack([pts, phi @ q])
    v = np.column_stack([np.zeros((len(pts), 2)), phi @ dq])
    a = np.column_stack([np.zeros((len(pts), 2)), phi @ ddq])
    return R, v, a


def test_eq9_forcing_is_the_dalembert_projection(wing):
    """∫ φ_k (-[dΩ/dt × R]_z - [Ω × (Ω × R)]_z) dm = dΩ/dt·b_k - Ω_z Ω·a_k + (Ω_x² + Ω_y²) q_k."""
    model, s, pts, phi, dm = wing
    for _ in range(3):
        om, dom, q = RNG.normal(size=3) * 50, RNG.normal(size=3) * 3e3, RNG.normal(size=s.n_modes) * 1e-3
        R, _, _ = _fields(pts, phi, q, 0 * q, 0 * q)
        inertial_z = np.cross(dom, R)[:, 2] + np.cross(om, np.cross(om, R))[:, 2]
        direct = -(phi * dm[:, None]).T @ inertial_z
        # Eq. 9 with no damping, no aerodynamics: q̈ + ω² q = (the projection above)
        eq9 = modal_acceleration(s, om[None], dom[None], q[None], 0 * q[None])[0] + s.omega**2 * q
        assert eq9 == pytest.approx(direct, rel=1e-8, abs=1e-10 * np.abs(direct).max())


def test_angular_momentum_and_inertial_moment_match_direct_integration(wing):
    """H_0 = ∫ R × dR/dt dm (Eq. 13-14) and M_0 = ∫ R × d²R/dt² dm (Eq. 15), with
    dR/dt = Ω × R + Ẇ e_z and d²R/dt² = Ẅ e_z + 2 Ω × Ẇ e_z + dΩ/dt × R + Ω × (Ω × R)."""
    model, s, pts, phi, dm = wing
    for _ in range(4):
        om, dom = RNG.normal(size=3) * 50, RNG.normal(size=3) * 3e3
        q, dq, ddq = (RNG.normal(size=s.n_modes) * sc for sc in (1e-3, 0.3, 1e2))
        R, v, a = _fields(pts, phi, q, dq, ddq)
        vel = np.cross(om, R) + v
        acc = a + 2 * np.cross(om, v) + np.cross(dom, R) + np.cross(om, np.cross(om, R))
        H_direct = (np.cross(R, vel) * dm[:, None]).sum(axis=0)
        M_direct = (np.cross(R, acc) * dm[:, None]).sum(axis=0)
        H = angular_momentum(s, om[None], q[None], dq[None])[0]
        M = inertial_moment(s, om[None], dom[None], q[None], dq[None], ddq[None])[0]
        assert H == pytest.approx(H_direct, rel=1e-8, abs=1e-9 * np.abs(H_direct).max())
        assert M == pytest.approx(M_direct, rel=1e-8, abs=1e-9 * np.abs(M_direct).max())


def test_inertial_moment_is_the_time_derivative_of_h(wing):
    """dH_0/dt in the rotating frame by central differences along a smooth trajectory."""
    _, s, _, _, _ = wing
    t = np.array([0.013])
    f = 2 * np.pi * np.array([[7.0, 11.0, 5.0]])

    def traj(t, d=0):
        om = 40 * np.sin(f * t[:, None] + d * np.pi / 2) * f**d
        return om.reshape(-1, 3)

    def modes(t, d=0):
        w = 2 * np.pi * np.array([13.0, 17.0, 19.0])
        return 1e-3 * w**d * np.sin(w * t[:, None] + d * np.pi / 2)

    h = 1e-7
    dH = (angular_momentum(s, traj(t + h), modes(t + h), modes(t + h, 1))
          - angular_momentum(s, traj(t - h), modes(t - h), modes(t - h, 1))) / (2 * h)
    H = angular_momentum(s, traj(t), modes(t), modes(t, 1))
    M = inertial_moment(s, traj(t), traj(t, 1), modes(t), modes(t, 1), modes(t, 2))
    assert M == pytest.approx(np.cross(traj(t), H) + dH, rel=1e-6)


def test_mean_power_of_a_uniform_sample():
    t = np.arange(100) / 100
    m = np.column_stack([np.sin(2 * np.pi * t), 1 + 0 * t, 0 * t])
    assert mean_power(m, np.column_stack([np.sin(2 * np.pi * t), 2 + 0 * t, 0 * t])) == pytest.approx(2.5)


def test_structure_input_checks(wing):
    model = wing[0]
    with pytest.raises(ValueError, match="damping ratios must be >= 0"):
        ModalStructure.from_model(model, 2, -0.1)
    with pytest.raises(ValueError, match=r"n_modes must be in \[1, 3\]"):
        ModalStructure.from_model(model, 5)
    with pytest.raises(ValueError, match="natural frequencies must be positive"):
        ModalStructure(np.array([0.0]), 0.0, np.zeros((1, 3)), np.zeros((1, 3)), np.eye(3), 1.0)
