"""Benchmark: modal analysis of the paper's wing on the shipped default mesh.

Times the whole `modes` stage as a user meets it (read + check the mesh, build the Argyris
basis, assemble, clamp, solve 6 modes, a_k, b_k, inertia), best and median of N runs in one
process after one warm-up (imports excluded).

    python scripts/bench_modal.py [--repeat 10]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

from flapwing import meshes
from flapwing import modal


def main(repeat: int = 10, n_modes: int = 6) -> dict:
    path = meshes.path(meshes.DEFAULT)
    material = modal.PlateMaterial(7.3e7, 235.5, 0.17e-3)
    times, model = [], None
    for i in range(repeat + 1):
        t0 = time.perf_counter()
        model = modal.plate_modes(modal.read_mesh(path), material, n_modes)
        if i:  # the first run warms caches (scikit-fem's lazy element set-up)
            times.append(time.perf_counter() - t0)
    return {
        "mesh": path.name, "n_triangles": model.mesh.n_triangles, "n_dofs": model.info["n_dofs"],
        "n_modes": n_modes, "repeat": repeat, "best_s": min(times), "median_s": statistics.median(times),
        "machine": f"{platform.processor() or platform.machine()}, {platform.python_version()}",
    }


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=10)
    print(json.dumps(main(ap.parse_args().repeat), indent=2))
