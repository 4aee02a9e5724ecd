"""3D ring-vortex UVLM (rom/uvlm3d/): against independent solutions, Kelvin, added mass, bad input."""

import numpy as np
import pytest

from flapwing import meshes, modal
from flapwing.rom import uvlm3d
from flapwing.rom.config import FlightConfig
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.uvlm3d import UVLM3DParameters, planform_lattice, simulate_wing

MESH = modal.structured_rectangle(0.05, 0.02, 3, 6)
PAPER = Kinematics.harmonic()


def rectangle(aspect_ratio, nc, ns, chord=1.0):
    y = np.linspace(0.0, aspect_ratio * chord, ns + 1)
    return planform_lattice(y, np.zeros(ns + 1), np.full(ns + 1, chord), nc)


def steady(aspect_ratio, nc, ns, alpha=np.radians(5.0), steps=None):
    """Impulsively started flat rectangle, U = c = rho = 1, prescribed wake, run to steady state:
    (C_L, C_Di, C_Y) in wind axes."""
    lat = rectangle(aspect_ratio, nc, ns)
    # a small core: the prescribed wake's trailing legs leave along the wing's side edges, where the
    # free wake's default core (0.2 chords) would smear the tip loading
    p = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, free_wake=False, air_density=1.0, core_radius=0.05)
    steps = steps or 30 * nc  # 30 chords of wake
    h = simulate_wing(lat, 1.0 / nc, steps, freestream=(np.cos(alpha), 0.0, np.sin(alpha)), params=p)
    f = h.force[-1]
    q = 0.5 * aspect_ratio
    lift = f[2] * np.cos(alpha) - f[0] * np.sin(alpha)
    drag = f[0] * np.cos(alpha) + f[2] * np.sin(alpha)
    return lift / q, drag / q, f[1] / q


def horseshoe_vlm(aspect_ratio, nc, ns, alpha):
    """An independent steady vortex-lattice solution (horseshoes along +x, plain numpy, written for
    this test): C_L of the same lattice. Katz & Plotkin Sec. 12.3."""
    x = np.linspace(0.0, 1.0, nc + 1)
    y = np.linspace(0.0, aspect_ratio, ns + 1)
    xb = x[:-1] + 0.25 * np.diff(x)
    cp = np.array([[x[i] + 0.75 * (x[i + 1] - x[i]), 0.5 * (y[j] + y[j + 1]), 0.0]
                   for i in range(nc) for j in range(ns)])

    def segment(a, b):
        r1, r2, r0 = cp - a, cp - b, b - a
        c = np.cross(r1, r2)
        d = r1 @ r0 / np.linalg.norm(r1, axis=1) - r2 @ r0 / np.linalg.norm(r2, axis=1)
        return c * (d / (c * c).sum(1) / (4 * np.pi))[:, None]

    far = 1e5
    a = np.zeros((nc * ns, nc * ns))
    for i in range(nc):
        for j in range(ns):
            p = [np.array(v, float) for v in ([far, y[j], 0], [xb[i], y[j], 0], [xb[i], y[j + 1], 0],
                                              [far, y[j + 1], 0])]
            a[:, i * ns + j] = (segment(p[0], p[1]) + segment(p[1], p[2]) + segment(p[2], p[3]))[:, 2]
    g = np.linalg.solve(a, -np.full(nc * ns, np.sin(alpha)))
    return (g.reshape(nc, ns).sum(0) * np.diff(y)).sum() * np.cos(alpha) / (0.5 * aspect_ratio)


@pytest.mark.parametrize("aspect_ratio, ns", [(1.0, 6), (4.0, 16)])
def test_steady_lift_matches_an_independent_horseshoe_lattice(aspect_ratio, ns):
    """The impulsively started ring lattice at steady state against a steady horseshoe VLM on the
    same panels: within 1 % (they differ by the wake's direction: along U here, along x there)."""
    alpha = np.radians(5.0)
    cl, _, cy = steady(aspect_ratio, 4, ns, alpha)
    assert cl == pytest.approx(horseshoe_vlm(aspect_ratio, 4, ns, alpha), rel=1e-2)
    assert abs(cy) < 1e-6 * cl  # a symmetric steady wing has no side force


def test_high_aspect_ratio_lift_slope_tends_to_two_pi():
    """AR 20: C_Lα within 4 % of Helmbold's 2πA/(2 + sqrt(A² + 4)) = 5.69 (Helmbold 1942, the
    lifting-surface fit for unswept wings; a VLM of a rectangle sits a few % below it), and
    C_Lα (1 + 2/AR) (the lifting-line correction removed) within 5 % of 2π."""
    alpha = np.radians(5.0)
    cl, cd, _ = steady(20.0, 2, 40, alpha, steps=60)
    slope = cl / alpha
    assert slope == pytest.approx(2 * np.pi * 20 / (2 + np.sqrt(404)), rel=4e-2)
    assert slope * (1 + 2 / 20) == pytest.approx(2 * np.pi, rel=5e-2)
    assert slope == pytest.approx(5.4778, rel=1e-3)  # regression pin (2 x 40 panels, 60 steps)


