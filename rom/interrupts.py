"""Stopping on Ctrl-C (SIGINT) and SIGTERM: promptly, with clean-up, with one line and exit status 128 + N.

Python raises KeyboardInterrupt for SIGINT, but only between bytecodes of the main thread, and
SIGTERM kills the process outright by default (no ``finally`` runs, so a half-written output
folder stays behind). Two pieces make every long run stoppable:

* :func:`stop_on_signals`: while it is active, the first SIGINT raises KeyboardInterrupt and the
  first SIGTERM raises :class:`Terminated` (a KeyboardInterrupt), in the main thread, so that
  ``finally`` blocks and context managers clean up; later signals are ignored so that the clean-up
  itself is not broken by a second Ctrl-C. A SIGINT that is ignored (``nohup``), or taken over by the
  application, is left alone.
* :func:`call_stoppable`: compiled loops (numba) hold the thread they run on until they return, so
  a signal would wait for the whole flight. The loop runs on a worker thread without the GIL and
  polls a one-element ``abort`` array once per step; the main thread waits, receives the signal,
  sets ``abort`` and waits for the loop to return (within one step), then raises.

The CLI (:func:`rom.cli.main`) maps the exception to its exit status with :func:`exit_status`:
130 for SIGINT, 143 for SIGTERM, as a shell reports a process killed by them.
"""

from __future__ import annotations

import contextlib
import signal
import threading


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by SIGTERM under :func:`stop_on_signals`; ``args == ("SIGTERM",)``."""

    def __init__(self, *args):
        super().__init__(*(args or ("SIGTERM",)))


def signal_of(exc: BaseException) -> signal.Signals:
    """The signal an interruption stands for: SIGTERM for :class:`Terminated` (or an interruption whose
    ``signum`` attribute or only argument says SIGTERM), SIGINT otherwise."""
    signum = getattr(exc, "signum", None)
    if isinstance(exc, Terminated) or signum == signal.SIGTERM or exc.args == ("SIGTERM",):
        return signal.SIGTERM
    return signal.SIGINT


def exit_status(exc: BaseException) -> int:
    """128 + the signal number of an interruption (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + int(signal_of(exc))


def describe(exc: BaseException) -> str:
    """'interrupted' (SIGINT) or 'stopped by SIGTERM'."""
    return "stopped by SIGTERM" if signal_of(exc) == signal.SIGTERM else "interrupted"


class _Handler:
    """The handler :func:`stop_on_signals` installs: raises on the first signal, ignores the rest."""

    def __init__(self):
        self.received: list[int] = []

    def __call__(self, signum, frame):
        if self.received:
            return
        self.received.append(signum)
        if signum == signal.SIGTERM:
            raise Terminated()
        raise KeyboardInterrupt("SIGINT")


def _takes_over(sig: int, handler) -> bool:
    if sig == signal.SIGINT:  # Python's own handler only: not an ignored SIGINT, nor the application's
        return handler is signal.default_int_handler
    return handler is not None and handler is not signal.SIG_IGN  # SIGTERM: unless ignored or not Python's


@contextlib.contextmanager
def stop_on_signals():
    """While the block runs: the first SIGINT raises KeyboardInterrupt, the first SIGTERM raises
    :class:`Terminated`, later ones are ignored; the previous handlers come back afterwards. Nested
    uses share the outer one's handler (one first signal per run). Signal handlers belong to the
    main thread: elsewhere nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    handler = _Handler()
    for sig in (signal.SIGINT, signal.SIGTERM):
        old = signal.getsignal(sig)
        if isinstance(old, _Handler):
            continue  # an outer block's: it stays
        if _takes_over(sig, old):
            previous[sig] = old
            signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def call_stoppable(func, args: tuple, abort):
    """``func(*args)`` for a compiled loop (``nogil=True``) that returns soon after ``abort[0]`` is set
    to 1; ``abort``: a one-element integer array among ``args``.

    In the main thread the loop runs on a worker thread (with this thread's numba thread count) and
    this thread waits for it: an interruption (KeyboardInterrupt, :class:`Terminated`) sets
    ``abort``, waits for the loop to return and is raised again; an exception of the loop is raised
    here. Elsewhere (no signals arrive there) ``func`` runs in the calling thread."""
    if threading.current_thread() is not threading.main_thread():
        return func(*args)
    import numba

    threads = numba.get_num_threads()
    outcome: dict = {}

    def run():
        numba.set_num_threads(threads)  # numba's thread count is per thread
        try:
            outcome["value"] = func(*args)
        except BaseException as exc:  # handed to the waiting thread
            outcome["error"] = exc

    worker = threading.Thread(target=run, name="flapwing-loop", daemon=True)
    worker.start()
    try:
        worker.join()
    except BaseException:
        abort[0] = 1
        while worker.is_alive():
            try:
                worker.join()
            except BaseException:  # a second signal while the loop winds down: keep waiting
                pass
        raise
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]
