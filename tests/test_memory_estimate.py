"""Every flight estimates its peak memory from sizes before allocating (rom.resolution,
AeroModel.memory_estimate) and refuses above max_memory_gb (--max-memory-gb) with one line.

The estimates are checked against the peak resident memory that a flight adds, measured in a fresh
interpreter (``sys.executable -c``) that first imports everything and flies a tiny case of the same
model (compiled kernels loaded, the element built, thread pools started), then resets the kernel's
peak-RSS counter (``/proc/self/clear_refs``) and reads the peak (VmHWM) after the measured flight.
The sizes are chosen so that the flight adds tens of MB, against about 0.1 MB for a repeat of the
tiny flight (the noise); one wingbeat of the fewest steps the kinematics allow keeps them fast.
"""

import json
import logging
import subprocess
import sys
import tracemalloc
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from flapwing import meshes, modal
from flapwing.rom import uvlm3d
from flapwing.rom.cli import main
from flapwing.rom.flight import FlightSettings, check_flight_memory, fly
from flapwing.rom.integrator import flight_setup
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.models import model_for
from flapwing.rom.resolution import GIB, memory_estimate
from flapwing.rom.uvlm3d import UVLM3DParameters

PAPER = Kinematics.harmonic()
#: E [Pa], ρ [kg m^-3], h [m]: the paper's stiff wing ten times as thick (ten times its mass, so that the
#: coupled lattices of every size here stay stable at 24 steps per wingbeat)
HEAVY = (2.4e8, 235.5, 1.7e-3)
STIFF = (2.4e8, 235.5, 0.17e-3)  #: the paper's stiff wing, for the checks flown in this process

PROBE = r"""
import json, sys
from flapwing import meshes, modal
from flapwing.rom.blade_element import DBETParameters
from flapwing.rom.flight import FlightSettings, check_flight_memory, fly
from flapwing.rom.integrator import flight_setup
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.models import model_for
from flapwing.rom.structure import PAPER_RETAINED_MODES
from flapwing.rom.uvlm2d import UVLMParameters
from flapwing.rom.uvlm3d import UVLM3DParameters


def status(field):  # [B]
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024


kind, sizes, steps, material = json.loads(sys.argv[1])
make = {"uvlm3d": lambda a, b: UVLM3DParameters(chordwise_panels=a, spanwise_panels=b),
        "uvlm": lambda a, b: UVLMParameters(n_blades=a, n_panels=b),
        "dbet": lambda a, b: DBETParameters(n_blades=a)}[kind]
wing = modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(*material), 6)
kinematics, settings = Kinematics.harmonic(), FlightSettings(steps_per_wingbeat=steps, wingbeats=1)
fly(wing, kinematics, make(2, 2), settings=settings)  # imports, kernels, the element, thread pools
params = make(*sizes)
setup = flight_setup(wing, kinematics, PAPER_RETAINED_MODES, None, settings, model_for(params).default_steps)
estimate = check_flight_memory(model_for(params), wing, params, setup, settings.max_memory_gb)
del setup
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # VmHWM restarts from the current resident size
before = status("VmRSS")
fly(wing, kinematics, params, settings=settings)
print(json.dumps({"estimate": estimate, "growth": status("VmHWM") - before}))
"""


