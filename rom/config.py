"""One run configuration for every flight: the Python API, ``flapwing fly``/``run`` and sweeps.

:class:`FlightConfig` holds every option of a flight (kinematics, aerodynamic model and its
coefficients, retained modes, damping, time integration) as keyword-only fields with the paper's
defaults (Table I kinematics, Table II models, taken from the one place each is written:
:data:`rom.kinematics.TABLE_I`, the model parameter dataclasses, :class:`FlightSettings`). Each
field's metadata says what it is (help text, unit, the kind of value it takes), and that one
description drives three things:

* validation, once, in ``__post_init__`` (one message naming the field, its value and what was
  expected), which also refuses a value the flight would ignore (:func:`refusal`): a frequency or
  harmonic angle next to a kinematics file, an option of another model than ``model`` (each
  model-specific field names the ``models`` that read it);
* the command line: :func:`add_cli_options` makes ``--NAME`` options from the fields (the name
  with ``_`` as ``-`` and without a unit suffix ``_deg``/``_hz``: ``roll_amplitude_deg`` is
  ``--roll-amplitude`` in degrees), :func:`config_from_cli` reads them back;
* sweeps: every field is a sweep parameter of the same name (:mod:`rom.sweep.cases`).

So a new option is one new field here (and its use in :meth:`FlightConfig.aero_parameters` or
:meth:`FlightConfig.kinematics_signals`). Angles are in degrees (``_deg``), everything else SI.
"""

from __future__ import annotations

import argparse
import functools
from dataclasses import dataclass, field, fields
from typing import Callable

import numpy as np

from .blade_element import REFERENCES, RESOLUTIONS, THETA_MODES, DBETParameters
from .checks import is_integer, is_number, is_positive
from .integrator import FlightSettings
from .kinematics import TABLE_I, Fourier, Harmonic, Kinematics, read_kinematics
from .models import MODELS
from .resolution import check_steps
from .structure import PAPER_DAMPING, PAPER_RETAINED_MODES
from .uvlm2d import UVLMParameters
from .uvlm3d import UVLM3DParameters


@dataclass(frozen=True)
class Kind:
    """A kind of option value: ``check(value) -> bool`` (Python values), ``parse(text)`` (command
    line), ``what``: the expectation in error messages."""

    what: str
    check: Callable[[object], bool]
    parse: Callable[[str], object]


def _parse_float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _parse_int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None


KINDS = {
    "finite": Kind("a finite number", is_number, _parse_float),
    "positive": Kind("a positive finite number", is_positive, _parse_float),
    "non_negative": Kind("a number >= 0", lambda v: is_number(v) and v >= 0, _parse_float),
    "positive_int": Kind("a positive integer", lambda v: is_integer(v) and v >= 1, _parse_int),
    "optional_positive_int": Kind("a positive integer (or null: the model's default)",
                                  lambda v: v is None or (is_integer(v) and v >= 1), _parse_int),
    "optional_non_negative": Kind("a number >= 0 (or null: the modal model's measured damping ratios, else "
                                  f"{PAPER_DAMPING:g})", lambda v: v is None or (is_number(v) and v >= 0), _parse_float),
    "optional_file": Kind("a file name (or null)", lambda v: v is None or (isinstance(v, str) and v != ""), str),
}


def _option(default, kind: str, help: str, group: str, choices: Callable[[], list] | None = None,
            models: tuple[str, ...] | None = None, **cli_default):
    """A field with its description; ``models``: the aerodynamic models that read it (their
    ``from_config``), None for an option of every flight; ``cli_default=VALUE``: the command
    line's default when it differs."""
    return field(default=default, metadata={"kind": kind, "help": help, "group": group, "choices": choices,
                                            "models": models, **cli_default})


def _model_names() -> list[str]:
    return sorted(MODELS)


_K, _A, _S = "kinematics (paper Table I defaults; angles in degrees)", "aerodynamics (paper Table II defaults)", \
    "structure and time integration"
