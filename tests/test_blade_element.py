"""DBET: the force decomposition against the lift/drag form, passivity, rigid-wing integrals."""

import numpy as np
import pytest
from conftest import load_script

from flapwing import modal
from flapwing.rom.blade_element import DBETParameters, blade_geometry
from flapwing.rom.blade_element import dbet_forces
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Harmonic, Kinematics

SPAN, CHORD = 0.05, 0.02
MAT = modal.PlateMaterial(7.3e7, 235.5, 0.17e-3)
RIGID = modal.PlateMaterial(7.3e13, 235.5, 0.17e-3)  # 10⁶ times stiffer: deflections ~1e-6 of the flexible
RNG = np.random.default_rng(3)


@pytest.fixture(scope="module")
def model():
    return modal.plate_modes(modal.structured_rectangle(SPAN, CHORD, 3, 6), MAT, 2)


@pytest.fixture(scope="module")
def rigid():
    return modal.plate_modes(modal.structured_rectangle(SPAN, CHORD, 2, 4), RIGID, 2)


def lift_drag_reference(geom, p: DBETParameters, omega, q, dq):
    """Slow reference (Eqs. 16-19 as written, loops): drag C_P sin² A + C_D0 along U, lift
    C_P |sin A cos A| perpendicular to U on the side of the chord the air approaches from,
    A the angle between U and the deformed chord. (n_t, n_b, 3) [N]."""
    out = np.zeros((len(omega), geom.n_blades, 3))
    for i in range(len(omega)):
        for j in range(geom.n_blades):
            r = np.array([geom.x_tqc[j], geom.y[j], geom.phi_tqc[j] @ q[i]])
            v = np.cross(omega[i], r) + [0, 0, geom.phi_tqc[j] @ dq[i]]
            u = -np.array([v[0], v[2]])  # air relative to the strip in its (x, z) plane
            if p.theta == "slope":
                theta = np.arctan(geom.dphi_dx_tqc[j] @ q[i])
            else:
                theta = np.arctan2((geom.phi_te[j] - geom.phi_le[j]) @ q[i], geom.chord[j])
            rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
            # the chord the angle of attack is measured from: deformed, or the x axis (then rotate by θ)
            frame = rot if p.angle_reference == "deformed" else np.eye(2)
            tangent, normal = frame[:, 0], frame[:, 1]
            A = np.arctan2(tangent[0] * u[1] - tangent[1] * u[0], tangent @ u)
            speed = np.linalg.norm(u)
            qdyn = 0.5 * p.air_density * speed**2 * geom.chord[j] * geom.width[j]
            drag_dir = u / speed
            lift_dir = np.array([-drag_dir[1], drag_dir[0]])
            if lift_dir @ normal * (u @ normal) < 0:
                lift_dir = -lift_dir
            f = (qdyn * (p.pressure_coefficient * np.sin(A) ** 2 + p.drag_coefficient) * drag_dir
                 + qdyn * p.pressure_coefficient * abs(np.sin(A) * np.cos(A)) * lift_dir)
            if p.angle_reference == "undeformed":
                f = rot @ f
            out[i, j] = [f[0], 0.0, f[1]]
    return out


@pytest.mark.parametrize("theta, reference", [("slope", "deformed"), ("chord", "deformed"),
                                              ("slope", "undeformed")])
def test_kernel_equals_lift_drag_form(model, theta, reference):
    """The branch-free form ½ρ c dy |U| [C_P (U·n) n + C_D0 U] equals lift ⟂ U plus drag ∥ U."""
    p = DBETParameters(theta=theta, angle_reference=reference)
    geom = blade_geometry(model, p.n_blades, 2)
    om = RNG.normal(size=(6, 3)) * 60
    q = RNG.normal(size=(6, 2)) * 2e-4
    dq = RNG.normal(size=(6, 2)) * 0.1
    fast = dbet_forces(geom, p, om, q, dq)
    slow = lift_drag_reference(geom, p, om, q, dq)
    assert fast == pytest.approx(slow, rel=1e-10, abs=1e-14)


