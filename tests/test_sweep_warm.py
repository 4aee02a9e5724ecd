"""Warm starts: a flight started from a neighbour's periodic state, the continuation
predictor of a sweep, and a slice of Fig. 12 against cold starts."""

import numpy as np
import pytest

from flapwing import meshes, modal
from flapwing.rom.flight import DivergenceError
from flapwing.rom.integrator import WarmStart
from flapwing.rom.sweep import expand, run_case, run_chunk
from flapwing.rom.sweep.cases import flight_config, scaled_model
from flapwing.rom.sweep.continuation import MAX_WEIGHT_SUM, Continuation, combine, lagrange_weights, order_cases
from flapwing.rom.sweep.executors import _chunks

TOL = 1e-6  # the default steady-state tolerance (FlightSettings.tolerance)
KEYS = ("tip_te_peak_deflection_m", "root_te_peak_deflection_m", "mean_lift_n", "mean_power_w")
UVLM_SMALL = {"model": "uvlm", "blades": 4, "panels": 6, "wake_vortices": 30, "steps_per_wingbeat": 60}


@pytest.fixture(scope="module")
def base():
    return modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)


def flight(base, case, start=None):
    config = flight_config(case)
    return config.fly(scaled_model(base, case), config.inputs(), start=start)


def relative(a: dict, b: dict) -> float:
    return max(abs(a[k] - b[k]) / abs(b[k]) for k in KEYS)


# ------------------------------------------------------------------ the flight's start

@pytest.mark.parametrize("extra", [{}, UVLM_SMALL], ids=["dbet", "uvlm"])
def test_a_warm_start_from_a_neighbour_ends_where_a_cold_start_does(base, extra):
    """f1 = 55.1 Hz from the periodic state of 55.0 Hz: fewer wingbeats, the same steady state (within
    what the tolerance allows: the cold run's own distance to the periodic state is about its last
    change, 1e-6 relative to max |q|)."""
    a, b = expand({"cases": [{"f1_hz": 55.0, "mass_mg": 60.0, **extra}, {"f1_hz": 55.1, "mass_mg": 60.0, **extra}]})
    neighbour = flight(base, a)
    cold = flight(base, b)
    warm = flight(base, b, start=neighbour.final_state)
    assert warm.info["warm_start"] and not cold.info["warm_start"]
    assert warm.converged and warm.wingbeats_run < cold.wingbeats_run
    assert relative(warm.summary(), cold.summary()) < 10 * TOL
    scale = np.abs(cold.q).max()
    assert np.abs(warm.q - cold.q).max() < 10 * TOL * scale


def test_the_final_state_is_the_periodic_state_at_phase_zero(base):
    """A converged flight's final state, flown again for one more wingbeat, comes back to itself (the
    periodic state), and the last wingbeat's first sample is that state (q at t = 0 of the period)."""
    case = expand({"cases": [{"f1_hz": 55.0, "mass_mg": 60.0, "tolerance": 1e-9}]})[0]
    r = flight(base, case)
    s = r.final_state
    scale = np.abs(r.q).max()
    assert np.abs(r.q[0] - s.q).max() < 1e-8 * scale  # the period closes on itself
    again = flight(base, case, start=s)  # the orbit it predicts is confirmed in one wingbeat
    assert again.wingbeats_run == 1 and again.convergence[0] < 1e-8 and np.abs(again.final_state.q - s.q).max() < 1e-8 * scale


def test_a_start_that_does_not_fit_or_a_fixed_wingbeat_count_starts_from_rest(base):
    case = expand({"cases": [{"f1_hz": 55.0, "mass_mg": 60.0}]})[0]
    cold = flight(base, case)
    other_steps = flight(base, {**case, "steps_per_wingbeat": 120})
    r = flight(base, case, start=other_steps.final_state)
    assert not r.info["warm_start"] and r.wingbeats_run == cold.wingbeats_run
    np.testing.assert_array_equal(r.q, cold.q)
    fixed = {**case, "wingbeats": 4}
    a, b = flight(base, fixed), flight(base, fixed, start=cold.final_state)
    assert not b.info["warm_start"]
    np.testing.assert_array_equal(a.q, b.q)


def test_a_warm_start_that_diverges_flies_again_from_rest(base):
    """A start far from the periodic state (q beyond the wing's size): the record is the cold run's."""
    case = expand({"cases": [{"f1_hz": 55.0, "mass_mg": 60.0}]})[0]
    good = flight(base, case).final_state
    bad = WarmStart(good.model, good.n_steps, good.q * 1e6, good.dq * 1e6, good.state, good.step, good.orbit)
    with pytest.raises(DivergenceError):
        flight(base, case, start=bad)
    record, cold = run_case(base, case, start=bad), run_case(base, case)
    assert record["status"] == "ok" and not record["warm_start"]
    assert all(record[k] == cold[k] for k in KEYS)


# ------------------------------------------------------------------ the predictor

def test_lagrange_weights_reproduce_a_cubic_and_sum_to_one():
    pts = [1.0, 1.1, 1.2, 1.35]
    w = lagrange_weights(1.45, pts)
    assert sum(w) == pytest.approx(1.0, rel=1e-14)
    f = lambda x: 2 - x + 3 * x**2 - 0.5 * x**3  # noqa: E731
    assert sum(wi * f(x) for wi, x in zip(w, pts)) == pytest.approx(f(1.45), rel=1e-12)