#: Which aerodynamic models read an option (the ``models`` of its field, written from each model's
#: ``from_config``): a flight refuses a value other than the default of an option its model does not read.
_AIR, _BLADED, _DBET, _STRIP, _LATTICE = ("dbet", "uvlm", "uvlm3d"), ("dbet", "uvlm"), ("dbet",), ("uvlm",), \
    ("uvlm3d",)


def _angle(name: str, what: str):
    return _option(TABLE_I[name], "finite", f"{what} [deg] (default {TABLE_I[name]:g})", _K)


@dataclass(frozen=True, kw_only=True)
class FlightConfig:
    """Every option of a flight (module docstring). Angles [deg], frequency [Hz], the rest SI."""

    model: str = _option("dbet", "choice", "aerodynamic model (default dbet)", _A, _model_names)
    frequency_hz: float = _option(TABLE_I["frequency_hz"], "positive",
                                  f"flapping frequency f [Hz] (default {TABLE_I['frequency_hz']:g})", _K)
    roll_amplitude_deg: float = _angle("roll_amplitude_deg", "roll amplitude")
    roll_phase_deg: float = _angle("roll_phase_deg", "roll phase")
    roll_offset_deg: float = _angle("roll_offset_deg", "roll offset")
    pitch_amplitude_deg: float = _angle("pitch_amplitude_deg", "pitch amplitude")
    pitch_phase_deg: float = _angle("pitch_phase_deg", "pitch phase")
    pitch_offset_deg: float = _angle("pitch_offset_deg", "pitch offset")
    yaw_amplitude_deg: float = _angle("yaw_amplitude_deg", "yaw amplitude")
    yaw_phase_deg: float = _angle("yaw_phase_deg", "yaw phase")
    yaw_offset_deg: float = _angle("yaw_offset_deg", "yaw offset")
    kinematics: str | None = _option(None, "optional_file", "JSON file with Fourier series or sampled angles "
                                     "(README); overrides the harmonic angles above", _K)
    air_density: float = _option(DBETParameters.air_density, "non_negative",
                                 f"air density [kg/m^3] (default {DBETParameters.air_density:g})", _A, models=_AIR)
    blades: int | None = _option(None, "optional_positive_int", f"blades across the span (default: "
                                 f"{DBETParameters.n_blades} DBET, {UVLMParameters.n_blades} UVLM)", _A,
                                 models=_BLADED)
    cp: float = _option(DBETParameters.pressure_coefficient, "non_negative",
                        f"DBET pressure coefficient C_P (default {DBETParameters.pressure_coefficient:g})", _A,
                        models=_DBET)
    cd0: float = _option(DBETParameters.drag_coefficient, "non_negative",
                         f"DBET drag offset coefficient C_D0 (default {DBETParameters.drag_coefficient:g})", _A,
                         models=_DBET)
    theta: str = _option(DBETParameters.theta, "choice", "DBET local deformation angle: slope at 3/4 chord "
                         "(default) or chord line", _A, lambda: sorted(THETA_MODES), models=_DBET)
    angle_reference: str = _option(DBETParameters.angle_reference, "choice", "DBET angle of attack from the "
                                   "deformed chord (default) or the x axis (Eq. 19 literally)", _A,
                                   lambda: sorted(REFERENCES), models=_DBET)
    force_resolution: str = _option(DBETParameters.force_resolution, "choice", "DBET lift and drag onto the "
                                    "chord: geometric (default) or the printed Eqs. 20-21 (zero normal force "
                                    "face-on; for comparison only)", _A, lambda: sorted(RESOLUTIONS), models=_DBET)
    panels: int = _option(UVLMParameters.n_panels, "positive_int",
                          f"UVLM panels per blade (default {UVLMParameters.n_panels})", _A, models=_STRIP)
    wake_vortices: int = _option(UVLMParameters.n_wake, "positive_int",
                                 f"UVLM wake vortices kept per blade, newest first (default {UVLMParameters.n_wake})",
                                 _A, models=_STRIP)
    cutoff: float = _option(UVLMParameters.cutoff, "positive", "UVLM vortex cut-off radius as a fraction of the "
                            f"local chord (default {UVLMParameters.cutoff:g})", _A, models=_STRIP)
    chordwise_panels: int = _option(UVLM3DParameters.chordwise_panels, "positive_int", "uvlm3d chordwise panels "
                                    f"(default {UVLM3DParameters.chordwise_panels})", _A, models=_LATTICE)
    spanwise_panels: int = _option(UVLM3DParameters.spanwise_panels, "positive_int", "uvlm3d spanwise panels "
                                   f"(default {UVLM3DParameters.spanwise_panels})", _A, models=_LATTICE)
    core_radius: float = _option(UVLM3DParameters.core_radius, "positive", "uvlm3d vortex core radius (Vatistas "
                                 f"n = 2) as a fraction of the mean chord (default {UVLM3DParameters.core_radius:g})",
                                 _A, models=_LATTICE)
    wake_length: int | None = _option(None, "optional_positive_int", "uvlm3d wake rows kept, newest first "
                                      "(default: all)", _A, models=_LATTICE)
    wake_viscosity: float = _option(UVLM3DParameters.wake_viscosity, "non_negative", "uvlm3d wake cores grow with "
                                    "age as Lamb-Oseen vortices of this viscosity [m^2/s] (default 0: fixed cores; "
                                    "6e-5 smooths a hovering wing's old wake, VALIDATION.md)", _A, models=_LATTICE)
    freestream_speed: float = _option(0.0, "non_negative", "uvlm3d uniform free stream [m/s] in the inertial frame "
                                      "(default 0: hover)", _A, models=_LATTICE)
    freestream_azimuth_deg: float = _option(0.0, "finite", "uvlm3d free-stream direction in the inertial Y-Z plane "
                                            "from +Y towards +Z [deg] (default 0)", _A, models=_LATTICE)
    freestream_elevation_deg: float = _option(0.0, "finite", "uvlm3d free-stream direction towards +X (down, as "
                                              "lift is -F_X) [deg] (default 0)", _A, models=_LATTICE)
    retain: int = _option(PAPER_RETAINED_MODES, "positive_int",
                          f"modes retained in the flight (default {PAPER_RETAINED_MODES}, as the paper)", _S)
    damping: float | None = _option(PAPER_DAMPING, "optional_non_negative", "modal damping ratio, every mode (default: "
                                    "the modal file's measured ratios if it has them, from `flapwing modes-import`, "
                                    f"else {PAPER_DAMPING:g}); the same rule with None in Python, null in a sweep", _S,
                                    cli_default=None)
    steps_per_wingbeat: int | None = _option(None, "optional_positive_int", "output steps per wingbeat (default: "
                                             "Table II, 100 for DBET, 200 for UVLM)", _S)
    wingbeats: int | None = _option(None, "optional_positive_int",
                                    "run exactly this many wingbeats (default: to --tolerance)", _S)
    tolerance: float = _option(FlightSettings.tolerance, "positive", "steady state: relative change of q between "
                               f"wingbeats (default {FlightSettings.tolerance:g})", _S)
    max_wingbeats: int = _option(FlightSettings.max_wingbeats, "positive_int",
                                 f"give up after this many wingbeats (default {FlightSettings.max_wingbeats})", _S)
    max_memory_gb: float = _option(FlightSettings.max_memory_gb, "positive", "refuse a run whose estimated memory "
                                   f"exceeds this [GiB] (default {FlightSettings.max_memory_gb:g})", _S)

    def __post_init__(self) -> None:
        bad = problems(self.__dict__)
        if bad:
            name, value, what = bad[0]
            raise ValueError(f"{name} = {value!r}, expected {what}")
        reason = refusal(self.__dict__, [n for n, f in OPTIONS.items() if self.__dict__[n] != f.default])
        if reason:
            raise ValueError(reason)

    # -- what the solvers take
    def kinematics_signals(self) -> Kinematics:
        """The prescribed roll, pitch and yaw (:class:`rom.kinematics.Kinematics`), radians inside."""
        if self.kinematics is not None:
            return read_kinematics(self.kinematics)
        d = np.deg2rad
        return Kinematics.harmonic(
            self.frequency_hz, d(self.roll_amplitude_deg), d(self.pitch_amplitude_deg), d(self.yaw_amplitude_deg),
            d(self.roll_phase_deg), d(self.pitch_phase_deg), d(self.yaw_phase_deg),
            d(self.roll_offset_deg), d(self.pitch_offset_deg), d(self.yaw_offset_deg))

    def aero_parameters(self):
        """The chosen model's parameters (e.g. :class:`DBETParameters`), from this configuration."""
        return MODELS[self.model].from_config(self)

    def settings(self) -> FlightSettings:
        return FlightSettings(self.steps_per_wingbeat, self.wingbeats, self.tolerance, min(3, self.max_wingbeats),
                              self.max_wingbeats, self.max_memory_gb)

    def inputs(self) -> tuple:
        """(kinematics, aerodynamic parameters, settings), every check done (the time resolution
        too, :func:`rom.resolution.check_steps`): call it before anything long."""
        kinematics, aero, settings = self.kinematics_signals(), self.aero_parameters(), self.settings()
        check_steps(self.output_steps, kinematics)
        return kinematics, aero, settings

    @property
    def output_steps(self) -> int:
        """Output steps per wingbeat of the flight: ``steps_per_wingbeat``, or the model's Table II default."""
        return self.steps_per_wingbeat or MODELS[self.model].default_steps

    def fly(self, model, inputs: tuple | None = None, start=None):
        """Fly a modal model with this configuration (:func:`rom.flight.fly`; ``start`` a warm start)."""
        from .flight import fly

        if self.retain > model.n_modes:
            raise ValueError(f"retain = {self.retain} exceeds the {model.n_modes} modes in the modal model")
        kinematics, aero, settings = inputs if inputs is not None else self.inputs()
        return fly(model, kinematics, aero, n_modes=self.retain, damping=self.damping, settings=settings, start=start)