def test_force_is_passive_and_pressure_is_normal_to_the_chord(model):
    """F·V <= 0 at the reference (three-quarter-chord) point; F - (skin friction along U) ∥ n."""
    p = DBETParameters()
    geom = blade_geometry(model, p.n_blades, 2)
    om = RNG.normal(size=(50, 3)) * 60
    q = RNG.normal(size=(50, 2)) * 3e-4
    dq = RNG.normal(size=(50, 2)) * 0.2
    F = dbet_forces(geom, p, om, q, dq)
    w = q @ geom.phi_tqc.T
    R = np.stack(np.broadcast_arrays(geom.x_tqc[None], geom.y[None], w), axis=-1)
    V = np.cross(om[:, None, :], R)
    V[..., 2] += dq @ geom.phi_tqc.T
    assert np.all(np.einsum("tbi,tbi->tb", F, V) <= 1e-18)
    U = -V[..., [0, 2]]
    kq = 0.5 * p.air_density * geom.chord * geom.width * np.linalg.norm(U, axis=-1)
    pressure = F[..., [0, 2]] - (kq * p.drag_coefficient)[..., None] * U
    theta = np.arctan(q @ geom.dphi_dx_tqc.T)
    tangent = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    assert np.abs(np.einsum("tbi,tbi->tb", pressure, tangent)).max() < 1e-12 * np.abs(pressure).max()


def test_rigid_flat_roll_matches_the_closed_form_strip_integral(rigid):
    """β = γ = 0: V = α̇ y e_z, face-on, A = 90°: F_z = -½ρ (C_P + C_D0) c α̇|α̇| Σ y_j² dy, and the
    midpoint sum of N strips is (L³/3)(1 - 1/(4N²)) exactly."""
    k = Kinematics(Harmonic(np.deg2rad(60), 10.0), Harmonic(0.0, 10.0), Harmonic(0.0, 10.0))
    p = DBETParameters()
    r = fly(rigid, k, p, settings=FlightSettings(wingbeats=2, steps_per_wingbeat=40))
    rate = k.evaluate(r.time).angular_velocity[:, 0]
    n = p.n_blades
    expected = -0.5 * p.air_density * 3.0 * CHORD * rate * np.abs(rate) * SPAN**3 / 3 * (1 - 1 / (4 * n * n))
    assert r.force_wing[:, 2] == pytest.approx(expected, rel=1e-5, abs=1e-6 * np.abs(expected).max())
    assert np.abs(r.force_wing[:, [0, 1]]).max() < 1e-5 * np.abs(expected).max()


def test_stiff_wing_reproduces_rigid_blade_element_forces(rigid):
    """(a) the paper's kinematics on a 10⁶ times stiffer wing: the total force equals the
    rigid-wing blade-element force integrated here from Ω × r alone (Eqs. 16-19)."""
    k = Kinematics.harmonic()
    p = DBETParameters()
    r = fly(rigid, k, p, settings=FlightSettings(wingbeats=3))
    geom = blade_geometry(rigid, p.n_blades, 2)
    om = k.evaluate(r.time).angular_velocity
    zeros = np.zeros((len(om), 2))
    reference = lift_drag_reference(geom, p, om, zeros, zeros).sum(axis=1)
    assert r.force_wing == pytest.approx(reference, rel=1e-4, abs=1e-5 * np.abs(reference).max())


def test_blades_follow_the_actual_planform():
    """A trapezoid tapering from 20 mm at the root to 10 mm at the tip: the strip chords follow it."""
    p = np.array([[0, 0], [0.02, 0], [0.01, SPAN], [0, SPAN]], float)
    mesh = modal.planar_mesh(p, np.array([[0, 1, 2], [0, 2, 3]]), np.array([[0, 3]]))
    m = modal.plate_modes(mesh, MAT, 2)
    geom = blade_geometry(m, 5, 2)
    assert geom.y == pytest.approx((np.arange(5) + 0.5) * SPAN / 5)
    assert geom.chord == pytest.approx(0.02 - 0.01 * geom.y / SPAN)
    assert geom.x_le == pytest.approx(0.0, abs=1e-15) and geom.width.sum() == pytest.approx(SPAN)


