"""The 3D ring-vortex UVLM beside PteraSoftware 5.1 (scripts/peer_pterasoftware.py, issue 9).

Slow, and skipped without the optional extra (``pip install -e ".[peers]"``). The reduced case
(10 chordwise x 5 spanwise panels, 72 steps per wingbeat, 2 wingbeats from rest, free stream 1 %
of the tip speed) runs in about 20 s; the tolerances come from the full comparison in
VALIDATION.md (20 x 10 panels, 72 steps, 3 wingbeats), where the two codes differ by the amounts
stated there for the reasons stated there.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "peer_pterasoftware.py"


def _script():
    spec = importlib.util.spec_from_file_location("peer_pterasoftware", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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
    its force formula: scripts/peer_pterasoftware_budget.py, VALIDATION.md) reproduces
    PteraSoftware, while ours as committed is above it in peak F_z. 10 x 5 panels, 72 steps, 2
    wingbeats, V = 1e-4 U_tip, wingbeat 2 (2026-12-15: PteraSoftware 2.043 mN mean lift, 4.309 mN
    peak; ours +2.5 %, +7.7 %; ours with its choices +0.2 %, +0.4 %; full case -1.2 %, -0.7 %);
    about 30 s."""
    _peer_with_pterasoftware()
    spec = importlib.util.spec_from_file_location("peer_pterasoftware_budget", SCRIPT.parent / "peer_pterasoftware_budget.py")
    budget = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(budget)
    r = budget.closure(10, 5, 72, 2)
    ptera, ours, closed = (r[k][1] for k in ("ptera", "ours", "ours with PteraSoftware's choices"))
    assert closed[0] == pytest.approx(ptera[0], rel=0.02)
    assert closed[1] == pytest.approx(ptera[1], rel=0.02)
    assert ours[1] / ptera[1] - 1 > 0.05  # without them the peak differs: the closure is not trivial
