"""Parameter sweeps: the scaling law, agreement with single runs, resume, failures, Dask, bad input."""

import csv
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from gate_model import wait_for

from flapwing import meshes
from flapwing import modal
from flapwing.rom.cli import main
from flapwing.rom.flight import fly
from flapwing.rom.sweep import case_id, expand, flight_inputs, read_record, run_case, run_sweep

SMALL = {"grid": {"f1_hz": [35.0, 50.0, 70.0], "mass_mg": [40.0, 80.0]}}


def table(path) -> dict:
    """results.csv as {column: array} (the csv module handles the quoted error messages)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))

    def column(name):
        values = [r[name] for r in rows]
        try:
            return np.array([float(v) if v != "" else np.nan for v in values])
        except ValueError:
            return np.array(values)

    return {name: column(name) for name in rows[0]}


def rows_but_seconds(path) -> list[list[str]]:
    """results.csv as its rows of text, without the last column (the run time of each case)."""
    with open(path, newline="") as f:
        return [row[:-1] for row in csv.reader(f)]


def assert_same_table(a: list[list[str]], b: list[list[str]], rel: float = 1e-5) -> None:
    """Two results tables (:func:`rows_but_seconds`) equal, numbers to ``rel``: a case redone starts
    from another neighbour's state (warm starts), which moves its outputs within the steady-state
    tolerance (1e-6 relative to the largest q; ``tests/test_sweep_warm.py``), and its count of
    wingbeats, hence the time of its peak deflection (counted from the run's start), by whole ones."""
    assert len(a) == len(b) and a[0] == b[0]
    counted = {a[0].index("wingbeats_run"), a[0].index("peak_deflection_time_s")}
    for ra, rb in zip(a[1:], b[1:]):
        assert len(ra) == len(rb)
        for x, y in (pair for i, pair in enumerate(zip(ra, rb)) if i not in counted):
            try:
                fx, fy = float(x), float(y)
            except ValueError:
                assert x == y
                continue
            assert fx == pytest.approx(fy, rel=rel, abs=1e-300), (ra[0], x, y)


@pytest.fixture(scope="module")
def base():
    return modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)


def test_scaling_law_equals_a_fresh_fe_run(base):
    """f1 x 1.4 and mass x 1.5 by scaling equal the FE model with E x 1.5 x 1.4² and ρ x 1.5."""
    sf, sm = 1.4, 1.5
    scaled = base.scaled(sf, sm)
    fresh = modal.plate_modes(base.mesh, modal.PlateMaterial(7.3e7 * sm * sf**2, 235.5 * sm, 0.17e-3), 2)
    assert scaled.omega == pytest.approx(fresh.omega, rel=1e-9)
    assert scaled.mass == pytest.approx(fresh.mass, rel=1e-12)
    assert scaled.inertia == pytest.approx(fresh.inertia, rel=1e-12)
    scale = np.abs(fresh.a).max()
    assert np.abs(scaled.a - fresh.a).max() < 1e-9 * scale and np.abs(scaled.b - fresh.b).max() < 1e-9 * scale
    pts = np.array([[0.02, 0.05], [0.011, 0.027]])
    assert scaled.evaluate(pts).phi == pytest.approx(fresh.evaluate(pts).phi, rel=1e-9)
    assert scaled.material.youngs_modulus == pytest.approx(fresh.material.youngs_modulus)


UVLM_SMALL = {"model": "uvlm", "blades": 4, "panels": 6, "wake_vortices": 30, "steps_per_wingbeat": 60}
FLY_UVLM_SMALL = ["--model", "uvlm", "--blades", "4", "--panels", "6", "--wake-vortices", "30",
                  "--steps-per-wingbeat", "60"]


