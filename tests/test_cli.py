"""The `flapwing` command line: the interface the checks use, and its errors."""

import json
import re
import subprocess
import sys

import meshio
import numpy as np
import pytest

from flapwing import meshes
from flapwing import modal
from flapwing.rom.cli import main

PAPER_ARGS = ["--modulus", "7.3e7", "--poisson", "0.3", "--density", "235.5", "--thickness", "0.00017"]


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_mesh_rectangle_then_modes_json(capsys, tmp_path):
    mesh_file = tmp_path / "plate.msh"
    code, out, _ = run(capsys, "mesh", "rectangle", "--span", 0.05, "--chord", 0.02, "-o", mesh_file, "--json")
    assert code == 0 and json.loads(out)["n_triangles"] > 0
    model_file = tmp_path / "plate.npz"
    code, out, _ = run(capsys, "modes", mesh_file, *PAPER_ARGS, "--modes", 4, "-o", model_file, "--json",
                       "--vtu", tmp_path / "m.vtu", "--png", tmp_path / "m.png")
    assert code == 0
    res = json.loads(out)
    assert len(res["frequencies_hz"]) == 4
    assert res["frequencies_hz"][0] == pytest.approx(39.86, rel=2e-3)
    assert res["mass_kg"] == pytest.approx(4.0035e-5, rel=1e-9)
    assert np.shape(res["a"]) == (4, 3) and np.shape(res["b"]) == (4, 3)
    assert np.shape(res["inertia_tensor"]) == (3, 3)
    assert res["orthonormality_error"] < 1e-10
    loaded = modal.load(model_file)
    assert loaded.frequencies_hz.tolist() == res["frequencies_hz"]
    assert meshio.read(tmp_path / "m.vtu").point_data["mode_1"].shape == (loaded.mesh.n_nodes,)
    assert (tmp_path / "m.png").stat().st_size > 1000


def test_mesh_outline_and_clamp_segment(capsys, tmp_path):
    outline = tmp_path / "wing.csv"
    outline.write_text("x,y\n0,0\n0.01,0\n0.012,0.03\n0,0.03\n")
    mesh_file = tmp_path / "wing.vtu"
    code, out, _ = run(capsys, "mesh", "outline", outline, "-o", mesh_file, "--json")
    assert code == 0
    code, out, _ = run(capsys, "modes", mesh_file, *PAPER_ARGS, "--modes", 2, "-o", tmp_path / "w",
                       "--clamp-segment", 0, 0, 0, 0.03, "--json")
    assert code == 0 and len(json.loads(out)["frequencies_hz"]) == 2


def test_shipped_insect_meshes_run(capsys, tmp_path):
    for name in ("hawkmoth", "fruitfly"):
        code, out, err = run(capsys, "modes", meshes.path(name), *PAPER_ARGS, "--modes", 3,
                             "-o", tmp_path / name, "--json")
        assert code == 0, err
        f = json.loads(out)["frequencies_hz"]
        assert 0 < f[0] < f[1] < f[2]


def _modes_argv(tmp_path, **changes):
    opts = dict(zip(PAPER_ARGS[::2], PAPER_ARGS[1::2]))
    opts.update({f"--{k.replace('_', '-')}": str(v) for k, v in changes.items()})
    return ["modes", str(meshes.path()), *[x for kv in opts.items() for x in kv], "-o", str(tmp_path / "x")]


@pytest.mark.parametrize("changes, match", [
    ({"modulus": 0}, "expected a positive"),
    ({"modulus": -5}, "expected a positive"),
    ({"density": "nan"}, "expected a positive finite"),
    ({"thickness": "thin"}, "expected a positive finite number"),
    ({"modes": 0}, "expected a positive integer"),
])
def test_modes_bad_option_values(capsys, tmp_path, changes, match):
    with pytest.raises(SystemExit) as exc:
        main(_modes_argv(tmp_path, **changes))
    assert exc.value.code == 2
    assert re.search(match, capsys.readouterr().err)


@pytest.mark.parametrize("changes, match", [
    ({"poisson": 0.5}, r"poisson_ratio must be in \(-1, 0.5\)"),
    ({"poisson": -1.2}, r"poisson_ratio must be in \(-1, 0.5\)"),
    ({"modes": 100000}, "free DOFs"),
    ({"leading_edge": "root"}, "no leading-edge group named 'root'"),
])
def test_modes_bad_input_is_one_clear_line(capsys, tmp_path, changes, match):
    code, out, err = run(capsys, *_modes_argv(tmp_path, **changes))
    assert code == 2 and out == ""
    assert err.startswith("flapwing: error:") and len(err.strip().splitlines()) == 1
    assert re.search(match, err), err
    assert not (tmp_path / "x.npz").exists()


