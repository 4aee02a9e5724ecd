"""Options a flight would ignore are refused, and so is a time resolution below the minimum, before
anything runs: through the Python API (``FlightConfig``), the command line and sweeps.

* a frequency or harmonic angle next to a kinematics file (the file sets them all);
* an option of another aerodynamic model than the chosen one;
* a sweep case with fewer steps per wingbeat than its kinematics need.
"""

import json
from collections import namedtuple
from dataclasses import dataclass

import numpy as np
import pytest

from flapwing import modal
from flapwing.rom import aero
from flapwing.rom.cli import build_parser, main
from flapwing.rom.config import OPTIONS, FlightConfig, config_from_cli, model_options
from flapwing.rom.sweep import expand, run_sweep

SHIPPED = ("dbet", "uvlm", "uvlm3d", "vacuum")
#: 12 Hz (not Table I's 10), roll and pitch harmonics, no yaw
KINEMATICS = {"frequency_hz": 12.0, "roll": {"amplitude_deg": 50.0},
              "pitch": {"amplitude_deg": 40.0, "phase_deg": 90.0, "offset_deg": 5.0}}
#: roll with a 13th harmonic: Ω has harmonics up to 13, so at least 6 x 13 = 78 steps per wingbeat
#: (more than the 72 that uvlm3d takes by default)
RIPPLED = {"frequency_hz": 10.0, "roll": {"fourier": {"sin_deg": [60.0] + [0.0] * 11 + [2.0]}}}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("conflicts")
    (folder / "k.json").write_text(json.dumps(KINEMATICS))
    (folder / "rippled.json").write_text(json.dumps(RIPPLED))
    model = folder / "wing.npz"
    modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 2, 4), modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2
                      ).save(model)
    return {"kinematics": str(folder / "k.json"), "rippled": str(folder / "rippled.json"), "model": str(model)}


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(code: int, out: str, err: str) -> str:
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("flapwing: error: "), err
    assert out == "" and "Traceback" not in err
    return lines[0][len("flapwing: error: "):]


# ------------------------------------------------------------------------------ a kinematics file

#: what the file of KINEMATICS sets, as the messages say it
ROLL = "the roll angle (amplitude 50 deg, phase 0 deg, offset 0 deg)"
PITCH = "the pitch angle (amplitude 40 deg, phase 90 deg, offset 5 deg)"
YAW = "the yaw angle (constant, 0 deg)"
#: (field, a value other than its default, what the file sets)
REPLACED = [
    ("frequency_hz", 20.0, "the frequency (12 Hz)"),
    ("roll_amplitude_deg", 30.0, ROLL), ("roll_phase_deg", 10.0, ROLL), ("roll_offset_deg", 10.0, ROLL),
    ("pitch_amplitude_deg", 30.0, PITCH), ("pitch_phase_deg", 0.0, PITCH), ("pitch_offset_deg", 3.0, PITCH),
    ("yaw_amplitude_deg", 10.0, YAW), ("yaw_phase_deg", 10.0, YAW), ("yaw_offset_deg", 10.0, YAW),
]


@pytest.mark.parametrize("name, value, sets", REPLACED)
def test_api_refuses_what_a_kinematics_file_replaces(files, name, value, sets):
    k = files["kinematics"]
    with pytest.raises(ValueError) as exc:
        FlightConfig(kinematics=k, **{name: value})
    assert str(exc.value) == f"{name} = {value!r} conflicts with kinematics = {k!r}, which sets {sets}: give one or " \
        "the other"


@pytest.mark.parametrize("name, value, sets", REPLACED)
def test_cli_refuses_what_a_kinematics_file_replaces(capsys, tmp_path, files, name, value, sets):
    flag = "--" + name.removesuffix("_deg").removesuffix("_hz").replace("_", "-")
    k = files["kinematics"]
    line = one_error_line(*run(capsys, "fly", files["model"], "--kinematics", k, flag, value, "-o", tmp_path / "o"))
    assert line == f"{flag} {value:g} conflicts with --kinematics {k}, which sets {sets}: give one or the other"
    assert not (tmp_path / "o").exists()


def test_cli_message_for_the_frequency_is_exact(capsys, tmp_path, files):
    k = files["kinematics"]
    line = one_error_line(*run(capsys, "fly", files["model"], "--kinematics", k, "--frequency", "20",
                               "-o", tmp_path / "o"))
    assert line == f"--frequency 20 conflicts with --kinematics {k}, which sets the frequency (12 Hz): give one or " \
        "the other"


