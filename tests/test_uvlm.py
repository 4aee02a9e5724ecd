"""Quasi-3D UVLM flight: against DBET and the 2D solver, convergence, energy, bad input, divergence."""

import numpy as np
import pytest

from flapwing import modal
from flapwing.rom.blade_element import DBETParameters
from flapwing.rom.flight import DivergenceError, FlightSettings, fly
from flapwing.rom.kinematics import Harmonic, Kinematics
from flapwing.rom.uvlm import uvlm_geometry
from flapwing.rom.uvlm2d import UVLMParameters, simulate_plate

MESH = modal.structured_rectangle(0.05, 0.02, 3, 6)
PAPER = Kinematics.harmonic()
SMALL = UVLMParameters(n_blades=6, n_panels=10, n_wake=50)


def material(E, rho=235.5):
    return modal.PlateMaterial(E, rho, 0.17e-3)


@pytest.fixture(scope="module")
def rigid():
    return modal.plate_modes(MESH, material(7.3e13), 2)


@pytest.fixture(scope="module")
def flexible():
    return modal.plate_modes(MESH, material(7.3e7), 2)


def test_rigid_wing_uvlm_and_dbet_are_the_same_order(rigid):
    """VALIDATION.md explains the differences (wake, added mass, no C_D0 skin friction in UVLM)."""
    ru = fly(rigid, PAPER, UVLMParameters(n_blades=10), settings=FlightSettings(wingbeats=3))
    rd = fly(rigid, PAPER, DBETParameters())
    u, d = ru.summary(), rd.summary()
    assert 0.7 < u["peak_wing_force_n"][2] / d["peak_wing_force_n"][2] < 1.4
    assert 0.7 < u["mean_lift_n"] / d["mean_lift_n"] < 1.4
    assert 0.7 < u["mean_power_w"] / d["mean_power_w"] < 1.4
    # the air only takes energy from a rigid wing flapping in still air: the aerodynamic moment
    # opposes the rotation on average, and its power is most of the total (Eq. 28)
    for r in (ru, rd):
        aero_power = -np.mean(np.einsum("ti,ti->t", r.moment_aero, r.omega_wing))
        assert 0.5 * r.summary()["mean_power_w"] < aero_power <= 1.0001 * r.summary()["mean_power_w"]


def test_one_blade_in_pure_pitch_is_the_2d_solver():
    """The coupling path: one blade of a rigid wing pitching about its leading edge (Ω = β̇ e_y)
    equals simulate_plate for the same section motion in still air."""
    span, chord = 0.05, 0.02
    mesh = modal.structured_rectangle(span, chord, 2, 4)
    m = modal.plate_modes(mesh, material(7.3e13), 2)
    f, amp = 10.0, np.deg2rad(5.0)
    k = Kinematics(Harmonic(0.0, f), Harmonic(amp, f), Harmonic(0.0, f))
    p = UVLMParameters(n_blades=1, n_panels=10, n_wake=60, air_density=1.2)
    r = fly(m, k, p, settings=FlightSettings(steps_per_wingbeat=120, wingbeats=1))
    # the same section in 2D: pure rotation about the leading edge (pivot 0) in still air;
    # the wing's pitch β about +y turns the trailing edge towards -z, i.e. nose-up in 2D terms
    dt = 1.0 / f / 120
    h = simulate_plate(chord, dt, 120, 0.0, pitch=lambda t: (amp * np.sin(2 * np.pi * f * t),
                                                             amp * 2 * np.pi * f * np.cos(2 * np.pi * f * t)),
                       pivot=0.0, params=p)
    # agreement to 1e-5 of the peak: the 10⁶ times stiffer wing still deflects by ~1e-9 m
    assert r.force_wing[:, 2] == pytest.approx(h.normal_force * span, abs=1e-5 * span * np.abs(h.normal_force).max())


