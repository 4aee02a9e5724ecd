"""OS errors while writing outputs: one line that names the user's path (never a temporary name) and
what to do; places that cannot be written are refused before any computation.

Faults are injected two ways: a writer made to fail with the errno a full disk gives (everywhere),
and, where this process may mount file systems (root on Linux), a real tiny tmpfs that fills up, is
read-only, or is itself the output folder (a mount point)."""

import errno
import json
import os
import subprocess
from pathlib import Path

import pytest

from flapwing.rom.cli import main

def full_disk() -> OSError:
    """The error write() raises on a full disk: no file name."""
    return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
FLY = ["--wingbeats", "2", "--steps-per-wingbeat", "60", "--no-resolution-check"]


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("flapwing: error: "), err
    return lines[0].removeprefix("flapwing: error: ")


@pytest.fixture(scope="module")
def modes_file(tmp_path_factory):
    from flapwing.rom.sweep import expand, modal_model_for

    path = tmp_path_factory.mktemp("modes") / "wing.npz"
    modal_model_for(expand({"cases": [{}]})[0], 2).save(path)
    return path


def test_a_full_disk_while_writing_the_history_names_it(capsys, tmp_path, modes_file, monkeypatch):
    from flapwing.rom.flight import FlightResult

    def full(self, path):
        raise full_disk()

    monkeypatch.setattr(FlightResult, "save_history", full)
    code, out, err = run(capsys, "fly", modes_file, *FLY, "-o", tmp_path / "out")
    assert code == 2 and out == ""
    assert one_line(err) == (f"no space left on device while writing {tmp_path / 'out' / 'history.csv'}: "
                             "free some space there, or write elsewhere")
    assert list(tmp_path.iterdir()) == []  # no output folder, no partial one


def test_a_full_disk_while_writing_a_plot_names_the_output_folder(capsys, tmp_path, modes_file, monkeypatch):
    from flapwing.rom import plots

    def full(*args, **kwargs):
        raise full_disk()

    monkeypatch.setattr(plots, "write_flight_plots", full)
    code, _, err = run(capsys, "fly", modes_file, *FLY, "-o", tmp_path / "out")
    assert code == 2
    assert one_line(err).startswith(f"no space left on device while writing {tmp_path / 'out'}: ")
    assert list(tmp_path.iterdir()) == []


def test_an_error_inside_the_temporary_folder_is_named_in_the_output_folder(capsys, tmp_path, modes_file,
                                                                            monkeypatch):
    """A permission error on a file inside the hidden temporary folder names that file in -o."""
    from flapwing.rom.flight import FlightResult

    def denied(self, path):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))

    monkeypatch.setattr(FlightResult, "save_history", denied)
    code, _, err = run(capsys, "fly", modes_file, *FLY, "-o", tmp_path / "out")
    assert code == 2
    assert one_line(err) == (f"permission denied while writing {tmp_path / 'out' / 'history.csv'}: "
                             "no permission to write there: write elsewhere")
    assert ".partial" not in err


