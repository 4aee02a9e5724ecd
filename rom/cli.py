"""The ``flapwing`` command line: ``mesh``, ``modes`` (:mod:`modal.cli`), ``fly``, ``sweep`` and ``run``.

Every command checks its input before any long computation. Every failure is one line
``flapwing: error: ...`` naming the file or option, exit status 2 (3 when a flight diverges), never a
traceback. Ctrl-C (SIGINT) or SIGTERM stops any command within about a step of its computation, with
one line and exit status 130 or 143 (:mod:`rom.interrupts`); their handlers are installed before the
heavy imports, so this holds from start-up on. Outputs are all or nothing: written next to their place
and moved in when complete; an existing output is refused unless ``--overwrite`` is given
(:mod:`modal.cli`). With ``--json`` a command prints exactly one JSON object on stdout; logs go to
stderr. Angles on the command line are in degrees (``_deg``), everything else SI.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from pathlib import Path

from .interrupts import describe, exit_status, stop_on_signals

# This module imports only the standard library at its top, so that `flapwing` installs its signal
# handlers (main) before numpy, numba and scikit-fem load; the commands import what they use.

log = logging.getLogger("flapwing")


def add_flight_options(p: argparse.ArgumentParser) -> None:
    """Every :class:`rom.config.FlightConfig` field as an option (Table I/II defaults), plus the
    output options of a flight."""
    from .config import add_cli_options

    from .outputs import add_output_options

    add_cli_options(p)
    p.add_argument("--vacuum", action="store_const", const="vacuum", dest="model",
                   help="no aerodynamic loads (structure and inertia only): the same as --model vacuum")
    o = p.add_argument_group("outputs")
    o.add_argument("--no-plots", action="store_true", help="write the summary, history and data files only")
    o.add_argument("--no-resolution-check", action="store_true",
                   help="skip the half-resolution rerun whose change the summary reports as 'resolution_check'")
    add_output_options(o)


def _flight_inputs(args):
    """The run configuration, everything a flight needs and its probes, validated before it runs."""
    from .config import config_from_cli
    from .outputs import OutputOptions

    config = config_from_cli(args)
    return config, config.inputs(), OutputOptions.from_cli(args)


def _relocated(value, stage: Path, out: Path):
    """``value`` (a summary) with every path inside the temporary folder ``stage`` moved to ``out``."""
    if isinstance(value, str) and (value == str(stage) or value.startswith(str(stage) + os.sep)):
        return str(out) + value[len(str(stage)):]
    if isinstance(value, dict):
        return {k: _relocated(v, stage, out) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return type(value)(_relocated(v, stage, out) for v in value)
    return value


def _fly_and_write(model, args, inputs, out: Path, label: str) -> dict:
    from flapwing.modal.cli import writing

    from .config import resolution_check
    from .outputs import check_probes, write_flight_outputs

    config, built, options = inputs
    if config.retain > model.n_modes:
        raise ValueError(f"--retain {config.retain} exceeds the {model.n_modes} modes in the modal model")
    if options.probes:
        check_probes(model, list(options.probes))  # on the wing, before the flight
    out.mkdir(parents=True, exist_ok=True)
    result = config.fly(model, built)
    summary = result.summary()
    if not args.no_resolution_check:
        summary["resolution_check"] = resolution_check(config, model, result)
    with writing(out / "history.csv"):  # a write error that names no file is named by the one written
        summary["history"] = result.save_history(out / "history.csv")
    extra = write_flight_outputs(model, result, built, options, out, label, damping=config.damping)
    summary.update({k: v for k, v in extra.items() if k != "files"})
    summary["outputs"] = extra["files"]
    if options.plots:
        from .plots import write_flight_plots

        summary["plots"] = write_flight_plots(model, {label: result}, out)
    return summary


def _cmd_fly(args) -> dict:
    from flapwing.modal import load
    from flapwing.modal.cli import check_output_folder, output_folder, refuse_inputs_inside

    out = check_output_folder(args.output, args.overwrite)
    if args.overwrite:
        refuse_inputs_inside(out, **{"the modal model": args.modes, "--kinematics": args.kinematics})
    inputs = _flight_inputs(args)  # all checks before loading anything heavy
    model = load(args.modes)
    with output_folder(args.output, args.overwrite) as stage:  # all files or none
        summary = {"modal_model": args.modes, **_fly_and_write(model, args, inputs, stage, args.model)}
        summary = _relocated(summary, stage, out)
        _write_summary(stage / "summary.json", summary)
    summary["summary"] = str(out / "summary.json")
    return summary


def _write_summary(path: Path, summary: dict) -> None:
    from flapwing.modal.cli import writing

    with writing(path):
        path.write_text(json.dumps(summary, indent=2))


def _cmd_run(args) -> dict:
    """The default job: the shipped default wing's modes, then a DBET flight; summary and plots."""
    from flapwing import meshes
    from flapwing.modal.cli import check_output_folder, modal_model, output_folder, refuse_inputs_inside, write_outputs

    out = check_output_folder(args.output, args.overwrite)
    if args.overwrite:
        refuse_inputs_inside(out, **{"--kinematics": args.kinematics, "--thickness-field": args.thickness_field,
                                     "--density-field": args.density_field,
                                     "--principal-angle-field": args.principal_angle_field})
    inputs = _flight_inputs(args)
    args.mesh = str(meshes.path(meshes.DEFAULT))
    with output_folder(args.output, args.overwrite) as stage:  # all files or none
        model = modal_model(args)
        files = write_outputs(model, str(stage / "modes.npz"), str(stage / "modes.vtu"), str(stage / "modes.png"))
        flight = _fly_and_write(model, args, inputs, stage, args.model)
        summary = {"wing": meshes.DEFAULT, "mesh": args.mesh, "modes": {**model.summary(), **files},
                   "flight": flight}
        summary = _relocated(summary, stage, out)
        _write_summary(stage / "summary.json", summary)
    summary["summary"] = str(out / "summary.json")
    return summary


