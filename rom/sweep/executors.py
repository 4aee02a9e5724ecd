"""Running cases: one case (:func:`run_case`), a chunk of cases on a worker (:func:`run_chunk`),
and the two executors of a sweep's chunks, a local process pool and a Dask cluster."""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

from .cases import OUTPUTS, _structural_key, case_id, flight_config, scaled_model
from .store import FORMAT, write_record


def run_case(base, case: dict) -> dict:
    """Fly one case on its wing's (unscaled) modal model; returns its record."""
    from ..flight import DivergenceError

    t0 = time.perf_counter()
    record = {"format": FORMAT, "id": case_id(case), "inputs": case}
    try:
        model = scaled_model(base, case)
        s = flight_config(case).fly(model).summary()
        record.update(status="ok", error="", **{k: s[k] for k in OUTPUTS[:6]},
                      f1_hz_model=float(model.frequencies_hz[0]), mass_kg_model=float(model.mass))
    except (DivergenceError, ValueError, FloatingPointError) as exc:
        record.update(status="failed", error=f"{type(exc).__name__}: {exc}")
    record["seconds"] = time.perf_counter() - t0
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
    A worker whose ``parent`` process has died (a killed sweep) stops before its next case.

    A module-level function: the process pool and Dask pickle it by reference."""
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


def _chunks(todo: list[dict], n_chunks: int) -> list[tuple[str, list[dict]]]:
    by_wing: dict[str, list[dict]] = {}
    for c in todo:
        by_wing.setdefault(_structural_key(c), []).append(c)
    out = []
    for key, cases in by_wing.items():
        size = max(1, math.ceil(len(cases) / max(1, n_chunks)))
        out += [(key, cases[i:i + size]) for i in range(0, len(cases), size)]
    return out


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
            ctx.set_forkserver_preload(["flapwing.rom.sweep.executors", "flapwing.rom.flight", "flapwing.rom.uvlm"])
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
