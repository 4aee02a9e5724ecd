"""Validation of the 2D UVLM (rom/uvlm2d.py) against Wagner and Theodorsen (numbers for VALIDATION.md).

A rigid flat plate, c = U = rho = 1, in potential flow (cut-off 1e-3 c unless stated):

* Wagner: impulsive start at alpha = 2 deg; C_l / (2 pi sin(a) cos(a)^2) against the exact Wagner
  function (from Theodorsen's C(k) by Garrick's Fourier relation, NACA Rep. 629, 1938) and R. T.
  Jones's approximation 1 - 0.165 exp(-0.0455 s) - 0.335 exp(-0.3 s) (NACA Rep. 681, 1940);
* Theodorsen (NACA Rep. 496, 1935): harmonic plunge h = h0 sin(wt) (h0 = 0.01 c) and pitch
  alpha0 sin(wt) (alpha0 = 1 deg) about the quarter and the mid chord, k = w c / (2U); first
  harmonic of C_L (least squares on cos, sin, 1, t over the last full period) against
  L = pi rho b^2 (h''_down + U a' - b a a'') + 2 pi rho U b C(k) [h'_down + U alpha + b (1/2 - a) alpha'];
* convergence in panels (fixed dt), in dt and panels together (U dt = panel length), and in dt at
  fixed panels; the effect of the paper's cut-off 0.25 c and of truncating the wake;
* a diagnostic of the pressure's unsteady term: replacing sum_{j<=i} Gamma_j by the panel-mean
  potential jump sum_{j<i} Gamma_j + Gamma_i / 2 (post hoc, from the bound-circulation history).

    python scripts/validation/uvlm2d_validation.py [out_dir] [--fast] [--json]

writes wagner.png, theodorsen.png and convergence.png into out_dir (default uvlm2d-validation/).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import quad
from scipy.special import hankel2e, sici

from flapwing.rom.uvlm2d import UVLMParameters, simulate_plate

CHORD = SPEED = RHO = 1.0
H0 = 0.01 * CHORD  # plunge amplitude
A0 = np.radians(1.0)  # pitch amplitude
ALPHA_WAGNER = np.radians(2.0)
CUTOFF = 1e-3
MOTIONS = (("plunge", 0.25), ("pitch", 0.25), ("pitch", 0.5))


# ---------------------------------------------------------------- theory
def theodorsen(k: float) -> complex:
    """C(k) = H1(k) / (H1(k) + i H0(k)), Hankel functions of the second kind (scaled: same ratio)."""
    if k == 0:
        return 1.0 + 0.0j
    h0, h1 = hankel2e(0, k), hankel2e(1, k)
    return complex(h1 / (h1 + 1j * h0))


def wagner(s: float) -> float:
    """Exact Wagner function, phi(s) = 1 + (2/pi) int_0^inf (F(k) - 1)/k sin(ks) dk (F = Re C)."""
    if s <= 0:
        return 0.5
    big = 200.0
    f = lambda k: (theodorsen(k).real - 1.0) / k if k > 0 else -np.pi / 2  # noqa: E731
    val = quad(f, 0.0, big, weight="sin", wvar=s, limit=2000)[0]
    tail = -0.5 * (np.pi / 2 - sici(big * s)[0])  # F = 1/2 beyond k = 200
    return 1.0 + 2.0 / np.pi * (val + tail)


def jones(s):
    return 1.0 - 0.165 * np.exp(-0.0455 * np.asarray(s)) - 0.335 * np.exp(-0.3 * np.asarray(s))


def theodorsen_cl(k: float, motion: str, pivot: float = 0.25) -> complex:
    """Complex amplitude of C_L(t) = Re(CL e^{iwt}) for h = H0 sin(wt) (up) or alpha = A0 sin(wt)."""
    b = CHORD / 2
    w = 2 * SPEED * k / CHORD
    a = 2 * pivot - 1  # pivot from mid-chord in semichords, positive aft
    sin = -1j  # sin(wt) = Re(-i e^{iwt})
    hdown, alpha = (-H0 * sin, 0.0) if motion == "plunge" else (0.0, A0 * sin)
    hd, hdd, ad, add = 1j * w * hdown, -w * w * hdown, 1j * w * alpha, -w * w * alpha
    lift = (np.pi * RHO * b * b * (hdd + SPEED * ad - b * a * add)
            + 2 * np.pi * RHO * SPEED * b * theodorsen(k) * (hd + SPEED * alpha + b * (0.5 - a) * ad))
    return complex(lift / (0.5 * RHO * SPEED**2 * CHORD))


def motion_amplitude(motion: str) -> complex:
    """Complex amplitude of the motion (h / c or alpha [rad]) on the same e^{iwt} convention."""
    return -1j * (H0 / CHORD if motion == "plunge" else A0)


# ---------------------------------------------------------------- UVLM runs
def resolution(k: float) -> tuple[float, int, int]:
    """(dt, n_panels, periods): U dt = panel length (c/20) for k >= 0.2, c/10 at k < 0.2 (run time)."""
    return (0.1, 10, 2) if k < 0.2 else (0.05, 20, 3 if k >= 0.3 else 2)


def bdf2(g: np.ndarray, dt: float) -> np.ndarray:
    """The backward differences plate_step uses (first order on the first two steps)."""
    d = np.empty_like(g)
    d[0] = g[0] / dt
    d[1] = (g[1] - g[0]) / dt
    d[2:] = (1.5 * g[2:] - 2.0 * g[1:-1] + 0.5 * g[:-2]) / dt
    return d


def fit_first_harmonic(t: np.ndarray, y: np.ndarray, w: float) -> complex:
    """Y with y ~ Re(Y e^{iwt}) + c0 + c1 t, least squares over the last full period."""
    m = t >= t[-1] - 2 * np.pi / w * (1 - 1e-9)
    tm = t[m]
    basis = np.column_stack([np.cos(w * tm), np.sin(w * tm), np.ones_like(tm), tm - tm.mean()])
    c = np.linalg.lstsq(basis, y[m], rcond=None)[0]
    return complex(c[0] - 1j * c[1])


def harmonic(k: float, motion: str, pivot: float = 0.25, dt: float | None = None, n_panels: int | None = None,
             periods: int | None = None, cutoff: float = CUTOFF, n_wake: int | None = None) -> dict:
    """UVLM first harmonic of C_L against Theodorsen; n_wake None keeps every vortex shed."""
    d0, n0, p0 = resolution(k)
    dt, n_panels, periods = dt or d0, n_panels or n0, periods or p0
    w = 2 * SPEED * k / CHORD
    n = int(round(periods * 2 * np.pi / w / dt)) + 1
    params = UVLMParameters(n_panels=n_panels, n_wake=n_wake or n + 1, air_density=RHO)
    amp = H0 if motion == "plunge" else A0
    f = lambda t: (amp * np.sin(w * t), amp * w * np.cos(w * t))  # noqa: E731
    kw = {"plunge": f} if motion == "plunge" else {"pitch": f}
    t0 = time.perf_counter()
    hist = simulate_plate(CHORD, dt, n, SPEED, pivot=pivot, params=params, cutoff=cutoff, **kw)
    seconds = time.perf_counter() - t0
    q = 0.5 * RHO * SPEED**2 * CHORD
    cl = fit_first_harmonic(hist.time, hist.lift / q, w)
    # diagnostic: the printed Eq. 27 / Katz & Plotkin 13.37 unsteady term Σ_{j<=i} Γ_j instead of our
    # panel-mean Σ_{j<i} Γ_j + Γ_i / 2 (uniform panels, lift ~ normal force): add the half back
    theta = A0 * np.sin(w * hist.time) if motion == "pitch" else 0.0
    corr = hist.lift + RHO * 0.5 * (CHORD / n_panels) * bdf2(hist.bound_circulation, dt) * np.cos(theta)
    cl_mid = fit_first_harmonic(hist.time, corr / q, w)
    th = theodorsen_cl(k, motion, pivot)
    return {"k": k, "motion": motion, "pivot": pivot, "dt": dt, "n_panels": n_panels, "periods": periods,
            "cutoff": cutoff, "n_wake": params.n_wake, "steps": n, "seconds": seconds,
            "cl_uvlm": cl, "cl_theory": th, "amp_error": abs(cl) / abs(th) - 1,
            "phase_error_deg": float(np.degrees(np.angle(cl / th))),
            "amp_error_printed_term": abs(cl_mid) / abs(th) - 1,
            "phase_error_printed_term_deg": float(np.degrees(np.angle(cl_mid / th)))}


def wagner_run(dt: float, n_panels: int, s_max: float = 40.0, n_wake: int | None = None) -> dict:
    n = int(round(s_max * CHORD / (2 * SPEED * dt))) + 1
    params = UVLMParameters(n_panels=n_panels, n_wake=n_wake or n + 1, air_density=RHO)
    t0 = time.perf_counter()
    hist = simulate_plate(CHORD, dt, n, SPEED, pitch=lambda t: (np.full_like(t, ALPHA_WAGNER), np.zeros_like(t)),
                          params=params, cutoff=CUTOFF)
    seconds = time.perf_counter() - t0
    s = 2 * SPEED * hist.time / CHORD
    steady = 2 * np.pi * np.sin(ALPHA_WAGNER) * np.cos(ALPHA_WAGNER) ** 2  # lumped vortex, no LE suction
    ratio = hist.lift / (0.5 * RHO * SPEED**2 * CHORD) / steady
    exact = np.array([wagner(x) for x in s])
    m = (s >= 1 - 1e-9) & (s <= 30 + 1e-9)
    m5 = (s >= 5 - 1e-9) & (s <= 30 + 1e-9)
    kelvin = np.abs(hist.bound_circulation + hist.wake_circulation).max() / np.abs(hist.bound_circulation).max()
    # the excluded first step: its impulse against the added-mass impulse pi rho b^2 U sin(a) (lift component)
    impulse = ratio[0] * steady * dt
    added_mass = np.pi * (CHORD / 2) ** 2 * SPEED * np.sin(ALPHA_WAGNER) * np.cos(ALPHA_WAGNER) / (0.5 * CHORD * SPEED**2)
    return {"dt": dt, "n_panels": n_panels, "s": s, "ratio": ratio, "exact": exact, "seconds": seconds,
            "max_err_exact_1_30": float(np.abs(ratio - exact)[m].max()),
            "max_err_exact_5_30": float(np.abs(ratio - exact)[m5].max()),
            "max_err_jones_1_30": float(np.abs(ratio - jones(s))[m].max()),
            "jones_vs_exact_1_30": float(np.abs(jones(s) - exact)[m].max()),
            "kelvin": float(kelvin), "first_step_impulse": float(impulse), "added_mass_impulse": float(added_mass)}


def _rate(h, e) -> float:
    return float(np.polyfit(np.log(h), np.log(np.abs(e)), 1)[0])


def main(fast: bool = False) -> dict:
    t_start = time.perf_counter()
    out: dict = {}
    # Wagner
    wag = [wagner_run(0.05, 20)] + ([] if fast else [wagner_run(0.1, 10), wagner_run(0.025, 40)])
    out["wagner"] = wag
    # Theodorsen table
    ks = (0.1, 0.5, 1.0) if fast else (0.1, 0.2, 0.3, 0.5, 0.75, 1.0)
    out["theodorsen"] = [harmonic(k, m, p) for k in ks for m, p in MOTIONS]
    out["cutoff_025"] = [harmonic(k, m, p, cutoff=0.25) for k in ks for m, p in MOTIONS[:2]]
    # convergence at k = 1 (the hardest case), plunge and quarter-chord pitch
    conv = {}
    for m, p in MOTIONS[:2]:
        panels = [harmonic(1.0, m, p, dt=0.05, n_panels=n) for n in ((5, 10, 20) if fast else (5, 10, 20, 40))]
        joint = [harmonic(1.0, m, p, dt=0.1 / 2**i, n_panels=10 * 2**i) for i in range(3 if fast else 4)]
        fixed = [harmonic(1.0, m, p, dt=dt, n_panels=20) for dt in ((0.05, 0.025) if fast else (0.1, 0.05, 0.025, 0.0125))]
        conv[f"{m}@{p}"] = {
            "panels_dt0.05": panels, "rate_panels": _rate([1 / r["n_panels"] for r in panels[:3]],
                                                         [r["amp_error"] for r in panels[:3]]),
            "joint_Udt=ds": joint,
            "rate_joint_amp": _rate([r["dt"] for r in joint], [r["amp_error"] for r in joint]),
            "rate_joint_phase": _rate([r["dt"] for r in joint], [r["phase_error_deg"] for r in joint]),
            "dt_at_20_panels": fixed}
    out["convergence"] = conv
    # wake truncation at k = 0.5 (wavelength U 2 pi / w = pi c / k = 6.28 c)
    lam = np.pi * CHORD / 0.5
    trunc = [harmonic(0.5, "plunge", 0.25, periods=8, n_wake=int(round(nl * lam / (0.05 * SPEED))))
             for nl in ((1, 2, 4) if fast else (1, 2, 3, 4, 6))]
    trunc.append(harmonic(0.5, "plunge", 0.25, periods=8))
    for r, nl in zip(trunc, list((1, 2, 4) if fast else (1, 2, 3, 4, 6)) + [None]):
        r["wake_wavelengths"] = nl
    out["truncation_k0.5"] = trunc
    out["seconds"] = time.perf_counter() - t_start
    return out


# ---------------------------------------------------------------- report
def _pct(x):
    return f"{100 * x:+.2f} %"


def _print(r: dict) -> None:
    print("Wagner (alpha = 2 deg), C_l / (2 pi sin a cos^2 a) against phi(s), s = 2Ut/c in [1, 30]:")
    print("| dt U/c | panels | max err vs exact | s in [5, 30] | max err vs Jones | Jones vs exact | Kelvin | "
          "1st-step impulse / added mass |")
    print("|---|---|---|---|---|---|---|---|")
    for w in r["wagner"]:
        print(f"| {w['dt']} | {w['n_panels']} | {w['max_err_exact_1_30']:.4f} | {w['max_err_exact_5_30']:.4f} | "
              f"{w['max_err_jones_1_30']:.4f} | {w['jones_vs_exact_1_30']:.4f} | {w['kelvin']:.1e} | "
              f"{w['first_step_impulse'] / w['added_mass_impulse']:.3f} |")
    print("\nTheodorsen, first harmonic of C_L (h0 = 0.01 c, alpha0 = 1 deg, cut-off 1e-3 c, whole wake kept):")
    print("| k | motion | dt U/c | panels | |C_L| UVLM | |C_L| theory | amplitude error | phase error [deg] | "
          "printed Eq. 27 term amplitude error | cut-off 0.25 c amplitude error | phase [deg] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    cut = {(c["k"], c["motion"], c["pivot"]): c for c in r["cutoff_025"]}
    for t in r["theodorsen"]:
        c = cut.get((t["k"], t["motion"], t["pivot"]))
        cs = f"{_pct(c['amp_error'])} | {c['phase_error_deg']:+.2f}" if c else "- | -"
        name = "plunge" if t["motion"] == "plunge" else f"pitch @ {t['pivot']} c"
        print(f"| {t['k']} | {name} | {t['dt']} | {t['n_panels']} | {abs(t['cl_uvlm']):.5f} | {abs(t['cl_theory']):.5f} | "
              f"{_pct(t['amp_error'])} | {t['phase_error_deg']:+.2f} | {_pct(t['amp_error_printed_term'])} | {cs} |")
    print("\nConvergence at k = 1 (amplitude error, phase error [deg]):")
    for key, c in r["convergence"].items():
        print(f"  {key}: panels at dt = 0.05 c/U: " + ", ".join(
            f"N={p['n_panels']}: {_pct(p['amp_error'])} / {p['phase_error_deg']:+.2f}" for p in c["panels_dt0.05"])
            + f"  (rate {c['rate_panels']:.2f})")
        print(f"  {key}: dt and panels together (U dt = c/N): " + ", ".join(
            f"dt={p['dt']}, N={p['n_panels']}: {_pct(p['amp_error'])} / {p['phase_error_deg']:+.2f}"
            for p in c["joint_Udt=ds"]) + f"  (rates {c['rate_joint_amp']:.2f}, {c['rate_joint_phase']:.2f})")
        print(f"  {key}: dt at 20 panels: " + ", ".join(
            f"dt={p['dt']}: {_pct(p['amp_error'])} / {p['phase_error_deg']:+.2f}" for p in c["dt_at_20_panels"]))
    print("\nWake truncation, plunge k = 0.5, dt = 0.05, 20 panels, 8 periods:")
    for t in r["truncation_k0.5"]:
        nl = t["wake_wavelengths"]
        label = "whole" if nl is None else f"{nl} wavelengths ({t['n_wake']} vortices)"
        print(f"  wake {label}: {_pct(t['amp_error'])} / {t['phase_error_deg']:+.2f} deg")
    print(f"\n{r['seconds']:.1f} s")


def _figures(r: dict, folder: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    # Wagner
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True, gridspec_kw={"height_ratios": [2.2, 1]})
    s = np.linspace(0, 40, 401)
    exact = np.array([wagner(x) for x in s])
    ax.plot(s, exact, "k-", lw=1.8, label="Wagner (exact, from C(k))")
    ax.plot(s, jones(s), "k--", lw=1.2, label="Jones (1940) approximation")
    styles = {0.1: ("C3", "x"), 0.05: ("C0", "o"), 0.025: ("C2", "+")}
    for w in r["wagner"]:
        col, mk = styles.get(w["dt"], ("C1", "s"))
        m = w["s"] > 0
        every = max(1, int(round(0.5 / (2 * w["dt"]))))
        ax.plot(w["s"][m][::every], w["ratio"][m][::every], mk, color=col, ms=4, mfc="none",
                label=f"UVLM, U dt/c = {w['dt']}, {w['n_panels']} panels")
        ax2.plot(w["s"][m], w["ratio"][m] - w["exact"][m], "-", color=col, lw=1.2)
    ax.set_ylim(0.45, 1.02)
    ax.set_ylabel(r"$C_l\,/\,(2\pi \sin\alpha \cos^2\alpha)$")
    ax.set_title(r"Impulsive start, $\alpha = 2^\circ$ (first-step added-mass spike not shown)")
    ax.legend(loc="lower right", fontsize=9)
    ax.grid(alpha=0.3)
    ax2.axhline(0, color="k", lw=0.8)
    ax2.plot(s, jones(s) - exact, "k--", lw=1.0, label="Jones − exact")
    ax2.set_ylim(-0.012, 0.03)
    ax2.set_xlabel(r"$s = 2Ut/c$")
    ax2.set_ylabel("UVLM − exact")
    ax2.legend(loc="upper right", fontsize=9)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(folder / "wagner.png")
    fig.savefig(paths[-1], dpi=130)
    plt.close(fig)

    # Theodorsen
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    kk = np.linspace(0.02, 1.05, 200)
    for col, (motion, scale, unit) in enumerate((("plunge", H0 / CHORD, r"$|C_L|\,/\,(h_0/c)$"),
                                                   ("pitch", A0, r"$|C_L|\,/\,\alpha_0$ [1/rad]"))):
        pivots = (0.25,) if motion == "plunge" else (0.25, 0.5)
        for p, color in zip(pivots, ("C0", "C1")):
            th = np.array([theodorsen_cl(k, motion, p) for k in kk]) / motion_amplitude(motion)
            lab = "" if motion == "plunge" else f", pivot {p} c"
            axes[0, col].plot(kk, np.abs(th), "-", color=color, label="Theodorsen" + lab)
            axes[1, col].plot(kk, np.degrees(np.angle(th)), "-", color=color)
            rows = [t for t in r["theodorsen"] if t["motion"] == motion and t["pivot"] == p]
            ratio = np.array([t["cl_uvlm"] for t in rows]) / motion_amplitude(motion)
            kr = [t["k"] for t in rows]
            axes[0, col].plot(kr, np.abs(ratio), "o", color=color, mfc="none", label="UVLM, cut-off 0.001 c" + lab)
            axes[1, col].plot(kr, np.degrees(np.angle(ratio)), "o", color=color, mfc="none")
            rows = [t for t in r["cutoff_025"] if t["motion"] == motion and t["pivot"] == p]
            if rows:
                ratio = np.array([t["cl_uvlm"] for t in rows]) / motion_amplitude(motion)
                kr = [t["k"] for t in rows]
                axes[0, col].plot(kr, np.abs(ratio), "x", color=color, label="UVLM, cut-off 0.25 c" + lab)
                axes[1, col].plot(kr, np.degrees(np.angle(ratio)), "x", color=color)
        axes[0, col].set_title("Plunge $h = h_0 \\sin\\omega t$" if motion == "plunge"
                                else "Pitch $\\alpha = \\alpha_0 \\sin\\omega t$")
        axes[0, col].set_ylabel(unit)
        axes[1, col].set_ylabel("phase of $C_L$ from the motion [deg]")
        axes[1, col].set_xlabel(r"$k = \omega c / (2U)$")
        axes[0, col].legend(fontsize=8)
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(folder / "theodorsen.png")
    fig.savefig(paths[-1], dpi=130)
    plt.close(fig)

    # convergence
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    for key, c in r["convergence"].items():
        mk = "o" if key.startswith("plunge") else "s"
        lab = "plunge" if key.startswith("plunge") else "pitch @ c/4"
        p = c["panels_dt0.05"]
        axes[0].loglog([1 / q["n_panels"] for q in p], [abs(q["amp_error"]) for q in p], mk + "-", color="C0", mfc="none",
                       label=f"{lab}: panels, U dt = 0.05 c")
        j = c["joint_Udt=ds"]
        axes[0].loglog([1 / q["n_panels"] for q in j], [abs(q["amp_error"]) for q in j], mk + "-", color="C2", mfc="none",
                       label=f"{lab}: U dt = c/N")
        f = c["dt_at_20_panels"]
        axes[1].loglog([q["dt"] for q in f], [abs(q["amp_error"]) for q in f], mk + "-", color="C3", mfc="none",
                       label=f"{lab}: 20 panels")
        axes[1].loglog([q["dt"] for q in j], [abs(q["amp_error"]) for q in j], mk + "--", color="C2", mfc="none",
                       label=f"{lab}: U dt = c/N")
    h = np.array([0.2, 0.025])
    axes[0].loglog(h, 0.6 * h, "k:", label="slope 1")
    axes[0].set_xlabel("panel length / c")
    axes[1].set_xlabel("U dt / c")
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator

    for ax, ticks in zip(axes, ([0.0125, 0.025, 0.05, 0.1, 0.2], [0.0125, 0.025, 0.05, 0.1])):
        ax.xaxis.set_major_locator(FixedLocator(ticks))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xticklabels([f"{t:g}" for t in ticks])
        ax.set_ylabel("$|C_L|$ amplitude error, k = 1")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axes[1].set_title("dt refined at fixed panels does not converge")
    axes[0].set_title("panel refinement")
    fig.tight_layout()
    paths.append(folder / "convergence.png")
    fig.savefig(paths[-1], dpi=130)
    plt.close(fig)
    return paths


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, complex):
        return [x.real, x.imag]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.floating):
        return float(x)
    return x


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    res = main(fast="--fast" in sys.argv)
    if "--json" in sys.argv:
        print(json.dumps(_jsonable(res), indent=2))
    else:
        _print(res)
        for path in _figures(res, Path(args[0] if args else "uvlm2d-validation")):
            print("wrote", path)
