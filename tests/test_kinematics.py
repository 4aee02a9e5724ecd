"""Flapping kinematics: Eq. 1 against the rotation matrices, analytic derivatives, signals."""

import numpy as np
import pytest

from flapwing.rom.kinematics import Fourier, Harmonic, Kinematics, Sampled, rotation_matrix

GENERAL = Kinematics(Harmonic(1.0, 7.0, 0.3, 0.1), Harmonic(0.6, 7.0, 1.2, -0.2), Harmonic(0.4, 7.0, -0.5, 0.3))
T = np.linspace(0.0, 1 / 7.0, 23)


def vee(S):
    return np.stack([S[..., 2, 1], S[..., 0, 2], S[..., 1, 0]], axis=-1)


def test_angular_velocity_is_eq1_of_the_rotation():
    """Ω (wing frame) = vee(Rᵀ dR/dt) for R = Rx(α) Ry(β) Rz(γ)."""
    h = 1e-6
    R = GENERAL.rotation(T)
    dR = (GENERAL.rotation(T + h) - GENERAL.rotation(T - h)) / (2 * h)
    omega = vee(np.transpose(R, (0, 2, 1)) @ dR)
    assert GENERAL.evaluate(T).angular_velocity == pytest.approx(omega, rel=1e-6, abs=1e-6)


def test_angular_acceleration_is_the_exact_derivative():
    h = 1e-6
    fd = (GENERAL.evaluate(T + h).angular_velocity - GENERAL.evaluate(T - h).angular_velocity) / (2 * h)
    assert GENERAL.evaluate(T).angular_acceleration == pytest.approx(fd, rel=1e-6, abs=1e-4)


def test_rotation_is_proper_orthogonal_and_ordered():
    R = GENERAL.rotation(T)
    assert np.allclose(R @ np.transpose(R, (0, 2, 1)), np.eye(3), atol=1e-14)
    assert np.allclose(np.linalg.det(R), 1.0)
    # pure roll rotates about +X: the span (wing y) goes towards +Z for positive roll
    Rx = rotation_matrix(np.array([0.3]), np.array([0.0]), np.array([0.0]))[0]
    assert Rx @ [0, 1, 0] == pytest.approx([0, np.cos(0.3), np.sin(0.3)])


def test_paper_kinematics_table_I():
    k = Kinematics.harmonic()
    assert k.frequency == 10.0 and k.period == pytest.approx(0.1)
    mid, reversal = k.evaluate([0.0, 0.025]).angles
    assert mid == pytest.approx([0.0, np.deg2rad(45), 0.0], abs=1e-12)  # mid-stroke: β = 45°
    assert reversal == pytest.approx([np.deg2rad(60), 0.0, 0.0], abs=1e-12)  # reversal: face-on


def test_paper_kinematics_leading_edge_first_in_both_half_strokes():
    """NOTES.md (f): the velocity of every wing point, Ω × r, has V_x = -Ω_z y < 0 (towards the
    leading edge at x = 0) except at the two stroke reversals, on the downstroke and upstroke."""
    k = Kinematics.harmonic()
    t = np.linspace(0, k.period, 2001)
    omega = k.evaluate(t).angular_velocity
    r = np.array([[0.01, y, 0.0] for y in np.linspace(0.001, 0.05, 7)])
    vx = np.cross(omega[:, None, :], r[None, :, :])[..., 0]  # (n_t, n_points)
    roll_rate = k.evaluate(t).angular_velocity[:, 0]
    away = np.abs(np.mod(t / k.period, 0.5) - 0.25) > 0.01  # exclude the reversals
    for stroke in (roll_rate > 0, roll_rate < 0):
        assert np.all(vx[stroke & away] < 0)


def test_fourier_and_sampled_reproduce_a_harmonic():
    h = Harmonic(0.8, 5.0, 0.4, 0.1)
    f = Fourier(5.0, cos=[0.8 * np.sin(0.4)], sin=[0.8 * np.cos(0.4)], offset=0.1)
    t = np.linspace(0, 0.4, 37)
    for a, b in zip(h.evaluate(t), f.evaluate(t)):
        assert a == pytest.approx(b, rel=1e-12, abs=1e-12)
    ts = np.linspace(0, 0.2, 400, endpoint=False)
    s = Sampled(ts, h.evaluate(ts)[0])
    assert s.frequency == pytest.approx(5.0)
    for a, b, tol in zip(h.evaluate(t), s.evaluate(t), (1e-8, 1e-5, 1e-2)):
        assert a == pytest.approx(b, rel=tol, abs=tol * np.abs(a).max())


def test_bad_kinematics():
    with pytest.raises(ValueError, match="share one flapping frequency"):
        Kinematics(Harmonic(1.0, 10.0), Harmonic(1.0, 12.0), Harmonic(0.0, 10.0))
    with pytest.raises(ValueError, match="amplitude must be finite"):
        Harmonic(float("nan"), 10.0)
    with pytest.raises(ValueError, match="frequency must be positive"):
        Harmonic(1.0, 0.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        Sampled([0, 2, 1, 3], [0, 0, 0, 0])
    with pytest.raises(ValueError, match="finite"):
        Fourier(10.0, cos=[np.inf])
