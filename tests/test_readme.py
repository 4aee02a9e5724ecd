"""The README runs as written: its shell commands (through the CLI, in process), the CSV outline,
the Python blocks, the kinematics JSON and the sweep TOML, with the outputs it promises.

``test_walkthrough`` (default suite) runs every ``flapwing mesh|modes|fly`` command of the
walk-through with options appended that make it small (argparse keeps an option's last value):
a coarser plate mesh, two wingbeats, a 4 x 6 UVLM lattice on a short wake, plots from the first
flight only. ``test_readme_as_written`` (``pytest -m slow``) runs the same commands unchanged, to a
periodic steady state at the Table II resolution, plus ``flapwing run`` and the sweeps that need
no cluster.
"""

import csv
import json
import re
import shlex
import tomllib
from pathlib import Path

import numpy as np
import pytest

from flapwing.rom.cli import main

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
PNG = b"\x89PNG\r\n\x1a\n"
WALKTHROUGH = ("flapwing mesh", "flapwing modes", "flapwing fly")
# what the README says the outputs hold
MODES_KEYS = ("frequencies_hz", "mass_kg", "a", "b", "inertia_tensor", "orthonormality_error")
FLY_KEYS = ("tip_te_peak_deflection_m", "root_te_peak_deflection_m", "peak_wing_force_n", "mean_inertial_force_n",
            "mean_lift_n", "mean_power_w", "wingbeats_run", "convergence", "seconds_per_wingbeat")
FLIGHT_PLOTS = ("deflection.png", "wing_forces.png", "moments.png", "inertial_forces.png", "power.png",
                "deflection_contours_dbet.png")
RUN_FILES = ("summary.json", "modes.npz", "modes.vtu", "modes.png", "history.csv") + FLIGHT_PLOTS[:5]
# appended to the README's commands in the default suite (the last value of an option wins)
SMALL_MESH = ["--size", "0.01"]                            # 26 triangles instead of 172
SMALL_FLIGHT = ["--wingbeats", "2"]                        # and "--no-plots" after the first flight
SMALL_UVLM = ["--blades", "4", "--panels", "6", "--wake-vortices", "20", "--steps-per-wingbeat", "40"]


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def _block_commands(block):
    """A shell block's ``flapwing ...`` commands (continuations joined, comments and ``cmd && `` prefixes dropped)."""
    commands = []
    for line in block.replace("\\\n", " ").splitlines():
        for part in line.split("&&"):
            argv = shlex.split(part, comments=True)
            if argv and argv[0] == "flapwing":
                commands.append(argv)
    return commands


def _commands(prefixes):
    """The README's ``flapwing ...`` commands in its bash blocks that start with one of ``prefixes``."""
    return [argv for block in _blocks("bash") for argv in _block_commands(block) if " ".join(argv).startswith(prefixes)]


def _option(argv, name):
    """The value argparse uses: the last one given."""
    values = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == name]
    return values[-1] if values else None


def _small(argv, first_flight):
    """The README command ``argv`` with the options that make it small appended."""
    if argv[1:3] == ["mesh", "rectangle"]:
        return argv + SMALL_MESH
    if argv[1] != "fly":
        return argv
    small = argv + SMALL_FLIGHT + ([] if first_flight else ["--no-plots"])
    return small + SMALL_UVLM if _option(small, "--model") == "uvlm" else small


def _is_png(path):
    return path.read_bytes()[:8] == PNG


def _check_modes(argv, out):
    for option in ("-o", "--vtu", "--png"):
        assert Path(_option(argv, option)).stat().st_size > 0, option
    assert _is_png(Path(_option(argv, "--png")))
    res = json.loads(out)
    assert set(MODES_KEYS) <= set(res), sorted(set(MODES_KEYS) - set(res))
    f = np.array(res["frequencies_hz"])
    assert len(f) == int(_option(argv, "--modes")) and np.all(np.diff(f) > 0)
    assert f[0] == pytest.approx(39.86, rel=2e-3)             # the paper's flexible wing (also on the coarse mesh)
    rho, h = float(_option(argv, "--density")), float(_option(argv, "--thickness"))
    assert res["mass_kg"] == pytest.approx(rho * h * 0.05 * 0.02, rel=1e-9)
    assert np.shape(res["a"]) == np.shape(res["b"]) == (len(f), 3) and res["orthonormality_error"] < 1e-8


