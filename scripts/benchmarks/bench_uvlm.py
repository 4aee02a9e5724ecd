"""Benchmark: quasi-3D UVLM flight of the paper's flexible wing at Table II resolution.

Times `rom.flight.fly` with UVLMParameters() (20 blades, 20 panels, 100 wake vortices,
200 steps per wingbeat) to a periodic steady state, counts the floating-point work of the compiled
loop per wingbeat from the algorithm's operation counts, and compares the achieved rate with the
machine's measured peak (numpy/OpenBLAS dgemm on all cores, n = 3000).

Operation counts per blade and step (N_p panels, N_w wake vortices in use; one Biot-Savart
interaction with cut-off = 10 flops, one influence coefficient = 15 flops):
influence matrix 15 N_p (N_p + 1); wake on control and vortex points 2 x 10 N_p N_w;
LU solve (2/3)(N_p+1)^3 + 2 (N_p+1)^2; wake convection 10 (N_w+1)(N_w+1+N_p) as if every pair were
evaluated twice (the symmetric self-induction of rom.uvlm2d evaluates each wake pair once, with 16
flops for both ends, so the rate below counts the work of the plain sum).

    python scripts/benchmarks/bench_uvlm.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np

from flapwing import meshes
from flapwing import modal
from flapwing.rom.flight import fly
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.uvlm2d import UVLMParameters


def flops_per_wingbeat(p: UVLMParameters, steps: int, wingbeats: int) -> float:
    """Floating-point operations of the steady (wake filled) wingbeats, per wingbeat."""
    npan, nw = p.n_panels, p.n_wake
    per_step = (15 * npan * (npan + 1) + 20 * npan * nw + (2 / 3) * (npan + 1) ** 3 + 2 * (npan + 1) ** 2
                + 10 * (nw + 1) * (nw + 1 + npan))
    return per_step * p.n_blades * steps


def dgemm_peak(n: int = 3000, repeat: int = 3) -> float:
    a, b = np.random.default_rng(0).random((2, n, n))
    a @ b
    best = min(_timed(lambda: a @ b) for _ in range(repeat))
    return 2 * n**3 / best


def _timed(f) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def main(repeat: int = 5) -> dict:
    model = modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)
    kin, p = Kinematics.harmonic(), UVLMParameters()
    t0 = time.perf_counter()
    r = fly(model, kin, p)
    first = time.perf_counter() - t0
    loop, whole = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = fly(model, kin, p)
        whole.append((time.perf_counter() - t0) / r.wingbeats_run)
        loop.append(r.seconds / r.wingbeats_run)
    flops = flops_per_wingbeat(p, r.info["steps_per_wingbeat"], r.wingbeats_run)
    peak = dgemm_peak()
    rate = flops / min(loop)
    return {
        "case": "paper flexible wing, 2 modes, 20 blades x 20 panels, 100 wake vortices, 200 steps/wingbeat",
        "wingbeats_to_steady_state": r.wingbeats_run,
        "loop_s_per_wingbeat": {"best": min(loop), "median": statistics.median(loop)},
        "fly_call_s_per_wingbeat": {"best": min(whole), "median": statistics.median(whole)},
        "first_call_s_including_compilation": first,
        "gflop_per_wingbeat": flops / 1e9, "achieved_gflops": rate / 1e9, "dgemm_peak_gflops": peak / 1e9,
        "fraction_of_peak": rate / peak, "paper_matlab_s_per_wingbeat": 2.5,
        "cores": os.cpu_count(), "machine": f"{platform.machine()}, Python {platform.python_version()}",
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    print(json.dumps(main(ap.parse_args().repeat), indent=2))
