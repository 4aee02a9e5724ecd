"""The case schema of a sweep: parameter names, defaults and checks, spec expansion, case ids,
and what a case's parameters mean to the solvers (its wing's modal model, its flight inputs)."""

from __future__ import annotations

import collections
import copy
import hashlib
import itertools
import json
import logging
import math
import os
import weakref
from pathlib import Path

from flapwing import meshes
from flapwing.modal.material import PAPER_WING
from flapwing.modal.planforms import FAMILIES, ParametricPlanform

from ..checks import is_number, is_positive
from ..config import HARMONIC, OPTIONS, FlightConfig, problems

log = logging.getLogger(__package__)

#: The most cases :func:`expand` builds unless told otherwise (``max_cases``, ``--max-cases``): a
#: case is about 1 kB in memory (its parameter dict) and again in ``sweep.json`` (the canonical
#: case list), so a million cases is about 1 GB of each; a bigger grid is more often a typo (a
#: step of 1e-3 for 1e-1) than a plan, and is refused, before anything is allocated, naming its size.
MAX_CASES = 1_000_000


#: The wing of a case: name -> (default, check, what is expected). SI, mass in mg; the paper's
#: flexible wing (Table I) by default.
WING: dict[str, tuple] = {
    "mesh": (meshes.DEFAULT, lambda v: isinstance(v, str) and v != "", "a shipped planform name or a mesh path"),
    "modulus": (PAPER_WING["modulus"], is_positive, "a positive modulus [Pa]"),
    "density": (PAPER_WING["density"], is_positive, "a positive density [kg/m^3]"),
    "thickness": (PAPER_WING["thickness"], is_positive, "a positive thickness [m]"),
    "poisson": (PAPER_WING["poisson"], lambda v: is_number(v) and -1 < v < 0.5, "a Poisson's ratio in (-1, 0.5)"),
    "f1_hz": (None, lambda v: v is None or is_positive(v), "a positive first natural frequency [Hz] (or null)"),
    "mass_mg": (None, lambda v: v is None or is_positive(v), "a positive wing mass [mg] (or null)"),
    "veins": (None, lambda v: v is None or (isinstance(v, str) and v != ""),
              "a veins file (JSON, as flapwing modes --veins) or a shipped veined wing's name (or null: none)"),
    "vein_stiffness_scale": (1.0, is_positive, "a positive factor on every vein's EI and GJ"),
    "vein_mass_scale": (1.0, is_positive, "a positive factor on every vein's mass and rotary inertia"),
}
#: The vein parameters of WING: part of a case's structure only when veins are given.
VEIN_PARAMETERS = ("veins", "vein_stiffness_scale", "vein_mass_scale")

def _optional(check):
    return lambda v: v is None or check(v)


#: The planform of a case by a parametric family (:mod:`modal.planforms`), meshed and solved on
#: demand: name -> (default, check, what is expected). ``planform = "mesh"`` (the default) uses
#: ``mesh``, and the others must then stay null; a family takes ``span`` and its own parameters
#: (``rectangle``: chord or aspect_ratio; ``tapered``: chord (the root chord) or aspect_ratio, and
#: taper; ``ellington``: aspect_ratio and r2). ``aspect_ratio`` is one wing's span / mean chord
#: (half Ellington's 4R^2/S of a wing pair). ``element_size`` null: mean chord / 5, as
#: ``flapwing mesh``.
PLANFORM: dict[str, tuple] = {
    "planform": ("mesh", lambda v: isinstance(v, str) and (v == "mesh" or v in FAMILIES),
                 f"'mesh' (use the mesh parameter) or a planform family: {', '.join(FAMILIES)}"),
    "span": (None, _optional(is_positive), "a positive span [m] (or null)"),
    "chord": (None, _optional(is_positive), "a positive chord [m] (the root chord of a tapered wing) (or null)"),
    "aspect_ratio": (None, _optional(is_positive), "a positive aspect ratio, one wing's span / mean chord (or null)"),
    "r2": (None, _optional(is_number), "a number (or null)"),
    "taper": (None, _optional(is_number), "a number (or null)"),
    "element_size": (None, _optional(is_positive), "a positive element size [m] (or null: mean chord / 5)"),
}
PLANFORM_FIELDS = ("span", "chord", "aspect_ratio", "r2", "taper")
#: Every parameter of a case and its default: the wing, then every field of the run configuration
#: (:class:`rom.config.FlightConfig`, same names, same checks), model first, then the planform family.
PARAMETERS: dict[str, object] = {"model": OPTIONS["model"].default, **{k: v[0] for k, v in WING.items()},
                                 **{k: f.default for k, f in OPTIONS.items() if k != "model"},
                                 **{k: v[0] for k, v in PLANFORM.items()}}
