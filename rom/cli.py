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

from flapwing.modal.cli import (PAPER_WING, add_commands, add_material_options, check_material_arguments,
                                modal_model, positive_int, write_outputs)

from .models import MODELS

log = logging.getLogger("flapwing")


def add_flight_options(p: argparse.ArgumentParser) -> None:
    """Every :class:`rom.config.FlightConfig` field as an option (Table I/II defaults), plus the
    output options of a flight."""
    from .config import add_cli_options

    add_cli_options(p)
    p.add_argument("--vacuum", action="store_const", const="vacuum", dest="model",
                   help="no aerodynamic loads (structure and inertia only): the same as --model vacuum")
    p.add_argument("--no-plots", action="store_true", help="write the summary and history only")


def _flight_inputs(args):
    """The run configuration and everything a flight needs, validated before it runs."""
    from .config import config_from_cli

    config = config_from_cli(args)
    return config, config.inputs()


def _fly_and_write(model, args, inputs, out: Path, label: str) -> dict:
    config, built = inputs
    if config.retain > model.n_modes:
        raise ValueError(f"--retain {config.retain} exceeds the {model.n_modes} modes in the modal model")
    out.mkdir(parents=True, exist_ok=True)
    result = config.fly(model, built)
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
    summary = {"modal_model": args.modes, **_fly_and_write(model, args, inputs, out, args.model)}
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
    flight = _fly_and_write(model, args, inputs, out, args.model)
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
    add_flight_options(pf)
    pf.add_argument("-o", "--output", required=True, help="output folder")
    pf.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    pf.set_defaults(func=_cmd_fly)

    ps = sub.add_parser("sweep", help="run a parameter sweep (resumable): 'paper' (Fig. 12) or a TOML/JSON spec")
    ps.add_argument("spec", help="'paper' for the built-in Fig. 12 study, or a sweep spec file (.toml or .json)")
    ps.add_argument("--model", choices=sorted(MODELS), help="aerodynamic model for every case (default dbet)")
    ps.add_argument("-o", "--output", required=True, help="output folder (an interrupted sweep resumes there)")
    ps.add_argument("--workers", type=positive_int, help="local worker processes (default: all cores)")
    ps.add_argument("--scheduler", metavar="ADDRESS",
                    help="run on a Dask cluster at ADDRESS (tcp://host:port), or 'local' for a LocalCluster")
    ps.add_argument("--json", action="store_true", help="print one JSON object on stdout (no progress bar)")
    ps.set_defaults(func=_cmd_sweep)

    pr = sub.add_parser("run", help="the default job: modes of the shipped default wing, then a DBET flight")
    add_material_options(pr, PAPER_WING)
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