def _check_flight(argv, out, plots):
    folder = Path(_option(argv, "-o"))
    summary = json.loads((folder / "summary.json").read_text())
    if "--json" in argv:
        printed = json.loads(out)
        assert set(FLY_KEYS) <= set(printed), sorted(set(FLY_KEYS) - set(printed))
        assert printed["tip_te_peak_deflection_m"] == summary["tip_te_peak_deflection_m"]
    assert summary["model"] == ("vacuum" if "--vacuum" in argv else _option(argv, "--model") or "dbet")
    assert summary["flapping_frequency_hz"] == float(_option(argv, "--frequency") or 10)
    if _option(argv, "--wingbeats"):
        assert summary["wingbeats_run"] == int(_option(argv, "--wingbeats"))
    else:
        assert summary["converged"], summary["convergence"]
    if "--vacuum" not in argv:
        assert summary["mean_lift_n"] == pytest.approx(-summary["mean_inertial_force_n"][0], rel=1e-12)
        assert 1e-3 < summary["tip_te_peak_deflection_m"] < 1e-2
    history = np.genfromtxt(folder / "history.csv", delimiter=",", names=True)   # as the README reads it
    assert len(history) == summary["steps_per_wingbeat"] and {"t", "q1", "w_te_tip", "power"} <= set(history.dtype.names)
    if _option(argv, "--steps-per-wingbeat"):
        assert summary["steps_per_wingbeat"] == int(_option(argv, "--steps-per-wingbeat"))
    written = {p.name for p in folder.glob("*.png")}
    if plots:
        assert set(FLIGHT_PLOTS) - {"deflection_contours_dbet.png"} <= written and all(
            _is_png(folder / name) for name in written)
        assert f"deflection_contours_{summary['model']}.png" in written
    else:
        assert not written


def _walkthrough(tmp_path, monkeypatch, capsys, small):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "meshes").symlink_to(ROOT / "meshes")
    commands = _commands(WALKTHROUGH)
    assert len(commands) == 8
    flights = [argv for argv in commands if argv[1] == "fly"]
    for argv in commands:
        first_flight = argv is flights[0]
        run = _small(argv, first_flight) if small else argv
        code = main(run[1:])
        out, err = capsys.readouterr()
        assert code == 0, (run, err)
        if argv[1] == "mesh":
            assert Path(_option(run, "-o")).stat().st_size > 0
        elif argv[1] == "modes":
            _check_modes(run, out)
        else:
            _check_flight(run, out, plots="--no-plots" not in run)

    csv_outline = re.search(r"```\n(# x \[m\].*?)```", README, flags=re.S).group(1)
    (tmp_path / "wing.csv").write_text(csv_outline)
    assert main(["mesh", "outline", "wing.csv", "-o", "wing.msh"]) == 0

    namespace = {}
    for block in _blocks("python"):  # in order: the second block uses the first one's model
        exec(compile(block, "README.md", "exec"), namespace)
    capsys.readouterr()
    assert namespace["model"].frequencies_hz[0] == pytest.approx(39.86, rel=2e-3)
    assert namespace["s"].phi.shape == (2, 6) and np.all(np.isfinite(namespace["s"].phi))
    assert namespace["result"].summary()["mean_lift_n"] > 0 and namespace["uvlm"].summary()["mean_lift_n"] > 0
    assert np.isfinite(namespace["plate"].lift[-1]) and namespace["plate"].lift[-1] > 0   # 3 degrees nose up

    from flapwing.rom.kinematics import kinematics_from_dict
    from flapwing.rom.sweep import expand

    assert kinematics_from_dict(json.loads(_blocks("json")[0])).frequency == 10
    assert len(expand(tomllib.loads(_blocks("toml")[0]))) == 7 * 2 + 1


def test_walkthrough(tmp_path, monkeypatch, capsys):
    _walkthrough(tmp_path, monkeypatch, capsys, small=True)


