"""Flying the wing: convergence, energy, superharmonic resonance, divergence, the paper's ranges."""

import numpy as np
import pytest

from flapwing import meshes
from flapwing import modal
from flapwing.rom.blade_element import DBETParameters
from flapwing.rom.flight import DivergenceError, FlightSettings, fly
from flapwing.rom.kinematics import Kinematics

MESH = modal.structured_rectangle(0.05, 0.02, 3, 6)
PAPER = Kinematics.harmonic()


def material(E):
    return modal.PlateMaterial(E, 235.5, 0.17e-3)


@pytest.fixture(scope="module")
def flexible():
    return modal.plate_modes(MESH, material(7.3e7), 2)


@pytest.fixture(scope="module")
def paper_wings():
    """The paper's three wings on the shipped default mesh, flown with DBET to steady state."""
    mesh = modal.read_mesh(meshes.path())
    out = {}
    for name, E in (("flexible", 7.3e7), ("medium", 1.365e8), ("stiff", 2.4e8)):
        out[name] = fly(modal.plate_modes(mesh, material(E), 2), PAPER)
    return out


def test_time_step_convergence_is_fourth_order(flexible):
    """(g) RK4: the trailing-edge tip history converges as h⁴ (h the sub-step)."""
    s = lambda n: FlightSettings(steps_per_wingbeat=n, wingbeats=4)  # noqa: E731
    ref = fly(flexible, PAPER, settings=s(1600))
    hs, errs = [], []
    for n in (100, 200, 400, 800):
        r = fly(flexible, PAPER, settings=s(n))
        err = np.abs(r.deflection_te_tip - ref.deflection_te_tip[:: 1600 // n]).max()
        hs.append(1.0 / (n * r.info["substeps"]))
        errs.append(err / np.abs(ref.deflection_te_tip).max())
    order = np.polyfit(np.log(hs[1:]), np.log(errs[1:]), 1)[0]
    assert 3.5 < order < 4.6, (hs, errs)
    assert errs[0] < 1e-5  # the default 100 steps per wingbeat: 1e-5 of the peak


def test_rigid_wing_in_vacuum_does_no_net_work():
    """(d) rigid wing, vacuum: M_0 · Ω = d/dt(½ Ωᵀ I_0 Ω), whose mean over a period is zero."""
    stiff = modal.plate_modes(MESH, material(7.3e13), 2)
    r = fly(stiff, PAPER, None, settings=FlightSettings(wingbeats=2))
    instantaneous = np.abs(r.power).max()
    assert abs(np.mean(r.power)) < 1e-10 * instantaneous
    omega = r.omega_wing
    kinetic_rate = np.einsum("ti,ij,tj->t", omega, stiff.inertia, PAPER.evaluate(r.time).angular_acceleration)
    assert r.power == pytest.approx(kinetic_rate, rel=1e-5, abs=1e-6 * instantaneous)


def test_energy_balance_of_the_flexible_wing(flexible):
    """Work-energy over one steady period: ⟨M_total · Ω⟩ = ⟨Σ 2 ζ_k ω_k q̇_k²⟩ - ⟨Σ F · V_qc⟩,
    the actuator's power feeds structural damping and the air (F·V at the force's point)."""
    r = fly(flexible, PAPER, settings=FlightSettings(tolerance=1e-9, steps_per_wingbeat=200))
    zeta_omega = 0.05 * flexible.omega[:2]
    damping = np.mean(np.sum(2 * zeta_omega * r.dq**2, axis=1))
    from flapwing.rom.blade_element import blade_geometry
    from flapwing.rom.blade_element import dbet_forces

    geom = blade_geometry(flexible, 10, 2)
    F = dbet_forces(geom, DBETParameters(), r.omega_wing, r.q, r.dq)
    R = np.stack(np.broadcast_arrays(geom.x_qc[None], geom.y[None], r.q @ geom.phi_qc.T), axis=-1)
    V = np.cross(r.omega_wing[:, None, :], R)
    V[..., 2] += r.dq @ geom.phi_qc.T
    air = np.mean(np.einsum("tbi,tbi->t", F, V))
    assert air < 0
    assert np.mean(r.power) == pytest.approx(damping - air, rel=1e-5)


def test_superharmonic_resonance_at_one_third_of_f1(flexible):
    """(h) vacuum: flapping at f₁/3 puts the 3f harmonic of the forcing on the first mode's resonance.
    The response has odd harmonics only (the kinematics are half-wave symmetric)."""
    f1 = flexible.frequencies_hz[0]

    def harmonics(f):
        r = fly(flexible, Kinematics.harmonic(frequency=f), None, settings=FlightSettings(steps_per_wingbeat=120))
        c = np.abs(np.fft.rfft(r.q[:, 0])) / len(r.q)
        return c[1:5]

    on = harmonics(f1 / 3)
    off = [harmonics(f1 / 3.6), harmonics(f1 / 2.6)]
    assert on[1] < 1e-6 * on[0] and on[3] < 1e-6 * on[0]
    assert all(on[2] / on[0] > 1.8 * h[2] / h[0] for h in off)
    assert on[2] > 0.4 * on[0]


def test_soft_wing_diverges_with_a_clear_error():
    """A wing with f₁ ≈ 3 Hz flapped at 10 Hz: the centrifugal softening ω₁² - (Ω_x² + Ω_y²) < 0."""
    soft = modal.plate_modes(MESH, material(5e5), 2)
    with pytest.raises(DivergenceError, match=r"diverged at t = .* s \(wingbeat \d+\), mode \d: .*centrifugal softening"):
        fly(soft, PAPER, None)


def test_flexible_wing_deflection_in_the_papers_range(paper_wings):
    """NOTES.md: the flexible wing's trailing-edge tip deflects about 5-5.5 mm (HiFi; DBET similar),
    the root 3.5-4 mm at most; tip above root; stiffer wings deflect less. We accept 4-6.5 mm
    at the tip (DBET's spread around HiFi in the paper's Fig. 7)."""
    s = {k: r.summary() for k, r in paper_wings.items()}
    tip = s["flexible"]["tip_te_peak_deflection_m"]
    assert 4.0e-3 < tip < 6.5e-3
    for k in s:
        assert s[k]["tip_te_peak_deflection_m"] > s[k]["root_te_peak_deflection_m"]
    assert s["flexible"]["root_te_peak_deflection_m"] < 4.0e-3
    d = [s[k]["tip_te_peak_deflection_m"] for k in ("flexible", "medium", "stiff")]
    assert d[0] > d[1] > d[2]
    for k in s:
        assert s[k]["converged"] and s[k]["final_change"] < 1e-6


def test_steady_state_convergence_is_reported(flexible):
    r = fly(flexible, PAPER, settings=FlightSettings(tolerance=1e-8))
    assert r.converged and r.convergence[-1] < 1e-8 and r.wingbeats_run == len(r.convergence)
    assert r.convergence[0] == 1.0 and np.all(np.diff(np.log(r.convergence[1:])) < 0.5)
    fixed = fly(flexible, PAPER, settings=FlightSettings(wingbeats=3))
    assert fixed.wingbeats_run == 3


def test_history_file_reads_in_one_line(flexible, tmp_path):
    r = fly(flexible, PAPER, settings=FlightSettings(wingbeats=2))
    path = r.save_history(tmp_path / "h.csv")
    data = np.genfromtxt(path, delimiter=",", names=True)
    assert data.shape == (100,) and data["w_te_tip"] == pytest.approx(r.deflection_te_tip, rel=1e-9)
    assert data["t_over_T"][0] == 0 and data["power"] == pytest.approx(r.power, rel=1e-9)


@pytest.mark.parametrize("kwargs, match", [
    ({"steps_per_wingbeat": 0}, "steps_per_wingbeat must be a positive integer"),
    ({"wingbeats": 0}, "wingbeats must be a positive integer"),
    ({"tolerance": 0.0}, "tolerance must be positive"),
])
def test_bad_settings(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FlightSettings(**kwargs)


def test_bad_fly_arguments(flexible):
    with pytest.raises(TypeError, match="kinematics must be"):
        fly(flexible, "paper")
    with pytest.raises(ValueError, match="damping ratios must be >= 0"):
        fly(flexible, PAPER, damping=-0.01)
    with pytest.raises(ValueError, match=r"n_modes must be in \[1, 2\]"):
        fly(flexible, PAPER, n_modes=3)