def _cmd_sweep(args) -> dict:
    """Run or resume a sweep; every check runs before anything does. Ctrl-C or SIGTERM raises
    :class:`~.sweep.SweepInterrupted`, a KeyboardInterrupt whose one line says how many cases are
    done and to run again to resume (exit status 130)."""
    from .sweep import MAX_CASES, load_spec, paper_study, run_sweep

    if args.spec == "paper":
        spec = paper_study()
        spec["base"] = {"model": args.model or "dbet"}
    else:
        spec = load_spec(args.spec)
        if args.model:
            if not isinstance(spec, dict) or not isinstance(spec.setdefault("base", {}), dict):
                raise ValueError(f"sweep spec {args.spec!r} must be a mapping with a 'base' mapping")
            spec["base"]["model"] = args.model
    summary = run_sweep(spec, args.output, workers=args.workers, scheduler=args.scheduler,
                        progress=False if args.json else None, max_cases=args.max_cases or MAX_CASES,
                        animate_frames=args.frames if args.animate else None)
    return summary.to_dict()


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``flapwing: error: ...`` (and where to find the usage), exit 2."""

    def error(self, message: str):
        self.exit(2, f"flapwing: error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    from flapwing.modal.cli import add_commands, add_material_options, add_overwrite_option, positive_int
    from flapwing.modal.material import PAPER_WING

    from .models import MODELS

    parser = _Parser(
        prog="flapwing", description="Flapping flexible insect wings: plate modes and reduced-order models.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True)
    add_commands(sub)

    pf = sub.add_parser("fly", help="fly a modal model with prescribed kinematics (DBET, strip or 3D UVLM, or vacuum)")
    pf.add_argument("modes", help="modal model file written by `flapwing modes` (.npz)")
    add_flight_options(pf)
    pf.add_argument("-o", "--output", required=True, help="output folder")
    add_overwrite_option(pf, "output folder (replaced whole)")
    pf.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    pf.set_defaults(func=_cmd_fly)

    ps = sub.add_parser("sweep", help="run a parameter sweep (resumable): 'paper' (Fig. 12) or a TOML/JSON spec")
    ps.add_argument("spec", help="'paper' for the built-in Fig. 12 study, or a sweep spec file (.toml or .json)")
    ps.add_argument("--model", choices=sorted(MODELS), help="aerodynamic model for every case (default dbet)")
    ps.add_argument("-o", "--output", required=True, help="output folder (an interrupted sweep resumes there)")
    ps.add_argument("--workers", type=positive_int, help="local worker processes (default: all cores)")
    ps.add_argument("--scheduler", metavar="ADDRESS",
                    help="run on a Dask cluster at ADDRESS (tcp://host:port), or 'local' for a LocalCluster")
    ps.add_argument("--max-cases", type=positive_int, metavar="N",
                    help="refuse a sweep of more than N cases (default 1000000: about 1 kB per case in memory "
                         "and in sweep.json)")
    ps.add_argument("--animate", action="store_true",
                    help="write every case it runs in 3D: OUT/animations/<case id>/wing.pvd (+ .vtu, wing.gif)")
    ps.add_argument("--frames", type=positive_int, default=50, metavar="N",
                    help="frames of each animation over the last wingbeat (default 50)")
    ps.add_argument("--json", action="store_true", help="print one JSON object on stdout (no progress bar)")
    ps.set_defaults(func=_cmd_sweep)

    pr = sub.add_parser("run", help="the default job: modes of the shipped default wing, then a DBET flight")
    add_material_options(pr, PAPER_WING, memory_option=False)
    add_flight_options(pr)
    pr.add_argument("-o", "--output", default="flapwing-output", help="output folder (default flapwing-output)")
    add_overwrite_option(pr, "output folder (replaced whole)")
    pr.set_defaults(func=_cmd_run)
    return parser


def _print(result: dict, indent: str = "") -> None:
    for key, value in result.items():
        if isinstance(value, dict):
            print(f"{indent}{key}:")
            _print(value, indent + "  ")
        elif key in ("a", "b", "inertia_tensor", "convergence"):
            import numpy as np

            print(f"{indent}{key}: {np.array2string(np.asarray(value), precision=4)}")
        else:
            print(f"{indent}{key}: {value}")


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (a multi-line message's lines joined with '; ')."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return "".join(line + ("" if i == len(lines) - 1 else " " if line.endswith(":") else "; ")
                   for i, line in enumerate(lines))


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns its exit status (module docstring)."""
    with stop_on_signals():
        args = None
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            return _run(parser, args)
        except KeyboardInterrupt as exc:  # outputs are all or nothing: an interrupted command wrote none
            print(f"flapwing: {_interruption(exc, args)}", file=sys.stderr)
            return exit_status(exc)