def test_joint_refinement_converges(flexible):
    """Panels and steps refined together (Katz & Plotkin: wake spacing ~ panel length): the tip
    deflection and mean lift settle; the successive changes shrink."""
    res = []
    for npan, steps in ((5, 50), (10, 100), (20, 200)):
        p = UVLMParameters(n_blades=6, n_panels=npan, n_wake=steps // 2)
        res.append(fly(flexible, PAPER, p, settings=FlightSettings(steps_per_wingbeat=steps, wingbeats=4)).summary())
    tip = np.array([r["tip_te_peak_deflection_m"] for r in res])
    lift = np.array([r["mean_lift_n"] for r in res])
    assert abs(tip[2] - tip[1]) < 0.6 * abs(tip[1] - tip[0])
    assert abs(lift[2] - lift[1]) < 0.6 * abs(lift[1] - lift[0])
    assert abs(tip[2] / tip[1] - 1) < 0.03 and abs(lift[2] / lift[1] - 1) < 0.03


def test_energy_balance_with_uvlm(flexible):
    """⟨M_total·Ω⟩ = ⟨Σ 2ζωq̇²⟩ - ⟨aerodynamic power on the wing⟩, the aerodynamic part computed from
    Q and the moment: P_aero = M_aero·Ω + Q·q̇. The air takes energy from a flapping wing."""
    r = fly(flexible, PAPER, SMALL, settings=FlightSettings(tolerance=1e-7))
    damping = np.mean(np.sum(2 * 0.05 * flexible.omega[:2] * r.dq**2, axis=1))
    from flapwing.rom.structure import ModalStructure, modal_acceleration

    s = ModalStructure.from_model(flexible, 2, 0.05)
    kin = PAPER.evaluate(r.time)
    Q = r.ddq - modal_acceleration(s, kin.angular_velocity, kin.angular_acceleration, r.q, r.dq)
    air = np.mean(np.einsum("ti,ti->t", r.moment_aero, r.omega_wing) + np.sum(Q * r.dq, axis=1))
    assert air < 0
    assert np.mean(r.power) == pytest.approx(damping - air, rel=2e-2)


def test_geometry_follows_the_planform():
    p = np.array([[0, 0], [0.02, 0], [0.01, 0.05], [0, 0.05]], float)
    mesh = modal.planar_mesh(p, np.array([[0, 1, 2], [0, 2, 3]]), np.array([[0, 3]]))
    m = modal.plate_modes(mesh, material(7.3e7), 2)
    g = uvlm_geometry(m, UVLMParameters(n_blades=5, n_panels=4), 2)
    assert g.chord == pytest.approx(0.02 - 0.01 * g.y / 0.05)
    assert g.x_nodes[:, -1] == pytest.approx(g.x_le + g.chord)
    assert np.abs(g.phi_nodes[:, 0]).max() < 1e-9 * np.abs(g.phi_nodes).max()  # clamped leading edge


@pytest.mark.parametrize("kwargs, match", [
    ({"n_panels": 0}, "n_panels must be a positive integer"),
    ({"n_blades": 0}, "n_blades must be a positive integer"),
    ({"n_wake": 0}, "n_wake must be a positive integer"),
    ({"cutoff": 0.0}, "cutoff must be a positive"),
    ({"cutoff": -0.1}, "cutoff must be a positive"),
])
def test_bad_uvlm_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        UVLMParameters(**kwargs)


def test_too_large_a_time_step_is_refused(flexible):
    """The air's travel per step over a chord is 2π Φ y / (c n) for a roll of amplitude Φ, whatever
    the frequency: a 3 rad pure roll at the minimum 24 steps moves 1.8 chords at the tip blade."""
    wide = Kinematics(Harmonic(3.0, 10.0), Harmonic(0.0, 10.0), Harmonic(0.0, 10.0))
    with pytest.raises(ValueError, match="time step is too large.*cross the plate"):
        fly(flexible, wide, SMALL, settings=FlightSettings(steps_per_wingbeat=24, wingbeats=1))


def test_diverging_uvlm_run_says_when_and_where():
    soft = modal.plate_modes(MESH, material(5e5), 2)
    with pytest.raises(DivergenceError, match=r"diverged at t = .* s \(wingbeat \d+\), mode \d"):
        fly(soft, PAPER, SMALL)


def test_implicit_added_mass_keeps_a_light_wing_stable():
    """A wing of 1/10 the paper's mass with the same f₁ (added-mass ratio about 4): plain explicit
    staggering diverges within a few steps; with the implicit added mass the run reaches a periodic
    state, and the added-mass matrix is symmetric positive definite and proportional to the air
    density."""
    from dataclasses import replace

    light = modal.plate_modes(MESH, material(7.3e6, 23.55), 2)
    with pytest.raises(DivergenceError, match="wingbeat 1"):
        fly(light, PAPER, replace(SMALL, implicit_added_mass=False))
    r = fly(light, PAPER, SMALL, settings=FlightSettings(tolerance=1e-5))
    assert r.converged and np.isfinite(r.q).all()
    from flapwing.rom.uvlm import added_mass

    g = uvlm_geometry(light, SMALL, 2)
    ma = added_mass(g.x_nodes, g.phi_nodes, g.phi_vortex, g.width, 1.18, 0.25)
    assert np.allclose(ma, ma.T, rtol=1e-3, atol=1e-6 * np.abs(ma).max())
    assert np.all(np.linalg.eigvalsh(0.5 * (ma + ma.T)) > 0)
    assert added_mass(g.x_nodes, g.phi_nodes, g.phi_vortex, g.width, 2.36, 0.25) == pytest.approx(2 * ma)


def test_added_mass_is_the_linearised_lattice_step(flexible):
    """M_a against a finite-difference linearisation of the lattice itself: the first step from rest
    (Ω = 0, q = 0) with a modal velocity q̇ = ε e_m gives, through the unsteady Bernoulli term,
    Q = -M_a e_m ε / dt (the backward difference's first step is Γ / dt), to O(ε²): the quasi-steady
    term and the shed vortex's offset are second order at rest. At rest the shed vortex leaves at
    the trailing edge, so the comparison is with added_mass(shed_fraction -> 0)."""
    from flapwing.rom import uvlm
    from flapwing.rom.integrator import flight_setup

    params = UVLMParameters(n_blades=5, n_panels=12, n_wake=10)
    setup = flight_setup(flexible, PAPER, 2, 0.05, FlightSettings(wingbeats=1), 200)
    g = uvlm_geometry(flexible, params, 2)
    ma = uvlm.added_mass(g.x_nodes, g.phi_nodes, g.phi_vortex, g.width, params.air_density, 1e-9)
    eps, fd = 1e-7, np.zeros((2, 2))
    for m in range(2):
        prep = uvlm.prepare(flexible, params, setup)
        dq = np.zeros(2)
        dq[m] = eps
        Q, total = np.zeros(2), np.zeros(6)
        uvlm.strip_step(prep.kernel, prep.state, np.zeros(2), dq, np.zeros(3), 0, Q, total)
        fd[:, m] = -Q * setup.dt / eps
    assert fd == pytest.approx(ma, rel=1e-5, abs=1e-5 * np.abs(ma).max())
    # and the shed vortex's position matters at the level the flight uses (a quarter panel)
    ma_flight = uvlm.added_mass(g.x_nodes, g.phi_nodes, g.phi_vortex, g.width, params.air_density, 0.25)
    assert not np.allclose(ma_flight, ma, rtol=1e-3)
