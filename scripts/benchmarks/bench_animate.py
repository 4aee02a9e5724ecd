"""Benchmark: what ``--animate`` adds to ``flapwing fly`` (the target: under 5 s for 50 frames).

The shipped fruit-fly wing (``meshes.path("fruitfly")``, E 5 GPa, ρ 1200 kg m^-3, h 2 µm, 6 modes
as ``flapwing modes`` computes by default), flapping at 200 Hz with DBET. Times, after a warm-up
(numba compilation, matplotlib's first import):

* ``write_animation`` alone (50 frames: the frames, the load per element, 50 .vtu, the .pvd and
  the GIF), and its parts (``wing_frames``, ``write_time_series``, ``write_gif``);
* the whole ``flapwing fly MODES -o OUT --frequency 200 --json`` in this process (``cli.main``:
  flight, half-resolution check, history, strain map, plots), with and without ``--animate``.

    python scripts/benchmarks/bench_animate.py [--repeat 3] [--frames 50]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import platform
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from flapwing import meshes, modal
from flapwing.rom import animation
from flapwing.rom.cli import main as cli
from flapwing.rom.flight import fly
from flapwing.rom.kinematics import Kinematics

MATERIAL = modal.PlateMaterial(5e9, 1200.0, 2e-6)
FREQUENCY_HZ = 200.0


def _timed(f) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def _stats(values: list[float]) -> dict:
    return {"best": min(values), "median": statistics.median(values)}


def main(repeat: int = 3, frames: int = 50) -> dict:
    work = Path(tempfile.mkdtemp(prefix="bench_animate_"))
    try:
        model = modal.plate_modes(modal.read_mesh(meshes.path("fruitfly")), MATERIAL, 6)
        model.save(work / "modes.npz")
        kin = Kinematics.harmonic(frequency=FREQUENCY_HZ)
        r = fly(model, kin)
        animation.write_animation(model, r, kin, work / "warm", frames=2)  # imports, compilation

        parts: dict[str, list[float]] = {"wing_frames": [], "write_time_series": [], "write_gif": [],
                                         "write_animation": []}
        wing = animation.wing_frames(model, r, kin, frames)
        calls = {"wing_frames": lambda i: animation.wing_frames(model, r, kin, frames),
                 "write_time_series": lambda i: animation.write_time_series(model, r, kin, work / f"ts{i}", frames,
                                                                            wing=wing),
                 "write_gif": lambda i: animation.write_gif(model, r, kin, work / f"g{i}.gif", frames, wing=wing),
                 "write_animation": lambda i: animation.write_animation(model, r, kin, work / f"a{i}", frames=frames)}
        for i in range(repeat):
            for name, call in calls.items():
                parts[name].append(_timed(lambda: call(i)))  # noqa: B023 (called at once)

        def fly_cli(name: str, extra: list[str]) -> None:
            with contextlib.redirect_stdout(io.StringIO()):
                code = cli(["fly", str(work / "modes.npz"), "-o", str(work / name), "--frequency", str(FREQUENCY_HZ),
                            "--json", "--overwrite", *extra])
            if code != 0:
                raise RuntimeError(f"flapwing fly exited with {code}")

        fly_cli("warm_cli", ["--animate", "--frames", "2"])
        without, with_ = [], []
        for _ in range(repeat):
            without.append(_timed(lambda: fly_cli("plain", [])))
            with_.append(_timed(lambda: fly_cli("animated", ["--animate", "--frames", str(frames)])))
        n_vtu = len(list((work / "animated").glob("wing_*.vtu")))
        return {
            "case": f"fruit fly mesh ({model.mesh.n_triangles} triangles, {model.mesh.points.shape[0]} nodes), "
                    f"E 5 GPa, rho 1200, h 2 um, 6 modes (2 retained), {FREQUENCY_HZ:g} Hz, DBET",
            "frames": frames, "repeat": repeat, "vtu_written": n_vtu,
            "seconds": {k: _stats(v) for k, v in parts.items()},
            "fly_cli_s": {"without_animate": _stats(without), "with_animate": _stats(with_)},
            "animate_adds_s": {"best": min(with_) - min(without),
                               "median": statistics.median(with_) - statistics.median(without)},
            "target_s": 5.0,
            "cores": os.cpu_count(), "load_average_1min": os.getloadavg()[0],
            "machine": f"{platform.machine()}, Python {platform.python_version()}",
        }
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--frames", type=int, default=50)
    args = ap.parse_args()
    print(json.dumps(main(args.repeat, args.frames), indent=2))
