"""Shared fixtures."""

import pytest


@pytest.fixture
def gate(tmp_path, monkeypatch):
    """The gate model (:mod:`gate_model`) for this test: registered here (and only during this test,
    so that other tests see the package's models alone), its gate folder in the environment of this
    process and of the subprocesses started with ``gate.env``."""
    from gate_model import MODEL, GateControl, plugin_environment

    from flapwing.rom.models import MODELS, register

    register(MODEL)
    control = GateControl(tmp_path / "gate")
    control.env = plugin_environment(tmp_path / "plugins", control.folder)
    monkeypatch.setenv("FLAPWING_TEST_GATE", str(control.folder))
    yield control
    del MODELS[MODEL.name]


def load_script(relative_path: str) -> "types.ModuleType":
    """The script at ``relative_path`` from the repository root (``"scripts/paper/paper_wings.py"``),
    imported as a module named after its file, without running its ``__main__`` block. A path that
    is not a file is refused with the path it resolved to."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / relative_path
    if not path.is_file():
        raise FileNotFoundError(f"load_script: no script {relative_path!r} (looked for {path})")
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
