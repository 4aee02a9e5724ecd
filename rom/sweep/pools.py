"""The local process pools' start method: one fork server per sweep process, started early.

A fork server, not fork: numba's threads in the sweep's process make fork() unsafe. The server
imports :data:`PRELOAD` once (numba, scipy, scikit-fem and the package: about half a second to
a second) and forks every worker of every pool from that state; :func:`start_server` launches it
in the background, so the sweep's own set-up (its wings' modes, their first case) overlaps its
start-up. Where the platform has no fork server the pools spawn (each worker imports alone).
"""

from __future__ import annotations

import multiprocessing as mp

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
    the first pool then forks its workers without waiting for the imports."""
    if "forkserver" not in mp.get_all_start_methods():
        return
    pool_context()
    from multiprocessing import forkserver

    forkserver.ensure_running()