#: What a case's modal model depends on (with ``planform`` != "mesh": the planform's parameters and
#: element size instead of ``mesh``; see :func:`_structural_key`).
STRUCTURAL = ("mesh", "modulus", "density", "thickness", "poisson")  # and VEIN_PARAMETERS when veins are given
#: What a case's record and results.csv hold: the flight summary's values (FLIGHT_OUTPUTS) and the
#: scaled wing's f1 and mass. REQUIRED_OUTPUTS: those every valid record has (the records of
#: version 0.1 lack the wing-wide peak and the station positions and stay valid).
FLIGHT_OUTPUTS = ("tip_te_peak_deflection_m", "root_te_peak_deflection_m", "mean_lift_n", "mean_power_w",
                  "wingbeats_run", "converged", "peak_deflection_m", "peak_deflection_x_m", "peak_deflection_y_m",
                  "peak_deflection_time_s", "root_station_y_m", "tip_station_y_m")
OUTPUTS = FLIGHT_OUTPUTS[:6] + ("f1_hz_model", "mass_kg_model") + FLIGHT_OUTPUTS[6:]
REQUIRED_OUTPUTS = OUTPUTS[:8]


def paper_study() -> dict:
    """The paper's Fig. 12 study: f1 = 30 ... 100 Hz in 0.1 Hz steps x masses 40, 60, 80 mg."""
    return {"grid": {"f1_hz": {"start": 30.0, "stop": 100.0, "step": 0.1}, "mass_mg": [40.0, 60.0, 80.0]}}


def _count(name: str, spec) -> float:
    """How many values a grid entry has (``math.inf`` for a range too fine to count), checking its
    form; nothing is allocated."""
    if isinstance(spec, dict):
        if set(spec) != {"start", "stop", "step"}:
            raise ValueError(f"grid entry {name!r}: a range needs exactly 'start', 'stop', 'step', got {sorted(spec)}")
        start, stop, step = (spec[k] for k in ("start", "stop", "step"))
        if not all(is_number(v) for v in (start, stop, step)) or step <= 0 or stop < start:
            raise ValueError(f"grid entry {name!r}: need finite start <= stop and step > 0, got {spec}")
        quotient = (stop - start) / step  # inf for a step of 1e-300
        return math.floor(quotient + 1e-9) + 1 if math.isfinite(quotient) else math.inf
    if isinstance(spec, (list, tuple)):
        if not spec:
            raise ValueError(f"grid entry {name!r} is an empty list")
        return len(spec)
    raise ValueError(f"grid entry {name!r} must be a list of values or a {{start, stop, step}} range, got {spec!r}")


def _values(name: str, spec) -> list:
    if isinstance(spec, dict):
        start, step = spec["start"], spec["step"]
        return [round(start + i * step, 12) for i in range(_count(name, spec))]
    return list(spec)


def _size(n: float) -> str:
    if not math.isfinite(n):
        return "more than 1e308"
    return f"{n:,}" if n < 1e15 else f"about {float(n):.3g}"


def _dedup_key(case: dict) -> str:
    """Equal values give equal keys (40 and 40.0 alike), whatever the key order."""
    return json.dumps({k: float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                       for k, v in case.items()}, sort_keys=True)


def unique_cases(cases: list[dict]) -> list[dict]:
    """``cases`` without repeats (equal parameter values), the first of each kept, in order."""
    seen: set[str] = set()
    out = []
    for c in cases:
        key = _dedup_key(c)
        if key not in seen:
            seen.add(key)
            out.append(c)
    return out