OPTIONS = {f.name: f for f in fields(FlightConfig)}
#: The options a kinematics file replaces: with ``kinematics`` given, the flight reads the file's
#: frequency and angles (a missing angle is zero) instead of these.
HARMONIC = tuple(TABLE_I)


#: The options only some models read (their fields name those ``models``).
MODEL_OPTIONS = tuple(n for n, f in OPTIONS.items() if f.metadata["models"] is not None)


def model_options(model: str) -> frozenset[str]:
    """The options of :data:`MODEL_OPTIONS` that model ``model`` reads: those whose field names it
    (this package's models), or, for a model registered from elsewhere (:func:`rom.aero.register`),
    those its ``from_config`` reads from a default configuration."""
    if model in MODELS and not MODELS[model].kernel_type.__module__.startswith("flapwing."):
        return _options_read(MODELS[model])
    return frozenset(n for n in MODEL_OPTIONS if model in OPTIONS[n].metadata["models"])


@functools.lru_cache(maxsize=None)
def _options_read(model) -> frozenset[str]:
    class Reads:  # a default configuration that notes the options read from it
        def __getattr__(self, name):
            read.add(name)
            return getattr(default, name)

    read: set[str] = set()
    default = FlightConfig(model=model.name)
    try:
        model.from_config(Reads())
    except Exception:  # it cannot build its parameters from a default configuration: nothing to go by
        return frozenset(MODEL_OPTIONS)
    return frozenset(read & set(MODEL_OPTIONS))


