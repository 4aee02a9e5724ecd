"""The result store of a sweep folder: its manifest (``sweep.json``), its lock (``sweep.lock``),
one record per case (``cases/<id>.json``, written atomically), the modal-model cache (``modal/``)
and the table (``results.csv``)."""

from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import logging
import math
import os
import shutil
import time
from pathlib import Path

from ..checks import is_number
from .cases import (OUTPUTS, PARAMETERS, REQUIRED_OUTPUTS, _structural_key, case_id, element_size_of, modal_model_for,
                    planform_of, unique_cases)

FORMAT = "flapwing-sweep"
LOCK = "sweep.lock"
STATUSES = ("ok", "failed")

log = logging.getLogger(__package__)


class SweepBusy(OSError):
    """Another process is running a sweep in this folder (it holds the folder's lock)."""


def _check_empty_or_sweep(folder: Path) -> None:
    if folder.exists() and not (folder / "sweep.json").exists() and any(p.name != LOCK for p in folder.iterdir()):
        raise ValueError(f"output folder {folder} is not empty and holds no sweep; use another folder")


@contextlib.contextmanager
def written(tmp: Path, path: Path):
    """Yield ``tmp`` for the block to write; then rename it to ``path`` (atomic: a reader sees the old
    file or the new one, whole). An OS error on the way names ``path`` and what to do
    (:func:`flapwing.modal.cli.output_error`: "no space left on device while writing ..."), and the
    temporary file is removed."""
    from flapwing.modal.cli import output_error

    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        if tmp.is_dir() and not tmp.is_symlink():
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            try:
                tmp.unlink(missing_ok=True)
            except OSError:
                pass
        raise output_error(exc, {tmp: path}, path) from None


@contextlib.contextmanager
def _folder_lock(folder: Path):
    """Hold an exclusive OS lock (``flock``) on ``folder/sweep.lock`` for the whole sweep, or raise
    :class:`SweepBusy` at once naming the holder's pid. The kernel releases the lock when this
    process dies, however it dies, so a killed sweep leaves no stale lock. The file is kept (it
    holds the last holder's pid): deleting a lock file races with the next process opening it."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    from flapwing.modal.cli import check_writable_place

    if not (folder / LOCK).exists():
        # refused before a lock file is left in someone's folder; a folder with a lock file is (or
        # was) a sweep's, possibly one that is just creating its files: the lock decides
        _check_empty_or_sweep(folder)
    check_writable_place(str(folder), "-o", "inside")
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepBusy(f"another sweep is running in {folder} (pid {_holder(fd)})") from None
        _check_empty_or_sweep(folder)  # under the lock the folder is ours: is it a sweep's?
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # releases the lock


def _holder(fd: int) -> str:
    """The pid written in a lock file by its holder (which writes it just after taking the lock)."""
    deadline = time.monotonic() + 2.0
    while True:
        text = os.pread(fd, 32, 0).decode(errors="replace").strip()
        if text.isdigit() or time.monotonic() > deadline:
            return text or "unknown"
        time.sleep(0.01)


def _ids_sha1(ids: list[str]) -> str:
    return hashlib.sha1("".join(ids).encode()).hexdigest()


def _prepare_folder(folder: Path, cases: list[dict], ids: list[str] | None = None) -> None:
    ids = [case_id(c) for c in cases] if ids is None else ids
    manifest = {"format": FORMAT, "cases": len(cases), "ids_sha1": _ids_sha1(ids)}
    path = folder / "sweep.json"
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except ValueError:
            old = None
        if not isinstance(old, dict):
            raise ValueError(f"{path} exists but is not a sweep manifest; use another output folder")
        if old.get("format") != FORMAT or (
                old.get("ids_sha1") != manifest["ids_sha1"] and not _same_without_repeats(old, manifest)):
            raise ValueError(f"output folder {folder} holds a different sweep ({old.get('cases')} cases); "
                             "use another folder or remove it")
    else:
        _check_empty_or_sweep(folder)
    (folder / "cases").mkdir(parents=True, exist_ok=True)
    (folder / "modal").mkdir(exist_ok=True)
    if not path.exists():
        with written(path.with_suffix(".tmp"), path) as tmp:
            tmp.write_text(json.dumps({**manifest, "inputs": cases}))


def _same_without_repeats(old: dict, manifest: dict) -> bool:
    """A folder written before repeated cases were dropped: the same sweep once its repeats go."""
    inputs = old.get("inputs")
    if not isinstance(inputs, list) or not all(isinstance(c, dict) for c in inputs):
        return False
    unique = unique_cases(inputs)
    return len(unique) < len(inputs) and _ids_sha1([case_id(c) for c in unique]) == manifest["ids_sha1"]


def write_record(folder: Path, record: dict) -> None:
    """Atomically write one case record (temporary file, then rename)."""
    path = folder / "cases" / f"{record['id']}.json"
    with written(path.with_suffix(f".{os.getpid()}.tmp"), path) as tmp:
        tmp.write_text(json.dumps(record))


def record_problem(record, expected_id: str, case: dict | None = None) -> str | None:
    """Why ``record`` is not a valid finished record of case ``expected_id`` (and of ``case`` when
    given), or None when it is: the format, its id, inputs whose id is that id, a known status,
    finite outputs when ok, an error message when failed."""
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        return "not a sweep record"
    if record.get("id") != expected_id:
        return f"its id is {record.get('id')!r}"
    inputs = record.get("inputs")
    if not isinstance(inputs, dict) or set(inputs) - set(PARAMETERS):
        return "its inputs are not a case"
    try:
        got = case_id(inputs)
    except (TypeError, ValueError):
        return "its inputs are not a case"
    if got != expected_id or (case is not None and got != case_id(case)):
        return "its inputs are not those of the case"
    if record.get("status") not in STATUSES:
        return f"unknown status {record.get('status')!r}"
    if record["status"] == "ok":
        bad = [k for k in REQUIRED_OUTPUTS if not (is_number(record.get(k)) or isinstance(record.get(k), bool))]
        if bad:
            return f"outputs missing or not finite: {', '.join(bad)}"
    elif not isinstance(record.get("error"), str):
        return "a failed record without its error"
    if not is_number(record.get("seconds")):
        return "no run time"
    return None


def read_record(path: Path, expected_id: str, case: dict | None = None) -> dict | None:
    """The finished record of case ``expected_id`` (of ``case`` when given), or None when it is
    missing, partial, corrupt or invalid (:func:`record_problem`; logged as a warning naming it):
    such a case runs again. The inputs of the record returned are ``case`` itself when given
    (equal by id: a record written before newer parameters existed lacks their defaults)."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        return None
    except OSError as exc:
        log.warning("%s cannot be read (%s); the case runs again", path, exc)
        return None
    try:
        record = json.loads(text)
    except ValueError:
        log.warning("%s is truncated or corrupt; the case runs again", path)
        return None
    problem = record_problem(record, expected_id, case)
    if problem is not None:
        log.warning("%s is not a valid record (%s); the case runs again", path, problem)
        return None
    if case is not None:
        record["inputs"] = case
    return record


