"""The wheel installs only under ``flapwing/``: it never owns a top-level ``modal`` or ``rom``.

The repository's folders ``modal/``, ``rom/``, ``meshes/`` install as ``flapwing.modal``,
``flapwing.rom``, ``flapwing.meshes`` (``[tool.setuptools.package-dir]``). The wheel is built from a
copy of the checkout, so the test leaves no ``build/`` or ``*.egg-info`` behind in it and no stale
``build/lib`` from an earlier build can add or hide files.
"""

from __future__ import annotations

import base64
import configparser
import hashlib
import importlib.metadata
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
NAME = PYPROJECT["project"]["name"]                        # flapwing
PACKAGE_DIRS = PYPROJECT["tool"]["setuptools"].get("package-dir", {})   # {"flapwing.modal": "modal", ...}
COPY_IGNORE = shutil.ignore_patterns(".git", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache",
                                     "*.pyc", "*.nbi", "*.nbc", "flapwing-output")


def _build_backend_installed() -> bool:
    """Whether this environment satisfies ``[build-system] requires`` (then no isolated build is needed)."""
    from packaging.requirements import Requirement

    for requirement in map(Requirement, PYPROJECT["build-system"]["requires"]):
        try:
            version = importlib.metadata.version(requirement.name)
        except importlib.metadata.PackageNotFoundError:
            return False
        if not requirement.specifier.contains(version, prereleases=True):
            return False
    return True


def build_wheel(source: Path, out: Path) -> Path:
    """``pip wheel`` of a source tree; without build isolation when this environment has the backend.

    Otherwise pip installs ``[build-system] requires`` into an isolated build environment from the
    configured index (the project itself is built with ``--no-deps`` either way).
    """
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(out), str(source)]
    if _build_backend_installed():
        command.insert(5, "--no-build-isolation")
    done = subprocess.run(command, capture_output=True, text=True, cwd=out)
    assert done.returncode == 0, f"{' '.join(command)}\n{done.stdout}\n{done.stderr}"
    (wheel,) = out.glob(f"{NAME}-*.whl")
    return wheel


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    source = tmp_path_factory.mktemp("source") / NAME
    shutil.copytree(ROOT, source, ignore=COPY_IGNORE, symlinks=True)
    return build_wheel(source, tmp_path_factory.mktemp("wheel"))


def _dist_info(names: list[str]) -> str:
    (dist_info,) = {n.split("/")[0] for n in names if n.split("/")[0].endswith(".dist-info")}
    return dist_info