@pytest.mark.parametrize("extra, argv", [({}, []), (UVLM_SMALL, FLY_UVLM_SMALL)], ids=["dbet", "uvlm"])
def test_sweep_case_matches_single_fly_runs(base, tmp_path, extra, argv):
    """A sweep row equals `fly` on the scaled model (to round-off), and a fresh FE run with the equivalent
    modulus and density, flown by `flapwing fly`, to 1e-9 relative."""
    case = expand({"cases": [{"f1_hz": 55.0, "mass_mg": 60.0, **extra}]})[0]
    record = run_case(base, case)
    sf, sm = 55.0 / base.frequencies_hz[0], 60e-6 / base.mass
    kin, aero, settings = flight_inputs(case)
    direct = fly(base.scaled(sf, sm), kin, aero, n_modes=2, damping=0.05, settings=settings).summary()
    for key in ("tip_te_peak_deflection_m", "mean_lift_n", "mean_power_w"):
        assert record[key] == pytest.approx(direct[key], rel=1e-12)  # mass factor 60 mg / m: round-off
    fresh = modal.plate_modes(base.mesh, modal.PlateMaterial(7.3e7 * sm * sf**2, 235.5 * sm, 0.17e-3), 2)
    fresh.save(tmp_path / "fresh.npz")
    assert main(["fly", str(tmp_path / "fresh.npz"), "-o", str(tmp_path / "f"), "--no-plots", "--json", *argv]) == 0
    single = json.loads((tmp_path / "f" / "summary.json").read_text())
    for key in ("tip_te_peak_deflection_m", "root_te_peak_deflection_m", "mean_lift_n", "mean_power_w"):
        assert record[key] == pytest.approx(single[key], rel=1e-9)


def test_sweep_table_and_trends(tmp_path):
    s = run_sweep(SMALL, tmp_path / "s", workers=2, progress=False)
    assert (s.cases, s.completed, s.failed, s.skipped) == (6, 6, 0, 0)
    data = table(s.results)
    assert len(data["case_id"]) == 6 and set(data["status"]) == {"ok"}
    for m in (40.0, 80.0):
        tip = data["tip_te_peak_deflection_m"][data["mass_mg"] == m]
        f1 = data["f1_hz"][data["mass_mg"] == m]
        assert np.all(np.diff(tip[np.argsort(f1)]) < 0)  # deflection falls with f1
    power = {m: data["mean_power_w"][data["mass_mg"] == m] for m in (40.0, 80.0)}
    assert np.all(power[80.0] > power[40.0])  # power rises with mass
    assert data["f1_hz_model"] == pytest.approx(data["f1_hz"], rel=1e-12)
    assert data["mass_kg_model"] == pytest.approx(data["mass_mg"] * 1e-6, rel=1e-12)


def test_corrupt_partial_and_missing_records_are_redone(tmp_path):
    folder = tmp_path / "s"
    first = run_sweep(SMALL, folder, workers=1, progress=False)
    first_table = rows_but_seconds(first.results)
    records = sorted((folder / "cases").glob("*.json"))
    before = {p.name: p.read_text() for p in records}
    records[0].write_text(records[0].read_text()[:40])  # partial
    records[1].write_text("garbage")  # corrupt
    records[2].unlink()  # missing
    untouched = {p.name: p.stat().st_mtime_ns for p in records[3:]}
    again = run_sweep(SMALL, folder, workers=1, progress=False)
    assert again.skipped == 3 and again.completed == 6
    assert {p.name: p.stat().st_mtime_ns for p in records[3:]} == untouched  # nothing finished was redone
    for p in records[:3]:  # redone from other neighbours' states: equal within the steady-state tolerance
        assert json.loads(p.read_text())["tip_te_peak_deflection_m"] == pytest.approx(
            json.loads(before[p.name])["tip_te_peak_deflection_m"], rel=1e-5)
    assert again.results == first.results
    assert_same_table(rows_but_seconds(again.results), first_table)


