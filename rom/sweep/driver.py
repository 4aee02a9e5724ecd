"""The sweep driver: expand the spec, skip finished cases, run the rest, write the table."""

from __future__ import annotations

import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

from .cases import _structural_key, case_id, expand
from .executors import _run_dask, _run_local, run_chunk
from .store import _base_models, _prepare_folder, read_record, write_table

log = logging.getLogger(__package__)  # "flapwing.rom.sweep", the logger name before the split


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


def run_sweep(spec: dict, folder: str | os.PathLike, *, workers: int | None = None, scheduler: str | None = None,
              progress: bool | None = None) -> SweepSummary:
    """Run (or resume) a sweep into ``folder``; see :mod:`flapwing.rom.sweep`.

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
