"""Speed of the 3D ring-vortex UVLM (rom/uvlm3d/): the rigid paper wing, free wake, 72 steps per
wingbeat, 3 wingbeats from rest (PteraSoftware's resolution), by wake length and panel count.

    python scripts/benchmarks/bench_uvlm3d.py [--wake-lengths 36,72,144,none] [--panels 20x10,10x5,30x15]
                                   [--repeat 3] [--json OUT.json]

Prints, per case, seconds per wingbeat of the compiled loop (best of ``repeat``), mean lift, the
Biot-Savart interactions (targets x segments summed over the steps) in double and in single
precision, their floating-point work (:data:`FLOPS_PER_INTERACTION`) and the achieved rate against
the machine's measured peaks (numpy/OpenBLAS dgemm and sgemm, n = 3000, all cores).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from flapwing import modal
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.uvlm3d import UVLM3DParameters

#: per segment-target interaction: r1, r2, r0 (9), r1 x r2 (9), |r1 x r2|² (5), r0·r1, r0·r2 (10),
#: |r1|², |r2|² (12), the core and the factor (6), the strength and the sums (7), with each of the 3
#: (reciprocal) square roots and the division counted as one
FLOPS_PER_INTERACTION = 62
STEPS, WINGBEATS = 72, 3


def interactions(nc: int, ns: int, n_steps: int, wake_length: int | None) -> tuple[float, float]:
    """(double, single) precision interactions of a flight of n_steps from rest (rom.uvlm3d.lattice_step):
    double: the wake's newest line and the bound segments on the wing's collocation and load points,
    and the influence matrix; single: the rest of the wake on the wing, every segment on the wake's corners."""
    f64 = f32 = 0.0
    npan, n_bseg = nc * ns, (nc + 1) * ns + nc * (ns + 1)
    n_load = nc * ns + nc * (ns + 1)
    for k in range(n_steps):
        nw = k if wake_length is None else min(k, wake_length)
        n_wseg = (nw + 1) * ns + nw * (ns + 1) if nw else 0
        f64 += npan * n_bseg + n_load * n_bseg + ((npan + n_load) * ns if nw else 0)
        f32 += (npan + n_load) * max(n_wseg - ns, 0) + (nw + 1) * (ns + 1) * (n_wseg + n_bseg)
    return f64, f32


def gemm_peak(dtype, n: int = 3000, repeat: int = 3) -> float:
    """Flop rate [Flop/s] of numpy's matrix product in ``dtype`` on all cores."""
    a, b = np.random.default_rng(0).random((2, n, n)).astype(dtype)
    a @ b
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - t0)
    return 2 * n**3 / best


def run_case(rigid, nc: int, ns: int, wake_length: int | None, repeat: int) -> dict:
    p = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, wake_length=wake_length)
    best, r = np.inf, None
    for _ in range(repeat):
        r = fly(rigid, Kinematics.harmonic(), p, settings=FlightSettings(steps_per_wingbeat=STEPS, wingbeats=WINGBEATS))
        best = min(best, r.seconds)
    f64, f32 = interactions(nc, ns, STEPS * WINGBEATS, wake_length)
    flop = (f64 + f32) * FLOPS_PER_INTERACTION
    return {"panels": f"{nc}x{ns}", "wake_length": wake_length, "seconds_per_wingbeat": best / WINGBEATS,
            "mean_lift_n": r.summary()["mean_lift_n"], "interactions_double": f64, "interactions_single": f32,
            "gflop_per_wingbeat": flop / WINGBEATS / 1e9, "achieved_gflops": flop / best / 1e9}


def main(wake_lengths=(36, 72, 144, None), panels=((20, 10),), repeat: int = 3) -> dict:
    mesh = modal.structured_rectangle(0.05, 0.02, 3, 6)
    rigid = modal.plate_modes(mesh, modal.PlateMaterial(7.3e9, 235.5, 0.17e-3), 2)
    fly(rigid, Kinematics.harmonic(), UVLM3DParameters(chordwise_panels=2, spanwise_panels=2),
        settings=FlightSettings(steps_per_wingbeat=STEPS, wingbeats=1))  # compile or load the kernels untimed
    peaks = {"dgemm_gflops": gemm_peak(np.float64) / 1e9, "sgemm_gflops": gemm_peak(np.float32) / 1e9}
    print(json.dumps(peaks))
    cases = []
    for nc, ns in panels:
        for wl in (wake_lengths if (nc, ns) == tuple(panels[0]) else (72, None)):
            c = run_case(rigid, nc, ns, wl, repeat)
            c["fraction_of_sgemm_peak"] = c["achieved_gflops"] / peaks["sgemm_gflops"]
            cases.append(c)
            print(json.dumps(c))
    return {"machine": platform.processor() or platform.machine(), "cores": os.cpu_count(),
            "numba_threads": int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count())), **peaks, "cases": cases}


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--wake-lengths", default="36,72,144,none")
    ap.add_argument("--panels", default="20x10", help="chordwise x spanwise, comma separated; the first gets "
                    "every wake length, the others 72 rows and the whole wake")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=None, help="write the results here")
    a = ap.parse_args()
    res = main(tuple(None if w == "none" else int(w) for w in a.wake_lengths.split(",")),
               tuple(tuple(int(v) for v in p.split("x")) for p in a.panels.split(",")), repeat=a.repeat)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=2)
