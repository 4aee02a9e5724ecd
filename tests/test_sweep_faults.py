"""Sweeps under faults: Ctrl-C and SIGTERM, a killed sweep's processes, two sweeps on one folder,
repeated cases, damaged records and modal caches, grids too big to build.

The interrupted, killed and locked sweeps fly the gate model (tests/gate_model.py): each case waits
at a gate until the test releases it, so the test knows which cases are finished and which
processes are inside one when it acts. Nothing here depends on how fast the machine is."""

import csv
import hashlib
import json
import logging
import math
import os
import signal
import subprocess
import sys
import threading
import tracemalloc
from pathlib import Path

import pytest
from gate_model import default_sigint, wait_for

from flapwing import modal
from flapwing.rom.cli import main
from flapwing.rom.sweep import MAX_CASES, SweepBusy, SweepInterrupted, case_id, expand, read_record, run_sweep
from flapwing.rom.sweep.cases import _structural_key, modal_model_for
from flapwing.rom.sweep.store import _prepare_folder

LINUX_PROC = Path("/proc/self/stat").exists()
needs_proc = pytest.mark.skipif(not LINUX_PROC, reason="tracks processes through /proc")

FAST = {"steps_per_wingbeat": 200, "wingbeats": 3, "retain": 1}
GATED = {**FAST, "model": "gate"}  #: cases that wait at the test's gate (tests/gate_model.py)


def gated_spec(n: int) -> dict:
    return {"base": GATED, "grid": {"f1_hz": [30.0 + 2 * i for i in range(n)]}}


def fast_spec(n: int) -> dict:
    return {"base": FAST, "grid": {"f1_hz": [30.0 + 2 * i for i in range(n)]}}


@pytest.fixture(scope="module")
def wing():
    """The default wing's one-mode model, solved once: the sweeps below start with it in their cache."""
    return modal_model_for(expand({"base": FAST, "cases": [{}]})[0], 1)


def seeded(folder: Path, spec: dict, wing) -> Path:
    """``folder`` made a sweep folder of ``spec`` with its wing's modal model cached (no FE solve)."""
    cases = expand(spec)
    _prepare_folder(folder, cases)
    wing.save(folder / "modal" / f"{_structural_key(cases[0])}_1.npz")
    return folder