def trefftz_drag(lattice, gamma_te, q):
    """Far-field (Trefftz-plane) induced drag coefficient of a span loading Γ(y) (ns,) [m²/s], the
    trailing-edge ring strengths (U = ρ = 1): trailing vortices of strength -ΔΓ at the stations,
    lifting-line downwash w = -Σ ΔΓ_k / (4π (y - y_k)) at the strip midpoints, D = -ρ Σ Γ w Δy."""
    y = lattice.stations
    jump = np.diff(np.concatenate([[0.0], gamma_te, [0.0]]))  # (ns + 1,) jump of Γ at each station
    mid = 0.5 * (y[1:] + y[:-1])
    w = -(jump[None, :] / (4 * np.pi * (mid[:, None] - y[None, :]))).sum(axis=1)
    return -(gamma_te * w * np.diff(y)).sum() / q


@pytest.mark.parametrize("aspect_ratio, ns, slope_pin", [(1.0, 8, 1.6241), (2.0, 12, 2.6343), (4.0, 16, 3.7586),
                                                         (8.0, 24, 4.6881)])
def test_lift_slope_and_induced_drag_of_rectangles(aspect_ratio, ns, slope_pin):
    """Rectangles AR 1-8 (4 chordwise panels, α = 5°, 30 chords of prescribed wake): the lift slope
    within 10 % of Helmbold's 2πA/(2 + sqrt(A² + 4)) (measured +9.5, +1.2, -3.2, -4.4 %: Helmbold is
    itself a fit to lifting-surface theory good to a few %; the lattice's AR-1 slope is high,
    VALIDATION.md); the near-field induced drag (Kutta-Joukowski on the bound segments) equal to the
    far-field Trefftz-plane drag of the same span loading within 1 % (measured <= 0.4 %); the lift
    equal to ρ U ∫Γ dy of that loading within 0.5 %."""
    alpha = np.radians(5.0)
    nc = 4
    lat = rectangle(aspect_ratio, nc, ns)
    p = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, free_wake=False, air_density=1.0, core_radius=0.05)
    h = simulate_wing(lat, 1.0 / nc, 30 * nc, freestream=(np.cos(alpha), 0.0, np.sin(alpha)), params=p)
    f, q = h.force[-1], 0.5 * aspect_ratio
    cl = (f[2] * np.cos(alpha) - f[0] * np.sin(alpha)) / q
    cd = (f[0] * np.cos(alpha) + f[2] * np.sin(alpha)) / q
    gamma_te = h.gamma[-1][nc - 1]
    helmbold = 2 * np.pi * aspect_ratio / (2 + np.sqrt(aspect_ratio**2 + 4))
    assert cl / alpha == pytest.approx(helmbold, rel=0.10)
    assert cd == pytest.approx(trefftz_drag(lat, gamma_te, q), rel=1e-2)
    assert cl == pytest.approx((gamma_te * np.diff(lat.stations)).sum() / q, rel=5e-3)
    assert cl / alpha == pytest.approx(slope_pin, rel=1e-3)  # regression pin


def test_induced_drag_is_near_the_elliptic_value():
    """C_Di against C_L²/(π AR): the Kutta-Joukowski segment forces keep the leading-edge suction, so
    C_Di ≈ C_L²/(π AR e), not C_L tan α (pressure normal to the plate only, 6 times more here).
    Span efficiency e within 0.9-1.1 (a rectangle's e is 0.95-0.99 in lifting-line theory; the
    near-field drag of a coarse lattice scatters by a few % about it, VALIDATION.md)."""
    alpha = np.radians(5.0)
    cl, cd, _ = steady(4.0, 4, 16, alpha)
    e = cl**2 / (np.pi * 4.0 * cd)
    assert 0.9 < e < 1.1
    assert cd < 0.3 * cl * np.tan(alpha)


def wagner(s):
    """Wagner's lift growth function, R. T. Jones's approximation (NACA Rep. 681, 1940); s = 2 U t / c."""
    return 1.0 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)


def test_impulsive_start_follows_katz_and_plotkins_program_16():
    """Katz & Plotkin's own 3D example (Low-Speed Aerodynamics, 2nd ed., Program 16, the unsteady
    rectangular lifting surface, run with its printed inputs: AR 8, α = 5°, 4 x 13 panels per half,
    U dt = c/16, 10 chords; its printed C_L, scripts/validation/kp_impulsive_start.py): ours on the same lattice
    (whole span, prescribed wake) follows its build-up within 1 % from one chord of travel on (measured
    0.52 % at s = 0.94, then 0.33 % at most), and the first step's added-mass spike within 2 %
    (measured -0.85 %). The steps in between (s = 0.12-0.9) are up to 8 % apart: Program 16 sheds at
    0.3 of the step's travel, ours at 0.25, and differentiates the potential at first order."""
    from conftest import load_script  # here: scripts/peers/peer_impulsive_start.py imports this file

    kp = load_script("scripts/validation/kp_impulsive_start.py")
    res = kp.compare(kp.ours(free_wake=False))
    assert abs(res[1][2]) < 0.02
    late = [d for k, (_, _, d) in res.items() if k >= 16]
    assert len(late) == 10 and max(abs(d) for d in late) < 0.01
    assert res[160][0] == pytest.approx(0.4034, rel=0.01)  # C_L after 10 chords, still rising


