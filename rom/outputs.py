"""What a flight writes besides its summary and history: probes, the strain map, the animation.

The command line's output options (:func:`add_output_options`) and the one call that writes what
they ask for (:func:`write_flight_outputs`), on top of :mod:`rom.probes` (probe histories, surface
strain) and :mod:`rom.animation` (the deforming wing in 3D).
"""

from __future__ import annotations

from pathlib import Path

from .animation import write_animation
from .probes import (Probe, check_probes, peak_strain_map, plot_strain_map, probe_histories, read_probes,
                     write_probes_csv, write_strain_vtu)

__all__ = ["add_output_options", "check_output_options", "check_probes", "probes_from_args", "write_flight_outputs"]


def add_output_options(parser) -> None:
    """``--probe NAME? X Y`` (repeatable), ``--probes FILE``, ``--animate``, ``--frames N`` on an
    argparse parser (the options of :func:`write_flight_outputs`)."""
    parser.add_argument("--probe", nargs=2, action="append", metavar=("X", "Y"), default=None,
                        help="a probe point (x, y) [m], wing frame (repeatable; named p1, p2, ...): "
                             "W, dW/dt, slopes and surface strain histories in probes.csv")
    parser.add_argument("--probes", metavar="FILE", default=None,
                        help="CSV of named probes, lines 'name,x,y' [m] (header optional)")
    parser.add_argument("--animate", action="store_true",
                        help="write the last wingbeat in 3D: wing.pvd (ParaView time series) and wing.gif; with "
                             "--model uvlm3d also lattice.pvd (+ lattice_NNNN.vtp, one per step): the bound panels "
                             "with ring strength, pressure jump and force, and the wake rings (replays the flight's "
                             "lattice: about the flight's time again)")
    parser.add_argument("--frames", type=int, default=50, metavar="N",
                        help="frames of the animation over the last wingbeat (default 50)")


def probes_from_args(args) -> list[Probe]:
    """The probes of ``--probe`` and ``--probes`` (empty list if none); ValueError naming a bad one.
    Call before the flight to fail early (the wing check needs the model: :func:`check_probes`)."""
    probes = []
    for i, (x, y) in enumerate(getattr(args, "probe", None) or []):
        name = f"p{i + 1}"
        try:
            probes.append(Probe(name, float(x), float(y)))
        except ValueError:
            raise ValueError(f"probe {name!r} (--probe {x} {y}): x, y must be numbers [m]") from None
    if getattr(args, "probes", None):
        probes += read_probes(args.probes)
    return probes


def check_output_options(args) -> list[Probe]:
    """Every check of the output options that needs no model (call before the flight): the probes of
    ``--probe``/``--probes`` (returned) and ``--frames``. ValueError with one clear line."""
    frames = getattr(args, "frames", 50)
    if getattr(args, "animate", False) and (isinstance(frames, bool) or int(frames) != frames or frames < 1):
        raise ValueError(f"--frames must be a positive integer, got {frames!r}")
    return probes_from_args(args)


def write_flight_outputs(model, result, kinematics, args, out_dir, label: str | None = None) -> dict:
    """Write what ``args`` asks for after a flight, return {name: path} (and summary numbers).

    Always: ``strain_map`` (``peak_strain.png`` unless ``args.no_plots``, ``peak_strain.vtu``) and the
    :meth:`StrainMap.summary` keys; with ``--probe``/``--probes``: ``probes.csv``; with ``--animate``:
    ``wing.pvd`` (+ ``wing_NNNN.vtu``) and ``wing.gif`` with ``args.frames`` frames, and for a uvlm3d
    flight ``lattice_pvd``, ``lattice.pvd`` (+ ``lattice_NNNN.vtp`` per step: :mod:`rom.lattice_vtk`;
    its parameters and damping from ``args``' flight options, :func:`rom.config.config_from_cli`).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict = {}
    smap = peak_strain_map(model, result)
    files["peak_strain_vtu"] = write_strain_vtu(model, smap, out / "peak_strain.vtu")
    if not getattr(args, "no_plots", False):
        files["peak_strain_png"] = plot_strain_map(model, smap, out / "peak_strain.png", label or result.model)
    probes = check_output_options(args)
    if probes:
        files["probes"] = write_probes_csv(probe_histories(model, result, probes), out / "probes.csv")
    if getattr(args, "animate", False):
        files.update(write_animation(model, result, kinematics, out, frames=getattr(args, "frames", 50)))
        if result.model == "uvlm3d":
            from .config import config_from_cli
            from .lattice_vtk import write_lattice_series

            config = config_from_cli(args, model="uvlm3d")
            lattice = write_lattice_series(model, result, kinematics, config.aero_parameters(), out,
                                           damping=config.damping)
            files.update({"lattice_pvd": lattice["pvd"], "lattice_vtp": lattice["vtp"]})
    return {**smap.summary(), "files": files}
