"""2D UVLM (rom/uvlm2d.py) against potential-flow theory for a rigid flat plate.

Truth is closed-form or published: the steady flat plate (the lumped-vortex model is exact for it),
Wagner's function (exact, from Theodorsen's C(k) by Garrick's Fourier relation, NACA Rep. 629,
1938; and R. T. Jones's approximation, NACA Rep. 681, 1940), Theodorsen's harmonic lift with the
added-mass terms (NACA Rep. 496, 1935), the added-mass impulse pi rho b^2 U sin(alpha) of an
impulsive start, and Kelvin's theorem. c = U = rho = 1, cut-off 1e-3 c (the potential-flow limit)
unless stated; the paper's cut-off 0.25 c is characterised in test_paper_cutoff_leaves_...

Measured errors and the reasons behind the tolerances are in VALIDATION.md and
scripts/validation/uvlm2d_validation.py. Two first-order errors dominate: the pressure's unsteady term
sum_{j<=i} Gamma_j over-counts the added-mass lift by about rho (ds/2) dGamma_b/dt (amplitude
+3 % at k = 1 with 20 panels; it halves with the panel length), and the lumped-vortex wake is
consistent only for U dt ~ panel length (refining dt alone at fixed panels does not converge).
"""

import numpy as np
import pytest
from conftest import load_script
from scipy.integrate import quad
from scipy.special import hankel2, sici

from flapwing.rom.uvlm2d import UVLMParameters, simulate_plate

H0 = 0.01  # plunge amplitude [c]
A0 = np.radians(1.0)  # pitch amplitude
POTENTIAL = 1e-3  # cut-off [c] for the potential-flow comparisons


# ------------------------------------------------------------------ theory
def theodorsen(k):
    """C(k) = H1(k) / (H1(k) + i H0(k)), Hankel functions of the second kind."""
    h0, h1 = hankel2(0, k), hankel2(1, k)
    return h1 / (h1 + 1j * h0)


def wagner(s):
    """Exact Wagner function phi(s) = 1 + (2/pi) int_0^inf (F(k) - 1)/k sin(ks) dk, F = Re C(k)."""
    f = lambda k: (theodorsen(k).real - 1.0) / k if k > 0 else -np.pi / 2  # noqa: E731
    val = quad(f, 0.0, 200.0, weight="sin", wvar=s, limit=2000)[0]
    return 1.0 + 2.0 / np.pi * (val - 0.5 * (np.pi / 2 - sici(200.0 * s)[0]))  # F = 1/2 beyond k = 200


def jones(s):
    return 1.0 - 0.165 * np.exp(-0.0455 * s) - 0.335 * np.exp(-0.3 * s)


def motion_terms(k, motion, pivot):
    """(h_down, alpha) complex amplitudes on Re(X e^{iwt}) for h = H0 sin(wt) up, alpha = A0 sin(wt)."""
    return (1j * H0, 0.0) if motion == "plunge" else (0.0, -1j * A0)


def theodorsen_cl(k, motion, pivot):
    """Complex C_L amplitude: L = pi rho b^2 (h'' + U a' - b a a'') + 2 pi rho U b C(k) Q (h down)."""
    b, w, a = 0.5, 2.0 * k, 2.0 * pivot - 1.0
    h, al = motion_terms(k, motion, pivot)
    q = 1j * w * h + al + b * (0.5 - a) * 1j * w * al
    lift = np.pi * b * b * (-w * w * h + 1j * w * al + b * a * w * w * al) + 2 * np.pi * b * theodorsen(k) * q
    return lift / 0.5


def theodorsen_gamma(k, motion, pivot):
    """Bound circulation: Kelvin (Gamma_b = -int gamma_w) and the Kutta condition (Gamma_qs = 2 pi b Q
    = -int sqrt((x+b)/(x-b)) gamma_w) for gamma_w ~ e^{-ikx/b} give Gamma_b / Gamma_qs =
    2i e^{-ik} / (pi k (H1 + i H0)), which tends to 1 as k -> 0."""
    b, w, a = 0.5, 2.0 * k, 2.0 * pivot - 1.0
    h, al = motion_terms(k, motion, pivot)
    q = 1j * w * h + al + b * (0.5 - a) * 1j * w * al
    return 2 * np.pi * b * q * 2j * np.exp(-1j * k) / (np.pi * k * (hankel2(1, k) + 1j * hankel2(0, k)))