def test_resume_after_a_kill_loses_nothing(tmp_path, gate):
    """Kill a sweep process mid-run (SIGKILL), then run it again in the same folder: the records
    written before the kill are kept as they are and only the missing cases run. The cases fly the
    gate model (tests/gate_model.py): three are let through, the kill comes while the fourth waits."""
    spec = {"base": {"model": "gate", "steps_per_wingbeat": 200, "tolerance": 1e-9},
            "grid": {"f1_hz": list(range(30, 70, 2))}}
    spec_file = tmp_path / "spec.json"
    spec_file.write_text(json.dumps(spec))
    folder = tmp_path / "out"
    cmd = [sys.executable, "-m", "flapwing.rom.cli", "sweep", str(spec_file), "-o", str(folder), "--workers", "1", "--json"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=gate.env)
    try:
        for n in range(3):
            gate.release(gate.wait_waiting(1)[0])
            wait_for(lambda: len(list((folder / "cases").glob("*.json"))) > n, 120, f"record {n + 1}")
        gate.wait_waiting(1)  # the fourth case is inside its flight
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    kept = {p.name: p.stat().st_mtime_ns for p in (folder / "cases").glob("*.json")}
    assert len(kept) == 3
    assert all(read_record(folder / "cases" / n, n.removesuffix(".json")) is not None for n in kept)  # none torn
    # the kill may tear a temporary file (`<id>.<pid>.tmp`, renamed to `<id>.json` once written);
    # leave one torn for sure, of a case not yet done: it must be harmless
    missing = [i for i in map(case_id, expand(spec)) if f"{i}.json" not in kept]
    (folder / "cases" / f"{missing[0]}.{proc.pid}.tmp").write_text('{"format": "flapwing-sweep", "id": "')
    torn = [p.name.split(".")[0] for p in (folder / "cases").glob("*.tmp")]
    gate.open()
    summary = run_sweep(spec, folder, workers=1, progress=False)
    assert summary.cases == 20 and summary.completed == 20 and summary.skipped == len(kept)
    assert {n: (folder / "cases" / n).stat().st_mtime_ns for n in kept} == kept
    assert missing[0] in torn and all(read_record(folder / "cases" / f"{i}.json", i) is not None for i in torn)


def test_a_diverging_case_is_recorded_and_the_rest_finish(tmp_path):
    spec = {"grid": {"f1_hz": [3.0, 40.0, 60.0]}}  # 3 Hz: centrifugal softening at 10 Hz flapping
    s = run_sweep(spec, tmp_path / "s", workers=1, progress=False)
    assert (s.completed, s.failed) == (2, 1)
    data = table(s.results)
    bad = int(np.flatnonzero(data["f1_hz"] == 3.0)[0])
    assert data["status"][bad] == "failed" and "centrifugal softening" in data["error"][bad]


def test_dask_local_cluster_equals_local(tmp_path):
    spec = {"grid": {"f1_hz": [40.0, 55.0], "mass_mg": [40.0, 60.0]}}
    local = run_sweep(spec, tmp_path / "local", workers=1, progress=False)
    dask = run_sweep(spec, tmp_path / "dask", scheduler="local", progress=False, animate_frames=2)
    a, b = table(local.results), table(dask.results)
    assert list(a["case_id"]) == list(b["case_id"]) and list(a["status"]) == list(b["status"])
    # a LocalCluster shares the folder: its workers' animations are there
    assert sorted(p.name for p in (tmp_path / "dask" / "animations").iterdir()) == sorted(b["case_id"])
    assert all(len(list(p.glob("wing_*.vtu"))) == 2 for p in (tmp_path / "dask" / "animations").iterdir())
    assert not (tmp_path / "local" / "animations").exists()
    for key in ("tip_te_peak_deflection_m", "mean_lift_n", "mean_power_w"):
        # the workers get the sampled mode shapes: equal to round-off but for the warm starts, whose
        # predecessors depend on the chunking (within the steady-state tolerance)
        assert b[key] == pytest.approx(a[key], rel=1e-5)