def rows(path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def records(folder: Path) -> dict[str, dict]:
    """The valid records in a sweep folder, by id."""
    out = {}
    for p in (folder / "cases").glob("*.json"):
        r = read_record(p, p.name.removesuffix(".json"))
        if r is not None:
            out[r["id"]] = r
    return out


def processes() -> dict[int, tuple[int, str, str]]:
    """pid -> (parent pid, state, start time) of every process, from /proc."""
    out = {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            out[int(d)] = (int(fields[1]), fields[0], fields[19])
    return out


def descendants(root: int, table: dict) -> dict[int, str]:
    """The descendants of ``root`` in a process table: pid -> start time (its identity)."""
    found: dict[int, str] = {}
    frontier = {root}
    while frontier:
        frontier = {p for p, (parent, _, _) in table.items() if parent in frontier and p not in found}
        found.update({p: table[p][2] for p in frontier})
    return found


def alive(tracked: dict[int, str]) -> list[int]:
    """The tracked processes still running (a zombie, or a new process with a recycled pid, is not)."""
    table = processes()
    return [p for p, start in tracked.items() if p in table and table[p][2] == start and table[p][1] not in "ZX"]


class Sweep:
    """A `flapwing sweep SPEC -o FOLDER --json` subprocess whose descendants are tracked."""

    def __init__(self, spec: dict, folder: Path, workers: int, new_session: bool = False, env: dict | None = None):
        spec_file = folder.parent / f"{folder.name}.json"
        spec_file.write_text(json.dumps(spec))
        self.folder = folder
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "flapwing.rom.cli", "sweep", str(spec_file), "-o", str(folder),
             "--workers", str(workers), "--json"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=new_session, env=env,
            preexec_fn=default_sigint)
        self.tracked: dict[int, str] = {}

    def track(self) -> int:
        if LINUX_PROC:
            self.tracked.update(descendants(self.proc.pid, processes()))
        return len(records(self.folder))

    def wait_for_records(self, n: int, timeout: float = 120.0) -> None:
        """Until ``n`` records are written (and the processes seen meanwhile tracked)."""
        wait_for(lambda: self.track() >= n, timeout, f"{n} records in {self.folder}")

    def start_workers(self, gate, workers: int) -> list[str]:
        """Release the first case (it runs in the sweep's own process), wait for its record, then
        for ``workers`` pool workers each waiting at the gate inside a case: 1 case done, the
        others held. Returns the workers' tickets."""
        first = gate.wait_waiting(1)
        assert len(first) == 1 and gate.pid(first[0]) == self.proc.pid, first
        gate.release(first[0])
        self.wait_for_records(1)
        held = wait_for(lambda: len(w := gate.waiting()) >= workers and w, 120, f"{workers} workers at the gate")
        self.track()
        assert len(held) == workers and self.proc.pid not in map(gate.pid, held), held
        return held

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        """Whatever happened, leave no process of this sweep behind (those still alive are killed)."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()
        for p in alive(self.tracked) if LINUX_PROC else ():
            os.kill(p, signal.SIGKILL)

    def communicate(self, timeout: float = 60.0) -> tuple[str, str]:
        try:
            return self.proc.communicate(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()


# ------------------------------------------------------------------------------------ interrupts

@needs_proc
@pytest.mark.parametrize("sig, group", [(signal.SIGINT, True), (signal.SIGINT, False), (signal.SIGTERM, False),
                                        (signal.SIGTERM, True)],
                         ids=["ctrl-c-to-group", "sigint-to-main", "sigterm-to-main", "sigterm-to-group"])
def test_an_interrupted_sweep_stops_at_once_and_keeps_what_is_done(tmp_path, wing, gate, sig, group):
    """Ctrl-C (to the whole process group, or to the sweep's process only) or SIGTERM, while two
    workers are inside a case that would never end: the sweep stops, no worker is left, nothing more
    is computed, the finished case is kept and in results.csv (the others `pending`), one line on
    stderr, exit status 130 (SIGINT) or 143 (SIGTERM); again resumes. (A sweep that did not stop
    its workers would hang here: they wait at the gate for ever.)"""
    spec = gated_spec(10)
    folder = seeded(tmp_path / "out", spec, wing)
    with Sweep(spec, folder, workers=2, new_session=group, env=gate.env) as sweep:
        held = sweep.start_workers(gate, 2)
        if group:
            os.killpg(sweep.proc.pid, sig)
        else:
            os.kill(sweep.proc.pid, sig)
        out, err = sweep.communicate(timeout=120)
        assert sweep.proc.returncode == 128 + sig, err
        wait_for(lambda: not alive(sweep.tracked), 120, "the sweep's workers, fork server and resource tracker to exit")
    assert set(map(gate.pid, held)) <= set(sweep.tracked)  # the workers were among the processes that exited
    done = records(folder)  # every process of the sweep has exited: this is final
    assert len(done) == 1
    how = "stopped by SIGTERM" if sig == signal.SIGTERM else "interrupted"
    line = (f"flapwing: sweep {how}: 1 of 10 cases done ({folder / 'results.csv'} has them); "
            "run the same command again to resume")
    assert err.splitlines() == [line] and out == ""
    table = rows(folder / "results.csv")
    ids = [case_id(c) for c in expand(spec)]
    assert [r["case_id"] for r in table] == ids  # one row per case, in order
    assert {r["case_id"] for r in table if r["status"] == "ok"} == set(done)
    assert all(r["status"] == "pending" and r["mean_lift_n"] == "" for r in table if r["case_id"] not in done)
    if group and sig == signal.SIGINT:  # the same sweep again finishes what is missing, and only that
        stamps = {i: (folder / "cases" / f"{i}.json").stat().st_mtime_ns for i in done}
        gate.open()
        s = run_sweep(spec, folder, workers=1, progress=False)
        assert (s.cases, s.completed, s.skipped) == (10, 10, 1)
        assert {i: (folder / "cases" / f"{i}.json").stat().st_mtime_ns for i in done} == stamps
        assert [r["status"] for r in rows(s.results)] == ["ok"] * 10


@needs_proc
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_a_sweep_interrupted_while_it_starts_says_one_line(tmp_path, sig):
    """The signal to the whole process group while the fork server is still importing (it is
    started with SIGINT ignored): one line, no traceback of any process, exit 130 or 143."""
    spec = fast_spec(4)
    folder = tmp_path / "out"
    with Sweep(spec, folder, workers=2, new_session=True) as sweep:
        def fork_server():
            sweep.track()
            return [p for p in sweep.tracked if b"forkserver" in _cmdline(p)]

        wait_for(fork_server, 120, "the fork server to start")
        os.killpg(sweep.proc.pid, sig)
        out, err = sweep.communicate(timeout=120)
        wait_for(lambda: not alive(sweep.tracked), 120, "the sweep's processes to exit")
    assert sweep.proc.returncode == 128 + sig, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err and out == "", err
    how = "stopped by SIGTERM" if sig == signal.SIGTERM else "interrupted"
    assert err.startswith(f"flapwing: sweep {how}: 0 of 4 cases done"), err


def _cmdline(pid: int) -> bytes:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read()
    except OSError:
        return b""


def test_sigterm_in_process_raises_sweep_interrupted_and_restores_the_handler(tmp_path, wing, gate):
    """The API: SweepInterrupted (a KeyboardInterrupt) after the table is written; the previous SIGTERM
    handler is back afterwards; the folder is unlocked and resumes."""
    late = []

    def mine(*_):  # the handler to restore, and a safety net should the signal come late
        late.append(1)

    previous = signal.signal(signal.SIGTERM, mine)
    spec = gated_spec(30)
    folder = seeded(tmp_path / "out", spec, wing)
    sent = threading.Event()

    def release_two_then_terminate():  # the third case is at the gate when SIGTERM comes
        for _ in range(2):
            gate.release(gate.wait_waiting(1)[0])
        wait_for(lambda: len(list((folder / "cases").glob("*.json"))) >= 2 and gate.waiting(), 120,
                 "2 records and the third case at the gate")
        sent.set()
        os.kill(os.getpid(), signal.SIGTERM)

    killer = threading.Thread(target=release_two_then_terminate, daemon=True)
    killer.start()
    try:
        with pytest.raises(SweepInterrupted) as info:
            run_sweep(spec, folder, workers=1, progress=False)
        killer.join(120)
        handler_after = signal.getsignal(signal.SIGTERM)
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert sent.is_set() and not late
    assert isinstance(info.value, KeyboardInterrupt) and handler_after is mine
    assert info.value.signum == signal.SIGTERM
    done = records(folder)
    assert len(done) == 2
    assert str(info.value).startswith("sweep stopped by SIGTERM: 2 of 30 cases done")
    assert (info.value.done, info.value.cases) == (2, 30)
    statuses = [r["status"] for r in rows(folder / "results.csv")]
    assert statuses.count("ok") == 2 and statuses.count("pending") == 28
    with pytest.raises(ValueError, match="holds a different sweep"):  # unlocked: it gets as far as the manifest
        run_sweep(gated_spec(2), folder, workers=1, progress=False)


# ------------------------------------------------------------------------------------ killed sweeps

@needs_proc
def test_a_killed_sweep_leaves_no_process_and_resumes_every_case_once(tmp_path, wing, gate):
    """SIGKILL the sweep's process while two workers are inside a case: the workers notice and exit,
    then the fork server and the resource tracker, which cleans up without a warning; nothing more is
    written; the same sweep again completes every case exactly once."""
    spec = gated_spec(10)
    folder = seeded(tmp_path / "out", spec, wing)
    with Sweep(spec, folder, workers=2, env=gate.env) as sweep:
        sweep.start_workers(gate, 2)
        os.kill(sweep.proc.pid, signal.SIGKILL)
        out, err = sweep.communicate(timeout=120)  # stderr closes once the last process holding it is gone
        wait_for(lambda: not alive(sweep.tracked), 120, f"the killed sweep's processes {sorted(sweep.tracked)} to exit")
    assert sweep.proc.returncode == -signal.SIGKILL
    assert out == "" and err == "", err  # nothing from the workers or the tracker ("leaked semaphore")
    kept = records(folder)
    assert len(kept) == 1
    gate.open()
    s = run_sweep(spec, folder, workers=1, progress=False)
    assert (s.cases, s.completed, s.skipped) == (10, 10, 1)
    ids = [r["case_id"] for r in rows(s.results)]
    assert ids == [case_id(c) for c in expand(spec)] and len(set(ids)) == 10
    assert {p.name for p in (folder / "cases").glob("*.json")} == {f"{i}.json" for i in ids}


# ------------------------------------------------------------------------------------ the lock

def test_a_second_sweep_on_a_running_folder_is_refused(tmp_path, capsys, wing, gate):
    spec = gated_spec(30)
    folder = seeded(tmp_path / "out", spec, wing)
    with Sweep(spec, folder, workers=1, env=gate.env) as sweep:
        gate.wait_waiting(1)  # the running sweep holds the lock while its first case waits
        reason = f"another sweep is running in {folder} (pid {sweep.proc.pid})"
        with pytest.raises(SweepBusy, match=reason.replace("(", r"\(").replace(")", r"\)")):
            run_sweep(spec, folder, workers=1, progress=False)
        spec_file = tmp_path / "out.json"
        assert main(["sweep", str(spec_file), "-o", str(folder), "--workers", "1", "--json"]) == 2
        assert capsys.readouterr().err.strip() == f"flapwing: error: {reason}"
        assert sweep.proc.poll() is None  # the running sweep goes on
    # (killed on leaving the block)
    # the kernel freed the lock of the killed process: the next sweep gets as far as the manifest
    with pytest.raises(ValueError, match="holds a different sweep"):
        run_sweep(gated_spec(2), folder, workers=1, progress=False)


def test_two_sweeps_started_together_on_a_fresh_folder_one_runs(tmp_path):
    spec, folder = fast_spec(12), tmp_path / "out"
    with Sweep(spec, folder, workers=1) as a, Sweep(spec, folder, workers=1) as b:
        (out_a, err_a), (out_b, err_b) = a.communicate(timeout=300), b.communicate(timeout=300)
    codes = sorted([a.proc.returncode, b.proc.returncode])
    assert codes == [0, 2], (err_a, err_b)
    winner, (out, _), (_, err) = (a, (out_a, err_a), (out_b, err_b)) if a.proc.returncode == 0 else \
        (b, (out_b, err_b), (out_a, err_a))
    assert err.strip() == f"flapwing: error: another sweep is running in {folder} (pid {winner.proc.pid})"
    summary = json.loads(out)
    assert (summary["cases"], summary["completed"], summary["skipped"]) == (12, 12, 0)
    assert len(rows(folder / "results.csv")) == 12


# ------------------------------------------------------------------------------------ repeated cases

def test_repeated_cases_run_once(tmp_path, caplog):
    spec = {"base": FAST, "grid": {"f1_hz": [40.0, 50.0, 40.0], "mass_mg": [40.0]},
            "cases": [{"f1_hz": 50, "mass_mg": 40}]}
    with caplog.at_level(logging.WARNING, logger="flapwing.rom.sweep"):
        cases = expand(spec)
    assert [c["f1_hz"] for c in cases] == [40.0, 50.0]  # the first of each kept, in order
    assert "2 repeated case(s) dropped" in caplog.text
    s = run_sweep(spec, tmp_path / "s", workers=1, progress=False)
    ids = [r["case_id"] for r in rows(s.results)]
    assert s.cases == 2 and len(ids) == len(set(ids)) == 2
    assert len(list((tmp_path / "s" / "cases").glob("*.json"))) == 2


def test_a_folder_written_with_repeated_cases_still_resumes(tmp_path):
    """Before repeats were dropped, the manifest listed them: that folder is the same sweep."""
    spec = {"base": FAST, "grid": {"f1_hz": [40.0, 40.0, 50.0]}}
    folder = tmp_path / "s"
    run_sweep(spec, folder, workers=1, progress=False)
    manifest = json.loads((folder / "sweep.json").read_text())
    old_inputs = [manifest["inputs"][0], *manifest["inputs"]]  # as 0.1 wrote it: 40 Hz twice
    old_ids = "".join(case_id(c) for c in old_inputs)
    manifest.update(cases=3, inputs=old_inputs, ids_sha1=hashlib.sha1(old_ids.encode()).hexdigest())
    (folder / "sweep.json").write_text(json.dumps(manifest))
    s = run_sweep(spec, folder, workers=1, progress=False)
    assert (s.cases, s.skipped) == (2, 2)


# ------------------------------------------------------------------------------------ damaged files

def test_invalid_records_are_recomputed(tmp_path, caplog):
    spec = {"base": FAST, "grid": {"f1_hz": [40.0, 45.0, 50.0, 55.0, 60.0, 65.0]}}
    folder = tmp_path / "s"
    first = run_sweep(spec, folder, workers=1, progress=False)
    original = {r["case_id"]: r for r in rows(first.results)}
    ids = list(original)
    paths = [folder / "cases" / f"{i}.json" for i in ids]
    edits = {
        0: lambda r: r.update(mean_lift_n=math.nan),  # json writes NaN, and reads it back
        1: lambda r: r["inputs"].update(f1_hz=99.0),  # the inputs of another case under this id
        2: lambda r: r.update(status="done"),
        3: lambda r: r.update(tip_te_peak_deflection_m=math.inf),
        4: lambda r: r.update(id=ids[5], inputs=json.loads(paths[5].read_text())["inputs"]),  # another case's record
    }
    for k, edit in edits.items():
        r = json.loads(paths[k].read_text())
        edit(r)
        paths[k].write_text(json.dumps(r))
    untouched = paths[5].stat().st_mtime_ns
    with caplog.at_level(logging.WARNING, logger="flapwing.rom.sweep"):
        again = run_sweep(spec, folder, workers=1, progress=False)
    assert (again.skipped, again.completed) == (1, 6)
    for k in edits:
        assert paths[k].name in caplog.text, f"no warning names {paths[k].name}"
        r = json.loads(paths[k].read_text())
        assert r["id"] == ids[k] and case_id(r["inputs"]) == ids[k] and r["status"] == "ok"
        assert r["mean_lift_n"] == pytest.approx(float(original[ids[k]]["mean_lift_n"]), rel=1e-12)
    assert paths[5].stat().st_mtime_ns == untouched
    assert [r["status"] for r in rows(again.results)] == ["ok"] * 6


@pytest.mark.parametrize("damage", ["truncated", "garbage", "wrong-wing"])
def test_a_damaged_modal_cache_is_rebuilt(tmp_path, caplog, damage):
    spec = {"base": FAST, "grid": {"f1_hz": [40.0, 50.0]}}
    folder = tmp_path / "s"
    first = run_sweep(spec, folder, workers=1, progress=False)
    (cache,) = (folder / "modal").glob("*.npz")
    good = cache.read_bytes()
    if damage == "truncated":
        cache.write_bytes(good[: len(good) // 2])
    elif damage == "garbage":
        cache.write_bytes(b"\0" * 100)
    else:  # a valid model file of another material, under this wing's key
        other = modal.load(cache)
        other.scaled(1.0, 2.0).save(tmp_path / "other.npz")
        m = modal.load(tmp_path / "other.npz")
        assert m.material.youngs_modulus != other.material.youngs_modulus
        cache.write_bytes((tmp_path / "other.npz").read_bytes())
    next((folder / "cases").glob("*.json")).unlink()
    with caplog.at_level(logging.WARNING, logger="flapwing.rom.sweep"):
        again = run_sweep(spec, folder, workers=1, progress=False)
    assert again.completed == 2 and again.skipped == 1
    assert cache.name in caplog.text and "solving it again" in caplog.text
    (tmp_path / "good.npz").write_bytes(good)
    assert list(modal.load(cache).frequencies_hz) == list(modal.load(tmp_path / "good.npz").frequencies_hz)
    assert [r["mean_lift_n"] for r in rows(again.results)] == [r["mean_lift_n"] for r in rows(first.results)]


# ------------------------------------------------------------------------------------ huge grids

HUGE = [
    ({"grid": {"f1_hz": list(range(1, 3801)), "mass_mg": list(range(1, 3801))}}, "14,440,000 cases"),
    ({"grid": {"f1_hz": {"start": 30.0, "stop": 100.0, "step": 1e-300}}}, "about 7e+301 cases"),
    ({"grid": {"f1_hz": {"start": -1e300, "stop": 1e300, "step": 1e-300}}}, "more than 1e308 cases"),
    ({"grid": {"f1_hz": {"start": 1.0, "stop": 2.0, "step": 1e-5}, "mass_mg": [40.0, 60.0]},
      "cases": [{"f1_hz": 3.0}]}, "200,003 cases"),
]


@pytest.mark.parametrize("spec, count", HUGE, ids=["1.4e7", "step-1e-300", "overflow", "2e5"])
def test_huge_sweeps_are_refused_before_anything_is_built(tmp_path, spec, count):
    limit = 100_000 if count == "200,003 cases" else MAX_CASES
    tracemalloc.start()
    try:
        with pytest.raises(ValueError) as info:
            run_sweep(spec, tmp_path / "s", workers=1, progress=False, max_cases=limit)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    message = str(info.value)
    assert f"the sweep has {count}, more than the limit of {limit:,}" in message
    assert "--max-cases N" in message and "max_cases" in message and "1 kB" in message
    assert peak < 5e6, f"{peak / 1e6:.0f} MB allocated before refusing"
    assert not (tmp_path / "s").exists()


def test_max_cases_can_be_raised(tmp_path, capsys):
    spec = {"base": FAST, "grid": {"f1_hz": [40.0, 45.0, 50.0]}}
    with pytest.raises(ValueError, match="the sweep has 3 cases, more than the limit of 2"):
        expand(spec, max_cases=2)
    assert len(expand(spec, max_cases=3)) == 3
    with pytest.raises(ValueError, match="max_cases must be a positive integer"):
        expand(spec, max_cases=0)
    spec_file = tmp_path / "s.json"
    spec_file.write_text(json.dumps(spec))
    assert main(["sweep", str(spec_file), "-o", str(tmp_path / "o"), "--workers", "1", "--max-cases", "2"]) == 2
    assert "more than the limit of 2" in capsys.readouterr().err and not (tmp_path / "o").exists()
    assert main(["sweep", str(spec_file), "-o", str(tmp_path / "o"), "--workers", "1", "--max-cases", "3",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["completed"] == 3


def test_unreadable_spec_files_are_one_clear_line(tmp_path):
    from flapwing.rom.sweep import load_spec

    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100000)
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b"[base]\nmesh = '\xe9'\n")
    for path, match in ((deep, "nested too deeply|malformed"), (latin, "not UTF-8")):
        with pytest.raises(ValueError, match=match):
            load_spec(path)
