"""The ``flapwing`` command line: ``mesh``, ``modes`` (:mod:`modal.cli`), ``fly``, ``sweep`` and ``run``.

Every command checks its input before any long computation and exits with status 2 and one
``flapwing: error: ...`` line on bad input (3 when a flight diverges). With ``--json`` a command
prints exactly one JSON object on stdout; logs go to stderr. Angles on the command line are in
degrees (``_deg``), everything else SI.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

import numpy as np

from flapwing.modal.cli import (PAPER_WING, add_commands, add_material_options, check_material_arguments, finite,
                       modal_model, positive, positive_int, write_outputs)

log = logging.getLogger("flapwing")


def _non_negative(text: str) -> float:
    v = finite(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return v


def add_flight_options(p: argparse.ArgumentParser) -> None:
    """Kinematics (Table I defaults), DBET (Table II defaults) and time-integration options."""
    k = p.add_argument_group("kinematics (paper Table I defaults; angles in degrees)")
    k.add_argument("--frequency", type=positive, default=10.0, help="flapping frequency f [Hz] (default 10)")
    for angle, amp, phase in (("roll", 60.0, 0.0), ("pitch", 45.0, 90.0), ("yaw", 0.0, 0.0)):
        k.add_argument(f"--{angle}-amplitude", type=finite, default=amp, metavar="DEG",
                       help=f"{angle} amplitude [deg] (default {amp:g})")
        k.add_argument(f"--{angle}-phase", type=finite, default=phase, metavar="DEG",
                       help=f"{angle} phase [deg] (default {phase:g})")
        k.add_argument(f"--{angle}-offset", type=finite, default=0.0, metavar="DEG", help=f"{angle} offset [deg]")
    k.add_argument("--kinematics", metavar="FILE",
                   help="JSON file with Fourier series or sampled angles (README); overrides the options above")
    a = p.add_argument_group("aerodynamics (paper Table II defaults)")
    a.add_argument("--air-density", type=_non_negative, default=1.18, help="air density [kg/m^3] (default 1.18)")
    a.add_argument("--blades", type=positive_int, help="blades across the span (default: 10 DBET, 20 UVLM)")
    a.add_argument("--cp", type=_non_negative, default=2.9, help="pressure coefficient C_P (default 2.9)")
    a.add_argument("--cd0", type=_non_negative, default=0.1, help="drag offset coefficient C_D0 (default 0.1)")
    a.add_argument("--theta", choices=("slope", "chord"), default="slope",
                   help="local deformation angle: slope at 3/4 chord (default) or chord line")
    a.add_argument("--angle-reference", choices=("deformed", "undeformed"), default="deformed",
                   help="angle of attack from the deformed chord (default) or the x axis (Eq. 19 literally)")
    a.add_argument("--panels", type=positive_int, default=20, help="UVLM panels per blade (default 20)")
    a.add_argument("--wake-vortices", type=positive_int, default=100,
                   help="UVLM wake vortices kept per blade, newest first (default 100)")
    a.add_argument("--cutoff", type=positive, default=0.25,
                   help="UVLM vortex cut-off radius as a fraction of the local chord (default 0.25)")
    a.add_argument("--vacuum", action="store_true", help="no aerodynamic loads (structure and inertia only)")
    s = p.add_argument_group("structure and time integration")
    s.add_argument("--retain", type=positive_int, default=2, metavar="N",
                   help="modes retained in the flight (default 2, as the paper)")
    s.add_argument("--damping", type=_non_negative, default=0.05, help="modal damping ratio (default 0.05)")
    s.add_argument("--steps-per-wingbeat", type=positive_int,
                   help="output steps per wingbeat (default: Table II, 100 for DBET, 200 for UVLM)")
    s.add_argument("--wingbeats", type=positive_int, help="run exactly this many wingbeats (default: to --tolerance)")
    s.add_argument("--tolerance", type=positive, default=1e-6,
                   help="steady state: relative change of q between wingbeats (default 1e-6)")
    s.add_argument("--max-wingbeats", type=positive_int, default=200, help="give up after this many (200)")
    p.add_argument("--no-plots", action="store_true", help="write the summary and history only")


def _kinematics(args):
    from .kinematics import Kinematics, kinematics_from_dict

    if args.kinematics:
        try:
            spec = json.loads(Path(args.kinematics).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"cannot read kinematics file {args.kinematics!r}: {exc}") from None
        return kinematics_from_dict(spec)
    d = np.deg2rad
    return Kinematics.harmonic(
        args.frequency, d(args.roll_amplitude), d(args.pitch_amplitude), d(args.yaw_amplitude),
        d(args.roll_phase), d(args.pitch_phase), d(args.yaw_phase),
        d(args.roll_offset), d(args.pitch_offset), d(args.yaw_offset))


def _flight_inputs(args):
    """Everything a flight needs, validated before it runs."""
    from .blade_element import DBETParameters
    from .flight import FlightSettings

    from .uvlm2d import UVLMParameters

    kinematics = _kinematics(args)
    if args.vacuum:
        aero = None
    elif getattr(args, "model", "dbet") == "uvlm":
        aero = UVLMParameters(args.panels, args.wake_vortices, args.cutoff, args.blades or 20, args.air_density)
    else:
        aero = DBETParameters(args.cp, args.cd0, args.blades or 10, args.air_density, args.theta,
                              args.angle_reference)
    settings = FlightSettings(args.steps_per_wingbeat, args.wingbeats, args.tolerance,
                              min(3, args.max_wingbeats), args.max_wingbeats)
    return kinematics, aero, settings


def _fly_and_write(model, args, inputs, out: Path, label: str) -> dict:
    from .flight import fly

    kinematics, aero, settings = inputs
    if args.retain > model.n_modes:
        raise ValueError(f"--retain {args.retain} exceeds the {model.n_modes} modes in the modal model")
    out.mkdir(parents=True, exist_ok=True)
    result = fly(model, kinematics, aero, n_modes=args.retain, damping=args.damping, settings=settings)
    summary = result.summary()
    summary["history"] = result.save_history(out / "history.csv")
    if not args.no_plots:
        from .plots import write_flight_plots

        summary["plots"] = write_flight_plots(model, {label: result}, out)
    return summary


def _cmd_fly(args) -> dict:
    from flapwing.modal import load

    inputs = _flight_inputs(args)  # all checks before loading anything heavy
    model = load(args.modes)
    out = Path(args.output)
    label = "vacuum" if args.vacuum else args.model
    summary = {"modal_model": args.modes, **_fly_and_write(model, args, inputs, out, label)}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    summary["summary"] = str(out / "summary.json")
    return summary


def _cmd_run(args) -> dict:
    """The default job: the shipped default wing's modes, then a DBET flight; summary and plots."""
    from flapwing import meshes

    inputs = _flight_inputs(args)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    args.mesh = str(meshes.path(meshes.DEFAULT))
    model = modal_model(args)
    files = write_outputs(model, str(out / "modes.npz"), str(out / "modes.vtu"), str(out / "modes.png"))
    flight = _fly_and_write(model, args, inputs, out, "vacuum" if args.vacuum else args.model)
    summary = {"wing": meshes.DEFAULT, "mesh": args.mesh, "modes": {**model.summary(), **files}, "flight": flight}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    summary["summary"] = str(out / "summary.json")
    return summary


