"""Parameter sweeps: many flights, resumable, on the local cores or a Dask cluster.

A sweep is a list of cases, each a full set of run parameters (:data:`PARAMETERS`, defaults:
the paper's flexible wing, Table I kinematics, Table II models). It is described by a dict (a
TOML or JSON file for ``flapwing sweep SPEC``)::

    {"base": {"model": "dbet", "mass_mg": 40},            # fixed values (optional)
     "grid": {"f1_hz": {"start": 30, "stop": 100, "step": 0.1},   # cartesian product
              "mass_mg": [40, 60, 80]},
     "cases": [{"f1_hz": 55, "pitch_amplitude_deg": 30}]}  # extra single cases (optional)

**Modal analysis once per wing.** Cases that share the planform, thickness, modulus, density and
Poisson's ratio share one finite-element solve, cached on disk by those inputs. ``f1_hz`` and
``mass_mg`` then scale that model exactly (:meth:`modal.ModalModel.scaled`: frequencies with
stiffness, mass-normalised shapes and a_k, b_k with mass), so the paper's 2 103-case study needs
one modal analysis.

**Nothing lost.** The output folder holds ``sweep.json`` (the canonical case list, so a folder of
another sweep is refused), one record per finished case in ``cases/<id>.json``, written
atomically (temporary file + rename) by the process that ran it, as soon as it finishes, and
the table ``results.csv`` (one row per case). Re-running with the same folder skips every case
with a valid record and redoes missing, partial or corrupt ones. A case that fails (a diverging
wing, say) is recorded with its error and the others go on.

**Parallel.** Cases run in chunks on a process pool of the local cores (``workers``), or on a
Dask distributed cluster (``scheduler``: an address, or ``"local"`` for a LocalCluster); the
results are identical, each case being computed by the same code from the same inputs.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import logging
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

FORMAT = "flapwing-sweep"


def _positive(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0


def _non_negative(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0


def _finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _positive_int(v):
    return isinstance(v, int) and not isinstance(v, bool) and v >= 1


#: name: (default, check, what is expected). Angles in degrees, the rest SI (mass in mg).
PARAMETERS: dict[str, tuple] = {
    "model": ("dbet", lambda v: v in ("dbet", "uvlm"), "'dbet' or 'uvlm'"),
    "mesh": ("rectangle_50x20mm", lambda v: isinstance(v, str) and v != "", "a shipped planform name or a mesh path"),
    "modulus": (7.3e7, _positive, "a positive modulus [Pa]"),
    "density": (235.5, _positive, "a positive density [kg/m^3]"),
    "thickness": (0.17e-3, _positive, "a positive thickness [m]"),
    "poisson": (0.3, lambda v: _finite(v) and -1 < v < 0.5, "a Poisson's ratio in (-1, 0.5)"),
    "f1_hz": (None, lambda v: v is None or _positive(v), "a positive first natural frequency [Hz] (or null)"),
    "mass_mg": (None, lambda v: v is None or _positive(v), "a positive wing mass [mg] (or null)"),
    "frequency_hz": (10.0, _positive, "a positive flapping frequency [Hz]"),
    "roll_amplitude_deg": (60.0, _finite, "a finite angle [deg]"),
    "pitch_amplitude_deg": (45.0, _finite, "a finite angle [deg]"),
    "yaw_amplitude_deg": (0.0, _finite, "a finite angle [deg]"),
    "roll_phase_deg": (0.0, _finite, "a finite angle [deg]"),
    "pitch_phase_deg": (90.0, _finite, "a finite angle [deg]"),
    "yaw_phase_deg": (0.0, _finite, "a finite angle [deg]"),
    "air_density": (1.18, _non_negative, "an air density >= 0 [kg/m^3]"),
    "damping": (0.05, _non_negative, "a damping ratio >= 0"),
    "retain": (2, _positive_int, "a positive number of retained modes"),
    "cp": (2.9, _non_negative, "a DBET C_P >= 0"),
    "cd0": (0.1, _non_negative, "a DBET C_D0 >= 0"),
    "blades": (None, lambda v: v is None or _positive_int(v), "a positive number of blades (or null: 10 DBET, 20 UVLM)"),
    "panels": (20, _positive_int, "a positive number of UVLM panels"),
    "wake_vortices": (100, _positive_int, "a positive number of UVLM wake vortices"),
    "cutoff": (0.25, _positive, "a positive UVLM cut-off [fraction of chord]"),
    "steps_per_wingbeat": (None, lambda v: v is None or _positive_int(v), "a positive step count (or null)"),
    "tolerance": (1e-6, _positive, "a positive steady-state tolerance"),
}
STRUCTURAL = ("mesh", "modulus", "density", "thickness", "poisson")
OUTPUTS = ("tip_te_peak_deflection_m", "root_te_peak_deflection_m", "mean_lift_n", "mean_power_w",
           "wingbeats_run", "converged", "f1_hz_model", "mass_kg_model")


def paper_study() -> dict:
    """The paper's Fig. 12 study: f1 = 30 ... 100 Hz in 0.1 Hz steps x masses 40, 60, 80 mg."""
    return {"grid": {"f1_hz": {"start": 30.0, "stop": 100.0, "step": 0.1}, "mass_mg": [40.0, 60.0, 80.0]}}