def resolved_reference(geom, p: DBETParameters, omega, q, dq) -> np.ndarray:
    """Slow reference in the module docstring's sign convention: signed A with sin A = U·n/|U|,
    cos A = U·t/|U|, L = C_P sin A cos A, D = C_P sin² A + C_D0, then F_N (along +n) and F_A (along +t)
    by the geometric rotation or by Eqs. 20-21 as printed; (n_t, n_b, 3) [N]."""
    out = np.zeros((len(omega), geom.n_blades, 3))
    cp, cd0 = p.pressure_coefficient, p.drag_coefficient
    for i in range(len(omega)):
        for j in range(geom.n_blades):
            r = np.array([geom.x_tqc[j], geom.y[j], geom.phi_tqc[j] @ q[i]])
            v = np.cross(omega[i], r) + [0, 0, geom.phi_tqc[j] @ dq[i]]
            u = -np.array([v[0], v[2]])
            theta = (np.arctan(geom.dphi_dx_tqc[j] @ q[i]) if p.theta == "slope"
                     else np.arctan2((geom.phi_te[j] - geom.phi_le[j]) @ q[i], geom.chord[j]))
            rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
            frame = rot if p.angle_reference == "deformed" else np.eye(2)
            t, n = frame[:, 0], frame[:, 1]
            speed = np.linalg.norm(u)
            sin_a, cos_a = u @ n / speed, u @ t / speed
            lift, drag = cp * sin_a * cos_a, cp * sin_a**2 + cd0
            if p.force_resolution == "geometric":
                f_n, f_a = drag * sin_a + lift * cos_a, drag * cos_a - lift * sin_a
            else:
                f_n, f_a = drag * cos_a + lift * sin_a, -drag * sin_a + lift * cos_a  # Eqs. (20)-(21)
            f = 0.5 * p.air_density * speed**2 * geom.chord[j] * geom.width[j] * (f_n * n + f_a * t)
            if p.angle_reference == "undeformed":
                f = rot @ f
            out[i, j] = [f[0], 0.0, f[1]]
    return out


@pytest.mark.parametrize("resolution", ["geometric", "printed"])
@pytest.mark.parametrize("theta, reference", [("slope", "deformed"), ("chord", "deformed"),
                                              ("slope", "undeformed")])
def test_kernel_equals_the_rotated_lift_and_drag(model, theta, reference, resolution):
    """In the docstring's sign convention, F_N = D sin A + L cos A, F_A = D cos A - L sin A is
    today's kernel (default), and F_N = D cos A + L sin A, F_A = -D sin A + L cos A (the printed
    Eqs. 20-21) is the ``printed`` option; the two differ (the option is not a no-op)."""
    p = DBETParameters(theta=theta, angle_reference=reference, force_resolution=resolution)
    geom = blade_geometry(model, p.n_blades, 2)
    om = RNG.normal(size=(6, 3)) * 60
    q = RNG.normal(size=(6, 2)) * 2e-4
    dq = RNG.normal(size=(6, 2)) * 0.1
    fast = dbet_forces(geom, p, om, q, dq)
    assert fast == pytest.approx(resolved_reference(geom, p, om, q, dq), rel=1e-10, abs=1e-14)
    if resolution == "printed":
        other = dbet_forces(geom, DBETParameters(theta=theta, angle_reference=reference), om, q, dq)
        assert np.abs(fast - other).max() > 0.1 * np.abs(other).max()
        # a rotation of each blade's force: magnitudes equal (|(F_N, F_A)| = |(D, L)| either way)
        assert np.linalg.norm(fast, axis=-1) == pytest.approx(np.linalg.norm(other, axis=-1), rel=1e-10)


def test_printed_resolution_has_no_normal_force_face_on(rigid):
    """Flat wing rolling face-on (U ∥ n, A = ±90°): the printed Eqs. 20-21 give F_N = 0 and the whole
    (C_P + C_D0) ½ρ|U|² c dy along the chord, F_A = -D sin A; the geometric resolution puts it along n."""
    geom = blade_geometry(rigid, 10, 2)
    om = np.array([[40.0, 0, 0], [-25.0, 0, 0]])
    zeros = np.zeros((2, 2))
    printed = dbet_forces(geom, DBETParameters(force_resolution="printed"), om, zeros, zeros)
    geometric = dbet_forces(geom, DBETParameters(), om, zeros, zeros)
    p = DBETParameters()
    # U = -Ω_x y e_z: sin A = -sign(Ω_x); |F| = ½ρ (C_P + C_D0) c dy Ω_x² y²
    size = 0.5 * p.air_density * 3.0 * geom.chord * geom.width * geom.y**2 * om[:, :1] ** 2
    sign = np.sign(om[:, :1])
    assert np.abs(printed[..., 2]).max() < 1e-12 * size.max()
    assert printed[..., 0] == pytest.approx(sign * size, rel=1e-12)
    assert geometric[..., 2] == pytest.approx(-sign * size, rel=1e-12)