def measured(kind: str, sizes: tuple, steps: int) -> dict:
    """Estimate and measured peak RSS growth [B] of one flight, in a fresh interpreter."""
    if not (Path("/proc/self/status").exists() and Path("/proc/self/clear_refs").exists()):
        pytest.skip("peak RSS is measured through Linux's /proc/self/status and clear_refs")
    done = subprocess.run([sys.executable, "-c", PROBE, json.dumps([kind, list(sizes), steps, HEAVY])],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("kind, sizes, steps", [
    ("uvlm3d", (12, 50), 24), ("uvlm3d", (16, 50), 24), ("uvlm3d", (20, 50), 24),  # 600 to 1 000 panels: 13-36 MB
    ("uvlm", (100, 20), 50),  # 100 blades x 20 panels: mostly the modes sampled at 4 100 points
    ("dbet", (2000, 0), 50),  # 2 000 blades: the modes at 8 000 points
])
def test_the_estimate_is_within_a_factor_two_of_the_measured_peak(kind, sizes, steps):
    m = measured(kind, sizes, steps)
    assert m["growth"] > 10e6, m  # well above the noise (about 0.1 MB)
    assert 0.5 < m["estimate"] / m["growth"] < 2.0, m


@pytest.fixture(scope="module")
def wing():
    out = modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(*STIFF), 2)
    fly(out, PAPER, None, settings=FlightSettings(wingbeats=1))  # builds the model's element once
    return out


def refusing_limit(model, aero, settings) -> float:
    """A limit [GiB] that the integrator's own check (in flight_setup) passes and the flight's refuses:
    halfway between the integrator's arrays and the flight's total."""
    setup = flight_setup(model, PAPER, 2, None, settings, model_for(aero).default_steps)
    total = check_flight_memory(model_for(aero), model, aero, setup, 1.0)
    own = memory_estimate(setup.n_steps, setup.n_sub, 2)
    assert own < 0.5 * total
    return float(f"{0.5 * (own + total) / GIB:.2g}")


def test_a_huge_lattice_is_refused_from_its_sizes_without_allocating(wing, monkeypatch):
    def no_lattice(*args):
        raise AssertionError("the lattice was built")

    from flapwing.rom.uvlm3d import model as uvlm3d_model

    monkeypatch.setattr(uvlm3d_model, "wing_lattice", no_lattice)  # where prepare looks it up
    huge = UVLM3DParameters(chordwise_panels=10**6, spanwise_panels=10**6)
    tracemalloc.start()
    try:
        with pytest.raises(ValueError) as err:
            fly(wing, PAPER, huge)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("this flight would need about 2.24e+16 GiB (uvlm3d lattice "
                                              "1000000 x 1000000 panels: ")
    assert "influence matrix 7.45e+15 GiB" in msg and "above the limit of 4 GiB (--max-memory-gb)" in msg
    assert msg.endswith("use fewer panels, a shorter --wake-length, or raise --max-memory-gb")
    assert peak < 1e6  # the integrator's setup (kinematics samples), nothing of the lattice's size


def test_the_uvlm3d_estimate_counts_the_matrices_and_the_wake(wing):
    settings = FlightSettings(wingbeats=2)
    setup = flight_setup(wing, PAPER, 2, None, settings, uvlm3d.MODEL.default_steps)
    est = uvlm3d.memory_estimate(wing, UVLM3DParameters(chordwise_panels=200, spanwise_panels=200), setup)
    parts = dict(est.parts)
    assert parts["influence matrix"] == 8.0 * 40000**2  # (P, P) doubles
    assert parts["segment influences"] == 8.0 * 40000 * (201 * 200 + 200 * 201)  # (P, bound segments)
    # the wake grows with the rows kept: every step of the flight by default, or wake_length
    kept = [dict(uvlm3d.memory_estimate(wing, UVLM3DParameters(wake_length=n), setup).parts)["wake"]
            for n in (36, 72, 144)]
    assert kept[0] < kept[1] < kept[2]
    assert dict(uvlm3d.memory_estimate(wing, UVLM3DParameters(), setup).parts)["wake"] == pytest.approx(kept[2])
    huge = uvlm3d.memory_estimate(wing, UVLM3DParameters(10**6, 10**6, wake_length=10**9), setup)
    assert np.isfinite(huge.total) and huge.total > 8e24