def test_impulsive_start_mid_span_follows_wagner():
    """AR 40 flat rectangle, α = 2°, step a quarter chord: the mid-span section's normal force per
    unit span against Wagner (2π α φ(s) per unit q c) within 3 % from one chord travelled and 1 %
    from two (measured 2.5 %, 0.6 %; the 3D wake's tip vortices reduce the mid-span load slowly),
    and against the 2D lumped-vortex solver on the same chordwise panels and step within 1 % at
    every step (measured 0.8 %: the same shedding rule, a quarter of the step's travel)."""
    from flapwing.rom.uvlm2d import UVLMParameters, simulate_plate

    alpha, nc, ns, ar, n = np.radians(2.0), 4, 40, 40.0, 60
    lat = rectangle(ar, nc, ns)
    p = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, free_wake=False, air_density=1.0)
    h = simulate_wing(lat, 1.0 / nc, n, freestream=(np.cos(alpha), 0.0, np.sin(alpha)), params=p)
    mid = h.panel[:, :, ns // 2, 2].sum(axis=1) / (ar / ns)
    t = np.arange(n) / nc  # chords travelled
    ratio = mid / (np.pi * np.sin(alpha) * wagner(2 * t))
    assert np.abs(ratio[t >= 1] - 1).max() < 3e-2
    assert np.abs(ratio[t >= 2] - 1).max() < 1e-2
    h2 = simulate_plate(1.0, 1.0 / nc, n, 1.0, direction=alpha,
                        params=UVLMParameters(n_panels=nc, n_wake=n + 1, air_density=1.0), cutoff=1e-3)
    assert mid == pytest.approx(h2.normal_force, rel=1e-2)
    assert ratio[-1] == pytest.approx(0.99377, rel=1e-3)  # regression pin


def test_harmonic_plunge_mid_span_against_theodorsen():
    """AR 40 rectangle plunging harmonically (a uniform free stream with a vertical component
    w0 cos ωt, k = ω b / U = 0.2, step a quarter chord, prescribed wake, 3 periods, the last fitted):
    the mid-span section's lift against Theodorsen, L = 2πρUb C(k) w0 + πρb² iω w0: amplitude
    within 1 % and phase within 0.5° (measured +0.2 %, 0.16° ahead; with half the step +2 %, the 2D
    lumped-vortex solver +1.3 %: the shedding rule's error, VALIDATION.md)."""
    from scipy.special import hankel2

    k, nc, ns, ar, U, b, w0 = 0.2, 4, 20, 40.0, 1.0, 0.5, 0.02
    om = k * U / b
    n_per = round(2 * np.pi / om * nc)
    dt = 2 * np.pi / om / n_per
    n = 3 * n_per
    t = np.arange(n) * dt
    lat = rectangle(ar, nc, ns)
    p = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, free_wake=False, air_density=1.0)
    h = simulate_wing(lat, dt, n, freestream=np.column_stack([np.full(n, U), np.zeros(n), w0 * np.cos(om * t)]),
                      params=p)
    mid = h.panel[-n_per:, :, ns // 2, 2].sum(axis=1) / (ar / ns)
    basis = np.column_stack([np.cos(om * t[-n_per:]), np.sin(om * t[-n_per:])])
    c, s = np.linalg.lstsq(basis, mid, rcond=None)[0]
    got = c - 1j * s
    C = hankel2(1, k) / (hankel2(1, k) + 1j * hankel2(0, k))
    ref = 2 * np.pi * U * b * C * w0 + np.pi * b**2 * 1j * om * w0
    ratio, lead = abs(got) / abs(ref), np.degrees(np.angle(got) - np.angle(ref))
    assert ratio == pytest.approx(1.0, abs=1e-2) and abs(lead) < 0.5
    assert ratio == pytest.approx(1.0021, abs=5e-4)  # regression pin


def test_kelvin_circulation_about_a_section_and_about_section_plus_wake():
    """Stokes on the velocity field itself (Biot-Savart of the segments, numerically integrated):
    ∮ v·dl about the mid-span section of a free-wake flapping-like run equals the section's bound
    circulation (the trailing-edge ring strength), and about the section plus its whole wake is zero
    (Kelvin: nothing is created), at every step checked."""
    nc, ns, ar = 4, 8, 4.0
    lat = rectangle(ar, nc, ns)
    p = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, core_radius=0.05, air_density=1.0)
    n = 12
    t = np.arange(n) * 0.25
    free = np.column_stack([np.ones(n), np.zeros(n), 0.1 * np.sin(t)])  # a heaving free stream
    j = ns // 2
    yj = 0.5 * (lat.stations[j] + lat.stations[j + 1])
    checks = []

    def loop(x0, x1, z0, z1, state, m=1500):
        g, w = np.polynomial.legendre.leggauss(m)
        total = 0.0
        for (a, b) in (((x0, z0), (x1, z0)), ((x1, z0), (x1, z1)), ((x1, z1), (x0, z1)), ((x0, z1), (x0, z0))):
            a, b = np.array(a), np.array(b)
            s = 0.5 * (g + 1)
            pts = a[None] + s[:, None] * (b - a)[None]
            p3 = np.column_stack([pts[:, 0], np.full(m, yj), pts[:, 1]])
            v = uvlm3d.velocity_field(state, p3)
            total += 0.5 * np.sum(w * (v[:, [0, 2]] @ (b - a)))
        return total

    def callback(k, st):
        if k in (3, n - 1):
            bound = st.gamma[1][nc - 1, j]
            # about the section: from the leading edge to halfway to the trailing-edge ring line
            # (x = 1 + 1/32); the loop's orientation x -> z is clockwise seen from +y, i.e. -Γ_y
            around = -loop(-0.5, 1.0 + 0.125 / 4, -0.5, 0.5, st)
            wake_x = st.wake[: st.count[0] + 1, :, 0].max() + 2.0
            everything = -loop(-0.5, wake_x, -2.0, 2.0, st)
            checks.append((bound, around, everything))

    simulate_wing(lat, 0.25, n, freestream=free, params=p, callback=callback)
    for bound, around, everything in checks:
        assert around == pytest.approx(bound, rel=2e-3)
        assert abs(everything) < 2e-3 * abs(bound)


