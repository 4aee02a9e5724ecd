"""Shared fixtures."""

import pytest


@pytest.fixture
def gate(tmp_path, monkeypatch):
    """The gate model (:mod:`gate_model`) for this test: registered here, its gate folder in the
    environment of this process and of the subprocesses started with ``gate.env``."""
    from gate_model import MODEL, GateControl, plugin_environment

    from flapwing.rom.models import MODELS, register

    if MODELS.get(MODEL.name) is not MODEL:
        register(MODEL)
    control = GateControl(tmp_path / "gate")
    control.env = plugin_environment(tmp_path / "plugins", control.folder)
    monkeypatch.setenv("FLAPWING_TEST_GATE", str(control.folder))
    return control