def _values(name: str, spec) -> list:
    if isinstance(spec, dict):
        if set(spec) != {"start", "stop", "step"}:
            raise ValueError(f"grid entry {name!r}: a range needs exactly 'start', 'stop', 'step', got {sorted(spec)}")
        start, stop, step = (spec[k] for k in ("start", "stop", "step"))
        if not all(_finite(v) for v in (start, stop, step)) or step <= 0 or stop < start:
            raise ValueError(f"grid entry {name!r}: need finite start <= stop and step > 0, got {spec}")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        return [round(start + i * step, 12) for i in range(n)]
    if isinstance(spec, (list, tuple)):
        if not spec:
            raise ValueError(f"grid entry {name!r} is an empty list")
        return list(spec)
    raise ValueError(f"grid entry {name!r} must be a list of values or a {{start, stop, step}} range, got {spec!r}")


def expand(spec: dict) -> list[dict]:
    """All cases of a sweep spec, each a complete parameter dict; checks names and ranges first."""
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
    defaults = {k: v[0] for k, v in PARAMETERS.items()}
    cases = []
    if grid:
        names = list(grid)
        for combo in itertools.product(*(_values(n, grid[n]) for n in names)):
            cases.append({**defaults, **base, **dict(zip(names, combo))})
    cases += [{**defaults, **base, **c} for c in extra]
    if not cases:
        raise ValueError("the sweep has no cases: give a non-empty 'grid' or 'cases'")
    bad = []
    for i, case in enumerate(cases):
        for name, value in case.items():
            if not PARAMETERS[name][1](value):
                bad.append(f"case {i} ({_short(case)}): {name} = {value!r}, expected {PARAMETERS[name][2]}")
    if bad:
        more = f" (and {len(bad) - 5} more)" if len(bad) > 5 else ""
        raise ValueError("values out of range:\n  " + "\n  ".join(bad[:5]) + more)
    return cases


def _short(case: dict) -> str:
    defaults = {k: v[0] for k, v in PARAMETERS.items()}
    return ", ".join(f"{k}={v}" for k, v in case.items() if v != defaults[k]) or "defaults"


def case_id(case: dict) -> str:
    """A stable identifier of a case's complete inputs."""
    return hashlib.sha1(json.dumps(case, sort_keys=True).encode()).hexdigest()[:16]


def _structural_key(case: dict) -> str:
    return hashlib.sha1(json.dumps({k: case[k] for k in STRUCTURAL}, sort_keys=True).encode()).hexdigest()[:16]


# ------------------------------------------------------------------------------ running one case