def first_harmonic(t, y, w):
    """Y with y ~ Re(Y e^{iwt}) + c0 + c1 t, least squares over the last full period."""
    m = t >= t[-1] - 2 * np.pi / w * (1 - 1e-9)
    tm = t[m]
    basis = np.column_stack([np.cos(w * tm), np.sin(w * tm), np.ones_like(tm), tm - tm.mean()])
    c = np.linalg.lstsq(basis, y[m], rcond=None)[0]
    return c[0] - 1j * c[1]


def harmonic(k, motion, pivot=0.25, dt=0.05, n_panels=20, periods=3, cutoff=POTENTIAL, n_wake=None):
    """UVLM first harmonics of C_L and Gamma_b, and their errors against Theodorsen."""
    w = 2.0 * k
    n = int(round(periods * 2 * np.pi / w / dt)) + 1
    params = UVLMParameters(n_panels=n_panels, n_wake=n_wake or n + 1, air_density=1.0)
    amp = H0 if motion == "plunge" else A0
    f = lambda t: (amp * np.sin(w * t), amp * w * np.cos(w * t))  # noqa: E731
    hist = simulate_plate(1.0, dt, n, 1.0, pivot=pivot, params=params, cutoff=cutoff, **{motion: f})
    cl, th = first_harmonic(hist.time, hist.lift / 0.5, w), theodorsen_cl(k, motion, pivot)
    g, gt = first_harmonic(hist.time, hist.bound_circulation, w), theodorsen_gamma(k, motion, pivot)
    return {"amp": abs(cl) / abs(th) - 1, "phase": np.degrees(np.angle(cl / th)),
            "gamma_amp": abs(g) / abs(gt) - 1, "gamma_phase": np.degrees(np.angle(g / gt)), "hist": hist}


def resolution(k):
    """U dt = panel length; c/10 below k = 0.2 (a long period), else c/20."""
    return {"dt": 0.1, "n_panels": 10, "periods": 2} if k < 0.2 else {"dt": 0.05, "n_panels": 20, "periods": 3}


# ------------------------------------------------------------------ the references themselves
def test_references_match_published_values():
    """C(k) against the table of Theodorsen (1935) as reprinted by Bisplinghoff, Ashley & Halfman
    (1955): F, G = 0.832, -0.172 (k = 0.1); 0.665, -0.179 (0.3); 0.598, -0.151 (0.5); 0.539,
    -0.100 (1.0). Wagner: phi(0+) = 1/2, phi -> 1 - 1/s, and Jones's fit within 0.7 % of it."""
    table = {0.1: 0.832 - 0.172j, 0.3: 0.665 - 0.179j, 0.5: 0.598 - 0.151j, 1.0: 0.539 - 0.100j}
    for k, c in table.items():
        assert abs(theodorsen(k) - c) < 1.5e-3, k
    assert wagner(1e-3) == pytest.approx(0.5, abs=1e-3)
    assert (1 - wagner(1000.0)) * 1000 == pytest.approx(1.0, abs=0.03)
    s = np.linspace(0.5, 40, 80)
    gap = np.abs(jones(s) - np.array([wagner(x) for x in s]))
    assert 0.004 < gap.max() < 0.007


# ------------------------------------------------------------------ 1. steady plate
@pytest.mark.parametrize("alpha_deg", [1.0, 2.0, 3.0])
@pytest.mark.parametrize("how", ["pitch", "direction", "plunge"])
def test_steady_lift_after_impulsive_start(alpha_deg, how):
    """s = 2Ut/c = 60 after an impulsive start, the wake truncated to its newest 10 c so the
    starting vortex has gone to 'infinity' (kept, it would still cost 1/s of the lift, see
    test_wagner_tail_needs_the_whole_wake). The lumped-vortex plate is exact in steady flow for
    any panel count: Gamma = pi c U sin(alpha); without leading-edge suction the lift is
    2 pi sin(a) cos^2(a) (incidence by pitch or by the free-stream direction) or 2 pi tan(a) (a
    plate descending at U tan(a); lift normal to U). Measured: within 0.06 % of these, 0.2 % of
    2 pi alpha; tolerances 0.15 % and 1 %."""
    a = np.radians(alpha_deg)
    params = UVLMParameters(n_panels=10, n_wake=100, air_density=1.0)
    kw = {"pitch": {"pitch": lambda t: (a, 0.0)}, "direction": {"direction": a},
          "plunge": {"plunge": lambda t: (-np.tan(a) * t, -np.tan(a))}}[how]
    hist = simulate_plate(1.0, 0.1, 301, 1.0, params=params, cutoff=POTENTIAL, **kw)
    cl = hist.lift[-1] / 0.5
    exact = 2 * np.pi * (np.tan(a) if how == "plunge" else np.sin(a) * np.cos(a) ** 2)
    gamma = np.pi * np.sin(a) / (np.cos(a) if how == "plunge" else 1.0)
    assert cl == pytest.approx(exact, rel=1.5e-3)
    assert cl == pytest.approx(2 * np.pi * a, rel=1e-2)
    assert hist.bound_circulation[-1] == pytest.approx(gamma, rel=1.5e-3)
    assert abs(cl - hist.lift[-2] / 0.5) < 1e-4 * cl  # steady