def _python_option(name: str, value) -> str:
    return f"{name} = {value!r}"


def _and(words: list[str]) -> str:
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]


def _signal_words(signal) -> str:
    """One angle signal of a kinematics file, in words (degrees)."""
    deg = np.rad2deg
    if isinstance(signal, Harmonic):
        if signal.amplitude == 0.0:
            return f"constant, {deg(signal.offset):g} deg"
        return (f"amplitude {deg(signal.amplitude):g} deg, phase {deg(signal.phase):g} deg, "
                f"offset {deg(signal.offset):g} deg")
    if isinstance(signal, Fourier):
        return f"a {signal.cos.size}-term Fourier series"
    return f"{signal.times.size} samples"


def refusal(values: dict, given, say: Callable[[str, object], str] = _python_option) -> str | None:
    """Why a flight of ``values`` (option name -> value) would not do what it was told, or None: an
    option of ``given`` (the names the user set) that the flight ignores, because the kinematics
    file ``values["kinematics"]`` replaces it (:data:`HARMONIC`), or, at a value other than its
    default, because the model ``values["model"]`` does not read it (:func:`model_options`).
    ``say(name, value)``: the option
    as the user wrote it (``frequency_hz = 20.0`` in Python, ``--frequency 20`` on the command line)."""
    given = set(given)
    given = [n for n in OPTIONS if n in given]  # in field order
    file = values.get("kinematics")
    replaced = [n for n in given if n in HARMONIC] if file is not None else []
    if replaced:
        kinematics = read_kinematics(file)
        sets = ([f"the frequency ({kinematics.frequency:g} Hz)"] if "frequency_hz" in replaced else []) + \
            [f"the {a} angle ({_signal_words(getattr(kinematics, a))})" for a in ("roll", "pitch", "yaw")
             if any(n.startswith(a + "_") for n in replaced)]
        return (f"{_and([say(n, values[n]) for n in replaced])} conflict{'s' if len(replaced) == 1 else ''} with "
                f"{say('kinematics', file)}, which sets {_and(sets)}: give one or the other")
    model = values.get("model", OPTIONS["model"].default)
    ignored = [n for n in given if OPTIONS[n].metadata["models"] is not None and n not in model_options(model)
               and values[n] != OPTIONS[n].default]  # at its default, the flight is what it would be without it
    if ignored:
        users = list(OPTIONS[ignored[0]].metadata["models"])
        other = say("model", users[0]) if len(users) == 1 else "one of those models"
        more = f" (and ignores {_and([say(n, values[n]) for n in ignored[1:]])})" if len(ignored) > 1 else ""
        return (f"{say(ignored[0], values[ignored[0]])} is an option of the {_and(users)} model"
                f"{'s' if len(users) > 1 else ''}; {say('model', model)} does not use it{more}: leave it out, "
                f"or choose {other}")
    return None


