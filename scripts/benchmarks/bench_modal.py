"""Benchmark: modal analysis of the paper's wing (default mesh) and of the shipped hawkmoth.

Per mesh, best and median of N runs in one process after one warm-up (imports excluded):

* ``read_s``: read + check the mesh (``modal.read_mesh``);
* ``analysis_s``: the analysis stage, ``modal.plate_modes`` (Argyris basis, assembly, clamp,
  6 modes, a_k, b_k, inertia);
* ``stage_s``: both, the whole ``modes`` stage as a user meets it;
* ``parts_s`` (``--parts``): best time of the analysis' parts, basis / assembly / solve, for the
  vectorised element and (``--reference``) for scikit-fem's own element, forms and eigsh's
  factorisation, the path before the vectorised one;
* ``cli_s`` (``--cli``): the whole ``flapwing modes MESH ... -o x.npz`` process, Python start-up
  and imports included (best of ``--cli-repeat``).

The top-level ``best_s`` / ``median_s`` are the default mesh's ``stage_s`` (read by
``scripts/benchmarks/benchmarks.py``). The 1-minute load average is recorded: on a shared machine it says how
much to trust the numbers.

    python scripts/benchmarks/bench_modal.py [--repeat 10] [--parts] [--reference] [--cli]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

from flapwing import meshes, modal

MESHES = (meshes.DEFAULT, "hawkmoth")
MATERIAL = {"youngs_modulus": 7.3e7, "density": 235.5, "thickness": 0.17e-3}


def _stats(times: list[float]) -> dict:
    return {"best": min(times), "median": statistics.median(times)}


def _parts(path, n_modes: int, vectorised: bool, repeat: int) -> dict:
    """Best time of basis, assembly and clamp + solve for one element path."""
    from flapwing.modal.plate import Scaling, assemble_plate, clamp_transform, make_basis, solve_modes

    material = modal.PlateMaterial(**MATERIAL)
    mesh = modal.read_mesh(path)
    best: dict[str, float] = {}
    for _ in range(repeat):
        t = {}
        t0 = time.perf_counter()
        scaling = Scaling.of(mesh.points)
        basis = make_basis(mesh, "argyris", scaling, vectorised=vectorised)
        t["basis"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        ops = assemble_plate(basis, material, scaling, vectorised=vectorised)
        t["assembly"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        T = clamp_transform(basis, mesh, "argyris")
        solve_modes(ops.stiffness, ops.mass, T, n_modes, factorisation="symmetric" if vectorised else "scipy")
        t["solve"] = time.perf_counter() - t0
        best = {k: min(v, best.get(k, v)) for k, v in t.items()}
    return best


def _cli(path, n_modes: int, repeat: int) -> float:
    """Best wall time of the whole ``flapwing modes`` process."""
    exe = shutil.which("flapwing")
    command = [exe] if exe else [sys.executable, "-c", "from flapwing.rom.cli import main; main()"]
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeat):
            out = os.path.join(tmp, f"modes{i}.npz")
            args = ["modes", str(path), "--modulus", str(MATERIAL["youngs_modulus"]),
                    "--density", str(MATERIAL["density"]), "--thickness", str(MATERIAL["thickness"]),
                    "--modes", str(n_modes), "-o", out]
            t0 = time.perf_counter()
            subprocess.run(command + args, check=True, stdout=subprocess.DEVNULL)
            times.append(time.perf_counter() - t0)
    return min(times)


def bench_mesh(name: str, repeat: int = 10, n_modes: int = 6, parts: bool = False, reference: bool = False,
               cli: bool = False, cli_repeat: int = 5) -> dict:
    path = meshes.path(name)
    material = modal.PlateMaterial(**MATERIAL)
    read, analysis, stage, model = [], [], [], None
    for i in range(repeat + 1):
        t0 = time.perf_counter()
        mesh = modal.read_mesh(path)
        t1 = time.perf_counter()
        model = modal.plate_modes(mesh, material, n_modes)
        t2 = time.perf_counter()
        if i:  # the first run warms caches (imports inside functions, first BLAS calls)
            read.append(t1 - t0)
            analysis.append(t2 - t1)
            stage.append(t2 - t0)
    out = {"mesh": path.name, "n_triangles": model.mesh.n_triangles, "n_dofs": model.info["n_dofs"],
           "n_modes": n_modes, "repeat": repeat, "frequencies_hz": model.frequencies_hz.tolist(),
           "read_s": _stats(read), "analysis_s": _stats(analysis), "stage_s": _stats(stage)}
    if parts or reference:
        out["parts_s"] = {"vectorised": _parts(path, n_modes, True, max(3, repeat // 2))}
        if reference:
            out["parts_s"]["scikit_fem"] = _parts(path, n_modes, False, 2)
    if cli:
        out["cli_s"] = _cli(path, n_modes, cli_repeat)
    return out


def main(repeat: int = 10, n_modes: int = 6, parts: bool = False, reference: bool = False,
         cli: bool = False, cli_repeat: int = 5) -> dict:
    load_before = os.getloadavg()[0]
    results = {name: bench_mesh(name, repeat, n_modes, parts, reference, cli, cli_repeat) for name in MESHES}
    default = results[meshes.DEFAULT]
    return {
        "mesh": default["mesh"], "n_triangles": default["n_triangles"], "n_dofs": default["n_dofs"],
        "n_modes": n_modes, "repeat": repeat,
        "best_s": default["stage_s"]["best"], "median_s": default["stage_s"]["median"],
        "meshes": results,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
                   f"Python {platform.python_version()}",
        "load_average_1min": [load_before, os.getloadavg()[0]],
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--parts", action="store_true", help="time basis / assembly / solve separately")
    ap.add_argument("--reference", action="store_true",
                    help="also time the parts on scikit-fem's own element (slow: about 2 s per hawkmoth run)")
    ap.add_argument("--cli", action="store_true", help="also time the whole `flapwing modes` process")
    ap.add_argument("--cli-repeat", type=int, default=5)
    a = ap.parse_args()
    print(json.dumps(main(a.repeat, parts=a.parts, reference=a.reference, cli=a.cli, cli_repeat=a.cli_repeat),
                     indent=2))