def test_not_a_mesh(capsys, tmp_path):
    bad = tmp_path / "bad.msh"
    bad.write_text("hello")
    code, out, err = run(capsys, "modes", bad, *PAPER_ARGS, "-o", tmp_path / "x")
    assert code == 2 and "as a mesh (format gmsh)" in err and not (tmp_path / "x.npz").exists()


def test_run_default_job(capsys, tmp_path):
    """The README's main command: modes of the default wing, then a DBET flight, summary and plots."""
    code, out, err = run(capsys, "run", "-o", tmp_path / "out", "--json")
    assert code == 0, err
    res = json.loads(out)
    for name in ("summary.json", "modes.npz", "modes.vtu", "modes.png", "history.csv", "deflection.png",
                 "wing_forces.png", "moments.png", "inertial_forces.png", "power.png"):
        assert (tmp_path / "out" / name).exists(), name
    assert res["modes"]["frequencies_hz"][0] == pytest.approx(39.86, rel=2e-3)
    assert 4e-3 < res["flight"]["tip_te_peak_deflection_m"] < 6.5e-3
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["flight"]["converged"]


FLY_KEYS = ("tip_te_peak_deflection_m", "root_te_peak_deflection_m", "peak_wing_force_n", "mean_inertial_force_n",
            "mean_lift_n", "mean_power_w", "wingbeats_run", "seconds_per_wingbeat")


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("fly") / "flexible.npz"
    mesh = modal.structured_rectangle(0.05, 0.02, 3, 6)
    modal.plate_modes(mesh, modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 4).save(path)
    return path


def test_fly_json_interface(capsys, tmp_path, model_file):
    code, out, err = run(capsys, "fly", model_file, "--model", "dbet", "-o", tmp_path / "f", "--json", "--no-plots")
    assert code == 0, err
    res = json.loads(out)
    for key in FLY_KEYS:
        assert key in res, key
    assert len(res["peak_wing_force_n"]) == 3 and len(res["mean_inertial_force_n"]) == 3
    assert res["mean_lift_n"] == pytest.approx(-res["mean_inertial_force_n"][0])
    data = np.genfromtxt(res["history"], delimiter=",", names=True)
    assert np.abs(data["w_te_tip"]).max() == pytest.approx(res["tip_te_peak_deflection_m"], rel=1e-9)
    # vacuum and options
    code, out, err = run(capsys, "fly", model_file, "--vacuum", "--wingbeats", 3, "--steps-per-wingbeat", 60,
                         "--frequency", 8, "--roll-amplitude", 50, "-o", tmp_path / "v", "--json", "--no-plots")
    assert code == 0, err
    res = json.loads(out)
    assert res["wingbeats_run"] == 3 and res["peak_wing_force_n"] == [0.0, 0.0, 0.0]


def test_fly_with_a_kinematics_file(capsys, tmp_path, model_file):
    spec = {"frequency_hz": 10, "roll": {"fourier": {"sin_deg": [60]}},
            "pitch": {"samples": {"t": np.linspace(0, 0.1, 50, endpoint=False).tolist(),
                                  "deg": (45 * np.cos(np.linspace(0, 2 * np.pi, 50, endpoint=False))).tolist()}}}
    (tmp_path / "k.json").write_text(json.dumps(spec))
    code, out, err = run(capsys, "fly", model_file, "--kinematics", tmp_path / "k.json", "-o", tmp_path / "k",
                         "--json", "--no-plots")
    assert code == 0, err
    harmonic = json.loads(run(capsys, "fly", model_file, "-o", tmp_path / "h", "--json", "--no-plots")[1])
    assert json.loads(out)["tip_te_peak_deflection_m"] == pytest.approx(harmonic["tip_te_peak_deflection_m"], rel=1e-3)


@pytest.mark.parametrize("argv, match", [
    (["--frequency", "0"], "expected a positive"),
    (["--blades", "0"], "expected a positive integer"),
    (["--steps-per-wingbeat", "-3"], "expected a positive integer"),
    (["--damping", "-0.1"], "expected a number >= 0"),
    (["--air-density", "-1"], "expected a number >= 0"),
    (["--roll-amplitude", "inf"], "expected a finite number"),
    (["--pitch-phase", "nan"], "expected a finite number"),
])
def test_fly_bad_options(capsys, tmp_path, model_file, argv, match):
    with pytest.raises(SystemExit) as exc:
        main(["fly", str(model_file), "-o", str(tmp_path / "x"), *argv])
    assert exc.value.code == 2 and re.search(match, capsys.readouterr().err)