def _start(value: float) -> WarmStart:
    arr = np.array([value, 2 * value])
    return WarmStart("dbet", 100, arr, -arr, {"wake": arr[None, :] * np.ones((3, 1)), "n": np.array([7])}, 300,
                     arr[None, :] * np.ones((100, 1)))


def test_the_continuation_extrapolates_along_a_line_and_copies_across_a_turn():
    f = lambda x: 1.0 + 0.3 * x - 0.02 * x**2 + 0.001 * x**3  # noqa: E731  a cubic: predicted exactly
    chain = Continuation()
    assert chain.start({"f1_hz": 30.0, "mass_mg": 40.0}) is None
    for x in (30.0, 30.1, 30.2, 30.3):
        chain.add({"f1_hz": x, "mass_mg": 40.0}, _start(f(x)))
    s = chain.start({"f1_hz": 30.4, "mass_mg": 40.0})
    assert s.q[0] == pytest.approx(f(30.4), rel=1e-9) and s.state["wake"][2, 1] == pytest.approx(2 * f(30.4), rel=1e-9)
    assert s.state["n"][0] == 7 and s.step == 300  # counts are copied, not extrapolated
    # a turn of the serpentine: another mass, the same f1: a copy of the last state
    turn = chain.start({"f1_hz": 30.3, "mass_mg": 60.0})
    assert turn.q[0] == f(30.3)
    # two parameters changing at once: a copy; a failed case breaks the chain
    assert chain.start({"f1_hz": 30.4, "mass_mg": 60.0}).q[0] == f(30.3)
    chain.add({"f1_hz": 30.4, "mass_mg": 40.0}, None)
    assert chain.start({"f1_hz": 30.5, "mass_mg": 40.0}) is None


def test_the_continuation_does_not_extrapolate_far_beyond_its_points():
    """A case far along the line (a resumed sweep's gap) gets a copy of the last state: any
    polynomial through the last points would amplify their own errors (the sum of |weights|) far
    beyond MAX_WEIGHT_SUM; a case one step on gets the cubic."""
    chain = Continuation()
    for x in (30.0, 30.1, 30.2, 30.3):
        chain.add({"f1_hz": x}, _start(x**3))
    assert chain.start({"f1_hz": 30.4}).q[0] == pytest.approx(30.4**3, rel=1e-12)
    assert chain.start({"f1_hz": 40.0}).q[0] == 30.3**3
    assert sum(abs(v) for v in lagrange_weights(40.0, [30.3, 30.2])) > MAX_WEIGHT_SUM


def test_combine_is_the_weighted_sum_of_float_arrays():
    s = combine([_start(1.0), _start(3.0)], [1.5, -0.5])
    assert s.q.tolist() == [0.0, 0.0] and s.state["n"].tolist() == [7]


def test_cases_are_ordered_as_a_serpentine_of_neighbours():
    cases = expand({"grid": {"f1_hz": [30.0, 30.1, 30.2, 30.3], "mass_mg": [40.0, 60.0, 80.0]}})
    ordered = order_cases(cases)
    assert sorted(map(repr, ordered)) == sorted(map(repr, cases))
    for a, b in zip(ordered, ordered[1:]):  # one parameter changes, by one grid step
        differ = [k for k in a if a[k] != b[k]]
        assert len(differ) == 1
        k = differ[0]
        grid = [30.0, 30.1, 30.2, 30.3] if k == "f1_hz" else [40.0, 60.0, 80.0]
        assert abs(grid.index(a[k]) - grid.index(b[k])) == 1
    chunks = _chunks(cases, 2)
    assert [len(c) for _, c in chunks] == [6, 6] and chunks[0][1] == ordered[:6]


# ------------------------------------------------------------------ a slice of Fig. 12

@pytest.mark.parametrize("extra, stop", [({}, 36.0), (UVLM_SMALL, 31.0)], ids=["dbet", "uvlm"])
def test_a_warm_started_slice_of_fig12_equals_cold_starts(base, extra, stop):
    """f1 = 30 ... stop Hz (0.1 Hz, Fig. 12's step) at 40 and 80 mg, the way a worker runs them
    (serpentine, each case from its predecessors): every output within 10 x the tolerance of the
    case flown from rest, and far fewer wingbeats."""
    spec = {"base": extra, "grid": {"f1_hz": {"start": 30.0, "stop": stop, "step": 0.1}, "mass_mg": [40.0, 80.0]}}
    cases = order_cases(expand(spec))
    warm = run_chunk(base, cases, None)
    cold = [run_case(base, c) for c in cases]
    assert [r["id"] for r in warm] == [r["id"] for r in cold]
    assert all(r["status"] == "ok" and r["converged"] for r in warm + cold)
    worst = max(relative(w, c) for w, c in zip(warm, cold))
    assert worst < 10 * TOL, worst
    assert sum(r["warm_start"] for r in warm) == len(cases) - 1  # all but the first
    n_warm, n_cold = sum(r["wingbeats_run"] for r in warm), sum(r["wingbeats_run"] for r in cold)
    assert n_warm < 0.6 * n_cold, (n_warm, n_cold)