def test_force_resolution_is_wired_through_config_cli_and_sweeps():
    """``flapwing fly --force-resolution printed`` and a sweep's ``force_resolution`` reach the DBET
    parameters; the default keeps the old sweep case ids; a bad value is refused naming the option."""
    import argparse

    from flapwing.rom.config import FlightConfig, add_cli_options, config_from_cli
    from flapwing.rom.sweep import case_id, expand, flight_inputs

    parser = argparse.ArgumentParser()
    add_cli_options(parser)
    cfg = config_from_cli(parser.parse_args(["--model", "dbet", "--force-resolution", "printed"]))
    assert cfg.aero_parameters().force_resolution == "printed"
    assert FlightConfig().aero_parameters().force_resolution == "geometric"
    (case,) = expand({"cases": [{"f1_hz": 40.0, "force_resolution": "printed"}]})
    assert flight_inputs(case)[1].force_resolution == "printed"
    (default,) = expand({"cases": [{"f1_hz": 40.0, "force_resolution": "geometric"}]})
    assert case_id(default) == "8554dee60ed2c2da" != case_id(case)  # tests/test_sweep.py's id
    with pytest.raises(ValueError, match="force_resolution"):
        FlightConfig(force_resolution="swapped")
    with pytest.raises(SystemExit):
        parser.parse_args(["--force-resolution", "swapped"])


@pytest.mark.parametrize("kwargs, match", [
    ({"n_blades": 0}, "n_blades must be a positive integer"),
    ({"air_density": -1.0}, "air_density must be finite and >= 0"),
    ({"pressure_coefficient": float("nan")}, "pressure_coefficient"),
    ({"theta": "tangent"}, "theta must be one of"),
    ({"angle_reference": "x"}, "angle_reference must be one of"),
    ({"force_resolution": "swapped"}, "force_resolution must be one of"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DBETParameters(**kwargs)


def test_printed_equations_do_not_give_the_papers_lift():
    """``scripts/paper/dbet_printed_equations.py`` (VALIDATION.md, "The printed Eqs. 20-21 and the lift
    trend"): with the printed resolution the normal force does not reverse with the angle of attack,
    so the two half-strokes' lift cancels: exactly (by symmetry) on the rigid wing, to under 8 % of
    the geometric lift on the flexible one; and wing-frame F_z never changes sign on the rigid wing
    (the geometric F_z swings between ±5.4 mN).
    The paper's ROMs fly with a lift near the CFD's, so its DBET did not use Eqs. 20-21 as printed."""
    script = load_script("scripts/paper/dbet_printed_equations.py")
    r = script.main()["wings"]
    for name in ("flexible", "medium", "stiff", "rigid"):
        geometric, printed = r[name]["geometric"], r[name]["printed"]
        assert abs(printed["mean_lift_mn"]) < 0.08 * geometric["mean_lift_mn"]
        assert printed["peak_fx_mn"] > 4 * geometric["peak_fx_mn"]  # the chordwise force F_A = -D sin A
    low, high = r["rigid"]["printed"]["fz_range_mn"]
    assert low > -1e-9 * high and r["rigid"]["geometric"]["fz_range_mn"][0] < -0.9 * high  # one-signed F_z
    assert abs(r["rigid"]["printed"]["mean_lift_mn"]) < 1e-6 * r["rigid"]["geometric"]["mean_lift_mn"]
    assert abs(r["rigid"]["printed"]["mean_power_mw"]) < 1e-6 * r["rigid"]["geometric"]["mean_power_mw"]
    # ours (geometric) and the one-way signed reading: more lift for the flexible wing than the rigid
    assert r["flexible"]["geometric"]["mean_lift_mn"] > r["rigid"]["geometric"]["mean_lift_mn"]
    assert r["flexible"]["signed_printed_one_way_lift_mn"] > r["rigid"]["signed_printed_one_way_lift_mn"]
    # regression pins of the VALIDATION.md table
    assert r["flexible"]["printed"]["mean_lift_mn"] == pytest.approx(-0.1136, abs=2e-3)
    assert r["flexible"]["printed"]["summary_force_resolution"] == "printed"  # a printed flight says so
    assert r["flexible"]["geometric"]["summary_force_resolution"] is None  # the default summary unchanged
    assert r["flexible"]["printed"]["tip_te_mm"] == pytest.approx(5.713, rel=2e-3)
    assert r["rigid"]["geometric"]["mean_lift_mn"] == pytest.approx(1.5709, rel=2e-3)