def _cmd_sweep(args) -> dict:
    from .sweep import expand, load_spec, paper_study, run_sweep

    if args.spec == "paper":
        spec = paper_study()
        spec["base"] = {"model": args.model or "dbet"}
    else:
        spec = load_spec(args.spec)
        if args.model:
            spec.setdefault("base", {})["model"] = args.model
    expand(spec)  # every check before anything runs
    workers = args.workers
    summary = run_sweep(spec, args.output, workers=workers, scheduler=args.scheduler,
                        progress=False if args.json else None)
    return summary.to_dict()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flapwing", description="Flapping flexible insect wings: plate modes and reduced-order models.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True)
    add_commands(sub)

    pf = sub.add_parser("fly", help="fly a modal model with prescribed kinematics (DBET, UVLM or vacuum)")
    pf.add_argument("modes", help="modal model file written by `flapwing modes` (.npz)")
    pf.add_argument("--model", choices=("dbet", "uvlm"), default="dbet", help="aerodynamic model (default dbet)")
    add_flight_options(pf)
    pf.add_argument("-o", "--output", required=True, help="output folder")
    pf.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    pf.set_defaults(func=_cmd_fly)

    ps = sub.add_parser("sweep", help="run a parameter sweep (resumable): 'paper' (Fig. 12) or a TOML/JSON spec")
    ps.add_argument("spec", help="'paper' for the built-in Fig. 12 study, or a sweep spec file (.toml or .json)")
    ps.add_argument("--model", choices=("dbet", "uvlm"), help="aerodynamic model for every case (default dbet)")
    ps.add_argument("-o", "--output", required=True, help="output folder (an interrupted sweep resumes there)")
    ps.add_argument("--workers", type=positive_int, help="local worker processes (default: all cores)")
    ps.add_argument("--scheduler", metavar="ADDRESS",
                    help="run on a Dask cluster at ADDRESS (tcp://host:port), or 'local' for a LocalCluster")
    ps.add_argument("--json", action="store_true", help="print one JSON object on stdout (no progress bar)")
    ps.set_defaults(func=_cmd_sweep)

    pr = sub.add_parser("run", help="the default job: modes of the shipped default wing, then a DBET flight")
    add_material_options(pr, PAPER_WING)
    pr.add_argument("--model", choices=("dbet", "uvlm"), default="dbet", help="aerodynamic model (default dbet)")
    add_flight_options(pr)
    pr.add_argument("-o", "--output", default="flapwing-output", help="output folder (default flapwing-output)")
    pr.set_defaults(func=_cmd_run)
    return parser


def _print(result: dict, indent: str = "") -> None:
    for key, value in result.items():
        if isinstance(value, dict):
            print(f"{indent}{key}:")
            _print(value, indent + "  ")
        elif key in ("a", "b", "inertia_tensor", "convergence"):
            print(f"{indent}{key}: {np.array2string(np.asarray(value), precision=4)}")
        else:
            print(f"{indent}{key}: {value}")


def main(argv: list[str] | None = None) -> int:
    from .flight import DivergenceError

    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, stream=sys.stderr,
                        format="%(levelname)s %(name)s: %(message)s")
    if args.command in ("modes", "run"):
        check_material_arguments(parser, args)
    try:
        result = args.func(args)
    except DivergenceError as exc:
        print(f"flapwing: error: {exc}", file=sys.stderr)
        return 3
    except (ValueError, TypeError, OSError) as exc:
        print(f"flapwing: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(result))
    else:
        _print(result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