def test_measured_modes_commands(tmp_path, monkeypatch, capsys):
    """The README's `flapwing modes-import` block as written (then its flight, small): CSV shapes with a
    frequency table and a UFF file, made here from the plate's own FE modes sampled at scattered points,
    fit back to those modes with the table's frequencies and damping, and the fitted model flies."""
    import pyuff

    from flapwing import modal

    monkeypatch.chdir(tmp_path)
    imports = [argv for block in _blocks("shell") for argv in _block_commands(block)]
    assert [argv[1] for argv in imports] == ["modes-import", "modes-import", "fly"]
    (mesh_cmd,) = [argv for argv in _commands(("flapwing mesh rectangle",)) if _option(argv, "-o") == "plate.msh"]
    assert main(mesh_cmd[1:]) == 0
    mesh = modal.read_mesh("plate.msh")
    material = modal.PlateMaterial(7.3e7, 235.5, 0.17e-3)  # the README's density and thickness
    fe = modal.plate_modes(mesh, material, 2)
    points = np.array([0.0, 0.0]) + np.array([0.02, 0.05]) * np.random.default_rng(0).random((60, 2))
    shapes = fe.evaluate(points).phi * np.array([1e3, -5e2])  # any unit and sign per mode
    header = "x,y,w_1,w_2"
    np.savetxt("shapes.csv", np.column_stack([points, shapes]), delimiter=",", header=header, comments="")
    table = "".join(f"{float(f)!r},0.03\n" for f in fe.frequencies_hz)
    Path("modes.csv").write_text("frequency_hz,damping_ratio\n" + table)
    numbers, zeros = np.arange(1, 61), np.zeros(60, int)
    uff = pyuff.UFF("scan.uff")
    uff.write_sets(pyuff.prepare_15(node_nums=numbers, def_cs=zeros, disp_cs=zeros, color=zeros + 1, x=points[:, 0],
                                    y=points[:, 1], z=np.zeros(60)), mode="add")
    for k in range(2):
        uff.write_sets(pyuff.prepare_55(
            model_type=1, analysis_type=2, data_ch=2, spec_data_type=8, data_type=2, n_data_per_node=3, r1=zeros * 0.0,
            r2=zeros * 0.0, r3=shapes[:, k], load_case=1, mode_n=k + 1, freq=float(fe.frequencies_hz[k]), modal_m=1.0,
            modal_damp_vis=0.03, modal_damp_his=0.0, node_nums=numbers), mode="add")
    capsys.readouterr()
    for argv in imports:
        run = argv + ["--overwrite"] if argv[1] == "modes-import" else argv + SMALL_FLIGHT + ["--no-plots"]
        code = main(run[1:])
        out, err = capsys.readouterr()
        assert code == 0, (run, err)
        if argv[1] == "modes-import":
            fitted = modal.load(_option(argv, "-o"))
            assert fitted.frequencies_hz == pytest.approx(fe.frequencies_hz, rel=1e-5)
            assert np.array_equal(fitted.damping_ratios, [0.03, 0.03])
            error = np.minimum(*(np.linalg.norm(fitted.dofs - sign * fe.dofs, axis=0) for sign in (1, -1)))
            # the FE modes back: 3-4 % (all dofs, slopes too) from 60 noise-free samples and the regulariser
            assert np.all(error < 0.08 * np.linalg.norm(fe.dofs, axis=0)), error
            if "--json" in argv:
                assert {"fit_residual", "mass_orthogonality"} <= set(json.loads(out))  # what the comment promises
    summary = json.loads((Path(_option(imports[2], "-o")) / "summary.json").read_text())
    assert summary["wingbeats_run"] == 2 and summary["tip_te_peak_deflection_m"] > 1e-3


@pytest.mark.slow
def test_readme_as_written(tmp_path, monkeypatch, capsys):
    """`pytest -m slow`: the commands unchanged, then the quick start's `flapwing run` and the local sweeps."""
    _walkthrough(tmp_path, monkeypatch, capsys, small=False)

    (run,) = _commands(("flapwing run",))
    assert main(run[1:]) == 0
    capsys.readouterr()
    folder = Path(_option(run, "-o"))
    for name in RUN_FILES:
        assert (folder / name).stat().st_size > 0, name

    (tmp_path / "my-sweep.toml").write_text(_blocks("toml")[0])
    sweeps = [argv for argv in _commands(("flapwing sweep",)) if not _option(argv, "--scheduler")]  # no cluster here
    assert len(sweeps) == 2
    for argv in sweeps:
        code = main(argv[1:])
        out, err = capsys.readouterr()
        assert code == 0, (argv, err)
        with open(Path(_option(argv, "-o")) / "results.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        expected = 2103 if argv[2] == "paper" else 7 * 2 + 1           # README: "2 103 cases"
        assert len(rows) == expected and {r["status"] for r in rows} == {"ok"}, {r["status"] for r in rows}
