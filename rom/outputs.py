"""What a flight writes besides its summary and history: probes, the strain map, the animation.

The command line's output options (:func:`add_output_options`), read once into an
:class:`OutputOptions`, and the one call that writes what they ask for (:func:`write_flight_outputs`), on
top of :mod:`rom.probes` (probe histories, surface
strain) and :mod:`rom.animation` (the deforming wing in 3D).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .animation import write_animation
from .probes import (Probe, check_probes, peak_strain_map, plot_strain_map, probe_histories, read_probes,
                     write_probes_csv, write_strain_vtu)

__all__ = ["OutputOptions", "add_output_options", "check_probes", "write_flight_outputs"]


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


@dataclass(frozen=True)
class OutputOptions:
    """What a flight writes besides its summary and history (:func:`write_flight_outputs`).

    probes : points whose W, dW/dt, slopes and surface strain histories go to ``probes.csv``;
    animate : the last wingbeat in 3D (``wing.pvd`` + ``wing.gif``; a uvlm3d flight's lattice too);
    frames : animation frames over the last wingbeat; plots : the PNG figures.
    """

    probes: tuple[Probe, ...] = ()
    animate: bool = False
    frames: int = 50
    plots: bool = True

    def __post_init__(self) -> None:
        frames = self.frames
        if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
            raise ValueError(f"--frames must be a positive integer, got {frames!r}")
        object.__setattr__(self, "probes", tuple(self.probes))

    @classmethod
    def from_cli(cls, args) -> "OutputOptions":
        """The options of :func:`add_output_options` (and ``--no-plots``) from parsed arguments, every
        check that needs no model done (call before the flight; the probes' wing check needs the
        model: :func:`check_probes`). ValueError with one clear line."""
        probes = []
        for i, (x, y) in enumerate(getattr(args, "probe", None) or []):
            name = f"p{i + 1}"
            try:
                probes.append(Probe(name, float(x), float(y)))
            except ValueError:
                raise ValueError(f"probe {name!r} (--probe {x} {y}): x, y must be numbers [m]") from None
        if getattr(args, "probes", None):
            probes += read_probes(args.probes)
        return cls(tuple(probes), bool(getattr(args, "animate", False)), getattr(args, "frames", 50),
                   not getattr(args, "no_plots", False))


def write_flight_outputs(model, result, inputs: tuple, options: OutputOptions, out_dir, label: str | None = None,
                         damping=None) -> dict:
    """Write what ``options`` asks for after a flight, return {"files": {name: path}, and summary numbers}.

    ``inputs``: the flight's (kinematics, aerodynamic parameters, settings), as
    :meth:`rom.config.FlightConfig.inputs` built them; ``damping``: the flight's modal damping (the
    lattice's replay of a uvlm3d flight uses both).

    Always: ``strain_map`` (``peak_strain.png`` unless not ``options.plots``, ``peak_strain.vtu``) and
    the :meth:`StrainMap.summary` keys; with probes: ``probes.csv``; with ``animate``: ``wing.pvd``
    (+ ``wing_NNNN.vtu``) and ``wing.gif`` with ``frames`` frames, and for a uvlm3d flight
    ``lattice_pvd``, ``lattice.pvd`` (+ ``lattice_NNNN.vtp`` per step: :mod:`rom.lattice_vtk`).
    """
    kinematics, aero = inputs[0], inputs[1]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict = {}
    smap = peak_strain_map(model, result)
    files["peak_strain_vtu"] = write_strain_vtu(model, smap, out / "peak_strain.vtu")
    if options.plots:
        files["peak_strain_png"] = plot_strain_map(model, smap, out / "peak_strain.png", label or result.model)
    if options.probes:
        files["probes"] = write_probes_csv(probe_histories(model, result, list(options.probes)), out / "probes.csv")
    if options.animate:
        files.update(write_animation(model, result, kinematics, out, frames=options.frames))
        if result.model == "uvlm3d":
            from .lattice_vtk import write_lattice_series

            lattice = write_lattice_series(model, result, kinematics, aero, out, damping=damping)
            files.update({"lattice_pvd": lattice["pvd"], "lattice_vtp": lattice["vtp"]})
    return {**smap.summary(), "files": files}
