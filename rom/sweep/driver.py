"""The sweep driver: lock the folder, expand the spec, skip finished cases, run the rest, write
the table; stop cleanly on Ctrl-C or SIGTERM."""

from __future__ import annotations

import logging
import os
import signal
import time
from dataclasses import dataclass
from pathlib import Path

from ..interrupts import describe, signal_of, stop_on_signals
from .cases import MAX_CASES, _structural_key, case_id, expand
from .executors import _run_dask, _run_local, run_chunk
from .pools import start_server
from .store import _base_models, _folder_lock, _prepare_folder, pending_record, read_records, write_table

log = logging.getLogger(__package__)  # "flapwing.rom.sweep", the logger name before the split


class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by Ctrl-C (SIGINT) or SIGTERM, after its finished cases were kept and its
    table written; ``str()`` is the one line to show. A KeyboardInterrupt, so that code that
    does not know sweeps still treats it as the user's interrupt (exit status 130)."""

    def __init__(self, message: str, done: int = 0, cases: int = 0, folder: str = "",
                 signum: int = signal.SIGINT):
        super().__init__(message)  # args == (message,): copies and pickles rebuild it from that
        self.done, self.cases, self.folder, self.signum = done, cases, folder, signal.Signals(signum)

    def __str__(self) -> str:
        return self.args[0]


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
              progress: bool | None = None, max_cases: int = MAX_CASES,
              animate_frames: int | None = None) -> SweepSummary:
    """Run (or resume) a sweep into ``folder``; see :mod:`flapwing.rom.sweep`.

    workers : local processes (default: the machine's cores; 1 runs in this process).
    scheduler : a Dask scheduler address, or ``"local"`` for a LocalCluster; overrides workers.
    progress : a tqdm bar (default: only on a terminal).
    max_cases : refuse a spec of more cases than this (:data:`~.cases.MAX_CASES`, see :func:`expand`).
    animate_frames : also write the last wingbeat in 3D with this many frames for every case that
        runs (not for cases found done): ``folder/animations/<case id>/wing.pvd`` (+ ``.vtu``,
        ``wing.gif``), written by the worker that flew it before its record (with a Dask cluster,
        on the workers' file system: see :func:`~.executors._run_dask`).

    Raises ValueError for a bad spec or a folder of another sweep, :class:`~.store.SweepBusy`
    (an OSError) when another process is running a sweep in ``folder``, and
    :class:`SweepInterrupted` on Ctrl-C or SIGTERM: queued cases are cancelled, running workers
    terminated, every finished record kept and ``results.csv`` written with the unfinished cases
    as ``pending`` rows; running it again resumes.
    """
    t0 = time.perf_counter()
    if animate_frames is not None and (isinstance(animate_frames, bool) or not isinstance(animate_frames, int)
                                       or animate_frames < 1):
        raise ValueError(f"animate_frames must be a positive integer, got {animate_frames!r}")
    cases = expand(spec, max_cases=max_cases)
    workers = workers or os.cpu_count() or 1
    folder = Path(folder)
    animate = None if animate_frames is None else (str((folder / "animations").absolute()), animate_frames)
    ids = [case_id(c) for c in cases]
    done: dict[str, dict] = {}
    prepared = False
    with stop_on_signals(), _folder_lock(folder):
        try:
            if scheduler is None and workers > 1:
                start_server()  # the pool's fork server: its imports overlap this process's set-up
            _prepare_folder(folder, cases, ids)
            prepared = True
            done = read_records(folder, cases, ids)
            skipped = len(done)
            todo = [c for c, i in zip(cases, ids) if i not in done]
            log.info("%d cases, %d already done, %d to run", len(cases), len(done), len(todo))
            if todo:
                models = _base_models(folder, todo, workers=workers)
                # the first case of each wing with several cases runs here: it samples the mode shapes
                # at the blade and panel points once, and the workers receive those samples with the
                # model (identical results whichever process or cluster runs a case); a wing with one
                # case (a morphology sweep) goes to the workers whole, or its flights would all run here
                first, count = {}, {}
                for c in todo:
                    key = _structural_key(c)
                    first.setdefault(key, c)
                    count[key] = count.get(key, 0) + 1
                first = {k: c for k, c in first.items() if count[k] > 1}
                if animate is not None:
                    Path(animate[0]).mkdir(exist_ok=True)
                for key, c in first.items():
                    done.update({r["id"]: r for r in run_chunk(models[key], [c], str(folder), animate=animate)})
                todo = [c for c in todo if case_id(c) not in done]
            if todo:
                if scheduler is not None:
                    new = _run_dask(models, todo, folder, scheduler, progress, animate)
                else:
                    new = _run_local(models, todo, folder, workers, progress, animate)
                done.update({r["id"]: r for r in new})
            table = write_table(folder, [done[i] for i in ids])
        except KeyboardInterrupt as exc:
            raise _interrupted(exc, folder, cases, ids, done, prepared) from None
    failed = sum(1 for i in ids if done[i]["status"] == "failed")
    return SweepSummary(len(cases), len(cases) - failed, failed, skipped,
                        time.perf_counter() - t0, str(table), str(folder))


def _interrupted(exc: KeyboardInterrupt, folder: Path, cases: list[dict], ids: list[str], done: dict,
                 prepared: bool) -> SweepInterrupted:
    """Keep what is done (the records workers wrote since their chunk began are on disk, not in
    ``done``), write the table with the rest pending, and say how to go on."""
    if isinstance(exc, SweepInterrupted):
        return exc
    n_done = 0
    if prepared:
        done = {**done, **read_records(folder, cases, ids, skip=done)}
        n_done = len(done)
        write_table(folder, [done.get(i) or pending_record(c, i) for c, i in zip(cases, ids)])
    where = f"{folder / 'results.csv'} has them" if prepared else "nothing written yet"
    return SweepInterrupted(f"sweep {describe(exc)}: {n_done} of {len(cases)} cases done ({where}); "
                            "run the same command again to resume", n_done, len(cases), str(folder), signal_of(exc))
