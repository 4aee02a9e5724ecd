"""One benchmark command: modal analysis, DBET and UVLM per wingbeat, and the Fig. 12 sweeps.

Prints one JSON object and rewrites the "Summary" block of BENCHMARKS.md (between the
`<!-- summary -->` markers) with a table beside the paper's figures, the command, machine and date.
Both Fig. 12 sweeps are run whole (2 103 cases each): with warm starts a case costs
less when its 0.1 Hz neighbour ran before it, so a subset of every n-th frequency
(``--uvlm-stride N``, extrapolated to 2 103 cases and labelled so) overstates the full sweep's time.
``--sweeps-only`` skips the per-wingbeat and modal benchmarks (the summary then keeps their rows
from the last full run).

    python scripts/benchmarks/benchmarks.py [--uvlm-stride 1] [--sweeps-only] [--no-write]
"""

from __future__ import annotations

import argparse
import datetime
import importlib.util
import json
import os
import platform
import re
import tempfile
from pathlib import Path

from flapwing.rom.sweep import paper_study, run_sweep

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]  # the repository root (this file is scripts/benchmarks/benchmarks.py)
PAPER = {"dbet_s_per_wingbeat": 0.093, "uvlm_s_per_wingbeat": 2.5, "dbet_sweep_s": 16.3 * 60, "uvlm_sweep_s": 7.3 * 3600}


def _script(name):
    spec = importlib.util.spec_from_file_location(name, HERE / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def main(uvlm_stride: int = 1, sweeps_only: bool = False) -> dict:
    out = {"machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}",
           "date": datetime.date.today().isoformat()}
    if not sweeps_only:
        out["modal"] = _script("bench_modal").main(repeat=5)
        out["dbet"] = _script("bench_dbet").main(repeat=10)
        out["uvlm"] = _script("bench_uvlm").main(repeat=2)
    with tempfile.TemporaryDirectory() as tmp:
        s = run_sweep({**paper_study(), "base": {"model": "dbet"}}, Path(tmp) / "dbet", progress=False)
        out["dbet_sweep"] = {"cases": s.cases, "failed": s.failed, "seconds": s.seconds,
                             "mean_wingbeats": _mean_wingbeats(s.results)}
        grid = paper_study()["grid"]
        f1 = [30.0 + 0.1 * i for i in range(0, 701, uvlm_stride)]
        spec = {"base": {"model": "uvlm"}, "grid": {"f1_hz": [round(v, 10) for v in f1], "mass_mg": grid["mass_mg"]}}
        s = run_sweep(spec, Path(tmp) / "uvlm", progress=False)
        out["uvlm_sweep"] = {"cases": s.cases, "failed": s.failed, "seconds": s.seconds,
                             "extrapolated_2103_cases_s": s.seconds * 2103 / s.cases if s.cases < 2103 else s.seconds,
                             "measured_subset": s.cases < 2103, "stride": uvlm_stride,
                             "mean_wingbeats": _mean_wingbeats(s.results)}
    return out


def _mean_wingbeats(results: str) -> float:
    import csv

    with open(results, newline="") as f:
        runs = [float(r["wingbeats_run"]) for r in csv.DictReader(f) if r["status"] == "ok"]
    return sum(runs) / max(1, len(runs))


def table(r: dict, old: dict | None = None) -> str:
    """The summary rows; those not measured in ``r`` (``--sweeps-only``) keep ``old``'s text."""
    u = r["uvlm_sweep"]
    uvlm_label = (f"{u['extrapolated_2103_cases_s'] / 60:.1f} min, extrapolated from {u['cases']} measured cases "
                  f"({u['seconds']:.0f} s, every {u['stride']}th f1)" if u["measured_subset"]
                  else f"{u['seconds'] / 60:.1f} min")
    old = old or {}
    d = r["dbet_sweep"]

    def value(what, key, text):
        return text() if key in r else old.get(what, "not measured")

    rows = [(what, value(what, key, text), paper) for what, key, text, paper in [
        ("modal analysis, paper's wing, default mesh", "modal", lambda: f"{r['modal']['median_s']:.2f} s",
         "(Abaqus, not stated)"),
        ("DBET, per wingbeat (whole `fly` call)", "dbet",
         lambda: f"{r['dbet']['fly_call_ms_per_wingbeat']['median']:.2f} ms", "93 ms"),
        ("UVLM, per wingbeat (whole `fly` call)", "uvlm",
         lambda: f"{r['uvlm']['fly_call_s_per_wingbeat']['median']:.3f} s", "2.5 s"),
        ("Fig. 12 sweep, DBET, 2 103 cases to steady state", "dbet_sweep",
         lambda: f"{d['seconds']:.1f} s ({d['mean_wingbeats']:.2f} wingbeats per case)", "16.3 min"),
        ("Fig. 12 sweep, UVLM, 2 103 cases", "uvlm_sweep",
         lambda: f"{uvlm_label} ({u['mean_wingbeats']:.2f} wingbeats per case)", "7.3 h")]]
    lines = ["| what | this machine | paper (MATLAB, i9-9900K) |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    return (f"Command: `python scripts/benchmarks/benchmarks.py` ({r['date']}, {r['machine']})\n\n"
            + "\n".join(lines) + "\n")


def _old_rows(text: str) -> dict:
    """The summary table's rows now in BENCHMARKS.md: what -> this machine's value."""
    block = re.search(r"<!-- summary -->(.*?)<!-- /summary -->", text, flags=re.S)
    rows = re.findall(r"^\| (.+?) \| (.+?) \| .+? \|$", block.group(1), flags=re.M) if block else []
    return dict(rows)


def write(r: dict, path: Path = ROOT / "BENCHMARKS.md") -> None:
    text = path.read_text()
    block = f"<!-- summary -->\n## Summary\n\n{table(r, _old_rows(text))}<!-- /summary -->"
    if "<!-- summary -->" in text:
        text = re.sub(r"<!-- summary -->.*?<!-- /summary -->", lambda _: block, text, flags=re.S)
    else:
        head, _, rest = text.partition("\n\n")
        text = f"{head}\n\n{block}\n\n{rest}"
    path.write_text(text)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--uvlm-stride", type=int, default=1)
    ap.add_argument("--sweeps-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    a = ap.parse_args()
    res = main(a.uvlm_stride, a.sweeps_only)
    if not a.no_write:
        write(res)
    print(json.dumps(res, indent=2))