def modal_model_for(case: dict, n_modes: int):
    """The finite-element modal model of a case's wing (before scaling)."""
    from flapwing import meshes
    from flapwing import modal

    mesh_path = case["mesh"]
    if mesh_path in meshes.PLANFORMS:
        mesh_path = str(meshes.path(mesh_path))
    material = modal.PlateMaterial(case["modulus"], case["density"], case["thickness"], case["poisson"])
    return modal.plate_modes(modal.read_mesh(mesh_path), material, n_modes)


def flight_inputs(case: dict):
    """(kinematics, aerodynamic parameters, settings) of a case."""
    from .blade_element import DBETParameters
    from .flight import FlightSettings
    from .kinematics import Kinematics
    from .uvlm2d import UVLMParameters

    d = np.deg2rad
    kin = Kinematics.harmonic(case["frequency_hz"], d(case["roll_amplitude_deg"]), d(case["pitch_amplitude_deg"]),
                              d(case["yaw_amplitude_deg"]), d(case["roll_phase_deg"]), d(case["pitch_phase_deg"]),
                              d(case["yaw_phase_deg"]))
    if case["model"] == "uvlm":
        aero = UVLMParameters(case["panels"], case["wake_vortices"], case["cutoff"], case["blades"] or 20,
                              case["air_density"])
    else:
        aero = DBETParameters(case["cp"], case["cd0"], case["blades"] or 10, case["air_density"])
    return kin, aero, FlightSettings(case["steps_per_wingbeat"], None, case["tolerance"])


def scaled_model(base, case: dict):
    """Apply the case's f1_hz and mass_mg to its wing's modal model (exact scaling law)."""
    sf = case["f1_hz"] / base.frequencies_hz[0] if case["f1_hz"] is not None else 1.0
    sm = case["mass_mg"] * 1e-6 / base.mass if case["mass_mg"] is not None else 1.0
    return base.scaled(sf, sm)


def run_case(base, case: dict) -> dict:
    """Fly one case on its wing's (unscaled) modal model; returns its record."""
    from .flight import DivergenceError, fly

    t0 = time.perf_counter()
    record = {"format": FORMAT, "id": case_id(case), "inputs": case}
    try:
        model = scaled_model(base, case)
        kin, aero, settings = flight_inputs(case)
        s = fly(model, kin, aero, n_modes=case["retain"], damping=case["damping"], settings=settings).summary()
        record.update(status="ok", error="", **{k: s[k] for k in OUTPUTS[:6]},
                      f1_hz_model=float(model.frequencies_hz[0]), mass_kg_model=float(model.mass))
    except (DivergenceError, ValueError, FloatingPointError) as exc:
        record.update(status="failed", error=f"{type(exc).__name__}: {exc}")
    record["seconds"] = time.perf_counter() - t0
    return record


def write_record(folder: Path, record: dict) -> None:
    """Atomically write one case record (temporary file, then rename)."""
    path = folder / "cases" / f"{record['id']}.json"
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(record))
    os.replace(tmp, path)


def read_record(path: Path, expected_id: str) -> dict | None:
    """A finished record, or None when it is missing, partial or corrupt."""
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("format") != FORMAT or record.get("id") != expected_id \
            or record.get("status") not in ("ok", "failed"):
        return None
    if record["status"] == "ok" and not all(isinstance(record.get(k), (int, float)) for k in OUTPUTS[:4]):
        return None
    return record


_WORKER_MODELS: dict = {}


def _alive(pid: int | None) -> bool:
    if pid is None:
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def run_chunk(base, cases: list[dict], folder: str | None, threads: int | None = None,
              parent: int | None = None) -> list[dict]:
    """Run cases that share one wing (worker side); writes each record as it finishes when
    ``folder`` is given, and returns them all. ``threads`` caps numba's threads in this process
    (one per worker process: the UVLM's parallel blades would otherwise oversubscribe the cores).
    A worker whose ``parent`` process has died (a killed sweep) stops before its next case."""
    if threads is not None:
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    base = _WORKER_MODELS.setdefault(base.info.get("sweep_key", id(base)), base)  # keep its element set-up
    out = []
    for case in cases:
        if not _alive(parent):
            break
        record = run_case(base, case)
        if folder is not None:
            write_record(Path(folder), record)
        out.append(record)
    return out


