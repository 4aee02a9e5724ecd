"""Stopping on Ctrl-C (SIGINT) and SIGTERM: promptly, with clean-up, with one line and exit status 128 + N.

Python raises KeyboardInterrupt for SIGINT, but only between bytecodes of the main thread, and
SIGTERM kills the process outright by default (no ``finally`` runs, so a half-written output
folder stays behind). Two pieces make every long run stoppable:

* :func:`stop_on_signals`: while it is active, the first SIGINT raises KeyboardInterrupt and the
  first SIGTERM raises :class:`Terminated` (a KeyboardInterrupt), in the main thread, so that
  ``finally`` blocks and context managers clean up; later signals are ignored so that the clean-up
  itself is not broken by a second Ctrl-C. A SIGINT that is ignored (``nohup``), or taken over by the
  application, is left alone.
* :func:`call_stoppable`: compiled loops (numba) hold the thread they run on until they return, and
  Python runs its signal handlers only between bytecodes, so a signal would wait for the whole
  flight. The loop releases the GIL and polls a one-element ``abort`` array once per step; a
  watcher thread, woken by the byte Python's C-level handler writes to the wakeup descriptor the
  moment a signal arrives, sets ``abort``; the loop returns within one step and the handler raises.

The CLI (:func:`rom.cli.main`) maps the exception to its exit status with :func:`exit_status`:
130 for SIGINT, 143 for SIGTERM, as a shell reports a process killed by them.
"""

from __future__ import annotations

import contextlib
import os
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


class _Watcher:
    """A daemon thread that reads the signal numbers Python's C-level handler writes to the wakeup
    file descriptor (:func:`signal.set_wakeup_fd`), at the moment a signal arrives, whatever the main
    thread is doing, and sets the running loop's ``abort`` flag for SIGINT and SIGTERM. It runs
    while the main thread is inside compiled code that released the GIL."""

    def __init__(self):
        self.read_fd, self.write_fd = os.pipe()
        os.set_blocking(self.write_fd, False)  # set_wakeup_fd needs a non-blocking descriptor
        self.abort = None  #: the running loop's flag, or None between loops
        self.signum = 0  #: the signal that set it
        threading.Thread(target=self._run, name="flapwing-signal-watcher", daemon=True).start()

    def _run(self) -> None:
        while True:
            for signum in os.read(self.read_fd, 64):
                abort = self.abort
                if signum in (signal.SIGINT, signal.SIGTERM) and abort is not None:
                    self.signum = signum
                    abort[0] = 1

    def arm(self) -> int | None:
        """Make this process's wakeup descriptor ours; the previous one, to restore, unless there was none."""
        old = signal.set_wakeup_fd(self.write_fd, warn_on_full_buffer=False)
        return None if old in (-1, self.write_fd) else old


_WATCHER: list[_Watcher] = []


def _forget_watcher() -> None:
    """In a forked child (a fork server's worker): the watcher thread did not come along; its own
    is started when the child first needs one."""
    if _WATCHER:
        old = _WATCHER.pop()
        try:
            signal.set_wakeup_fd(-1)
        except ValueError:  # forked from another thread than the main one
            return
        for fd in (old.read_fd, old.write_fd):
            os.close(fd)


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_watcher)


def call_stoppable(func, args: tuple, abort):
    """``func(*args)`` for a compiled loop (``nogil=True``) that returns soon after ``abort[0]`` is set
    to 1; ``abort``: a one-element integer array among ``args``.

    In the main thread of a POSIX process the loop runs here while :class:`_Watcher` sets ``abort``
    when SIGINT or SIGTERM arrives (Python's handler for it then raises as the loop returns: a
    KeyboardInterrupt, or :class:`Terminated` under :func:`stop_on_signals`). A signal with no Python
    handler (an ignored SIGINT, a default SIGTERM) does not reach the watcher and keeps its meaning.
    Elsewhere ``func`` runs as it is (no signals arrive in other threads). The loop keeps this
    thread's numba settings (its thread count); the cost is two system calls per call."""
    if os.name != "posix" or threading.current_thread() is not threading.main_thread():
        return func(*args)
    if not _WATCHER:
        _WATCHER.append(_Watcher())
    watcher = _WATCHER[0]
    previous = watcher.arm()
    watcher.abort = abort
    try:
        result = func(*args)
    finally:
        watcher.abort = None
        if previous is not None:  # another user's descriptor (asyncio's): theirs again
            signal.set_wakeup_fd(previous)
    if abort[0]:  # aborted, and Python's handler raised nothing (it ignored a repeated signal)
        raise Terminated() if watcher.signum == signal.SIGTERM else KeyboardInterrupt("SIGINT")
    return result
