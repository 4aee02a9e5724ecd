"""Every failure of the `flapwing` command line is one line `flapwing: error: ...` naming the file or
option, exit status 2 (3 for a diverged flight, 130 for an interruption), never a traceback; no
reader echoes the content of the file it was given; outputs are all written or none."""

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from flapwing import modal
from flapwing.modal import MeshError
from flapwing.modal.meshing import mesh_planform
from flapwing.modal.outline import Outline
from flapwing.rom.cli import main
from flapwing.rom.kinematics import kinematics_from_dict

PAPER_ARGS = ["--modulus", "7.3e7", "--poisson", "0.3", "--density", "235.5", "--thickness", "0.00017"]
SMALL_FLIGHT = ["--no-plots", "--wingbeats", "2", "--steps-per-wingbeat", "60"]
# a near-degenerate spike (2e-9 m wide at its base): gmsh makes zero-area triangles in it
SPIKE = [(0, 0), (0.02, 0), (0.02, 0.02), (0.01 + 1e-9, 0.02), (0.01, 0.06), (0.01 - 1e-9, 0.02), (0, 0.02)]
SECRET = "s3cret-line-of-a-private-file"


def run(capsys, *argv):
    """main(argv) -> (exit status, stdout, stderr)."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str, status: int, code: int, *needles) -> str:
    """Assert one stderr line `flapwing: error: ...` (status as given), holding every needle."""
    assert code == status, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("flapwing: error: "), err
    assert "Traceback" not in err
    for needle in needles:
        assert str(needle) in lines[0], (needle, lines[0])
    return lines[0]


def _saved_wing(tmp_path_factory, name: str, modulus: float):
    path = tmp_path_factory.mktemp("faults") / name
    modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 2, 4), modal.PlateMaterial(modulus, 235.5, 0.17e-3), 2
                      ).save(path)
    return path


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    return _saved_wing(tmp_path_factory, "wing.npz", 7.3e7)


@pytest.fixture(scope="module")
def soft_model_file(tmp_path_factory):
    """A wing so soft that centrifugal softening destabilises it: the flight diverges (exit 3)."""
    return _saved_wing(tmp_path_factory, "soft.npz", 5e5)


# ------------------------------------------------------------------------------------------ mesh

def test_mesh_output_with_an_unknown_extension_or_a_folder(capsys, tmp_path):
    code, out, err = run(capsys, "mesh", "rectangle", "--span", 0.05, "--chord", 0.02, "-o", tmp_path / "plate.xyz")
    one_error_line(err, 2, code, "plate.xyz", "unknown file extension '.xyz'")
    assert out == "" and list(tmp_path.iterdir()) == []
    code, _, err = run(capsys, "mesh", "rectangle", "--span", 0.05, "--chord", 0.02, "-o", tmp_path)
    one_error_line(err, 2, code, str(tmp_path), "is a folder")
    with pytest.raises(ValueError, match="unknown file extension"):  # the API refuses it before meshing too
        modal.meshing.mesh_rectangle(0.05, 0.02, 0.01, tmp_path / "plate.xyz")


def test_mesh_output_file_is_kept_unless_overwrite(capsys, tmp_path):
    target = tmp_path / "sub" / "plate.msh"  # the folder is made
    assert run(capsys, "mesh", "rectangle", "--span", 0.05, "--chord", 0.02, "--size", 0.01, "-o", target)[0] == 0
    before = target.read_bytes()
    code, _, err = run(capsys, "mesh", "rectangle", "--span", 0.05, "--chord", 0.01, "--size", 0.01, "-o", target)
    one_error_line(err, 2, code, str(target), "exists", "--overwrite")
    assert target.read_bytes() == before
    code, _, err = run(capsys, "mesh", "rectangle", "--span", 0.05, "--chord", 0.01, "--size", 0.01, "-o", target,
                       "--overwrite")
    assert code == 0, err
    assert target.read_bytes() != before and sorted(p.name for p in target.parent.iterdir()) == ["plate.msh"]


def test_near_degenerate_spike_outline(capsys, tmp_path):
    outline = tmp_path / "spike.csv"
    outline.write_text("x,y\n" + "".join(f"{x!r},{y!r}\n" for x, y in SPIKE))
    code, _, err = run(capsys, "mesh", "outline", outline, "-o", tmp_path / "spike.msh")
    one_error_line(err, 2, code, "spike.csv", "cannot mesh the outline", "sharpest vertex is points[4]")
    assert not (tmp_path / "spike.msh").exists()
    with pytest.raises(ValueError, match="degenerate"):  # a ValueError from the API (MeshingError)
        mesh_planform(Outline(np.array(SPIKE, float), [True, False, False, False, False, False, True]), 0.00133)


# ------------------------------------------------------------------------------------------ kinematics

@pytest.mark.parametrize("spec, needles", [
    ({"yaw": {"samples": {"t": [0, 0.025, 0.05, 0.075]}}}, ["yaw.samples", "missing ['deg']"]),
    ({"roll": {"fourier": "abc"}}, ["roll.fourier must be a JSON object"]),
    ({"roll": {"samples": None}}, ["roll.samples must be a JSON object, got None"]),
    ({"roll": {"fourier": {"sin_deg": [60, "5"]}}}, ["roll.fourier.sin_deg[1] must be a number"]),
    ({"pitch": {"amplitude_deg": True}}, ["pitch.amplitude_deg must be a number, got True"]),
    ({"pitch": {"amplitude_deg": 45, "fourier": {}}}, ["'fourier' comes alone"]),
    ({"frequency_hz": True}, ["frequency_hz must be a number"]),
    ({"frequency_hz": "10"}, ["frequency_hz must be a number"]),
    ({"yaw": {"samples": {"t": [0, 0.2, 0.1, 0.3], "deg": [0, 1, 2, 3]}}}, ["yaw.samples", "strictly increasing"]),
    ({"roll": {"amplitude_deg": 10 ** 400}}, ["roll.amplitude_deg is too large"]),
])
def test_bad_kinematics_files(capsys, tmp_path, model_file, spec, needles):
    path = tmp_path / "k.json"
    path.write_text(json.dumps({"frequency_hz": 10, **spec}))
    code, _, err = run(capsys, "fly", model_file, "--kinematics", path, "-o", tmp_path / "f", *SMALL_FLIGHT)
    one_error_line(err, 2, code, "kinematics file", str(path), *needles)
    assert not (tmp_path / "f").exists()
    with pytest.raises(ValueError, match=re.escape(needles[0])):
        kinematics_from_dict({"frequency_hz": 10, **spec})


def test_unreadable_kinematics_file(capsys, tmp_path, model_file):
    path = tmp_path / "k.json"
    path.write_text("[" * 100_000)  # deeper than the JSON parser's recursion limit
    code, _, err = run(capsys, "fly", model_file, "--kinematics", path, "-o", tmp_path / "f", *SMALL_FLIGHT)
    one_error_line(err, 2, code, str(path))


# ------------------------------------------------------------------------------------------ modal model files

def _mutated_model(tmp_path, model_file, name, drop_array=None, drop_header=None, arrays=None):
    with np.load(model_file) as f:
        data = {k: f[k] for k in f.files}
    header = json.loads(str(data["header"]))
    if drop_header:
        del header[drop_header]
    data["header"] = np.array(json.dumps(header))
    data.pop(drop_array, None)
    data.update(arrays or {})
    np.savez(tmp_path / name, **data)
    return tmp_path / name


@pytest.mark.parametrize("name, change, needle", [
    ("nopoints.npz", {"drop_array": "points"}, "the array 'points' is missing"),
    ("nomaterial.npz", {"drop_header": "material"}, "the header has no 'material'"),
    ("truncated.npz", {"arrays": "truncated"}, "the mode shapes ('dofs') have"),
    ("strings.npz", {"arrays": "strings"}, "the array 'omega' must be 1-D real"),
    ("nan.npz", {"arrays": "nan"}, "the array 'a' has non-finite values"),
])
def test_incomplete_modal_model_files(capsys, tmp_path, model_file, name, change, needle):
    with np.load(model_file) as f:
        dofs, a = f["dofs"], f["a"]
    arrays = {"truncated": {"dofs": dofs[:-5]}, "strings": {"omega": np.array(["1.0", "2.0"])},
              "nan": {"a": np.where(a == a.max(), np.nan, a)}}
    change = {**change, "arrays": arrays[change["arrays"]]} if "arrays" in change else change
    path = _mutated_model(tmp_path, model_file, name, **change)
    code, _, err = run(capsys, "fly", path, "-o", tmp_path / "f", *SMALL_FLIGHT)
    one_error_line(err, 2, code, name, needle)
    assert not (tmp_path / "f").exists()
    with pytest.raises(ValueError, match=re.escape(needle)):
        modal.load(path)


@pytest.mark.parametrize("content, needle", [
    (b"hello world\nthis is text\n", "not an .npz archive"),
    (b"\x93NUMPY\x01\x00v\x00{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }", "single NumPy array"),
    (b"PK\x03\x04" + b"\x00" * 40, "damaged .npz archive"),
])
def test_files_that_are_not_modal_models(capsys, tmp_path, content, needle):
    path = tmp_path / "m.npz"
    path.write_bytes(content)
    code, _, err = run(capsys, "fly", path, "-o", tmp_path / "f")
    line = one_error_line(err, 2, code, "m.npz", "is not a flapwing modal model file", needle)
    assert "allow_pickle" not in line  # numpy's advice to unpickle an unknown file is not repeated
    code, _, err = run(capsys, "fly", tmp_path, "-o", tmp_path / "f")
    one_error_line(err, 2, code, "is a folder, not a modal model file")


# ------------------------------------------------------------------------------------------ memory

def test_memory_errors(capsys, tmp_path, model_file, monkeypatch):
    huge = tmp_path / "huge.msh"  # a header that declares 10^11 nodes
    huge.write_text("$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n100000000000\n1 0 0 0\n$EndNodes\n")
    code, _, err = run(capsys, "modes", huge, *PAPER_ARGS, "-o", tmp_path / "m")
    one_error_line(err, 2, code, "huge.msh", "more data than fits in memory")
    field = tmp_path / "h.npy"
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (100000000000,), }".ljust(117) + "\n"
    field.write_bytes(b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header.encode() + bytes(64))
    code, _, err = run(capsys, "modes", huge, "--modulus", 7e7, "--density", 200, "--thickness-field", field,
                       "-o", tmp_path / "m")
    one_error_line(err, 2, code, "h.npy", "larger than the memory")

    def exhausted(*args, **kwargs):
        raise MemoryError()

    monkeypatch.setattr(modal, "load", exhausted)
    code, _, err = run(capsys, "fly", model_file, "-o", tmp_path / "f")
    one_error_line(err, 2, code, "out of memory")
    assert not (tmp_path / "f").exists()


# ------------------------------------------------------------------------------------------ no echo

READERS = [".stl", ".vtu", ".vtk", ".msh", ".obj", ".off", ".ply", ".inp", ".dat", ".mesh", ".su2", ".bdf",
           ".avs", ".xml", ".node", ".ugrid", ".wkt", ".tec", ".f3grid", ".mdpa", ".vol", ".dato", ".post"]


@pytest.mark.parametrize("suffix", READERS)
def test_no_reader_echoes_the_file(capsys, tmp_path, suffix):
    """A symlink with a mesh extension to a private text file: no line of that file in our message."""
    private = tmp_path / "private"
    private.write_text(f"{SECRET}:x:0:0:root:/root:/bin/bash\nsecond {SECRET} line 12 3.5 abc\n")
    link = tmp_path / f"wing{suffix}"
    link.symlink_to(private)
    code, out, err = run(capsys, "modes", link, *PAPER_ARGS, "-o", tmp_path / "m")
    line = one_error_line(err, 2, code, f"wing{suffix}")
    assert SECRET not in line and "bin/bash" not in line and out == ""
    with pytest.raises(MeshError) as exc:
        modal.read_mesh(link)
    assert SECRET not in str(exc.value) and len(str(exc.value).splitlines()) == 1


def test_reader_text_that_quotes_nothing_is_kept(tmp_path):
    """A reader's own reason stays when it repeats nothing of the file (here meshio's VTK header check)."""
    path = tmp_path / "w.vtk"
    path.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(MeshError, match=r"cannot read .*w\.vtk.* as a mesh \(format vtk\): "):
        modal.read_mesh(path)


@pytest.mark.parametrize("text", [f"x,y\n0,0\n1,{SECRET}\n0,1\n", f"{SECRET},y\n0,0\n"])
def test_outline_reader_does_not_echo(capsys, tmp_path, text):
    path = tmp_path / "o.csv"
    path.write_text(text)
    code, _, err = run(capsys, "mesh", "outline", path, "-o", tmp_path / "o.msh")
    line = one_error_line(err, 2, code, "o.csv", ":3: non-numeric value in column 2" if "1," in text else ":1:")
    assert SECRET not in line


def test_field_reader_does_not_echo(capsys, tmp_path):
    mesh = tmp_path / "plate.msh"
    assert run(capsys, "mesh", "rectangle", "--span", 0.05, "--chord", 0.02, "--size", 0.01, "-o", mesh)[0] == 0
    field = tmp_path / "h.csv"
    field.write_text(f"1e-4\n{SECRET}\n")
    code, _, err = run(capsys, "modes", mesh, "--modulus", 7e7, "--density", 200, "--thickness-field", field,
                       "-o", tmp_path / "m")
    assert SECRET not in one_error_line(err, 2, code, "h.csv", "thickness field")


# ------------------------------------------------------------------------------------------ last resorts

def test_unexpected_exception_is_one_line(capsys, tmp_path, model_file, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(modal, "load", broken)
    code, _, err = run(capsys, "fly", model_file, "-o", tmp_path / "f")
    line = one_error_line(err, 2, code, "internal error: RuntimeError: boom; second line (please report)")
    assert not (tmp_path / "f").exists() and line


class ResumeLater(KeyboardInterrupt):
    pass


@pytest.mark.parametrize("exc, expected", [
    (KeyboardInterrupt(), "flapwing: interrupted: {out} was not written (nothing changed there)"),
    (ResumeLater("interrupted after 3 of 8 cases; run the same command again to resume"),
     "flapwing: interrupted after 3 of 8 cases; run the same command again to resume"),
])
def test_keyboard_interrupt(capsys, tmp_path, model_file, monkeypatch, exc, expected):
    def interrupted(*args, **kwargs):
        raise exc

    monkeypatch.setattr(modal, "load", interrupted)
    code, out, err = run(capsys, "fly", model_file, "-o", tmp_path / "f")
    assert code == 130 and err == expected.format(out=tmp_path / "f") + "\n" and out == ""


def test_option_errors_are_one_line(capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["modes", "x.msh", "--modulus", "abc", "--density", "1", "--thickness", "1", "-o", str(tmp_path / "m")])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    one_error_line(err, 2, 2, "--modulus", "expected a positive finite number", "flapwing modes --help")
    with pytest.raises(SystemExit) as exc:
        main(["modes", "x.msh", "--modulus", "1", "-o", str(tmp_path / "m")])
    one_error_line(capsys.readouterr().err, 2, exc.value.code, "--thickness")


# ------------------------------------------------------------------------------------------ output folders

def test_fly_output_folder_is_complete_or_absent(capsys, tmp_path, model_file):
    out = tmp_path / "flight"
    code, stdout, err = run(capsys, "fly", model_file, "-o", out, "--json", *SMALL_FLIGHT)
    assert code == 0, err
    printed = json.loads(stdout)
    summary = json.loads((out / "summary.json").read_text())
    assert printed["history"] == summary["history"] == str(out / "history.csv") and Path(summary["history"]).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flight"]  # no temporary folder left

    (out / "notes.txt").write_text("mine")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    code, _, err = run(capsys, "fly", model_file, "-o", out, "--frequency", 12, *SMALL_FLIGHT)
    one_error_line(err, 2, code, str(out), "not empty", "--overwrite")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before

    code, _, err = run(capsys, "fly", model_file, "-o", out, "--frequency", 12, "--overwrite", *SMALL_FLIGHT)
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["history.csv", "peak_strain.vtu", "summary.json"]  # replaced whole, not merged
    assert json.loads((out / "summary.json").read_text())["flapping_frequency_hz"] == 12
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flight"]

    empty = tmp_path / "empty"
    empty.mkdir()
    assert run(capsys, "fly", model_file, "-o", empty, *SMALL_FLIGHT)[0] == 0 and (empty / "summary.json").exists()
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    code, _, err = run(capsys, "fly", model_file, "-o", a_file, *SMALL_FLIGHT)
    one_error_line(err, 2, code, "a-file", "not a folder")
    code, _, err = run(capsys, "fly", out / "history.csv", "-o", out, "--overwrite", *SMALL_FLIGHT)
    one_error_line(err, 2, code, "lies in the output folder")


def test_diverged_or_failed_flight_leaves_nothing(capsys, tmp_path, soft_model_file, model_file, monkeypatch):
    code, out, err = run(capsys, "fly", soft_model_file, "--vacuum", "-o", tmp_path / "s")
    one_error_line(err, 3, code, "centrifugal softening")
    assert out == "" and list(tmp_path.iterdir()) == []

    old = tmp_path / "old"
    old.mkdir()
    (old / "summary.json").write_text("{}")
    code, _, err = run(capsys, "fly", soft_model_file, "--vacuum", "-o", old, "--overwrite")
    assert code == 3 and [p.name for p in old.iterdir()] == ["summary.json"]  # untouched

    from flapwing.rom import plots

    def failing(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(plots, "write_flight_plots", failing)
    code, _, err = run(capsys, "fly", model_file, "-o", tmp_path / "p", "--wingbeats", 2, "--steps-per-wingbeat", 60)
    one_error_line(err, 2, code, "disk full")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old"]  # no partial folder, no temporary folder


def test_run_refuses_an_existing_output_folder_before_computing(capsys, tmp_path, monkeypatch):
    out = tmp_path / "flapwing-output"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "run")
    one_error_line(err, 2, code, "flapwing-output", "--overwrite")
    code, _, err = run(capsys, "run", "-o", ".", "--overwrite")
    one_error_line(err, 2, code, "current folder")
    assert [p.name for p in out.iterdir()] == ["summary.json"]


def test_modes_outputs(capsys, tmp_path, monkeypatch):
    mesh = tmp_path / "plate.msh"
    assert run(capsys, "mesh", "rectangle", "--span", 0.05, "--chord", 0.02, "--size", 0.01, "-o", mesh)[0] == 0
    argv = ["modes", mesh, *PAPER_ARGS, "--modes", 2]
    folder = tmp_path / "folder"
    folder.mkdir()
    code, _, err = run(capsys, *argv, "-o", folder)
    one_error_line(err, 2, code, "folder", "is a folder")
    assert not (tmp_path / "folder.npz").exists()  # it used to write DIR.npz
    files = ["-o", tmp_path / "m", "--vtu", tmp_path / "m.vtu", "--png", tmp_path / "m.png"]
    assert run(capsys, *argv, *files)[0] == 0
    stamps = {p: p.stat().st_mtime_ns for p in tmp_path.glob("m.*")}
    assert sorted(p.name for p in stamps) == ["m.npz", "m.png", "m.vtu"]
    for option, path in (("-o", "m"), ("--vtu", "m.vtu"), ("--png", "m.png")):
        outputs = {"-o": tmp_path / "new", option: tmp_path / path}
        code, _, err = run(capsys, *argv, *[x for kv in outputs.items() for x in kv])
        one_error_line(err, 2, code, option, path, "exists", "--overwrite")
    assert not (tmp_path / "new.npz").exists()
    code, _, err = run(capsys, *argv, "-o", tmp_path / "a", "--vtu", tmp_path / "a.npz")
    one_error_line(err, 2, code, "must be different files")
    assert {p: p.stat().st_mtime_ns for p in tmp_path.glob("m.*")} == stamps

    from flapwing.modal import export

    def failing(*args, **kwargs):
        raise OSError("no space left")

    monkeypatch.setattr(export, "plot_modes", failing)
    code, _, err = run(capsys, *argv, *files, "--overwrite")
    one_error_line(err, 2, code, "no space left")
    assert {p: p.stat().st_mtime_ns for p in tmp_path.glob("m.*")} == stamps  # none written, none touched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder", "m.npz", "m.png", "m.vtu", "plate.msh"]
    monkeypatch.undo()
    code, _, err = run(capsys, *argv, *files, "--overwrite")
    assert code == 0, err
    assert all(p.stat().st_mtime_ns != stamps[p] for p in stamps)


def test_output_errors_name_the_option_before_any_solve(capsys, tmp_path, monkeypatch):
    """Refusals come before the (long) modal solve and flight."""
    calls = []
    monkeypatch.setattr(modal, "plate_modes", lambda *a, **k: calls.append(a))
    existing = tmp_path / "m.npz"
    existing.write_bytes(b"")
    code, _, err = run(capsys, "modes", "missing.msh", *PAPER_ARGS, "-o", existing)
    one_error_line(err, 2, code, "-o", "exists")
    assert calls == [] and os.path.getsize(existing) == 0