def expand(spec: dict, max_cases: int = MAX_CASES) -> list[dict]:
    """All cases of a sweep spec, each a complete parameter dict; checks names and ranges first,
    then each case as its run would (its planform, veins and :meth:`FlightConfig.inputs
    <rom.config.FlightConfig.inputs>`: options its kinematics file or model would ignore, the
    minimum steps per wingbeat of its kinematics), once per distinct set of flight options, so
    that a case that could not run as specified is refused before anything runs.

    Repeated cases (a value listed twice in a grid, a ``cases`` entry equal to a grid case) are
    run once: the first is kept, and the number dropped is logged. A spec of more than
    ``max_cases`` cases (:data:`MAX_CASES`, about 1 kB each in memory and in ``sweep.json``) is
    refused from the grid sizes, before any case is built; raise ``max_cases`` to allow it.
    """
    if not isinstance(spec, dict):
        raise ValueError(f"a sweep spec must be a mapping with 'base', 'grid' and/or 'cases', got {type(spec).__name__}")
    unknown_keys = set(spec) - {"base", "grid", "cases", "name"}
    if unknown_keys:
        raise ValueError(f"unknown sweep spec sections {sorted(unknown_keys)}; expected 'base', 'grid', 'cases'")
    base, grid, extra = spec.get("base", {}) or {}, spec.get("grid", {}) or {}, spec.get("cases", []) or []
    if not isinstance(base, dict) or not isinstance(grid, dict) or not isinstance(extra, list):
        raise ValueError("'base' and 'grid' must be mappings and 'cases' a list of mappings")
    for where, names in (("base", base), ("grid", grid), *((f"cases[{i}]", c) for i, c in enumerate(extra))):
        if not isinstance(names, dict):
            raise ValueError(f"{where} must be a mapping of parameter names to values")
        unknown = sorted(set(names) - set(PARAMETERS))
        if unknown:
            raise ValueError(f"unknown parameter names in {where}: {unknown}; known: {sorted(PARAMETERS)}")
    if not isinstance(max_cases, int) or isinstance(max_cases, bool) or max_cases < 1:
        raise ValueError(f"max_cases must be a positive integer, got {max_cases!r}")
    counts = {n: _count(n, grid[n]) for n in grid}
    total = math.prod(counts.values()) + len(extra) if grid else len(extra)  # exact ints, or inf
    if total > max_cases:
        biggest = max(counts, key=counts.get)  # there is a grid: len(extra) alone is a list in memory
        raise ValueError(f"the sweep has {_size(total)} cases, more than the limit of {max_cases:,} (each case takes "
                         f"about 1 kB in memory and in sweep.json); the largest grid entry is {biggest!r} with "
                         f"{_size(counts[biggest])} values; check the grid, or raise the limit with --max-cases N "
                         "(max_cases=N)")
    defaults = dict(PARAMETERS)
    cases = []
    if grid:
        names = list(grid)
        for combo in itertools.product(*(_values(n, grid[n]) for n in names)):
            cases.append({**defaults, **base, **dict(zip(names, combo))})
    cases += [{**defaults, **base, **c} for c in extra]
    if not cases:
        raise ValueError("the sweep has no cases: give a non-empty 'grid' or 'cases'")
    n_given = len(cases)
    cases = unique_cases(cases)
    if len(cases) < n_given:
        log.warning("%d repeated case(s) dropped (equal parameter values, the first kept); %d cases remain",
                    n_given - len(cases), len(cases))
    bad = []
    checks = {**WING, **PLANFORM}
    fine: set = set()  # (name, type, value) found in range, and the flight and planform options checked
    for i, case in enumerate(cases):
        seen = _seen_fine(case, fine)
        wrong = [] if seen else \
            [(n, v, checks[n][2]) for n, v in case.items() if n in checks and not checks[n][1](v)] + problems(case)
        bad += [f"case {i} ({_short(case)}): {name} = {value!r}, expected {what}" for name, value, what in wrong]
        if not wrong:
            if not seen:
                _note_fine(case, fine)
            keys = (("planform", repr([case.get(k) for k in (*PLANFORM, "element_size")])),
                    ("flight", repr([case[k] for k in OPTIONS])),
                    ("veins", repr([case[k] for k in ("mesh", "planform", "veins")])))  # the lines, not their scales
            if all(k in fine for k in keys):
                continue
            try:
                planform_of(case)
                config = flight_config(case)  # refuses the options its kinematics file or model would ignore
                resolution = ("resolution", repr([case[k] for k in ("kinematics", *HARMONIC)]), config.output_steps)
                if resolution in fine:  # its kinematics read and their minimum steps checked for an earlier case
                    config.aero_parameters(), config.settings()
                else:
                    config.inputs()
                if keys[2] not in fine:
                    check_case_veins(case)
                fine.update((*keys, resolution))
            except (ValueError, TypeError) as exc:
                bad.append(f"case {i} ({_short(case)}): {exc}")
    if bad:
        more = f" (and {len(bad) - 5} more)" if len(bad) > 5 else ""
        raise ValueError("cases refused before the run: " + "; ".join(bad[:5]) + more)  # one line
    return cases


def _value_key(name: str, value):
    """A hashable key for one parameter value (None for an unhashable one: checked every time)."""
    try:
        key = (name, type(value), value)
        hash(key)
        return key
    except TypeError:
        return None


def _seen_fine(case: dict, fine: set) -> bool:
    """Every value of ``case`` already found in range in an earlier case of the same sweep."""
    for n, v in case.items():
        key = _value_key(n, v)
        if key is None or key not in fine:
            return False
    return True