@pytest.fixture(scope="module")
def flexible():
    return modal.plate_modes(MESH, modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)


def _plain_segment_velocity(points, a, b, rc):
    """Velocity (n, 3) at points (n, 3) of one straight segment a -> b at unit strength, Vatistas
    n = 2 core rc [m] (the module docstring's formula), plain numpy: the slow reference."""
    r1, r2, r0 = points - a, points - b, b - a
    c = np.cross(r1, r2)
    d = r1 @ r0 / np.linalg.norm(r1, axis=1) - r2 @ r0 / np.linalg.norm(r2, axis=1)
    c2 = (c * c).sum(1)
    return c * (d / np.sqrt(c2 * c2 + (rc * np.linalg.norm(r0)) ** 4) / (4 * np.pi))[:, None]


def _core_radius(seg, k):
    """The core radius [m] of segment k of a segment array (its row 7 is (r_c |b - a|)⁴)."""
    return seg[7, k] ** 0.25 / np.linalg.norm(seg[3:6, k] - seg[:3, k])


def test_influence_matrix_is_the_normal_velocity_of_whole_unit_rings(flexible):
    """ring_matrix (unique segments, parallel compiled kernel) against a slow reference that walks
    each ring's own four legs with plain numpy, on the deformed lattice of the flexible wing (q ≠ 0,
    so every normal and collocation point is tilted) with the trailing-edge ring line moved aft."""
    nc, ns = 5, 4
    lat = uvlm3d.wing_lattice(flexible, UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns), 2)
    q = np.array([3e-4, -2e-4]) / np.abs(lat.corners[0, :, :, 2:]).max()  # tip deflection of a few mm
    pos, _, col, _, nrm, _ = uvlm3d.deformed_lattice(lat.corners, q, np.zeros(2))
    ring = pos[1].copy()
    ring[nc] += [1.5e-3, 0.0, 0.5e-3]
    rc = uvlm3d.BOUND_CORE * lat.mean_chord
    a = uvlm3d.ring_matrix(col, nrm, ring, rc)
    pts, normals = col.reshape(-1, 3), nrm.reshape(-1, 3)
    ref = np.zeros_like(a)
    for k in range(nc):
        for m in range(ns):
            corners = [ring[k, m], ring[k, m + 1], ring[k + 1, m + 1], ring[k + 1, m]]
            v = sum(_plain_segment_velocity(pts, corners[e], corners[(e + 1) % 4], rc) for e in range(4))
            ref[:, k * ns + m] = (v * normals).sum(1)
    assert a == pytest.approx(ref, rel=1e-10, abs=1e-12 * np.abs(ref).max())
    assert np.abs(np.diag(a)).min() > 0.5 * np.abs(a).max()  # the own ring dominates its collocation point


