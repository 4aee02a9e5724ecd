"""Benchmark: DBET flight of the paper's flexible wing (Table I kinematics, Table II DBET).

Reports, after one warm-up run (numba compilation, cached on disk afterwards), the best and
median of N runs of (a) the compiled time integration alone, per wingbeat, and (b) the whole
`rom.flight.fly` call (blade geometry, integration to steady state, outputs), per wingbeat.

    python scripts/benchmarks/bench_dbet.py [--repeat 20]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

from flapwing import meshes
from flapwing import modal
from flapwing.rom.blade_element import DBETParameters
from flapwing.rom.flight import fly
from flapwing.rom.kinematics import Kinematics


def main(repeat: int = 20) -> dict:
    model = modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)
    kin, aero = Kinematics.harmonic(), DBETParameters()
    t0 = time.perf_counter()
    fly(model, kin, aero)
    first = time.perf_counter() - t0
    loop, whole = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = fly(model, kin, aero)
        whole.append((time.perf_counter() - t0) / r.wingbeats_run)
        loop.append(r.seconds / r.wingbeats_run)
    return {
        "case": "paper flexible wing, 2 modes, 10 blades, 100 steps/wingbeat, RK4",
        "wingbeats_to_steady_state": r.wingbeats_run, "substeps": r.info["substeps"],
        "integration_ms_per_wingbeat": {"best": 1e3 * min(loop), "median": 1e3 * statistics.median(loop)},
        "fly_call_ms_per_wingbeat": {"best": 1e3 * min(whole), "median": 1e3 * statistics.median(whole)},
        "first_call_s_including_compilation": first, "repeat": repeat,
        "paper_matlab_ms_per_wingbeat": 93.0,
        "machine": f"{platform.machine()}, Python {platform.python_version()}",
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=20)
    print(json.dumps(main(ap.parse_args().repeat), indent=2))
