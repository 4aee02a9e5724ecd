"""The 3D lattice's vortex-core options (UVLM3DParameters): core law, bound core, core growth.

The defaults fly the pinned flight bit for bit; every other option value changes it; the algebraic
kernel and the grown cores are the formulas their docstrings write; bad values are refused.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pin_flights
import pytest
from conftest import load_script

from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.uvlm3d import BOUND_CORE, LAMB_OSEEN, UVLM3DParameters, planform_lattice, simulate_wing
from flapwing.rom.uvlm3d.biot_savart import induced_velocity_algebraic, induced_velocity32_algebraic

PAPER = Kinematics.harmonic()
PIN = "uvlm3d_flexible"
REF = np.load(pin_flights.OUT)
#: every option at its default, spelled out
DEFAULTS = {"core_law": "vatistas", "bound_core": BOUND_CORE, "bound_core_law": "vatistas",
            "newest_line_core": "bound", "convection_core": "wake", "squire_coefficient": 0.0, "core_age": "line",
            "wake_viscosity": 0.0}
#: one other value of each option (core_age only matters when the cores grow: with ν_w)
OTHERS = [{"core_law": "algebraic"}, {"bound_core": 0.03}, {"bound_core_law": "algebraic"},
          {"newest_line_core": "wake"}, {"convection_core": "own"}, {"squire_coefficient": 1e-4},
          {"wake_viscosity": 6e-5}, {"wake_viscosity": 6e-5, "core_age": "ring"}]


@pytest.fixture(scope="module")
def pinned():
    """The pinned uvlm3d flight's wing, its parameters and settings, and the flight at the defaults."""
    E, _, aero_kw, kw = pin_flights.cases()[PIN]
    model = pin_flights.wing(E)
    params = UVLM3DParameters(**aero_kw)
    settings = FlightSettings(wingbeats=kw["wingbeats"], steps_per_wingbeat=kw["steps_per_wingbeat"])
    return model, params, settings, fly(model, PAPER, replace(params, **DEFAULTS), settings=settings)


def test_the_defaults_fly_the_pinned_flight(pinned):
    """Every core option given at its default value: the pinned histories, bit for bit on the CPU
    that wrote the pins (else to 1e-12)."""
    r = pinned[3]
    exact = str(REF[pin_flights.HOST_KEY]) == pin_flights.host_cpu()
    for field in pin_flights.FIELDS:
        got, ref = getattr(r, field), REF[f"{PIN}/{field}"]
        if exact:
            assert np.array_equal(got, ref), field
        else:
            assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max(), field


@pytest.mark.parametrize("options", OTHERS, ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items()))
def test_every_core_option_changes_the_flight(pinned, options):
    """Each option's other value moves the flexible wing's force history by more than 1e-6 and less
    than its peak (measured: 2 % for ν_w to 67 % for the newest line with the wake's core, which then
    no longer cancels the bound trailing-edge segments; the hovering wake amplifies every change)."""
    model, params, settings, default = pinned
    r = fly(model, PAPER, replace(params, **options), settings=settings)
    assert np.isfinite(r.force_wing).all()
    change = np.abs(r.force_wing - default.force_wing).max() / np.abs(default.force_wing).max()
    assert 1e-6 < change < 1.0


def _plain_algebraic(points, a, b, rc):
    """Velocity (n, 3) of one segment a -> b at unit strength with the algebraic core (PteraSoftware's
    1/(h² + r_c²)), plain numpy."""
    r1, r2, r0 = points - a, points - b, b - a
    c = np.cross(r1, r2)
    d = r1 @ r0 / np.linalg.norm(r1, axis=1) - r2 @ r0 / np.linalg.norm(r2, axis=1)
    return c * (d / ((c * c).sum(1) + (rc * np.linalg.norm(r0)) ** 2) / (4 * np.pi))[:, None]


def test_algebraic_kernel_is_its_formula():
    """The algebraic core law's compiled kernels against plain numpy, within and outside the core:
    double precision to 1e-12, single to 1e-5 of the largest velocity."""
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=(2, 20, 3))
    rc = rng.uniform(0.05, 0.5, 20)
    seg = np.zeros((8, 20))
    seg[:3], seg[3:6], seg[6] = a.T, b.T, rng.normal(size=20)
    seg[7] = (rc * np.linalg.norm(b - a, axis=1)) ** 4
    targets = np.concatenate([rng.normal(size=(40, 3)), 0.5 * (a + b) + 0.01 * rng.normal(size=(20, 3))])
    ref = sum(g * _plain_algebraic(targets, a[k], b[k], rc[k]) for k, g in enumerate(seg[6]))
    v64 = np.zeros_like(targets)
    induced_velocity_algebraic(targets, seg, 20, v64)
    assert v64 == pytest.approx(ref, rel=1e-12, abs=1e-12 * np.abs(ref).max())
    v32 = np.zeros(targets.shape, np.float32)
    induced_velocity32_algebraic(targets.astype(np.float32), seg.astype(np.float32), 20, v32)
    assert np.abs(v32 - ref).max() < 1e-5 * np.abs(ref).max()


def _core_radius(seg, k):
    """The core radius [m] of segment k (row 7 is (r_c |b - a|)⁴)."""
    return seg[7, k] ** 0.25 / np.linalg.norm(seg[3:6, k] - seg[:3, k])