def _interruption(exc: KeyboardInterrupt, args) -> str:
    """The one line for an interrupted command (without the ``flapwing: `` prefix): the interruption's
    own message where it has one (a sweep's says how many cases are done), else what was stopped."""
    message = _one_line(exc)
    if message and message not in ("SIGINT", "SIGTERM"):
        return message
    output = getattr(args, "output", None)
    return describe(exc) + (f": {output} was not written (nothing changed there)" if output else "")


def _run(parser, args) -> int:
    from .flight import DivergenceError

    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, stream=sys.stderr,
                        format="%(levelname)s %(name)s: %(message)s")
    if args.command in ("modes", "run"):
        from flapwing.modal.cli import check_material_arguments

        check_material_arguments(parser, args)
    try:
        result = args.func(args)
    except BrokenPipeError:
        return _reader_left()
    except DivergenceError as exc:
        print(f"flapwing: error: {_one_line(exc)}", file=sys.stderr)
        return 3
    except MemoryError as exc:
        print(f"flapwing: error: out of memory{': ' + _one_line(exc) if str(exc) else ''}", file=sys.stderr)
        return 2
    except (ValueError, TypeError, OSError) as exc:
        print(f"flapwing: error: {_one_line(exc) or type(exc).__name__}", file=sys.stderr)
        return 2
    except Exception as exc:  # the last resort: still one line, never a traceback
        log.debug("internal error", exc_info=True)
        print(f"flapwing: error: internal error: {type(exc).__name__}: {_one_line(exc)[:300]} (please report)",
              file=sys.stderr)
        return 2
    try:
        if args.json:
            print(json.dumps(result))
        else:
            _print(result)
        sys.stdout.flush()
    except BrokenPipeError:
        return _reader_left()
    return 0


def _reader_left() -> int:
    """``flapwing ... | head``: the reader of stdout closed the pipe. Not an error of the run (its files
    are written); send the rest of stdout to /dev/null, so that the interpreter's final flush raises no
    second BrokenPipeError, and exit as a tool killed by SIGPIPE would (128 + 13)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout without a file descriptor (captured)
        pass
    return 141


if __name__ == "__main__":
    sys.exit(main())
