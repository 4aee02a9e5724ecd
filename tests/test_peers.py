"""The 3D ring-vortex UVLM beside PteraSoftware 5.1 (scripts/peers/peer_pterasoftware.py).

Slow, and skipped without the optional extra (``pip install -e ".[peers]"``). The reduced case
(10 chordwise x 5 spanwise panels, 72 steps per wingbeat, 2 wingbeats from rest, free stream 1 %
of the tip speed) runs in about 20 s; the tolerances come from the full comparison in
VALIDATION.md (20 x 10 panels, 72 steps, 3 wingbeats), where the two codes differ by the amounts
stated there for the reasons stated there.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import load_script


def _script():
    return load_script("scripts/peers/peer_pterasoftware.py")


def test_bad_input_refused_before_any_run():
    peer = _script()
    with pytest.raises(ValueError, match="fractions"):
        peer.main(fractions=(0.0,))
    with pytest.raises(ValueError, match="chordwise_panels"):
        peer.main(nc=0)
    with pytest.raises(ValueError, match="positive free stream"):
        peer.ptera_hover(4, 2, 8, 1, 0.0)


def _peer_with_pterasoftware():
    """The script's module, or a skip when PteraSoftware >= 5.1 is not importable (it has no
    ``__version__``, so the version comes from the installed distribution)."""
    pytest.importorskip("pterasoftware")
    peer = _script()
    try:
        peer.require_pterasoftware()
    except ImportError as e:
        pytest.skip(str(e))
    return peer


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    peer = _peer_with_pterasoftware()
    out = tmp_path_factory.mktemp("peers")
    return peer, peer.main(out, fast=True), out


@pytest.mark.slow
def test_same_wing_and_kinematics_in_both_codes():
    """The two codes fly the same lattice corners at every step (Table I in PteraSoftware's angles)."""
    peer = _peer_with_pterasoftware()
    ps = peer.require_pterasoftware()
    nc, ns, steps = 4, 3, 24
    problem = peer.ptera_problem(ps, nc, ns, steps, 1, 0.01 * peer.TIP_SPEED)
    ours = peer.ours_hover(nc, ns, steps, 1, 0.0)["corners"]
    for k, sp in enumerate(problem.steady_problems):
        assert np.abs(peer.panel_corner_grid(sp.airplanes[0].wings[0].panels) - ours[k]).max() < 1e-12


@pytest.mark.slow
def test_reduced_case_against_pterasoftware(reduced):
    """10 x 5 panels, 72 steps, 2 wingbeats, free stream 1 % of the tip speed (2026-12-15, uvlm3d as
    of e949f7a: mean lift +1.4 %, peak F_z +5.4 %, F_z history RMS difference 6.7 % of the peak). The
    bounds are the full comparison's (VALIDATION.md, 20 x 10 panels, 3 wingbeats, free streams 1e-4
    to 1e-2 of the tip speed, wingbeats 2 and 3): ours above PteraSoftware by 0.1 to 5.5 % in mean
    lift and 5.0 to 11.4 % in peak F_z, an RMS difference of 8.5 to 8.9 %, each with a margin of
    about 2 points. The peak bound is wider than the issue's 5 %, which the full case does not meet."""
    peer, r, out = reduced
    q = r["ratios"]["0.01"]
    assert abs(q["mean_lift"]) < 0.075
    assert abs(q["peak_fz"]) < 0.13
    assert q["fz_history_rms"] < 0.11
    m = r["metrics"]
    assert 3e-3 < m["ptera 0.01"]["peak_fz_n"] < 6e-3  # the "4.0 mN" of PteraSoftware, at this resolution
    # the small free stream barely matters for ours (full case, wingbeat 2: 0.1-1.6 % from true hover; here 0.3 %)
    assert m["ours 0.01"]["mean_lift_n"] == pytest.approx(m["ours hover"]["mean_lift_n"], rel=0.05)
    assert r["geometry_max_m"] < 1e-12
    assert (out / "fz_history.csv").stat().st_size > 0 and (out / "fz_history.png").stat().st_size > 0


@pytest.mark.slow
def test_budget_closes_on_pterasoftware():
    """Ours with PteraSoftware's three modelling choices (its bound core, its age-grown wake cores,
    its force formula: scripts/peers/peer_pterasoftware_budget.py, VALIDATION.md) reproduces
    PteraSoftware, while ours as committed is above it in peak F_z. 10 x 5 panels, 72 steps, 2
    wingbeats, V = 1e-4 U_tip, wingbeat 2 (2026-12-15: PteraSoftware 2.043 mN mean lift, 4.309 mN
    peak; ours +2.5 %, +7.7 %; ours with its choices +0.2 %, +0.4 %; full case -1.2 %, -0.7 %);
    about 30 s."""
    _peer_with_pterasoftware()
    budget = load_script("scripts/peers/peer_pterasoftware_budget.py")
    r = budget.closure(10, 5, 72, 2)
    ptera, ours, closed = (r[k][1] for k in ("ptera", "ours", "ours with PteraSoftware's choices"))
    assert closed[0] == pytest.approx(ptera[0], rel=0.02)
    assert closed[1] == pytest.approx(ptera[1], rel=0.02)
    assert ours[1] / ptera[1] - 1 > 0.05  # without them the peak differs: the closure is not trivial


@pytest.mark.slow
def test_impulsive_start_against_pterasoftware():
    """Impulsively started flat rectangle, AR 4, α = 5°, 4 x 8 panels, U dt = c/4, free wake in both,
    10 chords (scripts/peers/peer_impulsive_start.py --fast; about 5 s once PteraSoftware's kernels are
    compiled). Measured 2026-12-15 (uvlm3d sha256 b5e5a3a8...): C_L ours / Ptera - 1 = +0.03, -0.38,
    -0.73, -0.79 % at s = 1, 2, 5, 10 chords (the largest difference from s = 1 on, 0.79 % of
    PteraSoftware's last C_L: its bound and wake cores and its force formula, VALIDATION.md). The
    bound, 1.2 %, leaves 0.4 points above that (both codes are deterministic); it is specific to this case (the full
    AR 4 and AR 8 cases, 30 chords, reach 0.95 and 1.33 %). At s = 0+ the codes differ by their
    modelling choices, each checked apart: (1) the bound core (PteraSoftware's 0.03 c̄) raises its
    first-step circulation C_Γ by 3.4 % (bounds 2-5 %); with its initial cores cut 30-fold C_Γ
    equals ours (measured 0.004 %; bound 0.5 %); (2) the force formula: PteraSoftware's
    Kutta-Joukowski term on the trailing-edge ring line (-ρ U Γ_TE Δy at the first step) and its
    unsteady term with the ring's own strength (ρ U Γ_TE Δy / 2 more than our panel mean) put ours'
    first-step C_L above its cut-core one by C_Γ / 2 (measured 0.0681 against 0.0680; bound 2e-3).
    How it fails (measured by swapping ours' side): ours with a prescribed wake, 1.34 % from s = 1
    (first assertion on the build-up); ours with U dt = c/2, C_Γ(0+) +25 % and the C_L(0+) identity
    off by 0.23; ours with cosine spanwise spacing, C_Γ(0+) -9 %; the lattice corners are compared
    directly (a different chord, span or spacing). The build-up bound alone would pass the last two
    (1.1 and 1.0 %), which the first-step checks catch."""
    _peer_with_pterasoftware()
    imp = load_script("scripts/peers/peer_impulsive_start.py")
    r = imp.compare(4.0, 4, 8, 10.0)
    s, runs = r["summary"], r["runs"]
    assert s["geometry_max_m"] < 1e-12
    assert s["max_rel_diff_from_s1"] < 0.012
    cut = runs["ptera, cores x 0.0333"]
    g_ours, g_ptera, g_cut = runs["ours"]["cgamma"][0], runs["ptera"]["cgamma"][0], cut["cgamma"][0]
    assert g_cut == pytest.approx(g_ours, rel=5e-3)
    assert 0.02 < g_ptera / g_ours - 1 < 0.05
    assert runs["ours"]["cl"][0] - cut["cl"][0] == pytest.approx(0.5 * g_ours, abs=2e-3)
    # physics: the steady value of an independent horseshoe lattice, and a faster build-up than 2D Wagner
    assert runs["ours"]["cl"][-1] == pytest.approx(s["horseshoe_cl"], rel=0.015)
    f = s["fraction_of_final"]
    assert f["ours"]["1"] > f["wagner 2D"]["1"] + 0.1 and f["ptera"]["1"] > f["wagner 2D"]["1"] + 0.1


def test_impulsive_start_bad_input_refused_before_any_run():
    imp = load_script("scripts/peers/peer_impulsive_start.py")
    with pytest.raises(ValueError, match="spanwise_panels"):
        imp.ptera_impulsive(4.0, 4, 0, 10.0)
    with pytest.raises(ValueError, match="alpha_deg"):
        imp.ours_impulsive(4.0, 4, 8, 10.0, alpha_deg=0.0)
    with pytest.raises(ValueError, match="chords travelled"):
        imp.ours_impulsive(4.0, 4, 8, 0.1)