def test_cli_refuses_a_replaced_option_given_at_its_default_value(capsys, tmp_path, files):
    """--frequency 10 is Table I's value, but typed next to a 12 Hz file: the user asked for 10 Hz."""
    line = one_error_line(*run(capsys, "fly", files["model"], "--frequency", "10", "--kinematics", files["kinematics"],
                               "--roll-phase", "0", "-o", tmp_path / "o"))
    assert line.startswith("--frequency 10 and --roll-phase 0 conflict with --kinematics")
    assert "which sets the frequency (12 Hz) and the roll angle" in line


def test_sweep_refuses_a_case_with_a_kinematics_file_and_a_frequency(tmp_path, files):
    k = files["kinematics"]
    spec = {"grid": {"f1_hz": [40.0, 50.0]}, "cases": [{"kinematics": k, "pitch_amplitude_deg": 30.0}]}
    with pytest.raises(ValueError, match=rf"case 2 \(.*\): pitch_amplitude_deg = 30.0 conflicts with kinematics = "):
        run_sweep(spec, tmp_path / "s", workers=1, progress=False)
    assert not (tmp_path / "s").exists()


def test_cli_sweep_refuses_a_base_with_a_kinematics_file_and_a_frequency(capsys, tmp_path, files):
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps({"base": {"kinematics": files["kinematics"], "frequency_hz": 20}, "cases": [{}]}))
    line = one_error_line(*run(capsys, "sweep", spec, "-o", tmp_path / "s", "--workers", "1", "--json"))
    assert "case 0 (" in line and "frequency_hz = 20 conflicts with kinematics = " in line
    assert not (tmp_path / "s").exists()


def test_a_kinematics_file_alone_flies_its_frequency(capsys, tmp_path, files):
    assert FlightConfig(kinematics=files["kinematics"]).inputs()[0].frequency == 12.0
    code, out, err = run(capsys, "fly", files["model"], "--kinematics", files["kinematics"], "--wingbeats", 1,
                         "--no-plots", "--no-resolution-check", "-o", tmp_path / "o", "--json")
    assert code == 0, err
    assert json.loads(out)["wingbeats_run"] == 1
    # the wing's structure is not kinematics: f1_hz and mass_mg go with a kinematics file
    cases = expand({"base": {"kinematics": files["kinematics"]}, "grid": {"f1_hz": [40.0, 50.0], "mass_mg": [40.0]}})
    assert len(cases) == 2


# ------------------------------------------------------------------------------ the model's options

#: (model, field, a value other than its default, the models that read it)
IGNORED = [
    ("dbet", "freestream_speed", 2.0, "uvlm3d"),
    ("dbet", "freestream_azimuth_deg", 90.0, "uvlm3d"),
    ("dbet", "chordwise_panels", 4, "uvlm3d"),
    ("dbet", "core_radius", 0.3, "uvlm3d"),
    ("dbet", "wake_length", 10, "uvlm3d"),
    ("dbet", "wake_viscosity", 6e-5, "uvlm3d"),
    ("dbet", "panels", 5, "uvlm"),
    ("dbet", "cutoff", 0.2, "uvlm"),
    ("uvlm", "spanwise_panels", 4, "uvlm3d"),
    ("uvlm", "wake_length", 10, "uvlm3d"),
    ("uvlm", "cp", 1.0, "dbet"),
    ("uvlm", "force_resolution", "printed", "dbet"),
    ("uvlm3d", "cp", 1.0, "dbet"),
    ("uvlm3d", "cd0", 0.5, "dbet"),
    ("uvlm3d", "theta", "chord", "dbet"),
    ("uvlm3d", "angle_reference", "undeformed", "dbet"),
    ("uvlm3d", "blades", 5, "dbet and uvlm"),
    ("uvlm3d", "wake_vortices", 10, "uvlm"),
    ("vacuum", "air_density", 1.0, "dbet, uvlm and uvlm3d"),
    ("vacuum", "blades", 5, "dbet and uvlm"),
    ("vacuum", "core_radius", 0.3, "uvlm3d"),
]


@pytest.mark.parametrize("model, name, value, users", IGNORED)
def test_api_refuses_an_option_the_model_does_not_read(model, name, value, users):
    with pytest.raises(ValueError) as exc:
        FlightConfig(model=model, **{name: value})
    message = str(exc.value)
    plural = "s" if " " in users else ""
    assert message.startswith(f"{name} = {value!r} is an option of the {users} model{plural}; "
                              f"model = {model!r} does not use it: leave it out, or choose ")
    assert "\n" not in message


@pytest.mark.parametrize("model, name, value, users", IGNORED)
def test_cli_refuses_an_option_the_model_does_not_read(capsys, tmp_path, files, model, name, value, users):
    flag = "--" + name.removesuffix("_deg").replace("_", "-")
    typed = f"{value:g}" if isinstance(value, float) else str(value)
    line = one_error_line(*run(capsys, "fly", files["model"], "--model", model, flag, typed, "-o", tmp_path / "o"))
    assert line.startswith(f"{flag} {typed} is an option of the {users} model")
    assert f"; --model {model} does not use it" in line
    assert not (tmp_path / "o").exists()