def read_records(folder: Path, cases: list[dict], ids: list[str], skip=()) -> dict[str, dict]:
    """The valid finished records in ``folder/cases`` of the given cases, by id, except ids in
    ``skip``; one listing of the folder, then only the files present are read."""
    try:
        present = set(os.listdir(folder / "cases"))
    except FileNotFoundError:
        return {}
    out = {}
    for c, i in zip(cases, ids):
        if i not in skip and f"{i}.json" in present:
            r = read_record(folder / "cases" / f"{i}.json", i, c)
            if r is not None:
                out[i] = r
    return out


#: Uncached wings are solved in a process pool when there are at least this many (and more than one
#: worker): the pool's start-up, about a second, is worth a few FE solves (0.1-0.4 s each).
PARALLEL_SOLVES = 8


def _base_models(folder: Path, cases: list[dict], workers: int | None = None) -> dict:
    """One modal model per wing, from the folder's cache (unless damaged) or a fresh FE solve
    (meshing a parametric planform first), each written to the cache as soon as it is solved, so an
    interrupted sweep keeps them. Many uncached wings (a morphology sweep) are solved on ``workers``
    processes (default: the machine's cores; 1: here)."""
    n_modes = max(c["retain"] for c in cases)
    first: dict[str, dict] = {}
    for c in cases:
        first.setdefault(_structural_key(c), c)
    models, missing = {}, {}
    for key in sorted(first):
        path = folder / "modal" / f"{key}_{n_modes}.npz"
        model = _cached_model(path, first[key], n_modes) if path.exists() else None
        if model is None:
            missing[key] = (first[key], path)
        else:
            models[key] = model
    workers = (os.cpu_count() or 1) if workers is None else workers
    if workers > 1 and len(missing) >= PARALLEL_SOLVES:
        models.update(_solve_in_pool(missing, n_modes, min(workers, len(missing))))
    else:
        for key, (case, path) in missing.items():
            models[key] = _solve(case, n_modes, str(path))
    for key, model in models.items():
        model.info["sweep_key"] = f"{key}_{n_modes}"
    return {key: models[key] for key in sorted(models)}


