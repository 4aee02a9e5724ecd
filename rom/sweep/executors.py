"""Running cases: one case (:func:`run_case`), a chunk of cases on a worker (:func:`run_chunk`),
and the two executors of a sweep's chunks, a local process pool and a Dask cluster.

The pool's workers hold nothing that matters (each finished case is already on disk), so an
interrupted sweep terminates them, and each worker exits by itself within a second of the sweep's
process dying, even when killed (SIGKILL): no orphan keeps computing, or keeps the fork server
and the resource tracker alive (they exit once no worker is left)."""

from __future__ import annotations

import logging
import math
import os
import signal
import time
from pathlib import Path

from ..config import OPTIONS
from .cases import FLIGHT_OUTPUTS, _structural_key, case_id, flight_config, scaled_model
from .continuation import Continuation, order_cases
from .pools import alive, pool_context, start_time, stop_pool, watch_parent
from .store import FORMAT, write_record, written

log = logging.getLogger(__package__)


def run_case(base, case: dict, animate: tuple[str, int] | None = None, start=None) -> dict:
    """Fly one case on its wing's (unscaled) modal model; returns its record.

    ``start``: a warm start (:mod:`.continuation`); the record says whether it was used
    (``warm_start``); a warm-started flight that fails or finds no steady state flies again from rest.

    ``animate`` = (folder, frames): also write the case's last wingbeat in 3D
    (:func:`rom.animation.write_animation`: ``wing.pvd``, ``wing_NNNN.vtu``, ``wing.gif``) into
    ``folder/<case id>/``, by this process and before the record is returned (a case whose record
    is on disk has its animation; a failed case has none). The folder appears whole (written next
    to it, then renamed) and replaces an older one. ``seconds`` is the flight's time, without it.
    """
    return _run_case(base, case, animate, start)[0]


def _fly(config, model, inputs, start):
    """The flight of a case, from ``start`` when given; again from rest if that fails."""
    from ..flight import DivergenceError

    if start is not None:
        try:
            result = config.fly(model, inputs, start=start)
            if result.converged or not result.info.get("warm_start"):
                return result
        except DivergenceError:
            pass
        log.info("a warm start failed; flying the case from rest")
    return config.fly(model, inputs)


_INPUTS: dict = {}  #: this process's (FlightConfig, its inputs) by a case's flight options
_MAX_INPUTS = 64


def _flight_inputs(case: dict) -> tuple:
    """(config, (kinematics, aerodynamic parameters, settings)) of a case, built and checked once
    per process for every set of flight options (all Fig. 12 cases share one; frozen objects)."""
    key = repr([case[k] for k in OPTIONS])
    hit = _INPUTS.get(key)
    if hit is None:
        config = flight_config(case)
        hit = (config, config.inputs())
        if len(_INPUTS) >= _MAX_INPUTS:
            _INPUTS.clear()
        _INPUTS[key] = hit
    return hit


def _run_case(base, case: dict, animate, start) -> tuple[dict, object]:
    """(record, the flight's final state or None) of one case (:func:`run_case`)."""
    from ..flight import DivergenceError

    t0 = time.perf_counter()
    record = {"format": FORMAT, "id": case_id(case), "inputs": case}
    result = None
    try:
        model = scaled_model(base, case)
        config, inputs = _flight_inputs(case)
        result = _fly(config, model, inputs, start)
        s = result.summary()
        outputs = {**{k: s[k] for k in FLIGHT_OUTPUTS},
                   "f1_hz_model": float(model.frequencies_hz[0]), "mass_kg_model": float(model.mass)}
        bad = [k for k, v in outputs.items() if not math.isfinite(v)]
        if bad:  # an ok record has finite outputs: a record that has not is taken as damaged
            raise FloatingPointError(f"non-finite outputs: {', '.join(bad)}")
        record.update(status="ok", error="", **outputs, warm_start=bool(result.info.get("warm_start")))
    except (DivergenceError, ValueError, FloatingPointError) as exc:
        record.update(status="failed", error=f"{type(exc).__name__}: {exc}")
    record["seconds"] = time.perf_counter() - t0
    if animate is not None and record["status"] == "ok":
        write_case_animation(model, result, inputs, Path(animate[0]), record["id"], int(animate[1]), config.damping)
    final = result.final_state if record["status"] == "ok" else None
    return record, final


def write_case_animation(model, result, inputs: tuple, folder: Path, name: str, frames: int,
                         damping=None) -> Path:
    """``folder/name/`` with the animation of a flight, whole or not at all (a temporary folder of
    this process renamed into place; an older ``folder/name`` is replaced): ``wing.pvd`` and
    ``wing.gif``, and for a uvlm3d flight ``lattice.pvd`` (:mod:`rom.lattice_vtk`). ``inputs``:
    the case's (kinematics, aerodynamic parameters, settings); ``damping`` as the flight's."""
    import shutil

    from ..animation import write_animation

    final = folder / name
    kinematics, aero = inputs[0], inputs[1]
    with written(folder / f"{name}.{os.getpid()}.tmp", final) as tmp:
        shutil.rmtree(tmp, ignore_errors=True)
        write_animation(model, result, kinematics, tmp, frames=frames)
        if result.model == "uvlm3d":
            from ..lattice_vtk import write_lattice_series

            write_lattice_series(model, result, kinematics, aero, tmp, damping=damping)
        if final.exists():
            shutil.rmtree(final)
    return final


