"""Benchmark: a morphology sweep, 500 Ellington planforms (25 aspect ratios x 20 r2), DBET.

Every case is its own wing: the sweep meshes it (gmsh, mean chord / 5), solves its modes (FE,
once per geometry, on a process pool) and flies it (DBET to steady state), then the same command
resumes with nothing to do. Reports the whole sweep's time and where it goes (modal stage:
outline, mesh and FE solve of every wing; the flights: the rest), and the resume's.

    python scripts/benchmarks/bench_morphology.py [--aspect-ratios 25] [--r2s 20] [--workers N] [-o FOLDER]

Target: at most 2 min on the 2-core benchmark machine.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from flapwing.rom.sweep import driver, run_sweep


def spec(n_aspect: int = 25, n_r2: int = 20) -> dict:
    """The morphology study: span 50 mm, the paper's wing material, aspect ratio (one wing's span /
    mean chord) 2.5-5 (Ellington's 4R^2/S of the pair: 5-10), r2 0.47-0.62."""
    return {"base": {"model": "dbet", "planform": "ellington", "span": 0.05},
            "grid": {"aspect_ratio": [round(float(v), 9) for v in np.linspace(2.5, 5.0, n_aspect)],
                     "r2": [round(float(v), 9) for v in np.linspace(0.47, 0.62, n_r2)]}}


def main(n_aspect: int = 25, n_r2: int = 20, workers: int | None = None, folder: str | None = None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(folder) if folder is not None else Path(tmp) / "morphology"
        modal_seconds = []
        solve = driver._base_models

        def timed(*args, **kwargs):  # the modal stage, timed where the driver calls it
            t0 = time.perf_counter()
            try:
                return solve(*args, **kwargs)
            finally:
                modal_seconds.append(time.perf_counter() - t0)

        driver._base_models = timed
        try:
            s = spec(n_aspect, n_r2)
            t0 = time.perf_counter()
            first = run_sweep(s, out, workers=workers, progress=False)
            total = time.perf_counter() - t0
            cached = {p.name: p.stat().st_mtime_ns for p in (out / "modal").iterdir()}
            t0 = time.perf_counter()
            again = run_sweep(s, out, workers=workers, progress=False)
            resumed = time.perf_counter() - t0
            unchanged = cached == {p.name: p.stat().st_mtime_ns for p in (out / "modal").iterdir()}
        finally:
            driver._base_models = solve
    return {
        "case": f"{n_aspect} aspect ratios x {n_r2} r2, Ellington planforms, span 50 mm, paper wing material, DBET",
        "cases": first.cases, "ok": first.completed, "failed": first.failed,
        "geometries_cached": len(cached),
        "seconds": total, "modal_stage_seconds": modal_seconds[0] if modal_seconds else 0.0,
        "flights_and_rest_seconds": total - (modal_seconds[0] if modal_seconds else 0.0),
        "resume_seconds": resumed, "resume_skipped": again.skipped, "resume_cache_untouched": unchanged,
        "peak_rss_mb_sweep_process": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "target_seconds": 120.0, "workers": workers or os.cpu_count(),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
        "load_average_after": os.getloadavg()[0],
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--aspect-ratios", type=int, default=25)
    ap.add_argument("--r2s", type=int, default=20)
    ap.add_argument("--workers", type=int)
    ap.add_argument("-o", "--output", help="sweep folder to keep (default: a temporary one)")
    a = ap.parse_args()
    print(json.dumps(main(a.aspect_ratios, a.r2s, a.workers, a.output), indent=2))