def test_a_full_disk_while_writing_modes_names_the_file(capsys, tmp_path, monkeypatch):
    from flapwing import meshes
    from flapwing.modal import export

    def full(*args, **kwargs):
        raise full_disk()

    monkeypatch.setattr(export, "plot_modes", full)
    code, _, err = run(capsys, "modes", meshes.path(meshes.DEFAULT), "--modulus", "2e9", "--density", "1200",
                       "--thickness", "1e-4", "--modes", "2", "-o", tmp_path / "m.npz", "--png", tmp_path / "m.png")
    assert code == 2
    assert one_line(err) == (f"no space left on device while writing {tmp_path / 'm.png'}: "
                             "free some space there, or write elsewhere")
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_in_a_sweep_names_the_record(tmp_path, monkeypatch, capsys):
    from flapwing.rom.sweep import store

    real = Path.write_text

    def full_for_records(self, text, *args, **kwargs):
        if self.suffix == ".tmp" and self.parent.name == "cases":
            raise full_disk()
        return real(self, text, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", full_for_records)
    spec = tmp_path / "s.json"
    real(spec, json.dumps({"base": {"steps_per_wingbeat": 100, "wingbeats": 2, "retain": 1},
                           "grid": {"f1_hz": [40.0, 50.0]}}))
    code, _, err = run(capsys, "sweep", spec, "-o", tmp_path / "s", "--workers", "1", "--json")
    assert code == 2
    line = one_line(err)
    assert line.startswith(f"no space left on device while writing {tmp_path / 's' / 'cases'}{os.sep}") and \
        line.endswith(".json: free some space there, or write elsewhere"), line
    assert not list((tmp_path / "s" / "cases").glob("*.tmp"))
    assert store.written  # the one writer of the sweep folder's files


@pytest.mark.parametrize("command", ["fly", "mesh", "modes", "sweep"])
def test_a_path_through_a_file_is_refused_before_computing(capsys, tmp_path, modes_file, monkeypatch, command):
    from flapwing import meshes, modal

    monkeypatch.setattr(modal, "plate_modes", lambda *a, **k: pytest.fail("computed before refusing"))
    afile = tmp_path / "afile"
    afile.write_text("")
    argv = {"fly": ["fly", modes_file, "-o", afile / "out"],
            "mesh": ["mesh", "rectangle", "--span", "0.05", "--chord", "0.02", "-o", afile / "o.msh"],
            "modes": ["modes", meshes.path(meshes.DEFAULT), "--modulus", "2e9", "--density", "1200", "--thickness",
                      "1e-4", "-o", afile / "m.npz"],
            "sweep": ["sweep", "paper", "-o", afile / "s"]}[command]
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert one_line(err).endswith(f"{str(afile)!r} is a file, not a folder"), err
    assert [p.name for p in tmp_path.iterdir()] == ["afile"]


# ------------------------------------------------------------------------------------ real file systems

def _mount_tmpfs(where: Path, size: str) -> bool:
    where.mkdir(parents=True, exist_ok=True)
    try:
        return subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                              capture_output=True).returncode == 0
    except OSError:
        return False


@pytest.fixture
def tiny(tmp_path):
    """A 64 kB tmpfs at tmp_path/tiny (skipped where this process may not mount)."""
    where = tmp_path / "tiny"
    if os.name != "posix" or os.geteuid() != 0 or not _mount_tmpfs(where, "64k"):
        pytest.skip("needs permission to mount a tmpfs")
    yield where
    subprocess.run(["umount", "-l", str(where)], capture_output=True)


def test_a_really_full_disk(capsys, tiny, modes_file):
    code, _, err = run(capsys, "fly", modes_file, *FLY, "-o", tiny / "out")
    assert code == 2
    line = one_line(err)
    assert line.startswith("no space left on device while writing " + str(tiny / "out")), line
    assert line.endswith(": free some space there, or write elsewhere") and ".partial" not in line
    assert list(tiny.iterdir()) == []  # the partial folder is gone, and the space with it


def test_a_mount_point_and_a_read_only_file_system_are_refused_before_computing(capsys, tiny, modes_file):
    code, _, err = run(capsys, "fly", modes_file, *FLY, "-o", tiny, "--overwrite")
    assert code == 2
    assert one_line(err) == (f"-o {str(tiny)!r} is a mount point, which cannot be replaced; give a folder "
                             f"inside it (e.g. {str(tiny / 'run')!r})")
    assert subprocess.run(["mount", "-o", "remount,ro", str(tiny)], capture_output=True).returncode == 0
    for argv in (["fly", modes_file, *FLY, "-o", tiny / "out"], ["sweep", "paper", "-o", tiny / "s"]):
        code, _, err = run(capsys, *argv)
        assert code == 2
        assert one_line(err).endswith(f"the folder {str(tiny)!r} is on a read-only file system; write elsewhere")
