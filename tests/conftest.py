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