def test_single_precision_kernel_matches_double_on_a_hover_wake():
    """The wake's velocities (its convection, and on the wing but for its newest line) are summed in
    single precision with reciprocal square roots (``induced_velocity32``). On the wake of the rigid
    paper wing after half a wingbeat of hover (10 x 5 panels) it agrees with the double-precision
    kernel within 1e-5 of the largest velocity at the wake's corners and at points on the wing, and
    with the plain-numpy reference."""
    lat = planform_lattice(np.linspace(0.0, 0.05, 6), np.zeros(6), np.full(6, 0.02), 10)
    p = UVLM3DParameters(chordwise_panels=10, spanwise_panels=5)
    n, dt = 36, PAPER.period / 72
    t = np.arange(n) * dt
    h = simulate_wing(lat, dt, n, rotation=PAPER.rotation(t), omega=PAPER.evaluate(t).angular_velocity, params=p)
    st = h.state
    nw = n - 1
    n_wseg = (nw + 1) * 5 + nw * 6
    seg = np.ascontiguousarray(st.seg[:, 5:n_wseg])  # the wake without its newest line: the wake's core
    rng = np.random.default_rng(3)
    wake_corners = seg[:3].T
    on_wing = np.column_stack([rng.uniform(0, 0.02, 50), rng.uniform(0, 0.05, 50), np.zeros(50)])
    for targets in (np.ascontiguousarray(wake_corners), on_wing):
        v64 = np.zeros_like(targets)
        uvlm3d.induced_velocity(targets, seg, seg.shape[1], v64)
        v32 = np.zeros(targets.shape, np.float32)
        uvlm3d.induced_velocity32(targets.astype(np.float32), seg.astype(np.float32), seg.shape[1], v32)
        assert np.abs(v32 - v64).max() < 1e-5 * np.abs(v64).max()
        assert np.abs(v64).max() > 0.1  # [m/s]: the wake induces a real velocity here
    ref = sum(g * _plain_segment_velocity(on_wing, seg[:3, k], seg[3:6, k], _core_radius(seg, k))
              for k, g in enumerate(seg[6]))
    v64 = np.zeros_like(on_wing)
    uvlm3d.induced_velocity(on_wing, seg, seg.shape[1], v64)
    assert v64 == pytest.approx(ref, rel=1e-9, abs=1e-12 * np.abs(ref).max())


def test_added_mass_is_the_linearised_lattice_step(flexible):
    """M_a against a finite-difference linearisation of the lattice step from rest (Ω = 0, q = 0,
    q̇ = ε e_m): Q = -M_a e_m ε / dt to O(ε²) (the first backward difference is Γ / dt; the
    Kutta-Joukowski term is second order at rest; at rest the trailing-edge ring line is the
    trailing edge, zero offset). M_a is symmetric positive definite, ∝ ρ; the flight's M_a (the
    wingbeat's mean trailing-edge ring offset) is larger."""
    from dataclasses import replace

    from flapwing.rom.integrator import flight_setup

    params = UVLM3DParameters(chordwise_panels=6, spanwise_panels=5, wake_length=4)
    setup = flight_setup(flexible, PAPER, 2, 0.05, FlightSettings(wingbeats=1), 72)
    prep = uvlm3d.prepare(flexible, params, setup)
    lat = uvlm3d.wing_lattice(flexible, params, 2)
    ma = uvlm3d.added_mass(lat.corners, lat.load_phi, float(params.air_density), params.bound_core * lat.mean_chord,
                           np.zeros((6, 3)))
    eps, fd = 1e-7, np.zeros((2, 2))
    for m in range(2):
        prep = uvlm3d.prepare(flexible, params, setup)
        dq = np.zeros(2)
        dq[m] = eps
        Q, total = np.zeros(2), np.zeros(6)
        uvlm3d.lattice_step(prep.kernel, prep.state, np.zeros(2), dq, (0.0, 0.0, 0.0), 0, Q, total)
        fd[:, m] = -Q * setup.dt / eps
    assert fd == pytest.approx(ma, rel=1e-5, abs=1e-5 * np.abs(ma).max())
    for m_a in (ma, prep.added_mass):
        assert np.allclose(m_a, m_a.T, rtol=0.05, atol=0.02 * np.abs(m_a).max())
        assert np.all(np.linalg.eigvalsh(0.5 * (m_a + m_a.T)) > 0)
    assert np.all(np.diag(prep.added_mass) > 1.05 * np.diag(ma))
    assert uvlm3d.prepare(flexible, replace(params, air_density=2.36), setup).added_mass == \
        pytest.approx(2 * prep.added_mass)