@pytest.mark.parametrize("spec, match", [
    ({"grid": {}}, "no cases"),
    ({"grid": {"f1_hz": []}}, "empty list"),
    ({"grid": {"f1_hz": {"start": 30, "stop": 20, "step": 1}}}, "start <= stop"),
    ({"grid": {"f1_hz": {"from": 30}}}, "exactly 'start', 'stop', 'step'"),
    ({"grid": {"stiffness": [1, 2]}}, r"unknown parameter names in grid: \['stiffness'\]"),
    ({"base": {"mass": 40}}, r"unknown parameter names in base: \['mass'\]"),
    ({"grid": {"f1_hz": [40, -5]}}, r"case 1 \(f1_hz=-5\): f1_hz = -5"),
    ({"grid": {"model": ["dbet", "cfd"]}}, r"model = 'cfd', expected one of 'dbet', 'uvlm'"),
    ({"gird": {"f1_hz": [40]}}, "unknown sweep spec sections"),
    ([1, 2], "must be a mapping"),
    ({"cases": [{"veins": "fruitfly_veined"}]}, "vein 'costa' does not follow mesh edges"),  # the rectangle's
    ({"cases": [{"mesh": "fruitfly_veined", "veins": "none.json"}]}, "veins file not found: 'none.json'"),
    ({"cases": [{"planform": "rectangle", "span": 0.05, "chord": 0.02, "veins": "fruitfly_veined"}]},
     "needs planform = 'mesh'"),
    ({"grid": {"vein_stiffness_scale": [1.0, 0.0]}}, "vein_stiffness_scale = 0.0, expected a positive factor"),
])
def test_bad_sweeps_are_refused_before_any_case_runs(tmp_path, spec, match):
    with pytest.raises(ValueError, match=match):
        run_sweep(spec, tmp_path / "s", workers=1, progress=False)
    assert not (tmp_path / "s").exists()  # refused before the output folder is even made


def test_a_folder_of_another_sweep_is_refused(tmp_path):
    run_sweep({"grid": {"f1_hz": [40.0]}}, tmp_path / "s", workers=1, progress=False)
    with pytest.raises(ValueError, match="holds a different sweep"):
        run_sweep({"grid": {"f1_hz": [41.0]}}, tmp_path / "s", workers=1, progress=False)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="not empty and holds no sweep"):
        run_sweep({"grid": {"f1_hz": [41.0]}}, tmp_path / "other", workers=1, progress=False)