def _note_fine(case: dict, fine: set) -> None:
    for n, v in case.items():
        key = _value_key(n, v)
        if key is not None:
            fine.add(key)


def _short(case: dict) -> str:
    defaults = PARAMETERS
    return ", ".join(f"{k}={v}" for k, v in case.items() if v != defaults[k]) or "defaults"


#: Parameters added after version 0.1.0 (with the run configuration): left out of a case's id while
#: they hold their defaults, so that the ids, and the sweep folders, of 0.1.0 stay valid.
ADDED_AFTER_0_1 = ("roll_offset_deg", "pitch_offset_deg", "yaw_offset_deg", "kinematics", "theta", "angle_reference",
                   "wingbeats", "max_wingbeats", "max_memory_gb", "chordwise_panels", "spanwise_panels", "core_radius",
                   "wake_length", "freestream_speed", "freestream_azimuth_deg", "freestream_elevation_deg",
                   "force_resolution", "wake_viscosity", *PLANFORM, *VEIN_PARAMETERS)


def case_id(case: dict) -> str:
    """A stable identifier of a case's complete inputs."""
    key = {k: v for k, v in case.items() if not (k in ADDED_AFTER_0_1 and v == PARAMETERS[k])}
    return hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]


def _structural_key(case: dict) -> str:
    """The key of a case's modal model in a sweep's cache (``modal/<key>_<n_modes>.npz``): a hash of
    what the FE solve depends on. With ``planform = "mesh"`` (the default) the mesh and material,
    as in version 0.1; with a planform family the family, its parameters, the element size (the
    default resolved) and the material."""
    if case.get("planform", "mesh") == "mesh":
        key = {k: case[k] for k in STRUCTURAL}
        if case.get("veins") is not None:  # without veins: the key of version 0.1
            key.update({k: case[k] for k in VEIN_PARAMETERS})
    else:
        key = {k: case[k] for k in STRUCTURAL if k != "mesh"}
        key.update(planform=case["planform"], **{k: case[k] for k in PLANFORM_FIELDS},
                   element_size=element_size_of(case))
    return hashlib.sha1(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]


_PLANFORMS: dict[tuple, ParametricPlanform] = {}


def planform_of(case: dict) -> ParametricPlanform | None:
    """The parametric planform of a case (None with ``planform = "mesh"``); ValueError for a
    parameter the family does not take or out of its range, naming it. Cached per parameter set (the
    outline, built on demand, too)."""
    family = case.get("planform", "mesh")
    values = tuple(case.get(k) for k in PLANFORM_FIELDS)
    if family == "mesh":
        given = [k for k in (*PLANFORM_FIELDS, "element_size") if case.get(k) is not None]
        if given:
            raise ValueError(f"{', '.join(given)} set, but planform = 'mesh' (the wing is the mesh file); "
                             f"set planform to one of {', '.join(FAMILIES)}, or remove them")
        return None
    key = (family, *values)
    if key not in _PLANFORMS:
        if len(_PLANFORMS) > 100_000:
            _PLANFORMS.clear()
        _PLANFORMS[key] = ParametricPlanform(family, *values)
    return _PLANFORMS[key]


def element_size_of(case: dict) -> float | None:
    """The target element size [m] of a parametric planform's mesh: ``element_size``, or the
    planform's mean chord / 5 (:func:`modal.planforms.default_element_size`'s rule); None with
    ``planform = "mesh"``."""
    planform = planform_of(case)
    if planform is None:
        return None
    return case["element_size"] if case.get("element_size") is not None else 0.2 * planform.mean_chord


def mesh_path_of(case: dict) -> str:
    """The mesh file of a case with ``planform = "mesh"``: a shipped name (``meshes.PLANFORMS`` or
    ``meshes.VEINED``) resolved, or the path as given."""
    name = case["mesh"]
    return str(meshes.path(name)) if name in meshes.PLANFORMS or name in meshes.VEINED else name


_VEINS: dict[str, tuple] = {}