def test_coupled_loads_replay_and_balance_energy(flexible):
    """The flexible wing coupled to its two modes (6 x 5 panels, one wingbeat of 72 steps from rest):
    (1) the flight's aerodynamic force equals the standalone lattice driven by the flight's recorded
    q, q̇ and the kinematics (the step hook adds nothing hidden); (2) at every step the power of the
    panel forces on the load points' velocities, Σ F·(Ω × r + Ẇ e_z) with Ẇ from the FE mode shapes
    evaluated at the load points' own (x, y), equals Ω · M_aero + Q · q̇ (Q = Σ F_z φ(r), Eq. 12)
    within 0.3 % (the lattice's bilinear interpolation of the modes from its corners: the modes and
    the forces belong to the same points); (3) the implicit added-mass form: the
    work of the generalised force the structure felt, Q + M_a (q̈_lag - q̈), over the wingbeat
    equals that of the lattice's Q within 5 % of the wingbeat's |Q · q̇| work (their difference
    is M_a times the lag of the backward difference, O(dt))."""
    from flapwing.rom.uvlm2d import backward_difference

    params = UVLM3DParameters(chordwise_panels=6, spanwise_panels=5)
    r = fly(flexible, PAPER, params, settings=FlightSettings(steps_per_wingbeat=72, wingbeats=1))
    n, dt = r.q.shape[0], r.period / r.q.shape[0]
    t = np.arange(n) * dt
    lat = uvlm3d.wing_lattice(flexible, params, 2)
    omega = PAPER.evaluate(t).angular_velocity
    rec = []
    h = simulate_wing(lat, dt, n, rotation=PAPER.rotation(t), omega=omega, params=params, q=r.q, dq=r.dq,
                      callback=lambda k, st: rec.append((st.forces.copy(), st.points.copy())))
    assert h.force == pytest.approx(r.force_wing, rel=1e-9, abs=1e-9 * np.abs(r.force_wing).max())
    q_lat = np.array([f[:, 2] @ lat.load_phi for f, _ in rec])  # (n, 2)
    for k in (10, 40, 70):
        forces, points = rec[k]
        inside = np.clip(points[:, :2], 0.0, [0.02, 0.05])  # the trailing-edge ring's legs end just outside
        w_dot = flexible.evaluate(inside).phi[:, :2] @ r.dq[k]
        u = np.cross(omega[k], points) + np.outer(w_dot, [0.0, 0.0, 1.0])
        moment = np.cross(points, forces).sum(axis=0)
        # the lattice interpolates the modes bilinearly from its panel corners: 0.07 % here
        assert np.sum(forces * u) == pytest.approx(omega[k] @ moment + q_lat[k] @ r.dq[k], rel=3e-3)
        assert moment == pytest.approx(r.moment_aero[k], rel=1e-9, abs=1e-12)
    ma = r.info["added_mass_diagonal"]
    assert len(ma) == 2
    m_a = uvlm3d.added_mass(lat.corners, lat.load_phi, float(params.air_density), params.bound_core * lat.mean_chord,
                            uvlm3d.mean_trailing_edge_offset(lat, PAPER, params, dt))
    assert np.diag(m_a) == pytest.approx(ma)
    lag = np.array([[backward_difference(r.dq[k, m], r.dq[k - 1, m] if k > 0 else 0.0,
                                         r.dq[k - 2, m] if k > 1 else 0.0, k, dt) for m in range(2)]
                    for k in range(n)])
    felt = q_lat + (lag - r.ddq) @ m_a.T
    work_lat, work_felt = (np.einsum("tm,tm->t", g, r.dq) * dt for g in (q_lat, felt))
    assert abs(work_felt.sum() - work_lat.sum()) < 0.05 * np.abs(work_lat).sum()


def test_implicit_added_mass_keeps_a_light_wing_stable():
    """The strip model's light-wing test (tests/test_uvlm.py) with the 3D lattice: the paper's
    rectangle at 1/14 of its mass with the same f₁ (E and ρ both / 14), so that the 3D added mass
    is 4 modal masses (M_a₁₁ = 4.04 on this 4 x 4 lattice; the 3D M_a is 0.29 of the paper's wing
    against the strip model's 0.36, so 1/10 of the mass would give 2.9). Plain explicit staggering
    diverges within the first wingbeat; with the implicit added mass the flight reaches a periodic
    state to 1e-5 with a smooth force. The wake is truncated to a quarter wingbeat (18 rows, as the
    strip test keeps 50 of 200 steps): with the whole wake a hovering lattice's wake is chaotic
    after a few wingbeats (VALIDATION.md) and no flight is periodic."""
    from dataclasses import replace

    from flapwing.rom.flight import DivergenceError
    from flapwing.rom.integrator import flight_setup

    light = modal.plate_modes(MESH, modal.PlateMaterial(7.3e7 / 14, 235.5 / 14, 0.17e-3), 2)
    params = UVLM3DParameters(chordwise_panels=4, spanwise_panels=4, wake_length=18)
    setup = flight_setup(light, PAPER, 2, 0.05, FlightSettings(steps_per_wingbeat=72, wingbeats=1), 72)
    ma = uvlm3d.prepare(light, params, setup).added_mass
    assert 3.5 < ma[0, 0] < 4.5 and 2.5 < ma[1, 1] < 4.5  # the added-mass ratio of the strip test
    with pytest.raises(DivergenceError, match="wingbeat 1"):
        fly(light, PAPER, replace(params, implicit_added_mass=False),
            settings=FlightSettings(steps_per_wingbeat=72, wingbeats=1))
    r = fly(light, PAPER, params, settings=FlightSettings(steps_per_wingbeat=72, tolerance=1e-5, max_wingbeats=8))
    assert r.converged and np.isfinite(r.q).all()
    fz = r.force_wing[:, 2]
    assert np.abs(fz[2:] - 2 * fz[1:-1] + fz[:-2]).max() < 0.1 * np.abs(fz).max()  # measured 5 %


