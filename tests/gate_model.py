"""A test model whose flights wait at a gate: events, not sleeps, for the tests of interrupted sweeps.

``gate`` flies as vacuum (the same compiled kernel), but its ``prepare`` first announces the flight
by a ticket file ``GATE/<pid>-<n>.started`` and then waits until the test releases it
(``GATE/<pid>-<n>.go``) or opens the gate for every flight (``GATE/open``). ``GATE`` is the folder
in the environment variable ``FLAPWING_TEST_GATE``. A test so knows exactly how many cases are
finished and which processes are inside a case when it interrupts, kills or starts a second
sweep. Sweep subprocesses find the model through the ``flapwing.models`` entry point of a
distribution the test writes on PYTHONPATH (:func:`plugin_environment`), in every process of the
sweep (the fork server imports the registry, so its workers have the model too).
"""

from __future__ import annotations

import itertools
import os
import time
from dataclasses import dataclass
from pathlib import Path

from flapwing.rom import vacuum
from flapwing.rom.aero import AeroModel, no_stage_load, no_step_load

_TICKETS = itertools.count()
POLL = 0.005  #: how often a waiting flight looks at the gate [s] (it waits for an event, any time)


@dataclass(frozen=True)
class Gate:
    """The gate model's parameters: none."""


def _gate() -> Path:
    folder = os.environ.get("FLAPWING_TEST_GATE")
    if not folder:
        raise ValueError("the gate model needs FLAPWING_TEST_GATE, the gate folder")
    return Path(folder)


def prepare(model, params: Gate, setup):
    gate = _gate()
    ticket = f"{os.getpid()}-{next(_TICKETS)}"
    (gate / f"{ticket}.started").touch()
    while not ((gate / f"{ticket}.go").exists() or (gate / "open").exists()):
        time.sleep(POLL)
    return vacuum.prepare(model, vacuum.Vacuum(), setup)


MODEL = AeroModel("gate", Gate, 100, vacuum.VacuumKernel, prepare, no_step_load, no_stage_load,
                  lambda config: Gate(), "vacuum that waits at a gate (tests only)")


def wait_for(condition, timeout: float, what: str, period: float = 0.01):
    """The first true value of ``condition()``, polled; AssertionError after ``timeout`` seconds (a
    guard against a hang: the events waited for happen in far less)."""
    deadline = time.monotonic() + timeout
    while not (value := condition()):
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(period)
    return value


def default_sigint() -> None:
    """``preexec_fn`` of a subprocess that a test interrupts: SIGINT at its default action in the child,
    whatever this process inherited (a test run started as a background job of a non-interactive
    shell inherits SIGINT ignored, and a child that ignores it, by design, cannot be interrupted)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_DFL)


class GateControl:
    """The test's side of the gate folder."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def started(self) -> list[str]:
        """Tickets of the flights that reached the gate, in no particular order."""
        return sorted(p.name.removesuffix(".started") for p in self.folder.glob("*.started"))

    def waiting(self) -> list[str]:
        """Tickets at the gate and not released."""
        return [t for t in self.started() if not (self.folder / f"{t}.go").exists()]

    def wait_waiting(self, n: int, timeout: float = 120.0) -> list[str]:
        """Until ``n`` flights wait at the gate; their tickets."""
        return wait_for(lambda: len(w := self.waiting()) >= n and w, timeout, f"{n} flights at the gate {self.folder}")

    @staticmethod
    def pid(ticket: str) -> int:
        """The process a ticket's flight runs in."""
        return int(ticket.split("-")[0])

    def release(self, ticket: str) -> None:
        (self.folder / f"{ticket}.go").touch()

    def open(self) -> None:
        (self.folder / "open").touch()


def plugin_environment(root: Path, gate: Path) -> dict:
    """os.environ for a subprocess that has the gate model: a distribution's metadata with the
    entry point under ``root`` (created), and ``root`` and this folder on PYTHONPATH."""
    info = Path(root) / "flapwing_test_gate-0.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: flapwing-test-gate\nVersion: 0\n")
    (info / "entry_points.txt").write_text("[flapwing.models]\ngate = gate_model:MODEL\n")
    paths = [str(root), str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in paths if p), "FLAPWING_TEST_GATE": str(gate)}