def test_wheel_installs_only_under_flapwing(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    dist_info = _dist_info(names)
    assert re.fullmatch(rf"{NAME}-[^-]+\.dist-info", dist_info), dist_info
    outside = [n for n in names if not n.startswith((f"{NAME}/", f"{dist_info}/"))]
    assert not outside, f"files outside {NAME}/ and {dist_info}/: {outside}"
    assert {n.split("/")[0] for n in names} == {NAME, dist_info}
    assert f"{NAME}/__init__.py" not in names, f"{NAME} is a namespace package (PEP 420)"
    if f"{dist_info}/top_level.txt" in names:
        assert zipfile.ZipFile(wheel).read(f"{dist_info}/top_level.txt").decode().split() == [NAME]


def test_wheel_ships_every_module_of_the_mapped_folders(wheel):
    """A subpackage missing from ``[tool.setuptools] packages`` (e.g. a new rom/<sub>/) would be left out."""
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = set()
    for package, folder in PACKAGE_DIRS.items():
        for path in (ROOT / folder).rglob("*.py"):
            relative = path.relative_to(ROOT / folder)
            if "__pycache__" not in relative.parts:
                expected.add("/".join([*package.split("."), *relative.parts]))
    assert expected and {n for n in expected if n.startswith(f"{NAME}/rom/")}
    missing = sorted(expected - names)
    assert not missing, f"modules of the source folders missing from the wheel: {missing}"


def test_shipped_meshes_are_inside_flapwing_meshes(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    folder = ROOT / PACKAGE_DIRS.get(f"{NAME}.meshes", "meshes")
    shipped = sorted(p.name for pattern in ("*.msh", "*.json") for p in folder.glob(pattern))
    assert shipped, f"no *.msh / *.json in {folder}"
    in_wheel = [n for n in names if n.endswith((".msh", ".json")) and not n.startswith(_dist_info(names))]
    assert sorted(in_wheel) == sorted(f"{NAME}/meshes/{name}" for name in shipped)


def test_console_script_is_flapwing_rom_cli_main(wheel):
    archive = zipfile.ZipFile(wheel)
    entry_points = configparser.ConfigParser(delimiters=("=",))
    entry_points.read_string(archive.read(f"{_dist_info(archive.namelist())}/entry_points.txt").decode())
    assert dict(entry_points["console_scripts"]) == {"flapwing": "flapwing.rom.cli:main"}


# -- the acceptance: installed next to a distribution that owns top-level `modal` and `rom` --

FAKE = "other-modal-rom"
FAKE_MODULES = {"modal": "other modal", "rom": "other rom"}


def _record_line(name: str, data: bytes) -> str:
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return f"{name},sha256={digest},{len(data)}"


def write_fake_wheel(out: Path) -> Path:
    """A minimal wheel of another project owning the top-level packages ``modal`` and ``rom``.

    Written with zipfile (a wheel is a zip with a ``.dist-info``), so no build backend is needed.
    """
    dist, version = FAKE.replace("-", "_"), "1.0"
    dist_info = f"{dist}-{version}.dist-info"
    files = {f"{module}/__init__.py": f"MARKER = {marker!r}\n".encode() for module, marker in FAKE_MODULES.items()}
    files[f"{dist_info}/METADATA"] = f"Metadata-Version: 2.1\nName: {FAKE}\nVersion: {version}\n".encode()
    files[f"{dist_info}/WHEEL"] = b"Wheel-Version: 1.0\nGenerator: test_packaging\nRoot-Is-Purelib: true\nTag: py3-none-any\n"
    files[f"{dist_info}/top_level.txt"] = "".join(f"{m}\n" for m in FAKE_MODULES).encode()
    record = [_record_line(name, data) for name, data in files.items()] + [f"{dist_info}/RECORD,,"]
    files[f"{dist_info}/RECORD"] = ("\n".join(record) + "\n").encode()
    wheel = out / f"{dist}-{version}-py3-none-any.whl"
    with zipfile.ZipFile(wheel, "w") as archive:
        for name, data in files.items():
            archive.writestr(name, data)
    return wheel


class Venv:
    """A plain virtual environment; the project's dependencies come from this test's environment.

    ``--system-site-packages`` would expose the base interpreter (and whatever ``modal``, ``rom`` or
    ``flapwing`` it has), so instead one ``.pth`` line adds a folder of links to this environment's
    site-packages entries, minus the project's own (editable) install. It is appended after the
    venv's own site-packages, so it cannot shadow what pip installs there.
    """

    def __init__(self, path: Path):
        subprocess.run([sys.executable, "-m", "venv", str(path)], check=True, capture_output=True)
        self.python = path / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
        self.site = Path(self.run("import sysconfig; print(sysconfig.get_paths()['purelib'])").stdout.strip())
        dependencies = path.parent / "dependencies"
        dependencies.mkdir()
        for site in {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}:
            for entry in Path(site).iterdir():
                if not _is_own(entry.name) and entry.suffix != ".pth" and not (dependencies / entry.name).exists():
                    (dependencies / entry.name).symlink_to(entry)
        (self.site / "test_dependencies.pth").write_text(f"{dependencies}\n")

    def _call(self, args: list[str], check: bool) -> subprocess.CompletedProcess:
        # the venv's bin/ as working directory, never the checkout (whose modal/, rom/ would import)
        done = subprocess.run([str(self.python), *args], capture_output=True, text=True, cwd=self.python.parent,
                              env=_clean_env())
        if check:
            assert done.returncode == 0, f"{args}\n{done.stdout}\n{done.stderr}"
        return done

    def run(self, code: str, check: bool = True) -> subprocess.CompletedProcess:
        return self._call(["-c", textwrap.dedent(code)], check)

    def pip(self, *args: str) -> str:
        return self._call(["-m", "pip", *args, "--no-input", "--disable-pip-version-check"], True).stdout


def _clean_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}


def _is_own(entry: str) -> bool:
    """This project's installed files (editable or not), and anything named modal, rom or meshes."""
    return NAME in entry.split("-")[0].split(".")[0].lower() or re.split(r"[-.]", entry)[0] in {*FAKE_MODULES, "meshes"}


CHECK_OTHER = """
    import modal, rom, pathlib
    assert (modal.MARKER, rom.MARKER) == ({modal!r}, {rom!r}), (modal.MARKER, rom.MARKER)
    assert pathlib.Path(modal.__file__).parent == pathlib.Path({site!r}) / "modal", modal.__file__
"""
CHECK_FLAPWING = """
    import pathlib
    from flapwing import modal, rom, meshes
    import flapwing.rom.cli
    site = pathlib.Path({site!r})
    assert pathlib.Path(modal.__file__).parent == site / "flapwing" / "modal", modal.__file__
    assert pathlib.Path(rom.__file__).parent == site / "flapwing" / "rom", rom.__file__
    assert hasattr(modal, "plate_modes") and callable(flapwing.rom.cli.main)
    assert sorted(p.name for p in pathlib.Path(meshes.__file__).parent.glob("*.msh"))
"""


@pytest.mark.slow
def test_install_next_to_a_distribution_owning_top_level_modal_and_rom(wheel, tmp_path):
    venv = Venv(tmp_path / "venv")
    other = write_fake_wheel(tmp_path)
    check_other = CHECK_OTHER.format(site=str(venv.site), **FAKE_MODULES)
    check_flapwing = CHECK_FLAPWING.format(site=str(venv.site))
    assert venv.run("import modal", check=False).returncode != 0, "the fresh venv already sees a `modal`"
    assert venv.run("from flapwing import modal", check=False).returncode != 0, "the fresh venv already sees flapwing"

    venv.pip("install", "--no-deps", "--no-index", str(other))      # wheels: nothing to build, nothing to fetch
    venv.pip("install", "--no-deps", "--no-index", str(wheel))
    venv.run(check_other)
    venv.run(check_flapwing)
    script = venv.python.parent / "flapwing"
    help_text = subprocess.run([str(script), "--help"], capture_output=True, text=True, cwd=tmp_path, env=_clean_env())
    assert help_text.returncode == 0 and "fly" in help_text.stdout, help_text.stderr

    venv.pip("uninstall", "--yes", FAKE)
    venv.run(check_flapwing)
    assert venv.run("import modal", check=False).returncode != 0
    assert venv.run("import rom", check=False).returncode != 0

    venv.pip("install", "--no-deps", "--no-index", str(other))
    venv.pip("uninstall", "--yes", NAME)
    venv.run(check_other)
    assert venv.run("from flapwing import modal", check=False).returncode != 0