def _solve(case: dict, n_modes: int, path: str):
    """The FE modal model of a case's wing, also written to ``path`` (whole or not at all: a
    temporary file renamed into place). A module-level function: a process pool pickles it."""
    model = modal_model_for(case, n_modes)
    final = Path(path)
    with written(final.with_name(f"{final.stem}.{os.getpid()}.tmp.npz"), final) as tmp:
        model.save(tmp)
    return model


def _solver_init(parent: int, parent_start: str | None) -> None:
    """Pool worker set-up: Ctrl-C is the sweep's to handle (it stops the pool), and the worker exits
    by itself once the sweep's process is gone (killed outright)."""
    import signal

    from .pools import watch_parent

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    watch_parent(parent, parent_start)


def _solve_in_pool(missing: dict, n_modes: int, workers: int) -> dict:
    """:func:`_solve` for every (case, path) of ``missing`` (by key) on a fork-server process pool
    (not fork: numba's threads in this process make fork() unsafe); an interrupt stops the pool at
    once, keeping the wings already cached."""
    from concurrent.futures import ProcessPoolExecutor

    from .pools import pool_context, start_time, stop_pool

    ctx = pool_context()
    log.info("solving %d wings on %d processes", len(missing), workers)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_solver_init,
                               initargs=(os.getpid(), start_time(os.getpid())))
    try:
        futures = {key: pool.submit(_solve, case, n_modes, str(path)) for key, (case, path) in missing.items()}
        out = {key: f.result() for key, f in futures.items()}
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown()
    return out


def _cached_model(path: Path, case: dict, n_modes: int):
    """The cached modal model at ``path``, or None (logged) when it is damaged or not this wing's:
    it is then solved again, rather than blocking every resume."""
    from flapwing import modal

    try:
        model = modal.load(path)
        material = model.material
        problem = None if model.n_modes >= n_modes else f"{model.n_modes} modes, {n_modes} needed"
        if problem is None and not all(math.isfinite(v) for v in (*model.frequencies_hz, model.mass)):
            problem = "non-finite frequencies or mass"
        if problem is None and (not math.isclose(material.youngs_modulus, case["modulus"], rel_tol=1e-12)
                                or not math.isclose(material.poisson_ratio, case["poisson"], rel_tol=1e-12,
                                                    abs_tol=1e-15)):
            problem = "another wing's material"
        if problem is None and case.get("planform", "mesh") != "mesh" and model.info.get("planform") != {
                **planform_of(case).to_dict(), "element_size": element_size_of(case)}:
            problem = "another wing's planform"
    except Exception as exc:  # a damaged file fails anywhere in numpy, zipfile or the model's checks
        problem = f"{type(exc).__name__}: {exc}"
    if problem is not None:
        log.warning("cached modal model %s is unusable (%s); solving it again", path, problem)
        return None
    return model


def pending_record(case: dict, cid: str | None = None) -> dict:
    """The table row of a case not run yet (an interrupted sweep): status ``pending``, no outputs."""
    return {"id": case_id(case) if cid is None else cid, "inputs": case, "status": "pending", "error": "",
            "seconds": None}


def write_table(folder: Path, records: list[dict]) -> Path:
    """``results.csv``: one row per case (inputs, outputs, status, error, seconds); pandas.read_csv
    reads it. The status is ``ok``, ``failed``, or ``pending`` for a case an interrupted sweep has
    not run (its outputs and seconds empty). Written atomically (temporary file, then rename)."""
    path = folder / "results.csv"
    names = list(PARAMETERS)
    with written(path.with_suffix(f".{os.getpid()}.tmp"), path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["case_id", *names, *OUTPUTS, "status", "error", "seconds"])
        for r in records:
            inputs = r["inputs"]
            seconds = "" if r.get("seconds") is None else f"{r['seconds']:.6f}"
            w.writerow([r["id"], *("" if inputs.get(n) is None else inputs[n] for n in names),
                        *(r.get(k, "") for k in OUTPUTS), r["status"], r.get("error", ""), seconds])
    return path
