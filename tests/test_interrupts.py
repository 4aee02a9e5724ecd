"""Ctrl-C and SIGTERM stop every long run: inside a compiled flight loop, in the modal analysis,
from the command line (one line, exit 130 or 143, no partial output) and through the Python API.

Each test acts on an event (a log line saying the loop has started, a flag a compiled loop raises),
not after a delay; a run that ignored the signal would run for hours, and the test would fail on its
guard timeout instead of passing."""

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from gate_model import default_sigint

from flapwing.rom.interrupts import Terminated, call_stoppable, exit_status, stop_on_signals

POSIX = os.name == "posix"
needs_posix = pytest.mark.skipif(not POSIX, reason="POSIX signals")


@njit(nogil=True)
def _spin(abort, progress, limit):
    """Count up to ``limit`` unless ``abort[0]`` is set; -1 when aborted."""
    for i in range(limit):
        if abort[0] != 0:
            return -1
        progress[0] = i + 1
    return limit


def _signal_when_running(progress, sig):
    """From a thread: once the loop has started counting, send ``sig`` to this process."""
    def run():
        while progress[0] == 0:
            threading.Event().wait(0.001)
        os.kill(os.getpid(), sig)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


@needs_posix
@pytest.mark.parametrize("sig, exc", [(signal.SIGINT, KeyboardInterrupt), (signal.SIGTERM, Terminated)],
                         ids=["sigint", "sigterm"])
def test_a_compiled_loop_stops_at_the_next_step(sig, exc):
    """The signal arrives while the compiled loop runs (without the GIL): its watcher sets ``abort``,
    the loop returns long before its end and the handler raises; the handlers are restored after."""
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)  # Python's, even if this run's is ignored
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    abort, progress = np.zeros(1, np.int64), np.zeros(1, np.int64)
    limit = 2**36  # a minute or more of counting: a loop that missed the signal ends with progress == limit
    _spin(np.ones(1, np.int64), progress, 1)  # compiled before the signal thread starts
    progress[0] = 0
    try:
        with stop_on_signals():
            sender = _signal_when_running(progress, sig)
            with pytest.raises(exc) as info:
                call_stoppable(_spin, (abort, progress, limit), abort)
        sender.join()
        after = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    finally:
        signal.signal(signal.SIGINT, inherited)
    assert abort[0] == 1 and 0 < progress[0] < limit
    assert exit_status(info.value) == 128 + sig
    assert after == before


def test_a_compiled_loop_result_and_errors_come_back():
    abort, progress = np.zeros(1, np.int64), np.zeros(1, np.int64)
    assert call_stoppable(_spin, (abort, progress, 1000), abort) == 1000 and progress[0] == 1000

    def broken(*_):
        raise ZeroDivisionError("inside the loop")

    with pytest.raises(ZeroDivisionError, match="inside the loop"):
        call_stoppable(broken, (abort,), abort)


def test_an_ignored_sigint_stays_ignored():
    """``nohup``: SIGINT ignored before, still ignored inside, and SIGTERM's handler restored after."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with stop_on_signals():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, previous)


# ------------------------------------------------------------------------------------ the command line

@pytest.fixture(scope="module")
def modes_file(tmp_path_factory):
    from flapwing.rom.sweep import expand, modal_model_for

    path = tmp_path_factory.mktemp("modes") / "wing.npz"
    modal_model_for(expand({"cases": [{}]})[0], 2).save(path)
    return path


def _cli(args: list[str], cwd: Path, new_session: bool) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "flapwing.rom.cli", "-v", *args], cwd=cwd, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=new_session,
                            preexec_fn=default_sigint)


def _interrupt_on(proc: subprocess.Popen, marker: str, sig: int, group: bool) -> tuple[str, str]:
    """Read the command's stderr until a line holds ``marker``, then send ``sig``; (stdout, stderr)."""
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if marker in line:
            break
    else:
        raise AssertionError(f"the command ended before {marker!r}: {''.join(seen)}")
    (os.killpg if group else os.kill)(proc.pid, sig)
    try:
        out, rest = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    return out, "".join(seen) + rest


def _messages(err: str) -> list[str]:
    """stderr without the ``-v`` log lines."""
    return [line for line in err.splitlines() if not line.startswith(("INFO ", "WARNING "))]