# ------------------------------------------------------------------------------ the sweep driver

@dataclass(frozen=True)
class SweepSummary:
    """cases in the sweep; completed: finished without error; failed: finished with an error
    (recorded); skipped: found finished in the folder and not rerun."""

    cases: int
    completed: int
    failed: int
    skipped: int
    seconds: float
    results: str
    folder: str

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _prepare_folder(folder: Path, cases: list[dict]) -> None:
    ids = [case_id(c) for c in cases]
    manifest = {"format": FORMAT, "cases": len(cases), "ids_sha1": hashlib.sha1("".join(ids).encode()).hexdigest()}
    path = folder / "sweep.json"
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except ValueError:
            raise ValueError(f"{path} exists but is not a sweep manifest; use another output folder") from None
        if old.get("format") != FORMAT or old.get("ids_sha1") != manifest["ids_sha1"]:
            raise ValueError(f"output folder {folder} holds a different sweep ({old.get('cases')} cases); "
                             "use another folder or remove it")
    elif folder.exists() and any(folder.iterdir()):
        raise ValueError(f"output folder {folder} is not empty and holds no sweep; use another folder")
    (folder / "cases").mkdir(parents=True, exist_ok=True)
    (folder / "modal").mkdir(exist_ok=True)
    if not path.exists():
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps({**manifest, "inputs": cases}))
        os.replace(tmp, path)


def _base_models(folder: Path, cases: list[dict]) -> dict:
    """One modal model per wing, from the folder's cache or a fresh FE solve."""
    from flapwing import modal

    models = {}
    n_modes = max(c["retain"] for c in cases)
    for key in sorted({_structural_key(c) for c in cases}):
        case = next(c for c in cases if _structural_key(c) == key)
        path = folder / "modal" / f"{key}_{n_modes}.npz"
        model = modal.load(path) if path.exists() else None
        if model is None:
            model = modal_model_for(case, n_modes)
            model.save(path)
        model.info["sweep_key"] = f"{key}_{n_modes}"
        models[key] = model
    return models


def _chunks(todo: list[dict], n_chunks: int) -> list[tuple[str, list[dict]]]:
    by_wing: dict[str, list[dict]] = {}
    for c in todo:
        by_wing.setdefault(_structural_key(c), []).append(c)
    out = []
    for key, cases in by_wing.items():
        size = max(1, math.ceil(len(cases) / max(1, n_chunks)))
        out += [(key, cases[i:i + size]) for i in range(0, len(cases), size)]
    return out


def run_sweep(spec: dict, folder: str | os.PathLike, *, workers: int | None = None, scheduler: str | None = None,
              progress: bool | None = None) -> SweepSummary:
    """Run (or resume) a sweep into ``folder``; see the module docstring.

    workers : local processes (default: the machine's cores; 1 runs in this process).
    scheduler : a Dask scheduler address, or ``"local"`` for a LocalCluster; overrides workers.
    progress : a tqdm bar (default: only on a terminal).
    """
    t0 = time.perf_counter()
    cases = expand(spec)
    folder = Path(folder)
    _prepare_folder(folder, cases)
    ids = [case_id(c) for c in cases]
    done = {i: r for i in ids if (r := read_record(folder / "cases" / f"{i}.json", i)) is not None}
    todo = [c for c, i in zip(cases, ids) if i not in done]
    skipped = len(done)
    log.info("%d cases, %d already done, %d to run", len(cases), len(done), len(todo))
    if todo:
        models = _base_models(folder, todo)
        workers = workers or os.cpu_count() or 1
        # the first case of each wing runs here: it samples the mode shapes at the blade and panel
        # points once, and the workers receive those samples with the model (identical results
        # whichever process or cluster runs a case)
        first = {}
        for c in todo:
            first.setdefault(_structural_key(c), c)
        for key, c in first.items():
            done.update({r["id"]: r for r in run_chunk(models[key], [c], str(folder))})
        todo = [c for c in todo if case_id(c) not in done]
    if todo:
        if scheduler is not None:
            new = _run_dask(models, todo, folder, scheduler, progress)
        else:
            new = _run_local(models, todo, folder, workers, progress)
        done.update({r["id"]: r for r in new})
    table = write_table(folder, [done[i] for i in ids])
    failed = sum(1 for i in ids if done[i]["status"] == "failed")
    return SweepSummary(len(cases), len(cases) - failed, failed, skipped,
                        time.perf_counter() - t0, str(table), str(folder))