def test_fly_bad_files_and_divergence(capsys, tmp_path, model_file):
    code, _, err = run(capsys, "fly", tmp_path / "missing.npz", "-o", tmp_path / "x")
    assert code == 2 and "modal model file not found" in err
    wrong = tmp_path / "wrong.npz"
    np.savez(wrong, x=1)
    code, _, err = run(capsys, "fly", wrong, "-o", tmp_path / "x")
    assert code == 2 and "not a flapwing modal model" in err
    code, _, err = run(capsys, "fly", model_file, "--retain", 9, "-o", tmp_path / "x")
    assert code == 2 and "exceeds the 4 modes" in err
    soft = tmp_path / "soft.npz"
    modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 2, 4), modal.PlateMaterial(5e5, 235.5, 0.17e-3), 2).save(soft)
    code, out, err = run(capsys, "fly", soft, "--vacuum", "-o", tmp_path / "s", "--json")
    assert code == 3 and out == "" and "centrifugal softening" in err
    assert not (tmp_path / "s" / "history.csv").exists()


def test_console_entry_point_module():
    """`python -m rom.cli` works as the console script does (help exits 0)."""
    r = subprocess.run([sys.executable, "-m", "flapwing.rom.cli", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "modes" in r.stdout


def test_a_closed_pipe_is_no_error(tmp_path, model_file):
    """`flapwing fly ... | head -0`: the reader has gone before the summary is printed. The flight's
    files are written, stderr stays empty (no BrokenPipeError traceback, not even at exit) and the exit
    code is a SIGPIPE-killed tool's, 141."""
    cmd = [sys.executable, "-m", "flapwing.rom.cli", "fly", str(model_file), "--vacuum", "--wingbeats", "2",
           "-o", str(tmp_path / "f"), "--no-plots"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader leaves at once
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141 and err == ""
    assert (tmp_path / "f" / "history.csv").is_file()


def test_modes_with_thickness_and_density_fields(capsys, tmp_path):
    mesh = modal.read_mesh(meshes.path())
    np.savetxt(tmp_path / "h.csv", np.full(mesh.n_nodes, 0.17e-3))
    np.save(tmp_path / "rho.npy", np.full(mesh.n_nodes, 235.5))
    argv = ["modes", meshes.path(), "--modulus", "7.3e7", "--thickness-field", tmp_path / "h.csv",
            "--density-field", tmp_path / "rho.npy", "--modes", 2, "-o", tmp_path / "f", "--json"]
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    scalar = modal.plate_modes(mesh, modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)
    assert json.loads(out)["frequencies_hz"] == pytest.approx(scalar.frequencies_hz.tolist(), rel=1e-8)
    code, out, err = run(capsys, *argv[:-5], "--field-at", "element", "--modes", 2, "-o", tmp_path / "g")
    assert code == 2 and f"has {mesh.n_nodes} values; the mesh has {mesh.n_triangles} triangles" in err


def test_fly_uvlm_json_interface(capsys, tmp_path, model_file):
    code, out, err = run(capsys, "fly", model_file, "--model", "uvlm", "--panels", 8, "--wake-vortices", 40,
                         "--blades", 5, "--cutoff", 0.25, "--steps-per-wingbeat", 100, "--wingbeats", 3,
                         "-o", tmp_path / "u", "--json", "--no-plots")
    assert code == 0, err
    res = json.loads(out)
    for key in FLY_KEYS:
        assert key in res, key
    assert res["model"] == "uvlm" and res["n_panels"] == 8 and res["n_blades"] == 5 and res["n_wake"] == 40


@pytest.mark.parametrize("argv, match", [
    (["--panels", "0"], "expected a positive integer"),
    (["--wake-vortices", "0"], "expected a positive integer"),
    (["--cutoff", "0"], "expected a positive"),
    (["--cutoff", "-1"], "expected a positive"),
])
def test_fly_uvlm_bad_options(capsys, tmp_path, model_file, argv, match):
    with pytest.raises(SystemExit) as exc:
        main(["fly", str(model_file), "--model", "uvlm", "-o", str(tmp_path / "x"), *argv])
    assert exc.value.code == 2 and re.search(match, capsys.readouterr().err)


def test_fly_uvlm_time_step_too_large(capsys, tmp_path, model_file):
    # a 172 deg pure roll at the minimum 24 steps: the tip blade's air moves 1.8 chords per step
    code, _, err = run(capsys, "fly", model_file, "--model", "uvlm", "--roll-amplitude", 172, "--pitch-amplitude", 0,
                       "--steps-per-wingbeat", 24, "-o", tmp_path / "x")
    assert code == 2 and "time step is too large" in err
    code, _, err = run(capsys, "fly", model_file, "--steps-per-wingbeat", 4, "-o", tmp_path / "y")
    assert code == 2 and "below the minimum 24" in err