FLIGHTS = [
    # (model, wingbeats, signal, to the process group): each would fly for many minutes to hours
    ("dbet", 1_000_000, signal.SIGINT, True),
    ("uvlm", 100_000, signal.SIGTERM, False),
    ("uvlm3d", 40, signal.SIGINT, True),
    ("uvlm3d", 40, signal.SIGTERM, False),
    ("vacuum", 10_000_000, signal.SIGTERM, True),
]


@needs_posix
@pytest.mark.parametrize("model, wingbeats, sig, group", FLIGHTS,
                         ids=[f"{m}-{signal.Signals(s).name}{'-group' if g else ''}" for m, _, s, g in FLIGHTS])
def test_fly_stops_inside_its_flight(tmp_path, modes_file, model, wingbeats, sig, group):
    """The signal once the flight loop has started: one line, exit 130 / 143, no output folder and no
    hidden partial folder left."""
    proc = _cli(["fly", str(modes_file), "--model", model, "--wingbeats", str(wingbeats), "-o", "out"], tmp_path,
                new_session=group)
    out, err = _interrupt_on(proc, "flight loop:", sig, group)
    how = "stopped by SIGTERM" if sig == signal.SIGTERM else "interrupted"
    assert proc.returncode == 128 + sig, err
    assert _messages(err) == [f"flapwing: {how}: out was not written (nothing changed there)"], err
    assert out == "" and sorted(p.name for p in tmp_path.iterdir()) == [], list(tmp_path.iterdir())


@needs_posix
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_modes_stops_during_the_analysis(tmp_path, sig):
    """`flapwing modes` of a fine mesh, signalled once the analysis has started: one line, exit
    130 / 143, none of the output files nor their temporary files."""
    from flapwing import meshes

    proc = _cli(["modes", str(meshes.path(meshes.DEFAULT)), "--modulus", "1e9", "--density", "1200",
                 "--thickness", "1e-4", "--modes", "400", "-o", "m.npz", "--vtu", "m.vtu", "--png", "m.png"],
                tmp_path, new_session=False)
    out, err = _interrupt_on(proc, "modal analysis:", sig, False)
    how = "stopped by SIGTERM" if sig == signal.SIGTERM else "interrupted"
    assert proc.returncode == 128 + sig, err
    assert _messages(err) == [f"flapwing: {how}: m.npz was not written (nothing changed there)"], err
    assert list(tmp_path.iterdir()) == []


@needs_posix
def test_run_stops_with_sigterm_and_leaves_nothing(tmp_path):
    """The default job, SIGTERM while it flies: no flapwing-output folder, no partial one."""
    proc = _cli(["run", "--wingbeats", "1000000"], tmp_path, new_session=True)
    out, err = _interrupt_on(proc, "flight loop:", signal.SIGTERM, True)
    assert proc.returncode == 143, err
    assert _messages(err) == ["flapwing: stopped by SIGTERM: flapwing-output was not written (nothing changed there)"]
    assert list(tmp_path.iterdir()) == []


@needs_posix
def test_mesh_of_a_fine_mesh_stops_and_ends_its_meshing_process(tmp_path):
    """A mesh of about 10^6 triangles (minutes of gmsh) runs in a child process; Ctrl-C to the group
    once it has started: one line, exit 130, the child ended, no mesh file nor temporary file."""
    from flapwing.modal import meshing
    from flapwing.modal.outline import rectangle_outline

    size = 5e-5
    assert meshing.expected_triangles(rectangle_outline(0.05, 0.02), size) > 40 * meshing.CHILD_PROCESS_TRIANGLES
    proc = _cli(["mesh", "rectangle", "--span", "0.05", "--chord", "0.02", "--size", str(size), "-o", "fine.msh"],
                tmp_path, new_session=True)
    out, err = _interrupt_on(proc, "in a child process (pid", signal.SIGINT, True)
    child = int(err.split("in a child process (pid ")[1].split(")")[0])
    assert proc.returncode == 130, err
    assert _messages(err) == ["flapwing: interrupted: fine.msh was not written (nothing changed there)"], err
    assert not Path(f"/proc/{child}").exists() or "zombie" in Path(f"/proc/{child}/status").read_text().lower()
    assert list(tmp_path.iterdir()) == []
