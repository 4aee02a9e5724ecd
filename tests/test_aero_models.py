"""The aerodynamic-model interface: a new model is one file plus one registration line."""

import numpy as np
import pytest

from flapwing import modal
from flapwing.rom import aero
from flapwing.rom.config import FlightConfig
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics

MESH = modal.structured_rectangle(0.05, 0.02, 3, 6)


@pytest.fixture
def linear_drag():
    import linear_drag_model

    aero.register(linear_drag_model.MODEL)  # the one registration line
    yield linear_drag_model
    aero.MODELS.pop("linear_drag")


def test_a_toy_model_plugs_into_the_integrator_the_config_and_the_cli(linear_drag):
    """Linear viscous drag c Ẇ is extra modal damping Δζ_k = c / (2 ρh ω_k) (linear_drag_model.py):
    the toy model's flight equals a vacuum flight with that damping, to round-off."""
    model = modal.plate_modes(MESH, modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)
    kin, settings = Kinematics.harmonic(), FlightSettings(wingbeats=3)
    c = 0.3  # [Pa s/m]
    r = fly(model, kin, linear_drag.LinearDrag(c), settings=settings)
    extra = c / (235.5 * 0.17e-3) / (2 * model.omega[:2])
    ref = fly(model, kin, None, damping=0.05 + extra, settings=settings)
    assert r.model == "linear_drag" and r.info["drag_coefficient"] == c
    assert np.abs(r.q - ref.q).max() <= 1e-9 * np.abs(ref.q).max()
    # the damping really acted: without it the history differs by far more than round-off
    plain = fly(model, kin, None, settings=settings)
    assert np.abs(plain.q - ref.q).max() > 1e-3 * np.abs(ref.q).max()

    # compiled outside the disk cache: a test module's types must not enter the package's cache index
    from flapwing.rom import integrator

    kinds = lambda d: {str(sig[2]) for sig in d.signatures}  # noqa: E731
    assert any("LinearDragKernel" in k for k in kinds(integrator.integrate_uncached))
    assert not any("LinearDragKernel" in k for k in kinds(integrator.integrate))

    # the same name in the run configuration and on the command line
    assert FlightConfig(model="linear_drag").aero_parameters() == linear_drag.LinearDrag(0.05)
    from flapwing.rom.cli import build_parser

    args = build_parser().parse_args(["fly", "m.npz", "--model", "linear_drag", "-o", "x"])
    assert args.model == "linear_drag"


def test_unknown_parameters_and_names_are_refused():
    model = modal.plate_modes(MESH, modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)
    with pytest.raises(TypeError, match="aero must be one of DBETParameters, UVLMParameters, .*Vacuum"):
        fly(model, Kinematics.harmonic(), object())
    with pytest.raises(ValueError, match=r"model = 'cfd', expected one of 'dbet', 'uvlm', .*'vacuum'"):
        FlightConfig(model="cfd")
    with pytest.raises(ValueError, match="already registered"):
        aero.register(aero.AeroModel("dbet", object, 1, tuple, None, None, None, None))
