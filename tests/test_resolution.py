"""Time resolution: the minimum output steps follow from the kinematics' harmonics; memory is
estimated and refused before allocating (rom.resolution)."""

import numpy as np
import pytest

from flapwing import modal
from flapwing.rom.config import FlightConfig
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Fourier, Harmonic, Kinematics
from flapwing.rom.resolution import highest_harmonic, memory_estimate, minimum_steps

MESH = modal.structured_rectangle(0.05, 0.02, 3, 6)


@pytest.fixture(scope="module")
def wing():
    return modal.plate_modes(MESH, modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)


def test_the_harmonic_content_of_omega_sets_the_minimum():
    f = 10.0
    roll_only = Kinematics(Harmonic(1.0, f), Harmonic(0.0, f), Harmonic(0.0, f))
    assert highest_harmonic(roll_only) == 1 and minimum_steps(roll_only) == 24  # the floor
    # Table I: Ω mixes roll and pitch (Eq. 1): harmonics up to the 4th hold more than 1 %
    assert highest_harmonic(Kinematics.harmonic()) == 4 and minimum_steps(Kinematics.harmonic()) == 24
    # a roll with a 9th harmonic of 5 % of the fundamental's amplitude: Ω's 9th harmonic is 45 %
    rich = Kinematics(Fourier(f, sin=np.array([1.0, 0, 0, 0, 0, 0, 0, 0, 0.05])), Harmonic(0.0, f), Harmonic(0.0, f))
    assert highest_harmonic(rich) == 9 and minimum_steps(rich) == 54


@pytest.mark.parametrize("steps", [1, 4, 23])
def test_too_few_steps_are_refused_before_the_run(wing, steps):
    """Issue 12: 1 step gave mean lift +71 % and 4 steps 23 % off, both reported as converged."""
    with pytest.raises(ValueError, match=f"steps_per_wingbeat = {steps} is below the minimum 24"):
        fly(wing, Kinematics.harmonic(), settings=FlightSettings(steps_per_wingbeat=steps))
    with pytest.raises(ValueError, match="below the minimum 24"):
        FlightConfig(steps_per_wingbeat=steps).fly(wing)


def test_the_minimum_is_accurate(wing):
    """At the minimum (24 steps) DBET's mean lift and power agree with 400 steps to 0.1 % and the
    peak deflection (a sampled maximum) to 1 %: the rule's accuracy claim (rom.resolution)."""
    ref = fly(wing, Kinematics.harmonic(), settings=FlightSettings(steps_per_wingbeat=400)).summary()
    s = fly(wing, Kinematics.harmonic(), settings=FlightSettings(steps_per_wingbeat=24)).summary()
    for key, tol in (("mean_lift_n", 1e-3), ("mean_power_w", 1e-3), ("tip_te_peak_deflection_m", 1e-2)):
        assert s[key] == pytest.approx(ref[key], rel=tol), key


def test_memory_is_estimated_and_refused_before_allocating(wing):
    # --frequency 1e-6 Hz: a period of 11.6 days, about 1e7 RK4 sub-steps per output step
    slow = Kinematics.harmonic(frequency=1e-6)
    with pytest.raises(ValueError, match=r"would need about .* GiB .* above the limit of 4 GiB"):
        fly(wing, slow)
    with pytest.raises(ValueError, match=r"above the limit of 4 GiB"):
        fly(wing, Kinematics.harmonic(), settings=FlightSettings(steps_per_wingbeat=10**8))
    with pytest.raises(ValueError, match=r"above the limit of 0.001 GiB"):
        fly(wing, Kinematics.harmonic(), settings=FlightSettings(steps_per_wingbeat=20000, max_memory_gb=1e-3))
    # the estimate is of the right size: the integrator's kinematics samples dominate
    assert memory_estimate(100, 2, 2) == pytest.approx(8 * (400 * 9 * 4 + 100 * 42))


def test_half_resolution_check(wing):
    """The check reruns with half the steps (or twice, below the minimum) and reports the change."""
    from flapwing.rom.config import resolution_check

    config = FlightConfig()
    r = config.fly(wing)
    check = resolution_check(config, wing, r)
    half = fly(wing, Kinematics.harmonic(), settings=FlightSettings(steps_per_wingbeat=50,
                                                                   wingbeats=r.wingbeats_run)).summary()
    assert check["steps"] == 50
    expect = half["tip_te_peak_deflection_m"] / r.summary()["tip_te_peak_deflection_m"] - 1
    assert check["relative_change"]["tip_te_peak_deflection_m"] == pytest.approx(expect, rel=1e-9)
    assert 0 < check["max_relative_change"] < 0.02  # DBET at Table II resolution: well resolved
    coarse = FlightConfig(steps_per_wingbeat=24)
    assert resolution_check(coarse, wing, coarse.fly(wing))["steps"] == 48  # 12 would be refused


def test_a_modal_analysis_too_large_for_memory_is_refused_before_assembly():
    from flapwing.modal.model import BYTES_PER_TRIANGLE, memory_estimate

    mesh = modal.structured_rectangle(0.05, 0.02, 20, 50)  # 2 000 triangles: about 0.2 GB
    assert memory_estimate(mesh) == BYTES_PER_TRIANGLE * 2000
    with pytest.raises(ValueError, match=r"2000 triangles would need about 0.186 GiB, above the limit of 0.1 GiB"):
        modal.plate_modes(mesh, modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2, max_memory_gb=0.1)
    with pytest.raises(ValueError, match="max_memory_gb must be a positive number"):
        modal.plate_modes(mesh, modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2, max_memory_gb=True)


def test_cli_memory_limits(tmp_path, capsys):
    from flapwing import meshes
    from flapwing.rom.cli import main

    code = main(["modes", str(meshes.path()), "--modulus", "7.3e7", "--density", "235.5", "--thickness", "1.7e-4",
                 "--max-memory-gb", "0.001", "-o", str(tmp_path / "m.npz")])
    err = capsys.readouterr().err
    assert code == 2 and "172 triangles would need about" in err and not (tmp_path / "m.npz").exists()
    code = main(["run", "--max-memory-gb", "0.001", "-o", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert code == 2 and "above the limit of 0.001 GiB" in err and not (tmp_path / "r").exists()