def _bar(total: int, progress: bool | None):
    from tqdm import tqdm

    return tqdm(total=total, unit="case", disable=None if progress is None else not progress, smoothing=0.1)


def _run_local(models, todo, folder: Path, workers: int, progress) -> list[dict]:
    out = []
    with _bar(len(todo), progress) as bar:
        if workers == 1:
            for key, chunk in _chunks(todo, max(1, len(todo) // 50)):
                records = run_chunk(models[key], chunk, str(folder))
                out += records
                bar.update(len(records))
            return out
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        chunks = _chunks(todo, workers * 8)
        # a fork server, not fork: numba's OpenMP threads in this process make fork() unsafe
        if "forkserver" in mp.get_all_start_methods():
            ctx = mp.get_context("forkserver")
            ctx.set_forkserver_preload(["flapwing.rom.sweep", "flapwing.rom.flight", "flapwing.rom.uvlm"])
        else:
            ctx = mp.get_context("spawn")
        threads = max(1, (os.cpu_count() or 1) // workers)
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = [pool.submit(run_chunk, models[key], chunk, str(folder), threads, os.getpid())
                       for key, chunk in chunks]
            for f in as_completed(futures):
                records = f.result()
                out += records
                bar.update(len(records))
    return out


def _run_dask(models, todo, folder: Path, scheduler: str, progress) -> list[dict]:
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = LocalCluster(n_workers=os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=None) if scheduler == "local" else None
    client = Client(cluster if cluster is not None else scheduler)
    out = []
    try:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        futures = [client.submit(run_chunk, models[key], chunk, None, 1, pure=False)
                   for key, chunk in _chunks(todo, n_workers * 8)]
        with _bar(len(todo), progress) as bar:
            for f in as_completed(futures):
                records = f.result()
                for r in records:  # persisted here: the cluster need not share this file system
                    write_record(folder, r)
                out += records
                bar.update(len(records))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return out


def write_table(folder: Path, records: list[dict]) -> Path:
    """``results.csv``: one row per case (inputs, outputs, status, error); pandas.read_csv reads it."""
    path = folder / "results.csv"
    names = list(PARAMETERS)
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["case_id", *names, *OUTPUTS, "status", "error", "seconds"])
        for r in records:
            inputs = r["inputs"]
            w.writerow([r["id"], *("" if inputs[n] is None else inputs[n] for n in names),
                        *(r.get(k, "") for k in OUTPUTS), r["status"], r["error"], f"{r['seconds']:.6f}"])
    os.replace(tmp, path)
    return path


def load_spec(path: str | os.PathLike) -> dict:
    """Read a sweep spec from TOML (``.toml``) or JSON."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"cannot read sweep spec {str(path)!r}: {exc}") from None
    try:
        if path.suffix.lower() == ".toml":
            import tomllib

            return tomllib.loads(text)
        return json.loads(text)
    except ValueError as exc:
        raise ValueError(f"malformed sweep spec {str(path)!r}: {exc}") from None
