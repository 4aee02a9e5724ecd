"""Warm starts against cold starts over Fig. 12: the same cases flown the way a sweep's
worker flies them (serpentine order, each case from its predecessors' extrapolated periodic state)
and each from rest; prints the largest relative difference of every output and the wingbeats flown.

    python scripts/validation/warm_start_check.py [--model dbet] [--f1 30 100] [--masses 40 60 80]

Both runs use one process (no pool), so the numbers are the method's, not the chunking's.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from flapwing.rom.sweep import expand, paper_study, run_case, run_chunk
from flapwing.rom.sweep.cases import modal_model_for
from flapwing.rom.sweep.continuation import order_cases

KEYS = ("tip_te_peak_deflection_m", "root_te_peak_deflection_m", "peak_deflection_m", "mean_lift_n", "mean_power_w")


def main(model: str = "dbet", f1=(30.0, 100.0), masses=(40.0, 60.0, 80.0)) -> dict:
    grid = paper_study()["grid"]
    spec = {"base": {"model": model},
            "grid": {"f1_hz": {"start": float(f1[0]), "stop": float(f1[1]), "step": grid["f1_hz"]["step"]},
                     "mass_mg": [float(m) for m in masses]}}
    cases = order_cases(expand(spec))
    base = modal_model_for(cases[0], 2)
    t0 = time.perf_counter()
    warm = run_chunk(base, cases, None)
    t_warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    cold = [run_case(base, c) for c in cases]
    t_cold = time.perf_counter() - t0
    ok = [(w, c) for w, c in zip(warm, cold) if w["status"] == c["status"] == "ok"]
    diff = {k: max(abs(w[k] - c[k]) / abs(c[k]) for w, c in ok) for k in KEYS}
    return {"model": model, "cases": len(cases), "both_ok": len(ok),
            "max_relative_difference": diff,
            "wingbeats_per_case": {"warm": float(np.mean([w["wingbeats_run"] for w in warm])),
                                   "cold": float(np.mean([c["wingbeats_run"] for c in cold]))},
            "seconds_one_process": {"warm": t_warm, "cold": t_cold},
            "warm_started": int(sum(w.get("warm_start", False) for w in warm))}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="dbet")
    ap.add_argument("--f1", type=float, nargs=2, default=(30.0, 100.0), metavar=("START", "STOP"))
    ap.add_argument("--masses", type=float, nargs="+", default=(40.0, 60.0, 80.0))
    a = ap.parse_args()
    print(json.dumps(main(a.model, a.f1, a.masses), indent=2))