_WORKER_MODELS: dict = {}


def _worker_init(parent: int, parent_start: str | None, period: float = 0.25) -> None:
    """Pool worker set-up: Ctrl-C goes to the whole process group, and the sweep's process stops
    the pool itself (a worker hit by it would print a traceback and break the pool); the worker exits
    as soon as the sweep's process has died (:func:`.pools.watch_parent`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:  # numba takes "forkserver" for "fork" and guards its thread start-up with a named semaphore,
        # which a terminated worker leaks (a resource-tracker warning): this process never forks,
        # so its threads need numba's no-op guard, as under "spawn"
        from numba.np.ufunc import parallel

        if parallel._backend_init_process_lock is None:
            parallel._backend_init_process_lock = parallel._nop()
    except (ImportError, AttributeError):
        pass
    watch_parent(parent, parent_start, period)


def run_chunk(base, cases: list[dict], folder: str | None, threads: int | None = None,
              parent: int | None = None, animate: tuple[str, int] | None = None) -> list[dict]:
    """Run cases that share one wing (worker side); writes each record as it finishes when
    ``folder`` is given, and returns them all. ``threads`` caps numba's threads in this process
    (one per worker process: the UVLM's parallel blades would otherwise oversubscribe the cores).
    A worker whose ``parent`` process has died (a killed sweep) stops before its next case.
    ``animate`` = (folder, frames): each case's animation, written here (:func:`run_case`).

    Each case starts from its predecessors' periodic states (:class:`.continuation.Continuation`;
    the first from rest). A module-level function: the process pool and Dask pickle it by reference."""
    if threads is not None:
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    base = _WORKER_MODELS.setdefault(base.info.get("sweep_key", id(base)), base)  # keep its element set-up
    out = []
    chain = Continuation()
    for case in cases:
        if not alive(parent):
            break
        record, final = _run_case(base, case, animate, chain.start(case))
        chain.add(case, final)
        if folder is not None:
            write_record(Path(folder), record)
        out.append(record)
    return out


def _chunks(todo: list[dict], n_chunks: int) -> list[tuple[str, list[dict]]]:
    """Each wing's cases in serpentine order (:func:`.continuation.order_cases`), cut into at most
    ``n_chunks`` runs of neighbours: (wing key, cases) per chunk."""
    by_wing: dict[str, list[dict]] = {}
    for c in todo:
        by_wing.setdefault(_structural_key(c), []).append(c)
    out = []
    for key, cases in by_wing.items():
        cases = order_cases(cases)
        size = max(1, math.ceil(len(cases) / max(1, n_chunks)))
        out += [(key, cases[i:i + size]) for i in range(0, len(cases), size)]
    return out


def _bar(total: int, progress: bool | None):
    from tqdm import tqdm

    return tqdm(total=total, unit="case", disable=None if progress is None else not progress, smoothing=0.1)


def _run_local(models, todo, folder: Path, workers: int, progress, animate=None) -> list[dict]:
    out = []
    with _bar(len(todo), progress) as bar:
        if workers == 1:
            for key, chunk in _chunks(todo, max(1, len(todo) // 50)):
                records = run_chunk(models[key], chunk, str(folder), animate=animate)
                out += records
                bar.update(len(records))
            return out
        from concurrent.futures import ProcessPoolExecutor, as_completed

        chunks = _chunks(todo, workers * 8)
        ctx = pool_context()
        threads = max(1, (os.cpu_count() or 1) // workers)
        me = os.getpid()
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                                   initargs=(me, start_time(me)))
        try:
            futures = [pool.submit(run_chunk, models[key], chunk, str(folder), threads, me, animate)
                       for key, chunk in chunks]
            for f in as_completed(futures):
                records = f.result()
                out += records
                bar.update(len(records))
        except BaseException:  # an interrupt (or a failure): queued chunks never start, running ones stop
            stop_pool(pool)
            raise
        pool.shutdown()
    return out


def _run_dask(models, todo, folder: Path, scheduler: str, progress, animate=None) -> list[dict]:
    """The chunks on a Dask cluster; the records come back and are written here. Animations
    (``animate``) are written by the workers at the sweep folder's path: on the workers' file system,
    so they reach this machine only where that folder is shared (a LocalCluster, or a network file
    system mounted at the same path on every worker)."""
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = LocalCluster(n_workers=os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=None) if scheduler == "local" else None
    client = Client(cluster if cluster is not None else scheduler)
    out = []
    try:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})))
        futures = [client.submit(run_chunk, models[key], chunk, None, 1, None, animate, pure=False)
                   for key, chunk in _chunks(todo, n_workers * 8)]
        try:
            with _bar(len(todo), progress) as bar:
                for f in as_completed(futures):
                    records = f.result()
                    for r in records:  # persisted here: the cluster need not share this file system
                        write_record(folder, r)
                    out += records
                    bar.update(len(records))
        except BaseException:  # an interrupt: nothing left running or queued on the cluster
            client.cancel(futures)
            raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return out