#: The summary values the half-resolution check compares.
CHECKED = ("mean_lift_n", "mean_power_w", "tip_te_peak_deflection_m")


def resolution_check(config: FlightConfig, model, result) -> dict:
    """An inexpensive error estimate of a finished flight: the same flight with half the output
    steps (same wingbeats), and the relative change of mean lift, mean power and peak deflection.

    For a method of order p the error of the full-resolution result is about change / (2^p - 1);
    the RK4 structure is fourth order but the lumped-vortex UVLM only first order in dt with fixed
    panels (VALIDATION.md), so the change itself is reported, an upper estimate of the error. When
    half the steps would fall below the minimum (rom.resolution), the check doubles instead: the
    change is then to the finer run and ``steps`` says which.
    """
    from .resolution import minimum_steps

    kinematics, aero, settings = config.inputs()
    n = result.info["steps_per_wingbeat"]
    half = n // 2
    other = half if half >= minimum_steps(kinematics) else 2 * n
    from dataclasses import replace

    check = replace(config, steps_per_wingbeat=other, wingbeats=result.wingbeats_run).fly(model).summary()
    full = result.summary()
    change = {k: (check[k] - full[k]) / abs(full[k]) if full[k] != 0 else 0.0 for k in CHECKED}
    return {"steps": other, "relative_change": change, "max_relative_change": max(abs(v) for v in change.values())}