# ------------------------------------------------------------------ 2. Wagner
@pytest.fixture(scope="module")
def wagner_run():
    a = np.radians(2.0)
    params = UVLMParameters(n_panels=20, n_wake=1000, air_density=1.0)  # nothing dropped
    hist = simulate_plate(1.0, 0.05, 301, 1.0, pitch=lambda t: (a, 0.0), params=params, cutoff=POTENTIAL)
    s = 2 * hist.time
    return s, hist.lift / 0.5 / (2 * np.pi * np.sin(a) * np.cos(a) ** 2), hist


def test_wagner_lift_build_up(wagner_run):
    """Impulsive start at 2 deg, U dt = 0.05 c, 20 panels, whole wake, s = 2Ut/c in [1, 30].
    The first step's added-mass spike (a discrete delta function) is excluded here. Measured
    max |UVLM - phi|: 0.0126 against the exact Wagner function (at s = 1; 0.0034 for s >= 5; the
    error is the first-order added-mass over-count and halves with dt and panel length together),
    0.019 against Jones (whose own deviation is up to 0.0066). Tolerances 0.015, 0.004, 0.022."""
    s, ratio, _ = wagner_run
    m = (s >= 1 - 1e-9) & (s <= 30 + 1e-9)
    exact = np.array([wagner(x) for x in s[m]])
    err = ratio[m] - exact
    assert np.abs(err).max() < 0.015
    assert np.abs(err[s[m] >= 5 - 1e-9]).max() < 0.004
    assert np.abs(ratio[m] - jones(s[m])).max() < 0.022
    assert np.all(np.diff(ratio[2:]) > 0)  # monotone build-up after the start-up steps (BDF1 at steps 0, 1)
    assert abs(ratio[m][-1] - exact[-1]) < 5e-4


def test_first_step_spike_is_the_added_mass_impulse(wagner_run):
    """The excluded spike: an impulsive start sets the added mass pi rho b^2 moving at U sin(a)
    normal to the plate, an impulse pi rho b^2 U sin(a) (lift component x cos a) that the first
    step (BDF1 of Gamma / dt) delivers. Measured C_l[0] dt / impulse = 1.075 (1.034 at dt = 0.025,
    40 panels: the same first-order over-count); tolerance 12 %."""
    _s, ratio, hist = wagner_run
    a = np.radians(2.0)
    impulse = np.pi * 0.25 * np.sin(a) * np.cos(a) / 0.5
    assert ratio[0] > 4  # a spike, not part of the Wagner curve
    assert hist.lift[0] / 0.5 * 0.05 == pytest.approx(impulse, rel=0.12)


def test_wagner_tail_needs_the_whole_wake():
    """With every vortex kept, the lift approaches steady like the exact Wagner function,
    1 - phi ~ 1/s (the starting vortex at distance Ut), not like Jones's exponentials: at s = 80,
    phi = 0.9863, Jones 0.9957. Measured UVLM (U dt = 0.1 c, 10 panels) within 2e-4 of phi;
    tolerance 1e-3, and at least 0.7 % below Jones."""
    a = np.radians(2.0)
    params = UVLMParameters(n_panels=10, n_wake=1000, air_density=1.0)
    hist = simulate_plate(1.0, 0.1, 401, 1.0, direction=a, params=params, cutoff=POTENTIAL)
    ratio = hist.lift[-1] / 0.5 / (2 * np.pi * np.sin(a) * np.cos(a) ** 2)
    s = 2 * hist.time[-1]
    assert s == pytest.approx(80.0)
    assert ratio == pytest.approx(wagner(s), abs=1e-3)
    assert jones(s) - ratio > 0.007


