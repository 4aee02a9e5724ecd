"""The shipped example veined wing: mesh it, compute its modes with and without the veins,
fly it, and plot the modes with the veins drawn.

    python scripts/examples/veined_wing.py -o OUT [--size S] [--model dbet|uvlm] [--wingbeats N] [--overwrite]
    python scripts/examples/veined_wing.py --benchmark [--repeat 7]      # BENCHMARKS.md, "Modes of the example veined wing"

The wing is ``meshes/fruitfly_veined.json``: the model *Drosophila* outline with an **illustrative**
vein layout (10 tube veins, section properties in the file; see ``meshes/README.md``). Steps:

1. mesh the outline with its veins embedded (:func:`modal.meshing.mesh_planform`, element size
   ``--size``, default mean chord / 5 as ``flapwing mesh``), written to ``OUT/wing.msh``;
2. the first :data:`N_MODES` modes of the membrane alone and of the membrane with the veins
   (:func:`modal.plate_modes`, same mesh, same :data:`MEMBRANE`), a table of both;
3. the static stiffness F / w under a point load at mid-chord of the station y = r2 R (near the
   centre of aerodynamic pressure in hover), which Wehmann et al. (2019, Biol. Open 8, bio038299)
   measured on living fruit flies: about 0.6 N/m for bending lines from the hinge to points near
   the centre of pressure. An order-of-magnitude check of the illustrative properties, no more (their
   wings are cambered and corrugated, their hinge is not a clamp);
4. a flight of each wing (DBET by default, ``--model uvlm``) with Drosophila-like harmonic kinematics
   :data:`KINEMATICS` (200 Hz, stroke amplitude 70 deg, pitch 45 deg at mid-stroke, the paper's
   Table I phases), 2 retained modes and 5 % damping as in the paper, to a periodic steady state
   (or ``--wingbeats``); the veined wing also flown nearly rigid (its modes scaled to 30 times the
   frequency; deflection ∝ 1/ω², so 1/900 of the flexible one) as the reference for the effect of
   flexibility, and again with half the output steps (:func:`rom.config.resolution_check`) as the
   time-step check;
5. ``OUT/summary.json``, ``OUT/modes.png`` (veined wing, veins drawn), ``OUT/modes_membrane.png``,
   the flight figures of :func:`rom.plots.write_flight_plots` (both wings), ``OUT/history_*.csv``.

The membrane (:data:`MEMBRANE`) is illustrative too: thickness 2 µm, E = 3 GPa (the middle of
the 1-5 GPa measured for locust wing membrane by Smith, Herbert & Wootton 2000, J. Exp. Biol. 203,
2933), cuticle density 1200 kg/m³. The first natural frequency is not compared with a fruit-fly
measurement (none found); for scale, honeybee wings' first mode is 602 ± 145 Hz at a 234 Hz
wingbeat (Clark et al. 2017, J. Exp. Biol., doi:10.1242/jeb.154609: the "stiff element", first mode
above the wingbeat frequency), as it is here.

Mesh convergence of the veined frequencies is slower than the membrane's (about first order: f1 =
1725.9, 1720.8, 1718.2 Hz and f3 = 6012, 5956, 5917 Hz at element sizes h, h/2, h/4 with h the
default; the membrane alone agrees to 1e-4), presumably from the stress concentrations where veins
end inside the membrane: on the default mesh f1 is within 0.5 % of the h/4 value, f3 within 2 %.

OUT must be a new or empty folder unless ``--overwrite`` (then it is replaced whole); everything is
written to a temporary folder first, so a failure leaves OUT untouched (``flapwing``'s rule).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import numpy as np

from flapwing import meshes, modal
from flapwing.modal.cli import output_folder, positive
from flapwing.modal.meshing import mesh_planform
from flapwing.modal.model import plate_operators, sample_matrices
from flapwing.modal.outline_io import read_outline
from flapwing.modal.planforms import default_element_size, polygon_r2
from flapwing.modal.plate import spd_factor
from flapwing.modal.veins import read_veins
from flapwing.rom.config import FlightConfig, resolution_check

WING = "fruitfly_veined"

#: Illustrative Drosophila-scale membrane (module docstring): 2 µm, 3 GPa, 1200 kg/m³, ν = 0.3.
MEMBRANE = modal.PlateMaterial(youngs_modulus=3e9, density=1200.0, thickness=2e-6, poisson_ratio=0.3)

#: Modes computed (the table and the figure); the flight retains the paper's 2.
N_MODES = 6

#: Harmonic Drosophila-like kinematics (``rom.config.FlightConfig`` fields, degrees and Hz): a
#: fruit fly beats its wings at about 200 Hz with a stroke of about 140 deg peak to peak and the wing
#: pitched about 45 deg at mid-stroke; phases as the paper's Table I (pitch 90 deg ahead of roll).
KINEMATICS = {"frequency_hz": 200.0, "roll_amplitude_deg": 70.0, "pitch_amplitude_deg": 45.0,
              "pitch_phase_deg": 90.0}

#: Measured point stiffness of fruit-fly wings near the centre of pressure [N/m] (Wehmann et al. 2019).
MEASURED_STIFFNESS = 0.6

#: Frequency factor of the rigid reference flight.
RIGID = 30.0

#: Summary values of each flight kept in the table (all of them are in ``summary.json``).
FLIGHT_KEYS = ("tip_te_peak_deflection_m", "root_te_peak_deflection_m", "peak_deflection_m", "mean_lift_n",
               "mean_power_w", "peak_wing_force_n", "wingbeats_run", "converged", "seconds",
               "steps_per_wingbeat", "substeps")


def load_point(outline) -> np.ndarray:
    """(1, 2) [m]: mid-chord of the wing's section at y = r2 R (R the largest y, r2 the outline's
    second-moment radius, :func:`modal.planforms.polygon_r2`)."""
    p = np.asarray(outline.points)
    y = polygon_r2(p) * p[:, 1].max()
    a, b = p, np.roll(p, -1, axis=0)
    crossing = (np.minimum(a[:, 1], b[:, 1]) <= y) & (y < np.maximum(a[:, 1], b[:, 1]))
    x = a[crossing, 0] + (y - a[crossing, 1]) / (b[crossing, 1] - a[crossing, 1]) * (b[crossing, 0] - a[crossing, 0])
    return np.array([[0.5 * (x.min() + x.max()), y]])


def point_stiffness(mesh, material, veins, point: np.ndarray) -> float:
    """Static F / w [N/m] under a unit point force at ``point`` (1, 2) [m], plate clamped along its
    leading edge: K_r u = Tᵀ Pᵀ, w = P T u (P the value row of the point, :func:`modal.model.sample_matrices`)."""
    fe = plate_operators(mesh, material, "argyris", tuple(veins))
    P = sample_matrices(fe.basis, fe.scaling, point)[0]  # (1, n_dofs)
    T = fe.clamp
    K_r = (T.T @ fe.ops.stiffness @ T).tocsc()
    u = spd_factor(K_r).solve(np.asarray((T.T @ P.T).todense()).ravel())
    return 1.0 / float((P @ (T @ u))[0])


def _flight_row(summary: dict) -> dict:
    return {k: summary[k] for k in FLIGHT_KEYS if k in summary}


def main(output: str | None = None, size: float | None = None, model: str = "dbet", wingbeats: int | None = None,
         overwrite: bool = False, plots: bool = True) -> dict:
    """Run the example (module docstring); write into ``output`` when given. Returns the summary dict."""
    if model not in ("dbet", "uvlm"):
        raise ValueError(f"model must be 'dbet' or 'uvlm', got {model!r}")
    if size is not None and not (np.isfinite(size) and size > 0):
        raise ValueError(f"size must be a positive element size [m], got {size!r}")
    config = FlightConfig(model=model, wingbeats=wingbeats, **KINEMATICS)  # checks the flight options first
    config.inputs()
    if output is None:
        with tempfile.TemporaryDirectory() as folder:
            return _run(Path(folder), size, config, write=False, plots=False)
    with output_folder(output, overwrite) as stage:  # refuses a non-empty OUT before any computation
        return _run(stage, size, config, write=True, plots=plots)


def _run(folder: Path, size: float | None, config: FlightConfig, write: bool, plots: bool) -> dict:
    source = meshes.outline_path(WING)
    outline, veins = read_outline(source), read_veins(source)
    size = default_element_size(outline) if size is None else float(size)
    mesh_planform(outline, size, folder / "wing.msh")
    mesh = modal.read_mesh(folder / "wing.msh")
    membrane = modal.plate_modes(mesh, MEMBRANE, N_MODES)
    veined = modal.plate_modes(mesh, MEMBRANE, N_MODES, veins=veins)
    point = load_point(outline)
    stiffness = {"membrane": point_stiffness(mesh, MEMBRANE, (), point),
                 "veined": point_stiffness(mesh, MEMBRANE, veins, point)}

    wings = {"veined": veined, "membrane only": membrane}
    results = {label: config.fly(m) for label, m in wings.items()}
    rigid = config.fly(veined.scaled(frequency_factor=RIGID))
    check = resolution_check(config, veined, results["veined"])

    f_v, f_m = veined.frequencies_hz, membrane.frequencies_hz
    out = {
        "wing": WING, "outline": str(source), "element_size_m": size, "n_nodes": mesh.n_nodes,
        "n_triangles": mesh.n_triangles, "veins": [v.name for v in veins],
        "membrane": MEMBRANE.to_dict(), "kinematics": KINEMATICS,
        "modes": {"veined_hz": f_v.tolist(), "membrane_hz": f_m.tolist(), "ratio": (f_v / f_m).tolist(),
                  "veined_seconds": veined.info["seconds"], "membrane_seconds": membrane.info["seconds"]},
        "mass_kg": {"veined": veined.mass, "membrane": membrane.mass, "veins": veined.mass - membrane.mass},
        "point_stiffness": {"point_m": point[0].tolist(), "veined_n_per_m": stiffness["veined"],
                            "membrane_n_per_m": stiffness["membrane"],
                            "measured_n_per_m": MEASURED_STIFFNESS,
                            "measured_source": "Wehmann et al. 2019, Biol. Open 8, bio038299 (about 0.6 N/m)"},
        "flight": {label: _flight_row(r.summary()) for label, r in results.items()},
        "rigid_reference": _flight_row(rigid.summary()),
        "resolution_check": check,
    }
    veined_flight = out["flight"]["veined"]
    veined_flight["lift_vs_rigid"] = veined_flight["mean_lift_n"] / out["rigid_reference"]["mean_lift_n"] - 1
    if write:
        if plots:
            from flapwing.modal.export import plot_modes
            from flapwing.rom.plots import write_flight_plots

            plot_modes(veined, folder / "modes.png")
            plot_modes(membrane, folder / "modes_membrane.png")
            write_flight_plots(wings, results, folder)
        for label, r in results.items():
            r.save_history(folder / f"history_{label.replace(' ', '_')}.csv")
        full = {**out, "flight_full": {label: r.summary() for label, r in results.items()}}
        (folder / "summary.json").write_text(json.dumps(full, indent=2))
    return out


def benchmark(repeat: int = 7, cli_repeat: int = 5) -> dict:
    """Speed of the modes of the shipped veined wing (BENCHMARKS.md; the target: under 2 s).

    ``analysis_s``: best and median of ``repeat`` calls of :func:`modal.plate_modes` on the shipped
    ``fruitfly_veined.msh`` with its veins (6 modes, :data:`MEMBRANE`), after one warm-up, and the same
    without veins (``best_cpu``: the process's CPU time, all threads); ``cli_s``: best of
    ``cli_repeat`` whole ``flapwing modes MESH --veins FILE -o x.npz`` processes (Python start-up and
    imports included), wall time and, ``cli_cpu_s``, the process's CPU time (user + system: what a
    loaded machine does not inflate). The 1-minute load average before and after.
    """
    import os
    import platform
    import resource
    import shutil
    import statistics
    import subprocess
    import sys
    import time

    mesh_path, veins_path = meshes.path(WING), meshes.outline_path(WING)
    mesh, veins = modal.read_mesh(mesh_path), read_veins(veins_path)
    load = [os.getloadavg()[0]]

    def timed(with_veins) -> dict:
        times, cpu = [], []
        for i in range(repeat + 1):
            t0, c0 = time.perf_counter(), time.process_time()
            modal.plate_modes(mesh, MEMBRANE, N_MODES, veins=with_veins)
            if i:  # the first call warms caches (imports inside functions, first BLAS calls)
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
        return {"best": min(times), "median": statistics.median(times), "best_cpu": min(cpu)}

    out = {"mesh": mesh_path.name, "n_triangles": mesh.n_triangles, "n_veins": len(veins), "n_modes": N_MODES,
           "repeat": repeat, "analysis_s": timed(veins), "analysis_without_veins_s": timed(())}
    exe = shutil.which("flapwing")
    command = [exe] if exe else [sys.executable, "-c", "from flapwing.rom.cli import main; main()"]
    m = MEMBRANE
    times, cpu = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(cli_repeat):
            args = ["modes", str(mesh_path), "--veins", str(veins_path), "--modulus", str(m.youngs_modulus),
                    "--density", str(m.density), "--thickness", str(m.thickness), "--modes", str(N_MODES),
                    "-o", os.path.join(tmp, f"modes{i}.npz")]
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(command + args, check=True, stdout=subprocess.DEVNULL)
            times.append(time.perf_counter() - t0)
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu.append(c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime)
    load.append(os.getloadavg()[0])
    # wall time waits for a core on a loaded machine; the process's CPU time (user + system) does not
    out.update({"cli_s": min(times), "cli_cpu_s": min(cpu), "cli_command": "flapwing " + " ".join(args[:-1]) + " x.npz",
                "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
                           f"Python {platform.python_version()}", "load_average_1min": load})
    return out


def report(r: dict) -> str:
    """The printed tables of a :func:`main` result."""
    mat = r["membrane"]
    head = (f"{r['wing']}: {r['n_nodes']} nodes, {r['n_triangles']} triangles (element size "
            f"{r['element_size_m'] * 1e3:.3g} mm), {len(r['veins'])} veins; membrane {mat['thickness_m'] * 1e6:g} um, "
            f"E = {mat['youngs_modulus_pa'] / 1e9:g} GPa (illustrative)")
    lines = [head, "", f"{'mode':>4s} {'membrane [Hz]':>14s} {'veined [Hz]':>12s} {'ratio':>6s}"]
    m = r["modes"]
    for k, (a, b) in enumerate(zip(m["membrane_hz"], m["veined_hz"])):
        lines.append(f"{k + 1:4d} {a:14.1f} {b:12.1f} {b / a:6.2f}")
    mass = r["mass_kg"]
    s = r["point_stiffness"]
    v = r["flight"]["veined"]
    lines += [
        "",
        (f"mass: membrane {mass['membrane'] * 1e9:.2f} ug, veins {mass['veins'] * 1e9:.2f} ug, "
         f"wing {mass['veined'] * 1e9:.2f} ug"),
        (f"point stiffness at ({s['point_m'][0] * 1e3:.2f}, {s['point_m'][1] * 1e3:.2f}) mm: membrane "
         f"{s['membrane_n_per_m']:.3g} N/m, veined {s['veined_n_per_m']:.3g} N/m (measured on fruit flies "
         f"about {s['measured_n_per_m']:g} N/m)"),
        "",
        (f"flight ({v.get('steps_per_wingbeat')} steps x {v.get('substeps')} RK4 substeps per wingbeat for the "
         "veined wing):"),
        f"{'wing':14s} {'tip TE':>8s} {'peak':>8s} {'lift':>8s} {'power':>8s} {'beats':>5s}",
        f"{'':14s} {'[um]':>8s} {'[um]':>8s} {'[uN]':>8s} {'[uW]':>8s}",
    ]
    for label, f in [*r["flight"].items(), ("rigid (ref.)", r["rigid_reference"])]:
        lines.append(f"{label:14s} {f['tip_te_peak_deflection_m'] * 1e6:8.2f} {f['peak_deflection_m'] * 1e6:8.2f} "
                     f"{f['mean_lift_n'] * 1e6:8.3f} {f['mean_power_w'] * 1e6:8.3f} {f['wingbeats_run']:5d}")
    c = r["resolution_check"]
    lines.append(f"half/double-step check ({c['steps']} steps): largest relative change {c['max_relative_change']:.2g}")
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-o", "--output", help="output folder (new or empty, or --overwrite); required unless --benchmark")
    ap.add_argument("--size", type=positive, default=None, help="element size [m] (default mean chord / 5)")
    ap.add_argument("--model", choices=("dbet", "uvlm"), default="dbet", help="aerodynamic model (default dbet)")
    ap.add_argument("--wingbeats", type=int, default=None, help="run exactly this many wingbeats (default: to a "
                    "periodic steady state)")
    ap.add_argument("--overwrite", action="store_true", help="replace a non-empty output folder")
    ap.add_argument("--benchmark", action="store_true", help="only time the modes of the shipped veined wing "
                    "(analysis stage and the whole `flapwing modes --veins` process) and print JSON")
    ap.add_argument("--repeat", type=int, default=7, help="--benchmark: timed analysis runs (default 7)")
    a = ap.parse_args()
    if a.benchmark:
        print(json.dumps(benchmark(a.repeat), indent=2))
        raise SystemExit(0)
    if a.output is None:
        ap.error("-o/--output is required (or --benchmark)")
    try:
        result = main(a.output, a.size, a.model, a.wingbeats, a.overwrite)
    except ValueError as exc:
        ap.error(str(exc))
    print(report(result))
    print(f"\nwrote {a.output}/")