@pytest.mark.parametrize("core_age, newest_line_core", [("line", "bound"), ("ring", "wake")])
def test_grown_cores_are_the_lamb_oseen_squire_formula(core_age, newest_line_core):
    """After 10 steps of a plunging rectangle, every wake segment's core in the last solve is
    r_c² = r_c0² + 4 λ (ν_w + a |Γ|) age dt with |Γ| its ring's strength (a chordwise segment: the
    mean of its two rings') and its age by line or by ring (UVLM3DParameters); the newest line has
    the bound core, or with ``newest_line_core="wake"`` the wake's, aged."""
    nc, ns, n, dt = 3, 4, 10, 0.05
    lat = planform_lattice(np.linspace(0.0, 2.0, ns + 1), np.zeros(ns + 1), np.ones(ns + 1), nc)
    p = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, air_density=1.0, wake_viscosity=2e-3,
                         squire_coefficient=0.05, core_age=core_age, newest_line_core=newest_line_core)
    t = np.arange(n) * dt
    free = np.column_stack([np.ones(n), np.zeros(n), 0.2 * np.sin(3 * t)])
    kept = {}

    def callback(k, st):  # the last solve's segments, and the wake strengths it saw (before its shedding)
        if k == n - 2:
            kept["gamma"] = st.wake_gamma.copy()
        if k == n - 1:
            kept["seg"] = st.seg.copy()

    simulate_wing(lat, dt, n, freestream=free, params=p, callback=callback)
    seg, gam = kept["seg"], np.abs(kept["gamma"])
    nw = n - 1  # rings at the last solve
    rc0, rc_bound = p.core_radius * lat.mean_chord, p.bound_core * lat.mean_chord
    rate = 4 * LAMB_OSEEN * dt * (p.wake_viscosity + p.squire_coefficient * gam)  # (nw + 1, ns) per ring
    by_ring = core_age == "ring"
    for i in range(nw + 1):  # spanwise lines, the newest first
        for j in range(ns):
            r = min(i, nw - 1)
            if i == 0 and newest_line_core == "bound":
                expected = rc_bound
            else:
                expected = np.sqrt(rc0**2 + rate[r, j] * ((r + 1) if by_ring else i))
            assert _core_radius(seg, i * ns + j) == pytest.approx(expected, rel=1e-9)
    c0 = (nw + 1) * ns
    for j in range(ns + 1):  # chordwise segments
        for i in range(nw):
            mean = 0.5 * (rate[i, max(j - 1, 0)] + rate[i, min(j, ns - 1)])
            expected = np.sqrt(rc0**2 + mean * ((i + 1) if by_ring else (i + 0.5)))
            assert _core_radius(seg, c0 + j * nw + i) == pytest.approx(expected, rel=1e-9)


def test_the_budget_script_sets_options_and_runs_ours_without_pterasoftware():
    """scripts/peers/peer_pterasoftware_budget.py builds PteraSoftware's choices as options (no
    source of ours read or patched): each variant is a valid UVLM3DParameters and flies ours
    (a small case), and the variants differ from ours and from each other."""
    budget = load_script("scripts/peers/peer_pterasoftware_budget.py")
    both = budget.PTERA_BOUND_OPTIONS | budget.PTERA_WAKE_OPTIONS
    variants = {"ours": None, "bound": budget.PTERA_BOUND_OPTIONS, "both": both,
                "newest bound": both | budget.NEWEST_LINE_BOUND}
    forces = []
    for options in variants.values():
        run = budget.run_ours(24, 1, options, nc=4, ns=2)
        assert run["params"] == replace(run["params"], **(options or {}))
        assert np.isfinite(run["force"]).all() and np.isfinite(run["te_vel"]).all()
        forces.append(run["force"])
    assert not any(np.array_equal(a, b) for k, a in enumerate(forces) for b in forces[k + 1:])


@pytest.mark.parametrize("kwargs, match", [
    ({"core_law": "lamb-oseen"}, "^core_law must be one of 'vatistas', 'algebraic', got 'lamb-oseen'$"),
    ({"core_law": None}, "^core_law must be one of"),
    ({"bound_core_law": "Vatistas"}, "^bound_core_law must be one of"),
    ({"bound_core": 0.0}, "^bound_core must be a positive fraction of the mean chord, got 0.0$"),
    ({"bound_core": -1e-3}, "^bound_core must be a positive"),
    ({"bound_core": float("nan")}, "^bound_core must be a positive"),
    ({"bound_core": True}, "^bound_core must be a positive"),
    ({"bound_core": "0.03"}, "^bound_core must be a positive"),
    ({"newest_line_core": "aged"}, "^newest_line_core must be one of 'bound', 'wake', got 'aged'$"),
    ({"convection_core": "bound"}, "^convection_core must be one of 'wake', 'own'"),
    ({"core_age": 1}, "^core_age must be one of 'line', 'ring', got 1$"),
    ({"squire_coefficient": -1e-4}, "^squire_coefficient must be finite and >= 0"),
    ({"squire_coefficient": float("inf")}, "^squire_coefficient must be finite and >= 0"),
    ({"core_radius": True}, "^core_radius must be a positive"),
])
def test_bad_core_options_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        UVLM3DParameters(**kwargs)