def test_cli_message_for_a_free_stream_without_the_lattice_is_exact(capsys, tmp_path, files):
    line = one_error_line(*run(capsys, "fly", files["model"], "--freestream-speed", "2", "-o", tmp_path / "o"))
    assert line == ("--freestream-speed 2 is an option of the uvlm3d model; --model dbet does not use it: leave it "
                    "out, or choose --model uvlm3d")
    line = one_error_line(*run(capsys, "fly", files["model"], "--vacuum", "--air-density", "1", "--cp", "1",
                               "-o", tmp_path / "o"))
    assert line == ("--air-density 1 is an option of the dbet, uvlm and uvlm3d models; --model vacuum does not use "
                    "it (and ignores --cp 1): leave it out, or choose one of those models")


@pytest.mark.parametrize("spec, match", [
    ({"base": {"freestream_speed": 1.0}, "cases": [{}]},
     r"case 0 \(freestream_speed=1.0\): freestream_speed = 1.0 is an option of the uvlm3d model; model = 'dbet'"),
    ({"base": {"model": "uvlm", "chordwise_panels": 4}, "cases": [{}]},
     r"chordwise_panels = 4 is an option of the uvlm3d model; model = 'uvlm' does not use it"),
    ({"base": {"core_radius": 0.3}, "grid": {"model": ["uvlm3d", "dbet"]}},
     r"case 1 \(core_radius=0.3\): core_radius = 0.3 is an option of the uvlm3d model; model = 'dbet'"),
    ({"base": {"model": "vacuum"}, "grid": {"cp": [1.0, 2.0]}}, r"cp = 1.0 is an option of the dbet model"),
])
def test_sweep_refuses_an_option_its_model_does_not_read(tmp_path, spec, match):
    with pytest.raises(ValueError, match=match):
        run_sweep(spec, tmp_path / "s", workers=1, progress=False)
    assert not (tmp_path / "s").exists()