# ------------------------------------------------------------------ 3. Kelvin
@pytest.mark.parametrize("cutoff", [POTENTIAL, 0.25])
def test_kelvin_total_circulation_is_zero_at_every_step(cutoff):
    """Bound + every vortex ever shed = 0 at every step (Eq. 26), also after the wake is cut to its
    newest 30 vortices (the kept wake alone then no longer balances the bound circulation)."""
    w = 1.0
    params = UVLMParameters(n_panels=12, n_wake=30, air_density=1.0)
    hist = simulate_plate(1.0, 0.05, 250, 1.0, direction=0.02, pivot=0.4, params=params, cutoff=cutoff,
                          plunge=lambda t: (0.05 * np.sin(w * t), 0.05 * w * np.cos(w * t)),
                          pitch=lambda t: (0.1 * np.sin(w * t + 1), 0.1 * w * np.cos(w * t + 1)))
    scale = np.abs(hist.bound_circulation).max()
    assert scale > 0.05
    assert np.abs(hist.bound_circulation + hist.wake_circulation).max() < 1e-12 * scale
    assert np.allclose(hist.bound_circulation, hist.gamma.sum(axis=1), rtol=0, atol=1e-14)
    assert len(hist.wake) == 30
    assert abs(hist.bound_circulation[-1] + hist.wake[:, 2].sum()) > 1e-3 * scale  # vortices were dropped


# ------------------------------------------------------------------ 4. Theodorsen
CASES = [(k, m, p) for k in (0.1, 0.3, 0.5, 1.0) for m, p in (("plunge", 0.25), ("pitch", 0.25), ("pitch", 0.5))]


@pytest.mark.parametrize("k, motion, pivot", CASES)
def test_theodorsen_harmonic_lift(k, motion, pivot):
    """First harmonic of C_L over the last period (of 3; of 2 at k = 0.1), h0 = 0.01 c, alpha0 =
    1 deg, the whole wake kept (2-3 wavelengths; truncating it is worse: see the script), U dt =
    panel length = c/20 (c/10 at k = 0.1). Measured amplitude errors within 0.05 % for k <= 0.5,
    +0.1 % (0.75), +0.2-0.25 % (1.0), phases within 0.1 deg; tolerances: amplitude 0.5 %, phase
    0.3 deg. (With the printed Eq. 27 term Σ_{j<=i} Γ_j the amplitude is 1.3-1.5 % high at k = 0.5
    and 2.3-3.1 % at k = 1: the script's table.) The bound circulation matches Theodorsen's
    (Kelvin + Kutta) to 0.35 %, with a phase lead of w dt / 4 (the shed vortex sits at a quarter
    of its step)."""
    r = harmonic(k, motion, pivot, **resolution(k))
    assert abs(r["amp"]) < 5e-3
    assert abs(r["phase"]) < 0.3
    quarter_step = np.degrees(2 * k * resolution(k)["dt"] / 4)
    assert abs(r["gamma_amp"]) < 5e-3
    assert abs(r["gamma_phase"] - quarter_step) < 0.25


@pytest.mark.parametrize("k", [0.1, 1.0])
def test_paper_cutoff_leaves_the_small_amplitude_lift_unchanged(k):
    """The cut-off (Eq. 24) regularises only the wake's convection (module docstring). For a nearly
    flat wake that moves the vortices but changes the plate's loads only at second order in the
    amplitude: the paper's r_co = 0.25 c changes Theodorsen's first harmonic by < 1e-5 in amplitude
    and < 0.001 deg in phase (measured, plunge, h0 = 0.01 c), while the final wake positions move
    by about 0.1 c. (An earlier version also cut off the wake's influence on the plate; there 0.25 c
    overestimated the amplitude by +0.6 % at k = 0.1 and +15.5 % at k = 1.) Tolerances 1e-3, 0.05 deg."""
    a = harmonic(k, "plunge", **resolution(k))
    b = harmonic(k, "plunge", cutoff=0.25, **resolution(k))
    assert abs(a["amp"] - b["amp"]) < 1e-3
    assert abs(a["phase"] - b["phase"]) < 0.05
    assert np.abs(a["hist"].wake[:, :2] - b["hist"].wake[:, :2]).max() > 0.02  # the cut-off did act


# ------------------------------------------------------------------ 5. convergence
@pytest.mark.parametrize("motion", ["plunge", "pitch"])
def test_theodorsen_error_falls_with_panels(motion):
    """k = 1, U dt = 0.05 c: 5, 10, 20 panels give amplitude errors +5.8, +2.7, +0.25 % (plunge;
    pitch +5.3, +2.5, +0.22 %). Asserted: each halving of the panel length cuts the amplitude error
    by at least 1.8 and the 20-panel error is below 0.5 %. (At 40 panels and the same dt the error
    changes sign, -1.2 %: dt alone then limits, see the next tests.)"""
    r = [harmonic(1.0, motion, dt=0.05, n_panels=n) for n in (5, 10, 20)]
    amp = np.abs([x["amp"] for x in r])
    assert np.all(amp[:-1] / amp[1:] > 1.8) and amp[-1] < 5e-3


