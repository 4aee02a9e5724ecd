"""The paper's parameter study (Fig. 12): f1 = 30 ... 100 Hz (0.1 Hz) x masses 40, 60, 80 mg.

Runs `rom.sweep` with the built-in study for DBET and, optionally, UVLM (all 2 103 cases, or every
n-th frequency with --uvlm-stride), then plots peak trailing-edge tip deflection, mean lift and
average power against f1 for each mass and model, and prints the trends VALIDATION.md states.

    python scripts/paper/paper_sweep.py -o paper-sweep [--uvlm-stride 10] [--no-uvlm]
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from flapwing.rom.sweep import paper_study, run_sweep

MASSES = (40.0, 60.0, 80.0)


def read_table(path) -> dict:
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["status"] == "ok"]
    keys = ("f1_hz", "mass_mg", "tip_te_peak_deflection_m", "mean_lift_n", "mean_power_w")
    return {k: np.array([float(r[k]) for r in rows]) for k in keys}


def trends(t: dict) -> dict:
    """The Fig. 12 statements, per mass: deflection falls with f1; lift and power against f1; power with mass."""
    out = {}
    for m in MASSES:
        sel = t["mass_mg"] == m
        o = np.argsort(t["f1_hz"][sel])
        tip, lift, power = (t[k][sel][o] for k in ("tip_te_peak_deflection_m", "mean_lift_n", "mean_power_w"))
        out[m] = {"deflection_falls_with_f1": bool(np.all(np.diff(tip) < 0)),
                  "tip_at_30hz_over_chord": float(tip[0] / 0.02), "tip_at_100hz_mm": float(1e3 * tip[-1]),
                  "lift_30_100hz_mn": [float(1e3 * lift[0]), float(1e3 * lift[-1])],
                  "power_30_100hz_mw": [float(1e3 * power[0]), float(1e3 * power[-1])],
                  "power_rises_with_f1": bool(power[-1] > power[0])}
    p = {m: t["mean_power_w"][t["mass_mg"] == m][np.argsort(t["f1_hz"][t["mass_mg"] == m])] for m in MASSES}
    out["power_rises_with_mass_at_every_f1"] = bool(np.all(p[40.0] < p[60.0]) and np.all(p[60.0] < p[80.0]))
    return out


def main(output: str = "paper-sweep", uvlm: bool = True, uvlm_stride: int = 10, workers: int | None = None) -> dict:
    folder = Path(output)
    runs = {"dbet": run_sweep({**paper_study(), "base": {"model": "dbet"}}, folder / "dbet", workers=workers)}
    if uvlm:
        spec = paper_study()
        grid = spec["grid"]["f1_hz"]
        f1 = [round(grid["start"] + i * grid["step"] * uvlm_stride, 10)
              for i in range(int((grid["stop"] - grid["start"]) / (grid["step"] * uvlm_stride) + 1e-9) + 1)]
        spec = {"base": {"model": "uvlm"}, "grid": {"f1_hz": f1, "mass_mg": list(MASSES)}}
        runs["uvlm"] = run_sweep(spec, folder / f"uvlm_stride{uvlm_stride}", workers=workers)
    tables = {k: read_table(r.results) for k, r in runs.items()}
    out = {k: {"summary": r.to_dict(), "trends": trends(tables[k])} for k, r in runs.items()}
    out["figure"] = str(plot(tables, folder / "fig12.png"))
    (folder / "summary.json").write_text(json.dumps(out, indent=2))
    return out


def plot(tables: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    quantities = (("tip_te_peak_deflection_m", 1e3, "peak TE tip deflection [mm]"),
                  ("mean_lift_n", 1e3, "mean lift −F_X [mN]"), ("mean_power_w", 1e3, "average power [mW]"))
    colors = dict(zip(MASSES, ("C0", "C1", "C2")))
    styles = {"dbet": "-", "uvlm": "--"}
    for ax, (key, scale, label) in zip(axes, quantities):
        for model, t in tables.items():
            for m in MASSES:
                sel = t["mass_mg"] == m
                o = np.argsort(t["f1_hz"][sel])
                ax.plot(t["f1_hz"][sel][o], scale * t[key][sel][o], styles[model], color=colors[m],
                        label=f"{model.upper()}, {m:.0f} mg", marker="o" if model == "uvlm" else None, ms=3)
        ax.set_xlabel("first natural frequency f1 [Hz]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Parameter study (paper Fig. 12): 5 x 2 cm wing, Table I kinematics")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--output", default="paper-sweep")
    ap.add_argument("--no-uvlm", action="store_true")
    ap.add_argument("--uvlm-stride", type=int, default=10, help="UVLM at every n-th f1 (1: all 701)")
    a = ap.parse_args()
    res = main(a.output, not a.no_uvlm, a.uvlm_stride)
    print(json.dumps({k: v for k, v in res.items()}, indent=2))