def test_cli_sweep_refuses_an_option_its_model_does_not_read(capsys, tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text("[base]\nwake_length = 10\n\n[grid]\nf1_hz = [40.0, 50.0]\n")
    line = one_error_line(*run(capsys, "sweep", spec, "--model", "uvlm", "-o", tmp_path / "s", "--workers", "1",
                               "--json"))
    assert "wake_length = 10 is an option of the uvlm3d model; model = 'uvlm' does not use it" in line
    assert not (tmp_path / "s").exists()


def test_the_options_of_each_model_are_those_its_from_config_reads():
    """The table of which model reads which option (the fields' ``models``) against what each
    shipped model's ``from_config`` really reads from a configuration."""
    aerodynamic = {n for n, f in OPTIONS.items() if f.metadata["group"].startswith("aerodynamics")} - {"model"}
    for name in SHIPPED:
        read = set()
        config = FlightConfig(model=name)

        class Reads:
            def __getattr__(self, option):
                read.add(option)
                return getattr(config, option)

        aero.MODELS[name].from_config(Reads())
        assert model_options(name) == read & aerodynamic, name
        for option in aerodynamic - read:  # and every other aerodynamic option is refused with it
            assert OPTIONS[option].metadata["models"] and name not in OPTIONS[option].metadata["models"]


def test_a_model_registered_from_elsewhere_takes_the_options_its_from_config_reads():
    @dataclass(frozen=True)
    class AirOnly:
        air_density: float

    kernel = namedtuple("AirOnlyKernel", ["rho"])
    model = aero.AeroModel("air_only", AirOnly, 100, kernel, None, None, None,
                           lambda config: AirOnly(config.air_density))
    aero.register(model)
    try:
        assert FlightConfig(model="air_only", air_density=1.0).aero_parameters() == AirOnly(1.0)
        with pytest.raises(ValueError, match="cp = 2.0 is an option of the dbet model; model = 'air_only' does not"):
            FlightConfig(model="air_only", cp=2.0)
    finally:
        aero.MODELS.pop("air_only")


def test_the_options_of_the_chosen_model_and_the_defaults_of_every_model_are_taken():
    for name in SHIPPED:
        FlightConfig(model=name).inputs()
        config_from_cli(build_parser().parse_args(["fly", "m.npz", "--model", name, "-o", "x"])).inputs()
    lattice = FlightConfig(model="uvlm3d", freestream_speed=2.0, freestream_azimuth_deg=90.0, core_radius=0.3,
                           wake_length=10, air_density=1.0)
    assert lattice.aero_parameters().freestream == pytest.approx([0.0, 0.0, 2.0], abs=1e-12)
    assert FlightConfig(model="dbet", cp=1.0, blades=5, air_density=1.0).aero_parameters().n_blades == 5
    assert FlightConfig(model="uvlm", panels=5, blades=5, cutoff=0.2).aero_parameters().n_panels == 5
    args = build_parser().parse_args(["fly", "m.npz", "--model", "uvlm3d", "--freestream-speed", "2", "-o", "x"])
    assert config_from_cli(args).aero_parameters().freestream_speed == 2.0
    # an option given at its default value with a model that does not read it is harmless
    assert config_from_cli(build_parser().parse_args(["fly", "m.npz", "--panels", "20", "-o", "x"])).panels == 20
    cases = expand({"base": {"model": "uvlm3d", "freestream_speed": 1.0}, "grid": {"f1_hz": [40.0, 50.0]}})
    assert [c["freestream_speed"] for c in cases] == [1.0, 1.0]


def test_cli_flies_the_lattice_in_a_free_stream(capsys, tmp_path, files):
    code, out, err = run(capsys, "fly", files["model"], "--model", "uvlm3d", "--freestream-speed", "2",
                         "--chordwise-panels", "2", "--spanwise-panels", "2", "--wingbeats", "1", "--no-plots",
                         "--no-resolution-check", "-o", tmp_path / "o", "--json")
    assert code == 0, err
    assert np.isfinite(json.loads(out)["mean_lift_n"])


# ------------------------------------------------------------------------------ time resolution

def test_api_refuses_too_few_steps_before_the_flight(files):
    with pytest.raises(ValueError, match=r"^steps_per_wingbeat = 3 is below the minimum 24 for these kinematics"):
        FlightConfig(steps_per_wingbeat=3).inputs()
    # the model's default steps (72 for uvlm3d) are checked too: the rippled roll needs 78
    with pytest.raises(ValueError, match=r"^steps_per_wingbeat = 72 is below the minimum 78"):
        FlightConfig(model="uvlm3d", kinematics=files["rippled"]).inputs()
    FlightConfig(model="uvlm3d", kinematics=files["rippled"], steps_per_wingbeat=78).inputs()


def test_cli_refuses_too_few_steps_before_loading_the_model(capsys, tmp_path):
    line = one_error_line(*run(capsys, "fly", tmp_path / "missing.npz", "--steps-per-wingbeat", "3",
                               "-o", tmp_path / "o"))
    assert line.startswith("steps_per_wingbeat = 3 is below the minimum 24")
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("spec, match", [
    ({"base": {"steps_per_wingbeat": 3}, "cases": [{}]},
     r"case 0 \(steps_per_wingbeat=3\): steps_per_wingbeat = 3 is below the minimum 24"),
    ({"grid": {"steps_per_wingbeat": [48, 3], "f1_hz": [40.0, 50.0]}},
     r"case 2 \(f1_hz=40.0, steps_per_wingbeat=3\): steps_per_wingbeat = 3 is below the minimum 24"),
    ({"grid": {"model": ["dbet", "uvlm3d"]}, "base": {"kinematics": "RIPPLED"}},
     r"case 1 \(model=uvlm3d, kinematics=.*\): steps_per_wingbeat = 72 is below the minimum 78"),
])
def test_sweep_refuses_too_few_steps_before_the_run(tmp_path, files, spec, match):
    spec = json.loads(json.dumps(spec).replace('"RIPPLED"', json.dumps(files["rippled"])))
    with pytest.raises(ValueError, match=match):
        run_sweep(spec, tmp_path / "s", workers=1, progress=False)
    assert not (tmp_path / "s").exists()


def test_cli_sweep_refuses_too_few_steps(capsys, tmp_path):
    spec = tmp_path / "s.json"
    spec.write_text(json.dumps({"base": {"steps_per_wingbeat": 3}, "grid": {"f1_hz": [40.0, 50.0]}}))
    line = one_error_line(*run(capsys, "sweep", spec, "-o", tmp_path / "s", "--workers", "1", "--json"))
    assert "case 0 (" in line and "steps_per_wingbeat = 3 is below the minimum 24" in line
    assert not (tmp_path / "s").exists()


def test_a_sweep_checks_the_resolution_once_per_kinematics_and_steps(monkeypatch, files):
    """1 000 cases over C_P with two kinematics and two step counts: four resolution checks."""
    from flapwing.rom import config

    checked = []
    check = config.check_steps
    monkeypatch.setattr(config, "check_steps", lambda n, kinematics: (checked.append(n), check(n, kinematics)))
    cases = expand({"grid": {"cp": {"start": 1.0, "stop": 3.495, "step": 0.01}, "steps_per_wingbeat": [48, 96],
                             "kinematics": [None, files["kinematics"]]}})
    assert len(cases) == 1000
    assert sorted(checked) == [48, 48, 96, 96]