def veins_of(case: dict) -> tuple:
    """The veins of a case (:class:`modal.veins.Vein`, sections scaled by ``vein_stiffness_scale`` and
    ``vein_mass_scale``), () without; ``veins`` a veins file or a shipped veined wing's name (its
    outline file). The file is read once per process. ValueError, one line, for an unreadable file
    or veins on a parametric planform (whose mesh edges cannot follow them)."""
    source = case.get("veins")
    if source is None:
        return ()
    if case.get("planform", "mesh") != "mesh":
        raise ValueError(f"veins = {source!r} needs planform = 'mesh': the veins must follow the edges of a mesh "
                         f"made with them (flapwing mesh outline), not of a generated {case['planform']!r} planform")
    if source not in _VEINS:
        from flapwing.modal.veins import read_veins

        path = meshes.outline_path(source) if source in meshes.VEINED else source
        _VEINS[source] = read_veins(path)
    from flapwing.modal.veins import Vein

    stiffness, mass = case.get("vein_stiffness_scale", 1.0), case.get("vein_mass_scale", 1.0)
    return tuple(Vein(v.line, v.section.scaled(stiffness, mass)) for v in _VEINS[source])


def check_case_veins(case: dict) -> None:
    """Before a sweep runs: the case's veins file reads and its veins follow the edges of its mesh."""
    veins = veins_of(case)
    if veins:
        from flapwing import modal
        from flapwing.modal.veins import check_veins

        mesh = modal.read_mesh(mesh_path_of(case))
        check_veins(veins, mesh.points, mesh.triangles)


def load_spec(path: str | os.PathLike) -> dict:
    """Read a sweep spec from TOML (``.toml``) or JSON."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"cannot read sweep spec {str(path)!r}: not UTF-8 text") from None
    except OSError as exc:
        raise ValueError(f"cannot read sweep spec {str(path)!r}: {exc}") from None
    try:
        if path.suffix.lower() == ".toml":
            import tomllib

            return tomllib.loads(text)
        return json.loads(text)
    except RecursionError:
        raise ValueError(f"malformed sweep spec {str(path)!r}: nested too deeply") from None
    except ValueError as exc:
        raise ValueError(f"malformed sweep spec {str(path)!r}: {exc}") from None


# ------------------------------------------------------------------------------ a case's solver inputs

def modal_model_for(case: dict, n_modes: int):
    """The finite-element modal model of a case's wing (before scaling)."""
    from flapwing import modal

    material = modal.PlateMaterial(case["modulus"], case["density"], case["thickness"], case["poisson"])
    planform = planform_of(case)
    if planform is not None:
        from flapwing.modal.planforms import planform_mesh

        size = element_size_of(case)
        model = modal.plate_modes(planform_mesh(planform.outline(), size), material, n_modes)
        model.info["planform"] = {**planform.to_dict(), "element_size": size}
        return model
    return modal.plate_modes(modal.read_mesh(mesh_path_of(case)), material, n_modes, veins=veins_of(case))


def flight_config(case: dict) -> FlightConfig:
    """The run configuration of a case (its flight fields)."""
    return FlightConfig(**{k: case[k] for k in OPTIONS})


def flight_inputs(case: dict):
    """(kinematics, aerodynamic parameters, settings) of a case."""
    return flight_config(case).inputs()


#: The element set-ups (scikit-fem bases, about 35 MB for 900 Argyris triangles) of the last wings
#: flown in this process, by model: the flights of a wing share its one, and a sweep over hundreds of
#: planforms, whose models all stay in memory, keeps only these few (not 35 MB per wing).
_BASES: collections.OrderedDict = collections.OrderedDict()
_MAX_BASES = 4


def _basis_of(base):
    """The element set-up of ``base`` (built once while it is among the last :data:`_MAX_BASES` used)."""
    key = id(base)
    held = _BASES.get(key)
    if held is None or held[0]() is not base:
        basis = base.__dict__.get("basis") or base.basis
        held = _BASES[key] = (weakref.ref(base), basis)
        while len(_BASES) > _MAX_BASES:
            _BASES.popitem(last=False)
    _BASES.move_to_end(key)
    return held[1]


def scaled_model(base, case: dict):
    """Apply the case's f1_hz and mass_mg to its wing's modal model (exact scaling law).

    The result shares ``base``'s arrays and sampled mode shapes, and holds the element set-up
    (:func:`_basis_of`), which ``base`` itself does not keep: it goes with the last case flown."""
    basis = _basis_of(base)
    base.__dict__["basis"] = basis
    try:
        if case["f1_hz"] is None and case["mass_mg"] is None:
            base._shape_function_cache  # made on base first: the copy's samples stay with the wing
            model = copy.copy(base)  # scaled(1, 1) equals it bit for bit
        else:
            sf = case["f1_hz"] / base.frequencies_hz[0] if case["f1_hz"] is not None else 1.0
            sm = case["mass_mg"] * 1e-6 / base.mass if case["mass_mg"] is not None else 1.0
            model = base.scaled(sf, sm)
    finally:
        del base.__dict__["basis"]
    model.__dict__["basis"] = basis
    return model