def test_stiff_wing_is_periodic_with_half_a_wingbeat_of_wake_and_chaotic_with_all():
    """The roughness of the coupled medium and stiff wings (VALIDATION.md) is the whole free wake's,
    not the coupling's. The stiff wing (2.4e8 Pa, ω₁ dt = 0.64 at 72 steps) on a coarse 4 x 4
    lattice: with the newest 36 wake rows (half a wingbeat) kept, the coupled flight converges to
    a periodic state (change of q per wingbeat 1e-4 after 5 wingbeats, 2e-6 after 7, falling by a
    factor of 3 or more per wingbeat: an attracting orbit) with a smooth F_z (second difference 9 %
    of the peak); with the whole wake the wing meets the tangle of its earlier wakes from the third
    wingbeat on, q changes by 30-80 % from one wingbeat to the next and F_z is rough (the wake's
    sensitivity: a 1e-10 m perturbation of the rigid wing's wake reaches the size of the force
    within three wingbeats, scripts/validation/uvlm3d_validation.py); with wake cores that grow with age
    (``wake_viscosity``) the whole wake's loads are smooth again."""
    stiff = modal.plate_modes(MESH, modal.PlateMaterial(2.4e8, 235.5, 0.17e-3), 2)
    short = UVLM3DParameters(chordwise_panels=4, spanwise_panels=4, wake_length=36)
    r = fly(stiff, PAPER, short, settings=FlightSettings(steps_per_wingbeat=72, tolerance=1e-4, max_wingbeats=6))
    assert r.converged and r.summary()["wingbeats_run"] == 5
    assert np.all(r.convergence[3:] < r.convergence[2:-1] / 3)
    fz = r.force_wing[:, 2]
    assert np.abs(fz[2:] - 2 * fz[1:-1] + fz[:-2]).max() < 0.15 * np.abs(fz).max()
    whole = fly(stiff, PAPER, UVLM3DParameters(chordwise_panels=4, spanwise_panels=4),
                settings=FlightSettings(steps_per_wingbeat=72, wingbeats=5))
    assert np.all(whole.convergence[2:] > 0.1)  # measured 0.32, 0.78, 0.73
    fz = whole.force_wing[:, 2]
    assert np.abs(fz[2:] - 2 * fz[1:-1] + fz[:-2]).max() > 0.3 * np.abs(fz).max()  # measured 72 %
    # the whole wake with cores growing as Lamb-Oseen vortices' (ν_w = 4 ν_air)
    aged = fly(stiff, PAPER, UVLM3DParameters(chordwise_panels=4, spanwise_panels=4, wake_viscosity=6e-5),
               settings=FlightSettings(steps_per_wingbeat=72, wingbeats=5))
    fz = aged.force_wing[:, 2]
    assert np.abs(fz[2:] - 2 * fz[1:-1] + fz[:-2]).max() < 0.1 * np.abs(fz).max()  # measured 3.5 %
    assert aged.convergence[2] < 0.1  # measured 0.047


def test_rigid_flapping_gives_a_spanwise_force_and_lift():
    """The paper's rigid wing in hover (Table I): F_y non-zero (strip models have none), lift
    positive and of the strip models' order (VALIDATION.md)."""
    rigid = modal.plate_modes(MESH, modal.PlateMaterial(7.3e9, 235.5, 0.17e-3), 2)
    p = UVLM3DParameters(chordwise_panels=4, spanwise_panels=5, wake_length=36)
    r = fly(rigid, PAPER, p, settings=FlightSettings(steps_per_wingbeat=72, wingbeats=2))
    s = r.summary()
    assert s["model"] == "uvlm3d" and s["spanwise_panels"] == 5
    assert s["peak_wing_force_n"][1] > 1e-5
    assert 0.5e-3 < s["mean_lift_n"] < 3e-3


@pytest.mark.parametrize("kwargs, match", [
    ({"chordwise_panels": 0}, "chordwise_panels must be a positive integer"),
    ({"spanwise_panels": 0}, "spanwise_panels must be a positive integer"),
    ({"core_radius": 0.0}, "core_radius must be a positive"),
    ({"core_radius": -1.0}, "core_radius must be a positive"),
    ({"wake_length": 0}, "wake_length must be a positive integer"),
    ({"freestream_speed": -1.0}, "freestream_speed must be"),
    ({"wake_viscosity": -1e-5}, "wake_viscosity must be finite and >= 0"),
    ({"wake_viscosity": float("nan")}, "wake_viscosity must be finite and >= 0"),
])
def test_bad_parameters_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        UVLM3DParameters(**kwargs)


@pytest.mark.parametrize("field, value", [("chordwise_panels", 0), ("spanwise_panels", 0), ("core_radius", 0.0),
                                          ("core_radius", -0.1)])
def test_bad_config_names_the_option(field, value):
    with pytest.raises(ValueError, match=f"^{field} = "):
        FlightConfig(model="uvlm3d", **{field: value})


def test_too_large_a_time_step_is_refused(flexible):
    """A 3 rad roll at 24 steps per wingbeat moves the tip's trailing edge 2π 3 L / 24 = 1.96 chords
    per step (as the strip model's test): refused before the run, naming the option."""
    from flapwing.rom.kinematics import Harmonic

    wide = Kinematics(Harmonic(3.0, 10.0), Harmonic(0.0, 10.0), Harmonic(0.0, 10.0))
    with pytest.raises(ValueError, match="steps_per_wingbeat is too small for uvlm3d"):
        fly(flexible, wide, UVLM3DParameters(chordwise_panels=2, spanwise_panels=2),
            settings=FlightSettings(steps_per_wingbeat=24, wingbeats=1))