def expected(name: str) -> str:
    """What option ``name`` takes, in words."""
    meta = OPTIONS[name].metadata
    if meta["kind"] == "choice":
        return "one of " + ", ".join(repr(c) for c in meta["choices"]())
    return KINDS[meta["kind"]].what


def check(name: str, value) -> bool:
    meta = OPTIONS[name].metadata
    if meta["kind"] == "choice":
        return isinstance(value, str) and value in meta["choices"]()
    return KINDS[meta["kind"]].check(value)


def problems(values: dict) -> list[tuple[str, object, str]]:
    """(name, value, expected) for every value of ``values`` (option name -> value) out of range."""
    return [(n, v, expected(n)) for n, v in values.items() if n in OPTIONS and not check(n, v)]


def cli_flag(name: str) -> str:
    """``--roll-amplitude`` for ``roll_amplitude_deg``: no unit suffix, dashes."""
    for suffix in ("_deg", "_hz"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
    return "--" + name.replace("_", "-")


def _cli_type(name: str):
    kind = OPTIONS[name].metadata["kind"]

    def parse(text: str):
        value = KINDS[kind].parse(text)
        if not check(name, value):
            raise argparse.ArgumentTypeError(f"expected {expected(name)}, got {text!r}")
        return value
    parse.__name__ = kind  # argparse names the type in its own messages
    return parse


#: The attribute of a parsed namespace that holds the names of the flight options given on the
#: command line (:class:`_Given`, :func:`config_from_cli`).
GIVEN = "flight_options_given"


class _Given(argparse.Action):
    """argparse's ``store``, noting the option's name in ``namespace.<GIVEN>``: a frequency or
    harmonic angle is refused next to ``--kinematics`` even when given at its default value."""

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        given = getattr(namespace, GIVEN, None)
        if given is None:
            given = set()
            setattr(namespace, GIVEN, given)
        given.add(self.dest)


def _cli_option(name: str, value) -> str:
    """An option as written on the command line: ``--frequency 20``."""
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return f"{cli_flag(name)} {text}"


def add_cli_options(parser: argparse.ArgumentParser, skip: tuple[str, ...] = ()) -> None:
    """Add one ``--NAME`` option per :class:`FlightConfig` field (grouped as in the dataclass); each
    notes itself as given (:data:`GIVEN`) when used."""
    groups: dict[str, argparse._ArgumentGroup] = {}
    for f in fields(FlightConfig):
        if f.name in skip:
            continue
        meta = f.metadata
        g = groups.setdefault(meta["group"], parser.add_argument_group(meta["group"]))
        kw = {"default": meta.get("cli_default", f.default), "help": meta["help"], "dest": f.name, "action": _Given}
        if meta["kind"] == "choice":
            kw["choices"] = meta["choices"]()
        else:
            kw["type"] = _cli_type(f.name)
        if f.name.endswith("_deg"):
            kw["metavar"] = "DEG"
        elif f.name.endswith("_hz"):
            kw["metavar"] = "HZ"
        elif meta["kind"] == "optional_file":
            kw["metavar"] = "FILE"
        g.add_argument(cli_flag(f.name), **kw)


def config_from_cli(args: argparse.Namespace, **overrides) -> FlightConfig:
    """The :class:`FlightConfig` of parsed command-line options (see :func:`add_cli_options`).

    Refuses (ValueError, naming the options as typed) an option given on the command line that the
    flight would ignore (:func:`refusal`); in a namespace not made by :func:`add_cli_options`'
    parser, the options that differ from their command-line defaults count as given."""
    values = {**{name: getattr(args, name) for name in OPTIONS if hasattr(args, name)}, **overrides}
    given = getattr(args, GIVEN, None)
    if given is None:
        given = [n for n, v in values.items() if v != OPTIONS[n].metadata.get("cli_default", OPTIONS[n].default)]
    reason = None if problems(values) else refusal(values, given, _cli_option)  # else FlightConfig says which
    if reason:
        raise ValueError(reason)
    return FlightConfig(**values)
