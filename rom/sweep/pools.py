"""The local process pools: their start method (one fork server per sweep process, started early),
stopping them, and their workers' watch on the sweep's process.

A fork server, not fork: numba's threads in the sweep's process make fork() unsafe. The server
imports :data:`PRELOAD` once (numba, scipy, scikit-fem and the package: about half a second to
a second) and forks every worker of every pool from that state; :func:`start_server` launches it
in the background, so the sweep's own set-up (its wings' modes, their first case) overlaps its
start-up. Where the platform has no fork server the pools spawn (each worker imports alone).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time

#: Modules the fork server imports before forking workers; the last flies one tiny DBET case
#: (:mod:`.warmup`), so workers start with the DBET loop loaded from numba's cache.
PRELOAD = ["flapwing.rom.sweep.executors", "flapwing.rom.flight", "flapwing.rom.uvlm", "flapwing.rom.sweep.warmup"]


def pool_context():
    """The multiprocessing context for a local pool (the fork server, started if it is not yet)."""
    if "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(PRELOAD)
    return ctx


def start_server() -> None:
    """Start the fork server now, in the background (no-op where there is none, or once running):
    the first pool then forks its workers without waiting for the imports.

    SIGINT is blocked in this thread while the server is spawned: the server inherits the blocked
    mask from its first instruction on (its imports run before multiprocessing's own code ignores
    SIGINT there), so a Ctrl-C to the process group during its start-up prints no traceback of it,
    and its workers (which ignore SIGINT: the sweep's process stops them) inherit it too. Here a
    SIGINT that came meanwhile is delivered once the mask is restored: the Ctrl-C is not lost. SIGTERM
    is not blocked: it ends a worker at once. The resource tracker is started first
    (multiprocessing blocks both signals while it spawns it, and the tracker unblocks them)."""
    if "forkserver" not in mp.get_all_start_methods():
        return
    pool_context()
    import signal
    from multiprocessing import forkserver, resource_tracker

    quiet_resource_tracker()
    resource_tracker.ensure_running()
    if not hasattr(signal, "pthread_sigmask"):
        forkserver.ensure_running()
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        forkserver.ensure_running()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


#: The warning filter for the resource tracker's report of semaphores it unlinks at its exit.
TRACKER_FILTER = "ignore:resource_tracker:UserWarning"


def quiet_resource_tracker() -> None:
    """Let the resource tracker clean up without a warning: when a sweep's process is killed outright
    (SIGKILL), the named semaphores of its pools are still registered, and the tracker unlinks them
    once the last worker has exited, which is its job, but it also warns of "leaked semaphore objects"
    on the user's terminal. The tracker is a separate interpreter started with this process's
    ``-W`` options (``sys.warnoptions``): this adds one that silences only messages starting with
    "resource_tracker" (the tracker's own), before the tracker starts."""
    import sys

    if TRACKER_FILTER not in sys.warnoptions:
        sys.warnoptions.append(TRACKER_FILTER)


KILL_WAIT = 60.0  #: the longest wait for a killed worker to be gone [s]


def stop_pool(pool, grace: float = 2.0) -> None:
    """Cancel the queued tasks of a ProcessPoolExecutor and end its processes now (SIGTERM, then
    SIGKILL after ``grace`` seconds): what they finished is on disk, a task cut short is simply not."""
    processes = list((pool._processes or {}).values())  # shutdown() forgets them
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        p.terminate()
    deadline = time.monotonic() + grace
    for p in processes:
        p.join(max(0.0, deadline - time.monotonic()))
        if p.is_alive():
            p.kill()
    for p in processes:  # dead for sure (a process in a system call dies when it returns): what they
        p.join(KILL_WAIT)  # wrote is final once this returns


def start_time(pid: int) -> str | None:
    """The start time of process ``pid`` (Linux ``/proc``; None elsewhere, or when it is gone or a
    zombie): with the pid, an identity that a recycled pid does not share."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()  # after "(comm)", which may hold spaces
    except OSError:
        return None
    return None if fields[0] in "ZX" else fields[19]


def alive(pid: int | None, started: str | None = None) -> bool:
    if pid is None:
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    if started is not None:  # a zombie (killed, not yet reaped) or a new process with its pid
        return start_time(pid) == started
    return True


def watch_parent(pid: int, started: str | None, period: float = 0.25) -> None:
    """In a pool worker: a daemon thread that exits this process as soon as process ``pid`` (started at
    ``started``, :func:`start_time`) has died: the sweep's process, killed outright. A fork server's
    child cannot use the parent-death signal: its parent is the fork server, which outlives the sweep
    while any worker holds its pipe. Nothing is lost: what the worker finished is on disk."""
    import threading

    def watch() -> None:
        while alive(pid, started):
            time.sleep(period)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="flapwing-sweep-watchdog").start()