def test_cli_sweep_toml(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('[base]\nmass_mg = 60.0\n\n[grid]\nf1_hz = {start = 40.0, stop = 41.0, step = 0.5}\n')
    assert main(["sweep", str(spec), "-o", str(tmp_path / "o"), "--workers", "1", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["cases"] == 3 and res["completed"] == 3 and res["failed"] == 0 and Path(res["results"]).exists()
    bad = tmp_path / "bad.toml"
    bad.write_text("[grid\nf1_hz = 3")
    assert main(["sweep", str(bad), "-o", str(tmp_path / "b")]) == 2
    assert "malformed sweep spec" in capsys.readouterr().err


def test_case_ids_are_stable():
    """The id of a case is a function of its complete inputs only (defaults filled in, any key order),
    and does not change between versions: a sweep folder written before resumes after."""
    (a,), (b,) = expand({"cases": [{"f1_hz": 40.0}]}), expand({"cases": [{"f1_hz": 40.0, "mass_mg": None}]})
    assert case_id(a) == case_id(b) == case_id(dict(reversed(list(a.items())))) == "8554dee60ed2c2da"
    assert case_id({**a, "f1_hz": 40.1}) != case_id(a)


@pytest.mark.parametrize("workers", [1, 2])
def test_sweep_animates_every_case_it_runs(base, tmp_path, capsys, workers):
    """`flapwing sweep --animate --frames 3`: OUT/animations/<case id>/ holds each case's wing.pvd, its
    3 .vtu and wing.gif, and the wing in them is that case's flight; a resumed sweep animates nothing
    it skips."""
    import meshio

    from flapwing.rom import animation
    from flapwing.rom.sweep import scaled_model

    spec = tmp_path / "s.json"
    spec.write_text(json.dumps({"grid": {"f1_hz": [45.0, 60.0]}}))
    out = tmp_path / "o"
    argv = ["sweep", str(spec), "-o", str(out), "--workers", str(workers), "--json", "--animate", "--frames", "3"]
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["completed"] == 2
    cases = expand(json.loads(spec.read_text()))
    assert sorted(p.name for p in (out / "animations").iterdir()) == sorted(case_id(c) for c in cases)  # no tmp
    for case in cases:
        folder = out / "animations" / case_id(case)
        vtu = [f"wing_{k:04d}.vtu" for k in range(3)]
        assert sorted(p.name for p in folder.iterdir()) == ["wing.gif", "wing.pvd", *vtu]
        kin, aero, settings = flight_inputs(case)
        model = scaled_model(base, case)
        r = fly(model, kin, aero, n_modes=2, damping=0.05, settings=settings)
        expected = animation.wing_frames(model, r, kin, frames=3)
        m = meshio.read(folder / "wing_0002.vtu")
        assert np.allclose(m.points, expected.points[2], rtol=0, atol=1e-12 * np.abs(expected.points).max())
        assert np.allclose(m.cell_data["pressure"][0], expected.pressure[2], rtol=1e-9, atol=0)
    stamp = {p: p.stat().st_mtime_ns for p in (out / "animations").rglob("*")}
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == 2
    assert {p: p.stat().st_mtime_ns for p in (out / "animations").rglob("*")} == stamp


def test_bad_animate_frames_are_refused_before_anything_runs(tmp_path, capsys):
    with pytest.raises(ValueError, match="animate_frames must be a positive integer"):
        run_sweep(SMALL, tmp_path / "s", workers=1, progress=False, animate_frames=0)
    assert not (tmp_path / "s").exists()
    with pytest.raises(SystemExit) as exit_:
        main(["sweep", "paper", "-o", str(tmp_path / "p"), "--animate", "--frames", "0"])
    assert exit_.value.code == 2
    assert "--frames" in capsys.readouterr().err and not (tmp_path / "p").exists()


def test_the_fork_servers_warm_up_flight_runs():
    """The fork server's preload flies one tiny DBET case (rom.sweep.warmup); it swallows failures
    (an optimisation only), so this is where a broken warm-up shows."""
    from flapwing.rom.sweep import pools, warmup

    assert warmup.WARMED
    assert "flapwing.rom.sweep.warmup" in pools.PRELOAD


def test_a_sweep_over_vein_stiffness_flies_the_veined_wing(tmp_path):
    """``veins`` (a shipped veined wing's name) with ``vein_stiffness_scale``: each case's wing is the
    FE model of the mesh with its veins scaled (f1 equal to plate_modes' to 1e-9), stiffer veins give
    a higher f1 and a smaller tip deflection, and the same wing without veins is a different model."""
    from flapwing.modal.veins import Vein, read_veins

    membrane = {"modulus": 3e9, "density": 1200.0, "thickness": 2e-6, "poisson": 0.3}  # scripts/examples/veined_wing.py's
    flight = {"frequency_hz": 200.0, "roll_amplitude_deg": 70.0, "pitch_amplitude_deg": 45.0, "wingbeats": 2}
    spec = {"base": {"mesh": "fruitfly_veined", "veins": "fruitfly_veined", **membrane, **flight},
            "grid": {"vein_stiffness_scale": [0.5, 2.0]}, "cases": [{"veins": None}]}
    s = run_sweep(spec, tmp_path / "s", workers=1, progress=False)
    assert (s.cases, s.completed, s.failed) == (3, 3, 0)
    data = table(s.results)
    mesh = modal.read_mesh(meshes.path("fruitfly_veined"))
    material = modal.PlateMaterial(3e9, 1200.0, 2e-6, 0.3)
    veins = read_veins(meshes.outline_path("fruitfly_veined"))
    for i, scale in enumerate((0.5, 2.0)):
        scaled = [Vein(v.line, v.section.scaled(scale, 1.0)) for v in veins]
        f1 = modal.plate_modes(mesh, material, 2, veins=scaled).frequencies_hz[0]
        assert data["f1_hz_model"][i] == pytest.approx(f1, rel=1e-9)
    bare = modal.plate_modes(mesh, material, 2).frequencies_hz[0]
    assert data["f1_hz_model"][2] == pytest.approx(bare, rel=1e-9)
    assert bare < data["f1_hz_model"][0] < data["f1_hz_model"][1]
    assert data["tip_te_peak_deflection_m"][1] < data["tip_te_peak_deflection_m"][0]
    assert len(list((tmp_path / "s" / "modal").glob("*.npz"))) == 3  # one model per wing
