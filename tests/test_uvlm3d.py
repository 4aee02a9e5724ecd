"""3D ring-vortex UVLM (rom/uvlm3d.py): against independent solutions, Kelvin, added mass, bad input."""

import numpy as np
import pytest

from flapwing import meshes, modal
from flapwing.rom import uvlm3d
from flapwing.rom.config import FlightConfig
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.uvlm2d import UVLMParameters, simulate_plate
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


def test_impulsive_start_mid_span_is_the_2d_solver():
    """AR 40 flat rectangle, α = 2°: the mid-span section's normal force per unit span against the 2D
    lumped-vortex solver (Wagner) on the same chordwise panels and step, within 2 % up to 15 chords
    travelled (measured: 0.8 %; the 3D wake's tip vortices reduce the mid-span load slowly)."""
    alpha, nc, ns, ar, n = np.radians(2.0), 4, 40, 40.0, 60
    lat = rectangle(ar, nc, ns)
    p = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, free_wake=False, air_density=1.0)
    h = simulate_wing(lat, 1.0 / nc, n, freestream=(np.cos(alpha), 0.0, np.sin(alpha)), params=p)
    mid = h.panel[:, :, ns // 2, 2].sum(axis=1) / (ar / ns)
    h2 = simulate_plate(1.0, 1.0 / nc, n, 1.0, direction=alpha,
                        params=UVLMParameters(n_panels=nc, n_wake=n + 1, air_density=1.0), cutoff=1e-3)
    assert mid == pytest.approx(h2.normal_force, rel=2e-2)
    assert mid[-1] / h2.normal_force[-1] == pytest.approx(0.99226, rel=1e-3)  # regression pin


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


def test_added_mass_is_the_linearised_lattice_step(flexible):
    """M_a against a finite-difference linearisation of the lattice step from rest (Ω = 0, q = 0,
    q̇ = ε e_m): Q = -M_a e_m ε / dt to O(ε²) (the first backward difference is Γ / dt; the
    Kutta-Joukowski term is second order at rest). M_a is symmetric positive definite, ∝ ρ."""
    from flapwing.rom.integrator import flight_setup

    params = UVLM3DParameters(chordwise_panels=6, spanwise_panels=5, wake_length=4)
    setup = flight_setup(flexible, PAPER, 2, 0.05, FlightSettings(wingbeats=1), 72)
    prep = uvlm3d.prepare(flexible, params, setup)
    ma = prep.added_mass
    eps, fd = 1e-7, np.zeros((2, 2))
    for m in range(2):
        prep = uvlm3d.prepare(flexible, params, setup)
        dq = np.zeros(2)
        dq[m] = eps
        Q, total = np.zeros(2), np.zeros(6)
        uvlm3d.lattice_step(prep.kernel, prep.state, np.zeros(2), dq, (0.0, 0.0, 0.0), 0, Q, total)
        fd[:, m] = -Q * setup.dt / eps
    assert fd == pytest.approx(ma, rel=1e-5, abs=1e-5 * np.abs(ma).max())
    assert np.allclose(ma, ma.T, rtol=0.05, atol=0.02 * np.abs(ma).max())
    assert np.all(np.linalg.eigvalsh(0.5 * (ma + ma.T)) > 0)
    from dataclasses import replace
    assert uvlm3d.prepare(flexible, replace(params, air_density=2.36), setup).added_mass == pytest.approx(2 * ma)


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
    """The paper's rigid wing in hover (Table I, 20 chordwise x 10 spanwise panels, 72 steps, two
    wingbeats from rest): no step-to-step alternation of F_z (its second difference stays below
    5 % of the peak; with a 0.05-chord core it reached 28 %), and the peak normal force within
    25 % of 4 mN (the paper's CFD about 4 mN; PteraSoftware 5.1 on the same wing 4.0 mN, issue 9)."""
    import logging

    rigid = modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(7.3e11, 235.5, 0.17e-3), 2)
    logging.getLogger("flapwing.rom.uvlm3d").setLevel(logging.ERROR)
    r = fly(rigid, PAPER, UVLM3DParameters(chordwise_panels=20, spanwise_panels=10),
            settings=FlightSettings(steps_per_wingbeat=72, wingbeats=2))
    fz = r.force_wing[:, 2]
    peak = np.abs(fz).max()
    assert np.abs(fz[2:] - 2 * fz[1:-1] + fz[:-2]).max() < 0.05 * peak
    assert peak == pytest.approx(4.0e-3, rel=0.25)
