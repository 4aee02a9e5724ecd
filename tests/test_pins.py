"""Regression pins: every flight of ``tests/pin_flights.py`` equals its stored histories to 1e-8.

The pins (``tests/data/flight_pins.npz``) were written by the code before the one-integrator
restructuring (DBET, the strip UVLM and vacuum of the paper's three wings, a DBET variant and two
small UVLM runs, one with plain explicit staggering), and the two uvlm3d flights of the flexible
wing (the whole wake in hover; a free stream with a truncated wake), which equal their pins bit for
bit on the CPU that wrote them (numba's fastmath sums round by the host's vector width; on another
CPU they are held to 1e-8 as the rest). Regenerate them only for a deliberate change of results:
``python tests/pin_flights.py [CASE ...]``.
"""

from pathlib import Path

import numpy as np
import pin_flights
import pytest

REF = np.load(Path(__file__).parent / "data" / "flight_pins.npz")
MODELS: dict = {}
RESULTS: dict = {}


@pytest.mark.parametrize("name", list(pin_flights.cases()))
def test_flight_equals_its_pin(name):
    r = RESULTS[name] = pin_flights.flight(name, MODELS)
    assert r.wingbeats_run == int(REF[f"{name}/wingbeats_run"])
    for field in pin_flights.FIELDS:
        ref = REF[f"{name}/{field}"]
        got = getattr(r, field)
        assert got.shape == ref.shape, field
        scale = np.abs(ref).max()
        assert np.abs(got - ref).max() <= 1e-8 * scale, f"{field}: {np.abs(got - ref).max() / scale:.2e} relative"


@pytest.mark.parametrize("name", [n for n, c in pin_flights.cases().items() if c[1] == "uvlm3d"])
def test_uvlm3d_flight_equals_its_pin_bit_for_bit(name):
    """Every history of the 3D lattice's flights is the pinned one exactly (np.array_equal), on the
    CPU that wrote the pins; elsewhere the 1e-8 test above is the check."""
    if str(REF[pin_flights.HOST_KEY]) != pin_flights.host_cpu():
        pytest.skip(f"the uvlm3d pins were written on another CPU ({str(REF[pin_flights.HOST_KEY]).split()[0]})")
    r = RESULTS.get(name) or pin_flights.flight(name, MODELS)
    assert r.wingbeats_run == int(REF[f"{name}/wingbeats_run"])
    for field in pin_flights.FIELDS:
        got, ref = getattr(r, field), REF[f"{name}/{field}"]
        assert got.dtype == ref.dtype and np.array_equal(got, ref), \
            f"{field}: {np.abs(got - ref).max() / np.abs(ref).max():.2e} relative"


@pytest.mark.parametrize("name", [n for n, c in pin_flights.cases().items() if c[1] in ("dbet", "uvlm")])
def test_load_distribution_sums_to_the_pinned_force(name):
    """The point loads (DBET: recomputed after the run; strip UVLM: recorded in the compiled loop at
    step % n_steps) summed over the points equal the pinned force history: recording them changed
    nothing, and they are the last wingbeat's, in output-step order."""
    r = RESULTS.get(name) or pin_flights.flight(name, MODELS)
    ref = REF[f"{name}/force_wing"]
    assert r.point_loads.shape[0] == ref.shape[0] and r.load_points.shape == (r.point_loads.shape[1], 2)
    assert np.abs(r.point_loads.sum(axis=1) - ref).max() <= 1e-8 * np.abs(ref).max()
