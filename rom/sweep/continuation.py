"""Warm starts along a sweep: neighbouring cases run one after another, each from its predecessors'
periodic state extrapolated along the line of cases they lie on (numerical continuation).

A case's periodic steady state (the modal state q, q̇ at phase 0 of the wingbeat and, for a
lattice, its wake) depends smoothly on the case's parameters away from the few places where it
does not (a harmonic resonance is sharp, not singular). :func:`order_cases` puts each wing's cases
in an order where consecutive cases differ in one parameter by one grid step wherever the grid
allows it (a serpentine over the finest parameter); :class:`Continuation` predicts the next
case's state from the last up to :data:`MAX_ORDER` + 1 cases on the same line by Lagrange
extrapolation in that parameter (a copy of the last state where there is no line), and the flight
runs from there to the same steady-state tolerance as from rest (:func:`rom.flight.fly`,
``start``). Measured on Fig. 12 (f1 steps of 0.1 Hz): a cubic prediction is within 1e-6 of the
periodic state, relative to the wingbeat's largest q, for about three cases in four, so most
cases need the two wingbeats the steady-state test itself takes (BENCHMARKS.md).

A warm-started case's outputs differ from its cold start's by no more than the steady-state
tolerance allows (``tests/test_sweep_warm.py`` over a slice of Fig. 12); they depend, at that
level, on which neighbour preceded it, hence on the chunking (the number of workers). A warm
start that fails (divergence, or no steady state) is flown again from rest.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from ..checks import is_number
from ..integrator import WarmStart

#: Highest order of the extrapolation (3: cubic, from the last four cases on the line).
MAX_ORDER = 3
#: Largest sum of |Lagrange weights| accepted (the amplification of the predecessors' own errors;
#: 15 for a cubic at equal spacing): a prediction far beyond its points drops to a lower order.
MAX_WEIGHT_SUM = 20.0


def order_cases(cases: list[dict]) -> list[dict]:
    """The cases in a serpentine order: grouped by the parameters that are not numbers, then by the
    numeric parameters that vary, the one with most distinct values fastest, its direction reversed
    at every turn so that consecutive cases stay neighbours. A list of one case or none, or of
    cases that vary in nothing numeric, keeps its order."""
    if len(cases) < 3:
        return list(cases)
    keys = [k for k in cases[0] if any(c[k] != cases[0][k] for c in cases)]
    numeric = [k for k in keys if all(is_number(c[k]) for c in cases)]
    other = [k for k in keys if k not in numeric]
    if not numeric:
        return list(cases)
    numeric.sort(key=lambda k: len({c[k] for c in cases}))
    fast, slow = numeric[-1], numeric[:-1]

    def group(c):
        return tuple(repr(c[k]) for k in other) + tuple(c[k] for k in slow)

    rows: dict[tuple, list[dict]] = {}
    for c in sorted(cases, key=lambda c: (group(c), c[fast])):
        rows.setdefault(group(c), []).append(c)
    out = []
    for i, row in enumerate(rows.values()):
        out += row if i % 2 == 0 else row[::-1]
    return out


def lagrange_weights(x: float, points: list[float]) -> list[float]:
    """Weights w_i with Σ w_i f(points_i) = the polynomial through the points, at ``x``."""
    w = []
    for i, xi in enumerate(points):
        v = 1.0
        for j, xj in enumerate(points):
            if j != i:
                v *= (x - xj) / (xi - xj)
        w.append(v)
    return w


def combine(starts: list[WarmStart], weights: list[float]) -> WarmStart:
    """Σ w_i start_i array by array (float arrays; counts and other integers from the first)."""
    def mix(arrays):
        first = np.asarray(arrays[0])
        if not np.issubdtype(first.dtype, np.floating):
            return first.copy()
        out = weights[0] * first
        for w, a in zip(weights[1:], arrays[1:]):
            out = out + w * np.asarray(a)
        return out

    s0 = starts[0]
    return WarmStart(s0.model, s0.n_steps, mix([s.q for s in starts]), mix([s.dq for s in starts]),
                     {k: mix([s.state[k] for s in starts]) for k in s0.state}, s0.step,
                     mix([s.orbit for s in starts]))


class Continuation:
    """The predecessors of one worker's chain of cases and the start they predict for the next.

    A fixed degree (the cubic where four cases lie on the line): choosing the degree by how well
    each predicted the last case was tried and is worse, the choice flip-flopping between cases
    confirmed in one wingbeat (whose orbits carry the tolerance's error) and the others.
    """

    def __init__(self, max_order: int = MAX_ORDER):
        self.max_order = int(max_order)
        self.history: deque = deque(maxlen=self.max_order + 1)  # (case, WarmStart), oldest first

    def add(self, case: dict, final: WarmStart | None) -> None:
        """Record a finished case's final state (None, for a failed case, breaks the chain)."""
        if final is None:
            self.history.clear()
        else:
            self.history.append((case, final))

    def start(self, case: dict) -> WarmStart | None:
        """The predicted periodic state of ``case`` (None with no predecessor)."""
        if not self.history:
            return None
        last_case, last = self.history[-1]
        differ = [k for k in case if case[k] != last_case.get(k)]
        if len(differ) != 1 or not is_number(case[differ[0]]):
            return last
        key = differ[0]
        line = []  # the trailing predecessors that differ from the case in ``key`` alone
        for c, s in reversed(self.history):
            if any(c.get(k) != case[k] for k in case if k != key) or not is_number(c.get(key)) \
                    or any(c[key] == p[key] for p, _ in line):
                break
            line.append((c, s))
        for order in range(len(line) - 1, 0, -1):
            pts = line[:order + 1]
            w = lagrange_weights(case[key], [c[key] for c, _ in pts])
            if sum(abs(v) for v in w) <= MAX_WEIGHT_SUM:
                return combine([s for _, s in pts], w)
        return last