@pytest.mark.parametrize("motion", ["plunge", "pitch"])
def test_theodorsen_error_is_first_order_in_dt_with_panels(motion):
    """dt halved with the panel length (U dt = c/N): N = 10, 20, 40 give amplitude errors +1.0,
    +0.25, +0.06 % and phase errors 0.27, 0.08, 0.02 deg (plunge, k = 1; pitch +0.8, +0.22,
    +0.07 %): about second order. Asserted: the errors fall by at least 2.5 per halving."""
    r = [harmonic(1.0, motion, dt=0.1 / 2**i, n_panels=10 * 2**i) for i in range(3)]
    amp, ph = np.abs([x["amp"] for x in r]), np.abs([x["phase"] for x in r])
    assert np.all(amp[:-1] / amp[1:] > 2.5) and np.all(ph[:-1] / ph[1:] > 2.5)


def test_dt_refinement_at_fixed_panels_is_capped_by_the_panel_error():
    """Refining dt alone does not converge to Theodorsen: with 20 panels at k = 1 the plunge
    amplitude error goes 3.1, 4.9, 6.6 % for U dt = 0.05, 0.025, 0.0125 c (the newest wake vortex
    ends up far nearer the last control point than the panel length; the bound circulation error
    grows to 3.6 %). It stays O(panel length): asserted below 8 %, the 40-panel run at the finest
    dt about half of it, and the U dt = panel length run the best of the three."""
    amp = [harmonic(1.0, "plunge", dt=dt, n_panels=20)["amp"] for dt in (0.05, 0.025, 0.0125)]
    assert max(amp) < 0.08 and amp[0] == min(amp)
    fine = harmonic(1.0, "plunge", dt=0.0125, n_panels=40)["amp"]
    assert 0.35 < fine / amp[2] < 0.65


# ------------------------------------------------------------------ 6. input checks
def test_simulate_plate_rejects_bad_input():
    p = UVLMParameters(n_panels=4, n_wake=10, air_density=1.0)
    with pytest.raises(ValueError, match="too large.*cross the plate"):
        simulate_plate(1.0, 1.5, 10, 1.0, params=p)
    with pytest.raises(ValueError, match="chord"):
        simulate_plate(0.0, 0.05, 10, 1.0, params=p)
    with pytest.raises(ValueError, match="chord"):
        simulate_plate(float("nan"), 0.05, 10, 1.0, params=p)
    for dt in (0.0, -0.1, float("inf")):
        with pytest.raises(ValueError, match="dt"):
            simulate_plate(1.0, dt, 10, 1.0, params=p)
    for n in (0, -3, 2.5):
        with pytest.raises(ValueError, match="n_steps"):
            simulate_plate(1.0, 0.05, n, 1.0, params=p)
    with pytest.raises(ValueError, match="speed"):
        simulate_plate(1.0, 0.05, 10, -1.0, params=p)
    for cutoff in (0.0, -0.25, float("nan")):  # the override must be checked like params.cutoff
        with pytest.raises(ValueError, match="cutoff"):
            simulate_plate(1.0, 0.05, 10, 1.0, params=p, cutoff=cutoff)
    for kw in ({"n_panels": 0}, {"n_wake": 0}, {"cutoff": 0.0}, {"n_panels": 2.5}, {"n_wake": True}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            UVLMParameters(**kw)
    h = simulate_plate(1.0, 1.0, 3, 1.0, params=p, direction=0.05)  # U dt = c is the limit, allowed
    assert np.all(np.isfinite(h.lift))


# ------------------------------------------------------------------ the validation script
def test_validation_script_fast(tmp_path):
    mod = load_script("scripts/validation/uvlm2d_validation.py")
    r = mod.main(fast=True)
    assert r["wagner"][0]["max_err_exact_1_30"] < 0.015 and r["wagner"][0]["kelvin"] < 1e-12
    for t in r["theodorsen"]:
        assert abs(t["amp_error"]) < 5e-3 and abs(t["phase_error_deg"]) < 0.3
        assert t["amp_error_printed_term"] > t["amp_error"]  # the printed Eq. 27 term over-counts
    for key in ("plunge@0.25", "pitch@0.25"):
        assert r["convergence"][key]["rate_joint_amp"] > 1.2
    paths = mod._figures(r, tmp_path)
    assert [p.name for p in paths] == ["wagner.png", "theodorsen.png", "convergence.png"]
    assert all(p.stat().st_size > 20_000 for p in paths)