def test_config_builds_the_model_with_a_free_stream():
    c = FlightConfig(model="uvlm3d", chordwise_panels=3, spanwise_panels=4, wake_length=10, freestream_speed=2.0,
                     freestream_azimuth_deg=90.0)
    p = c.aero_parameters()
    assert isinstance(p, UVLM3DParameters) and p.wake_length == 10
    assert p.freestream == pytest.approx([0.0, 0.0, 2.0], abs=1e-12)


def test_hover_force_of_the_rigid_paper_wing_is_smooth_and_near_the_published_peak():
    """The paper's rigid wing in hover (Table I, 20 chordwise x 10 spanwise panels, 72 steps, three
    wingbeats from rest, the third recorded): no step-to-step alternation of F_z (its second
    difference below 5 % of the peak: measured 2.4 %; 23 % before the wake's convection velocities
    took the wake's core for the bound segments too), and the peak normal force within 25 % of 4 mN
    (the paper's CFD about 4 mN; PteraSoftware 5.1 on the same wing 4.0 mN; measured 4.5).
    The regression pin is the second wingbeat's mean lift: the third's is the chaotic wake's (the
    wing meets its earlier wake), and rounding alone moves it by several per cent (1.971 mN on an
    Intel Xeon, 1.987 on an AMD EPYC with the same code; 2.038 with the wake's velocities on the wing
    in single precision, whose second wingbeat moved by 3e-4)."""
    import logging

    rigid = modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(7.3e11, 235.5, 0.17e-3), 2)
    logging.getLogger("flapwing.rom.uvlm3d").setLevel(logging.ERROR)
    r = fly(rigid, PAPER, UVLM3DParameters(chordwise_panels=20, spanwise_panels=10),
            settings=FlightSettings(steps_per_wingbeat=72, wingbeats=3))
    fz = r.force_wing[:, 2]
    peak = np.abs(fz).max()
    assert np.abs(fz[2:] - 2 * fz[1:-1] + fz[:-2]).max() < 0.05 * peak
    assert peak == pytest.approx(4.0e-3, rel=0.25)
    second = fly(rigid, PAPER, UVLM3DParameters(chordwise_panels=20, spanwise_panels=10),
                 settings=FlightSettings(steps_per_wingbeat=72, wingbeats=2))
    assert second.summary()["mean_lift_n"] == pytest.approx(1.9740e-3, rel=3e-3)  # regression pin


def test_hover_is_converging_in_the_time_step():
    """The rigid rectangle in hover, 20 x 10 panels, two wingbeats from rest at 72 and 144 steps
    per wingbeat: the second wingbeat's mean lift within 1 % and peak F_z within 1 % (measured 0.3
    and 0.4 %), the first wingbeat's mean lift within 2.5 % (measured 1.6 %; 288 steps: another
    1.9 %, VALIDATION.md)."""
    kin = PAPER
    lat = planform_lattice(np.linspace(0.0, 0.05, 11), np.zeros(11), np.full(11, 0.02), 20)
    out = []
    for n in (72, 144):
        t = np.arange(2 * n) * kin.period / n
        rot = kin.rotation(t)
        h = simulate_wing(lat, kin.period / n, 2 * n, rotation=rot, omega=kin.evaluate(t).angular_velocity,
                          params=UVLM3DParameters(chordwise_panels=20, spanwise_panels=10))
        lift = -np.einsum("tij,tj->ti", rot, h.force)[:, 0].reshape(2, n).mean(axis=1)
        out.append((*lift, np.abs(h.force[n:, 2]).max()))
    (a1, a2, ap), (b1, b2, bp) = out
    assert b2 == pytest.approx(a2, rel=1e-2) and bp == pytest.approx(ap, rel=1e-2)
    assert b1 == pytest.approx(a1, rel=2.5e-2)
    assert a2 == pytest.approx(1.9776e-3, rel=2e-3)  # regression pin


def test_wake_viscosity_is_a_flight_option():
    """`--wake-viscosity` (FlightConfig, sweeps) reaches UVLM3DParameters; a negative one is refused
    naming the option; at its default it leaves a sweep case's id as before (ADDED_AFTER_0_1)."""
    from flapwing.rom.config import FlightConfig
    from flapwing.rom.sweep.cases import ADDED_AFTER_0_1

    assert FlightConfig(model="uvlm3d", wake_viscosity=6e-5).aero_parameters().wake_viscosity == 6e-5
    assert FlightConfig(model="uvlm3d").aero_parameters().wake_viscosity == 0.0
    with pytest.raises(ValueError, match="wake_viscosity"):
        FlightConfig(model="uvlm3d", wake_viscosity=-1.0)
    assert "wake_viscosity" in ADDED_AFTER_0_1