def test_a_long_wake_is_refused_by_the_same_check(wing):
    with pytest.raises(ValueError, match=r"^this flight would need about .* GiB \(uvlm3d lattice 8 x 10 panels: "
                                         r"wake .* GiB.*\), above the limit of 4 GiB \(--max-memory-gb\); use fewer "
                                         r"panels, a shorter --wake-length, or raise --max-memory-gb$"):
        fly(wing, PAPER, UVLM3DParameters(wake_length=10**8))


def test_raising_the_limit_lets_a_refused_flight_run(wing):
    small = UVLM3DParameters(chordwise_panels=4, spanwise_panels=4)
    settings = FlightSettings(steps_per_wingbeat=24, wingbeats=1)
    limit = refusing_limit(wing, small, settings)
    with pytest.raises(ValueError, match=r"^this flight would need about .* GiB \(uvlm3d lattice 4 x 4 panels: .*\), "
                                         rf"above the limit of {limit:g} GiB \(--max-memory-gb\); use fewer panels, a "
                                         r"shorter --wake-length, or raise --max-memory-gb$"):
        fly(wing, PAPER, small, settings=replace(settings, max_memory_gb=limit))
    r = fly(wing, PAPER, small, settings=replace(settings, max_memory_gb=2 * limit))
    assert r.wingbeats_run == 1 and np.isfinite(r.force_wing).all()


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("memory") / "stiff.npz"
    modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 3, 6), modal.PlateMaterial(*STIFF), 2).save(path)
    return path


def test_the_cli_refuses_in_one_line_and_runs_with_a_higher_limit(capsys, tmp_path, model_file, caplog):
    caplog.set_level(logging.WARNING, logger="flapwing.rom.uvlm3d")
    code = main(["fly", str(model_file), "--model", "uvlm3d", "--chordwise-panels", "1000000", "--spanwise-panels",
                 "1000000", "-o", str(tmp_path / "huge")])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.splitlines()) == 1, err
    assert err.startswith("flapwing: error: this flight would need about ") and "--max-memory-gb" in err
    assert not (tmp_path / "huge").exists() and "experimental" not in caplog.text
    small = ["fly", str(model_file), "--model", "uvlm3d", "--chordwise-panels", "4", "--spanwise-panels", "4",
             "--steps-per-wingbeat", "24", "--wingbeats", "1", "--no-plots", "--no-resolution-check"]
    limit = refusing_limit(modal.load(model_file), UVLM3DParameters(chordwise_panels=4, spanwise_panels=4),
                           FlightSettings(steps_per_wingbeat=24, wingbeats=1))
    code = main(small + ["--max-memory-gb", f"{limit:g}", "-o", str(tmp_path / "refused")])
    out, err = capsys.readouterr()
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("flapwing: error: this flight would need")
    assert f"above the limit of {limit:g} GiB (--max-memory-gb)" in err and not (tmp_path / "refused").exists()
    code = main(small + ["--max-memory-gb", f"{2 * limit:g}", "-o", str(tmp_path / "runs"), "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["wingbeats_run"] == 1
    assert caplog.text.count("uvlm3d is experimental") == 1  # the warning, once the inputs are valid
    assert "issue" not in caplog.text


def test_a_uvlm3d_input_error_is_one_line_without_the_warning(capsys, tmp_path, model_file, caplog):
    # a 150° stroke at 24 steps: the trailing edge travels more than a chord per step (check_time_step)
    with caplog.at_level(logging.WARNING, logger="flapwing.rom.uvlm3d"):
        code = main(["fly", str(model_file), "--model", "uvlm3d", "--roll-amplitude", "150", "--steps-per-wingbeat",
                     "24", "-o", str(tmp_path / "f")])
    _, err = capsys.readouterr()
    assert code == 2 and len(err.splitlines()) == 1 and "steps_per_wingbeat is too small for uvlm3d" in err, err
    assert "experimental" not in caplog.text and "experimental" not in err


def test_the_model_descriptions_name_no_issue():
    from flapwing.rom.models import MODELS

    assert not [m.name for m in MODELS.values() if "issue" in m.description]
