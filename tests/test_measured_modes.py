"""Measured modes (modal/measured.py, ``flapwing modes-import``): the FE modes of the paper's 55 Hz
wing sampled at 200 scattered points with 2 % noise, imported from CSV and UFF (mode shapes in
dataset 55, or the vibrometer's FRFs in dataset 58) and flown with DBET, fly as the FE modes do;
the fit's residual is the noise level; the fitted modes are mass-orthogonal; the measured damping
ratios fly unless a damping ratio is given; bad input is one line, also through the CLI."""

import json

import numpy as np
import pytest

from flapwing import meshes, modal
from flapwing.modal.measured import (MeasuredModes, fit_measured_modes, read_csv_modes, read_measured_modes,
                                     write_csv_modes)
from flapwing.rom.cli import main
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.structure import ModalStructure

pyuff = pytest.importorskip("pyuff")

MEDIUM = {"modulus": 1.365e8, "poisson": 0.3, "density": 235.5, "thickness": 0.17e-3}  # f1 = 54.5 Hz
MATERIAL = modal.PlateMaterial(MEDIUM["modulus"], MEDIUM["density"], MEDIUM["thickness"], MEDIUM["poisson"])
MASS_ARGS = ["--density", "235.5", "--thickness", "0.00017"]
NOISE = 0.02  # standard deviation of the noise / RMS of each mode's samples
N_POINTS = 200
SETTINGS = FlightSettings(wingbeats=4)  # DBET, 100 steps per wingbeat: steady to 1e-6 after 4 wingbeats
CHECKED = ("tip_te_peak_deflection_m", "mean_lift_n", "mean_power_w")


@pytest.fixture(scope="module")
def mesh():
    return modal.read_mesh(meshes.path())


@pytest.fixture(scope="module")
def fe(mesh):
    """The FE modes of the 55 Hz wing on the default mesh (the truth)."""
    return modal.plate_modes(mesh, MATERIAL, 2)


@pytest.fixture(scope="module")
def fe_flight(fe):
    return fly(fe, Kinematics.harmonic(), settings=SETTINGS).summary()


def scattered_points(mesh, n=N_POINTS, seed=0):
    """n points uniform on the default mesh's 20 x 50 mm rectangle (x chordwise, y spanwise)."""
    lo, hi = mesh.points.min(axis=0), mesh.points.max(axis=0)
    assert mesh.areas.sum() == pytest.approx(np.prod(hi - lo), rel=1e-12)  # the planform fills its bounding box
    return lo + (hi - lo) * np.random.default_rng(seed).random((n, 2))


def noisy_measurement(fe, points, noise=NOISE, seed=1, zeta=(0.05, 0.05)) -> MeasuredModes:
    """φ_k at the points in arbitrary units (a scale and a sign per mode) plus Gaussian noise."""
    shapes = fe.evaluate(points).phi * np.array([3.0e3, -2.0e2])
    rms = np.sqrt(np.mean(shapes**2, axis=0))
    shapes = shapes + noise * rms * np.random.default_rng(seed).standard_normal(shapes.shape)
    return MeasuredModes(points, shapes, fe.frequencies_hz, np.asarray(zeta))


@pytest.fixture(scope="module")
def measured(mesh, fe):
    return noisy_measurement(fe, scattered_points(mesh))


def relative_changes(summary, reference):
    return {k: abs(summary[k] - reference[k]) / abs(reference[k]) for k in CHECKED}


def mass_norm_error(fe, model):
    """min over the sign of ||φ_fit ∓ φ_FE||_M per mode (both mass-normalised: 0 is exact, 1e-2 is 1 %;
    a mode's sign is a convention, the largest nodal deflection positive, which a near tie can flip)."""
    M = modal.model.plate_operators(fe.mesh, fe.material).ops.mass
    norms = [np.sqrt(np.einsum("ik,ik->k", diff, M @ diff)) for diff in (model.dofs - fe.dofs, model.dofs + fe.dofs)]
    return np.minimum(*norms)


# ------------------------------------------------------------------------------------------ the fit

def test_exact_samples_recover_the_fe_modes(mesh, fe):
    """Noise-free samples of shapes that lie in the FE space: the fit reproduces them (M-norm 1e-3),
    with their frequencies, a_k, b_k, mass and inertia."""
    fit = fit_measured_modes(mesh, MATERIAL, noisy_measurement(fe, scattered_points(mesh), noise=0.0))
    m = fit.model
    assert np.all(mass_norm_error(fe, m) < 1e-3), mass_norm_error(fe, m)
    assert np.all(fit.residual < 1e-4)
    assert m.frequencies_hz == pytest.approx(fe.frequencies_hz, rel=1e-12)
    signs = np.sign(np.sum(m.dofs * fe.dofs, axis=0))[:, None]
    assert m.a * signs == pytest.approx(fe.a, rel=2e-3, abs=1e-3 * np.abs(fe.a).max())
    assert m.b * signs == pytest.approx(fe.b, rel=2e-3, abs=1e-3 * np.abs(fe.b).max())
    assert (m.mass, m.center_of_mass.tolist(), m.inertia.tolist()) == \
        (fe.mass, fe.center_of_mass.tolist(), fe.inertia.tolist())  # the same mass model, bit for bit
    assert np.diag(fit.mass_gram) == pytest.approx(1.0, abs=1e-12)
    assert fit.equivalent_modulus == pytest.approx(MEDIUM["modulus"], rel=1e-3)  # Rayleigh: the true E


def test_noisy_fit_residual_is_the_noise_level_and_modes_are_mass_orthogonal(mesh, fe, measured):
    fit = fit_measured_modes(mesh, MATERIAL, measured)
    clean = noisy_measurement(fe, measured.points, noise=0.0)
    realised = np.linalg.norm(measured.shapes - clean.shapes, axis=0) / np.linalg.norm(measured.shapes, axis=0)
    # a fit that keeps the shape and removes the noise leaves ||(I - H) noise||, about the noise times
    # sqrt(1 - tr H / n) (tr H: the parameters the fit used, 20 to 35 of 200)
    expected = realised * np.sqrt(1.0 - fit.effective_dofs / N_POINTS)
    assert fit.residual == pytest.approx(expected, rel=0.1)
    assert np.all((0.7 * NOISE < fit.residual) & (fit.residual < 1.05 * NOISE)), fit.residual
    assert fit.max_off_diagonal < 1e-2, fit.mass_gram
    assert np.all(mass_norm_error(fe, fit.model) < 2e-2)
    assert np.all(fit.effective_dofs < N_POINTS / 4)
    # the regulariser is scale-free: other units of the shapes, another modulus, the same fit
    scaled = MeasuredModes(measured.points, 1e-6 * measured.shapes, measured.frequencies_hz, measured.damping_ratios)
    stiff = modal.PlateMaterial(10 * MEDIUM["modulus"], MEDIUM["density"], MEDIUM["thickness"], MEDIUM["poisson"])
    other = fit_measured_modes(mesh, stiff, scaled)
    assert other.model.dofs == pytest.approx(fit.model.dofs, rel=1e-6, abs=1e-9 * np.abs(fit.model.dofs).max())
    assert other.regularisation == pytest.approx(fit.regularisation)


def test_unregularised_fit_would_follow_the_noise(mesh, fe, measured):
    """The test above can fail: with the smallest α of the grid the fit interpolates the noise
    (residual far below the noise level, modes far from the FE modes)."""
    from flapwing.modal import measured as module

    grid = module.REGULARISATION_GRID
    try:
        module.REGULARISATION_GRID = grid[:1]
        fit = fit_measured_modes(mesh, MATERIAL, measured)
    finally:
        module.REGULARISATION_GRID = grid
    assert np.all(fit.residual < 0.1 * NOISE)
    assert np.all(mass_norm_error(fe, fit.model) > 0.05)  # ten times the regularised fit's error
    assert np.all(fit.rayleigh_frequencies_hz > 10 * fe.frequencies_hz)  # rough: the noise's bending energy


# ------------------------------------------------------------------------------- round trips, flown

def check_flight(model, fe_flight, fit_residual):
    change = relative_changes(fly(model, Kinematics.harmonic(), settings=SETTINGS).summary(), fe_flight)
    assert max(change.values()) < 0.02, change
    assert np.all((0.7 * NOISE < np.asarray(fit_residual)) & (np.asarray(fit_residual) < 1.05 * NOISE)), fit_residual
    return change


def test_csv_round_trip_flies_as_the_fe_modes(mesh, fe_flight, measured, tmp_path):
    write_csv_modes(measured, tmp_path / "shapes.csv", tmp_path / "modes.csv")
    back = read_csv_modes(tmp_path / "shapes.csv", tmp_path / "modes.csv")
    assert np.array_equal(back.shapes, measured.shapes) and np.array_equal(back.points, measured.points)
    fit = fit_measured_modes(mesh, MATERIAL, back)
    path = fit.model.save(tmp_path / "measured.npz")
    loaded = modal.load(path)  # the file `flapwing fly --modes` reads
    assert np.array_equal(loaded.damping_ratios, [0.05, 0.05]) and np.array_equal(loaded.dofs, fit.model.dofs)
    check_flight(loaded, fe_flight, fit.residual)


def write_uff_nodes(path, points, dataset=15):
    numbers = np.arange(1, len(points) + 1)
    zeros = np.zeros(len(points), int)
    prepare = pyuff.prepare_15 if dataset == 15 else pyuff.prepare_2411
    pyuff.UFF(str(path)).write_sets(prepare(node_nums=numbers, def_cs=zeros, disp_cs=zeros, color=zeros + 1,
                                            x=points[:, 0], y=points[:, 1], z=np.zeros(len(points))), mode="add")
    return numbers


def write_uff_55(path, measured: MeasuredModes, dataset=15):
    """Geometry (dataset 15 or 2411) and one dataset 55 (normal mode, z translation) per mode."""
    numbers = write_uff_nodes(path, measured.points, dataset)
    uff = pyuff.UFF(str(path))
    for k in range(measured.n_modes):
        zeros = np.zeros(measured.n_points)
        uff.write_sets(pyuff.prepare_55(
            model_type=1, analysis_type=2, data_ch=2, spec_data_type=8, data_type=2, n_data_per_node=3,
            r1=zeros, r2=zeros, r3=measured.shapes[:, k], load_case=1, mode_n=k + 1,
            freq=float(measured.frequencies_hz[k]), modal_m=1.0, modal_damp_vis=float(measured.damping_ratios[k]),
            modal_damp_his=0.0, node_nums=numbers), mode="add")


@pytest.mark.parametrize("dataset", [15, 2411])
def test_uff_mode_shapes_round_trip_flies_as_the_fe_modes(mesh, fe_flight, measured, tmp_path, dataset):
    write_uff_55(tmp_path / "scan.uff", measured, dataset)
    back = read_measured_modes(tmp_path / "scan.uff")
    assert back.shapes == pytest.approx(measured.shapes, rel=1e-5)  # E13.5: six digits
    assert back.points == pytest.approx(measured.points, rel=1e-5)
    assert back.frequencies_hz == pytest.approx(measured.frequencies_hz, rel=1e-5)
    assert np.array_equal(back.damping_ratios, [0.05, 0.05])
    fit = fit_measured_modes(mesh, MATERIAL, back)
    check_flight(fit.model, fe_flight, fit.residual)
    assert main([str(a) for a in ["modes-import", meshes.path(), tmp_path / "scan.uff", "--modulus", "1.365e8",
                                  *MASS_ARGS, "-o", tmp_path / "cli.npz"]]) == 0
    assert np.array_equal(modal.load(tmp_path / "cli.npz").dofs, fit.model.dofs)  # the CLI is this fit


def write_uff_units(path, length_factor, code=5):
    """Units dataset 164: ``length_factor`` converts metres to the file's length unit (1000: mm)."""
    pyuff.UFF(str(path)).write_sets(pyuff.prepare_164(
        units_code=code, units_description="file units", temp_mode=1, length=length_factor, force=1.0, temp=1.0,
        temp_offset=273.15), mode="add")


def test_uff_in_millimetres_reads_in_metres(measured, tmp_path):
    """A scan exported in millimetres (dataset 164, length factor 1000, what vibrometer software writes
    with mm selected): its node coordinates are divided by the factor; the same file without the units
    dataset is read as metres, 1000 times too large. A bad or ambiguous units dataset is refused."""
    in_mm = MeasuredModes(measured.points * 1000.0, measured.shapes, measured.frequencies_hz,
                          measured.damping_ratios)
    write_uff_units(tmp_path / "mm.uff", 1000.0)
    write_uff_55(tmp_path / "mm.uff", in_mm)
    back = read_measured_modes(tmp_path / "mm.uff")
    assert back.points == pytest.approx(measured.points, rel=1e-5)
    assert back.shapes == pytest.approx(measured.shapes, rel=1e-5)  # shapes are scale-free: not converted
    write_uff_55(tmp_path / "no_units.uff", in_mm)
    assert read_measured_modes(tmp_path / "no_units.uff").points == pytest.approx(measured.points * 1000.0,
                                                                                 rel=1e-5)
    write_uff_units(tmp_path / "two.uff", 1000.0)
    write_uff_units(tmp_path / "two.uff", 1.0, code=1)
    write_uff_55(tmp_path / "two.uff", in_mm)
    with pytest.raises(ValueError, match=r"2 units datasets \(164\) with different length factors \[1.0, 1000.0\]"):
        read_measured_modes(tmp_path / "two.uff")
    write_uff_units(tmp_path / "zero.uff", 0.0)
    write_uff_55(tmp_path / "zero.uff", in_mm)
    with pytest.raises(ValueError, match="units dataset 164 has length factor 0.0; expected a positive number"):
        read_measured_modes(tmp_path / "zero.uff")


def test_uff_complex_modes_give_frequency_damping_and_real_shapes(measured, tmp_path):
    """Dataset 55 of a complex eigenvalue analysis: λ = -ζ ω_n + i ω_n sqrt(1 - ζ²) gives f = ω_n / 2π and
    ζ; a shape rotated by a phase gives back the real one (up to the sign, a convention)."""
    numbers = write_uff_nodes(tmp_path / "complex.uff", measured.points)
    uff = pyuff.UFF(str(tmp_path / "complex.uff"))
    for k, zeta in enumerate((0.03, 0.2)):
        wn = 2 * np.pi * measured.frequencies_hz[k]
        zeros = np.zeros(measured.n_points, complex)
        uff.write_sets(pyuff.prepare_55(
            model_type=1, analysis_type=3, data_ch=2, spec_data_type=8, data_type=5, n_data_per_node=3, r1=zeros,
            r2=zeros, r3=measured.shapes[:, k] * np.exp(1j * (0.7 + k)), load_case=1, mode_n=k + 1,
            eig=complex(-zeta * wn, wn * np.sqrt(1 - zeta**2)), modal_a=1 + 0j, modal_b=0j, node_nums=numbers),
            mode="add")
    back = read_measured_modes(tmp_path / "complex.uff")
    assert back.frequencies_hz == pytest.approx(measured.frequencies_hz, rel=1e-5)
    assert back.damping_ratios == pytest.approx([0.03, 0.2], rel=1e-5)
    signs = np.sign(np.sum(back.shapes * measured.shapes, axis=0))
    assert back.shapes * signs == pytest.approx(measured.shapes, rel=1e-4, abs=1e-5 * np.abs(measured.shapes).max())


def synthetic_frfs(fe, points, reference, band_hz, zeta=0.05, noise=NOISE, seed=2):
    """Mobility FRFs (velocity / force) at the points for a force at ``reference``, from the FE modes:
    iω Σ_k φ_k(x) φ_k(x_ref) / (ω_k² - ω² + 2 i ζ ω_k ω), plus complex noise of ``noise`` times each
    point's RMS FRF. Returns (n_freq, n_points)."""
    phi, phi_ref = fe.evaluate(points).phi, fe.evaluate(reference).phi[0]
    w, wk = 2 * np.pi * band_hz, fe.omega
    receptance = (phi[None] * phi_ref / (wk**2 - w[:, None, None] ** 2 + 2j * zeta * wk * w[:, None, None])).sum(-1)
    mobility = 1j * w[:, None] * receptance
    rng = np.random.default_rng(seed)
    scale = np.sqrt(np.mean(np.abs(mobility) ** 2, axis=0)) / np.sqrt(2)
    return mobility + noise * scale * (rng.standard_normal(mobility.shape) + 1j * rng.standard_normal(mobility.shape))


def write_uff_scan(path, fe, points, band_hz=np.arange(2.0, 120.0, 0.5)):
    """A vibrometer scan file: the points (dataset 15) and one mobility FRF per point (dataset 58, z),
    from :func:`synthetic_frfs` with the force at (0.015, 0.045) m."""
    frf = synthetic_frfs(fe, points, np.array([0.015, 0.045]), band_hz)
    numbers = write_uff_nodes(path, points)
    uff = pyuff.UFF(str(path))
    for p, node in enumerate(numbers):
        uff.write_sets(pyuff.prepare_58(
            func_type=4, rsp_node=int(node), rsp_dir=3, ref_node=1, ref_dir=3, data=frf[:, p], x=band_hz,
            abscissa_spacing=1, abscissa_spec_data_type=18, ordinate_spec_data_type=11, orddenom_spec_data_type=13,
            id1="mobility"), mode="add")


def test_uff_frf_scan_round_trip_flies_as_the_fe_modes(mesh, fe, fe_flight, measured, tmp_path):
    """The vibrometer's own export: one velocity FRF (dataset 58, z) per scan point, poles from a table."""
    write_uff_scan(tmp_path / "scan.uff", fe, measured.points)
    table = tmp_path / "modes.csv"
    table.write_text("frequency_hz,damping_ratio\n" + "".join(f"{float(f)!r},0.05\n" for f in fe.frequencies_hz))
    back = read_measured_modes(tmp_path / "scan.uff", table)
    fit = fit_measured_modes(mesh, MATERIAL, back)
    assert np.all(mass_norm_error(fe, fit.model) < 2e-2)
    assert fit.max_off_diagonal < 1e-2
    change = relative_changes(fly(fit.model, Kinematics.harmonic(), settings=SETTINGS).summary(), fe_flight)
    assert max(change.values()) < 0.02, change


def test_veins_are_in_the_mass_model():
    """A veined wing (the shipped illustrative fruitfly): the measured model's mass, centre of mass and
    I_0 include the veins, exactly as the FE model's do; without them the mass is the membrane's."""
    from flapwing.modal.veins import read_veins

    mesh_ = modal.read_mesh(meshes.path("fruitfly_veined"))
    veins = read_veins(meshes.outline_path("fruitfly_veined"))
    membrane = modal.PlateMaterial(1e9, 1200.0, 1e-5)
    fe_ = modal.plate_modes(mesh_, membrane, 2, veins=veins)
    points = mesh_.points[np.random.default_rng(0).choice(mesh_.n_nodes, 60, replace=False)]
    measured_ = MeasuredModes(points, fe_.evaluate(points).phi, fe_.frequencies_hz, [0.05, 0.05])
    fit = fit_measured_modes(mesh_, membrane, measured_, veins=veins)
    assert (fit.model.mass, fit.model.inertia.tolist()) == (fe_.mass, fe_.inertia.tolist())
    assert fit.model.veins == fe_.veins and np.all(fit.residual < 1e-2)
    bare = fit_measured_modes(mesh_, membrane, measured_).model
    assert bare.mass == pytest.approx(1200.0 * 1e-5 * mesh_.areas.sum(), rel=1e-9)
    assert bare.mass < 0.9 * fe_.mass


# ------------------------------------------------------------------------------------------ damping

def test_measured_damping_flies_unless_a_damping_ratio_is_given(mesh, fe, tmp_path, capsys):
    fit = fit_measured_modes(mesh, MATERIAL, noisy_measurement(fe, scattered_points(mesh), zeta=(0.02, 0.08)))
    path = fit.model.save(tmp_path / "wing.npz")
    model = modal.load(path)
    assert ModalStructure.from_model(model, 2, None).damping.tolist() == [0.02, 0.08]
    assert ModalStructure.from_model(model, 1, None).damping.tolist() == [0.02]
    assert ModalStructure.from_model(model, 2, 0.05).damping.tolist() == [0.05, 0.05]
    assert ModalStructure.from_model(fe, 2, None).damping.tolist() == [0.05, 0.05]  # FE model: the paper's 5 %
    s = FlightSettings(wingbeats=2)
    default = fly(model, Kinematics.harmonic(), settings=s).summary()
    assert default["mean_power_w"] == fly(model, Kinematics.harmonic(), damping=[0.02, 0.08], settings=s
                                          ).summary()["mean_power_w"]
    given = fly(model, Kinematics.harmonic(), damping=0.05, settings=s).summary()
    assert abs(given["mean_power_w"] / default["mean_power_w"] - 1) > 1e-3  # the damping matters here
    flights = {}
    for name, extra in (("measured", []), ("given", ["--damping", "0.05"])):
        argv = ["fly", path, "--json", "-o", tmp_path / name, "--no-plots", "--no-resolution-check",
                "--wingbeats", "2", *extra]
        assert main([str(a) for a in argv]) == 0
        flights[name] = json.loads(capsys.readouterr().out)
    assert flights["measured"]["mean_power_w"] == pytest.approx(default["mean_power_w"], rel=1e-12)
    assert flights["given"]["mean_power_w"] == pytest.approx(given["mean_power_w"], rel=1e-12)


def test_fe_model_files_load_without_damping_ratios(fe, tmp_path):
    assert fe.damping_ratios is None
    assert modal.load(fe.save(tmp_path / "fe.npz")).damping_ratios is None
    arrays = dict(np.load(tmp_path / "fe.npz"))
    for bad in ([0.05], [0.05, 1.0], [0.05, np.nan]):  # a damaged file: one line naming the array
        np.savez(tmp_path / "bad.npz", **arrays, damping_ratios=np.array(bad))
        with pytest.raises(ValueError, match="'damping_ratios' must hold 2 ratios in \\[0, 1\\)"):
            modal.load(tmp_path / "bad.npz")


# ---------------------------------------------------------------------------------------------- CLI

def test_cli_imports_csv_and_reports_the_fit(mesh, fe_flight, measured, tmp_path, capsys):
    write_csv_modes(measured, tmp_path / "shapes.csv", tmp_path / "modes.csv")
    argv = ["modes-import", "--json", meshes.path(), tmp_path / "shapes.csv", "--frequencies", tmp_path / "modes.csv",
            *MASS_ARGS, "-o", tmp_path / "measured.npz"]
    assert main([str(a) for a in argv]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["file"] == str(tmp_path / "measured.npz")
    assert np.all((0.7 * NOISE < np.asarray(out["fit_residual"])) & (np.asarray(out["fit_residual"]) < 1.05 * NOISE))
    assert out["mass_orthogonality_max_off_diagonal"] < 1e-2
    assert out["damping_ratios"] == [0.05, 0.05]
    # no --modulus: the equivalent one is stored (the true E to the noise's effect on the Rayleigh quotients)
    assert out["material"]["youngs_modulus_pa"] == pytest.approx(MEDIUM["modulus"], rel=0.05)
    model = modal.load(tmp_path / "measured.npz")
    check_flight(model, fe_flight, out["fit_residual"])


def one_error_line(capsys, argv, *needles):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("flapwing: error: ") and "Traceback" not in err, err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


def _write(tmp_path, points, shapes, frequencies, damping, name="shapes.csv"):
    m = object.__new__(MeasuredModes)  # unchecked, to write bad files
    values = {"points": points, "shapes": shapes, "frequencies_hz": frequencies, "damping_ratios": damping}
    for key, value in values.items():
        object.__setattr__(m, key, np.asarray(value, float))
    object.__setattr__(m, "source", "test")
    names = ",".join(f"w_{k + 1}" for k in range(m.shapes.shape[1]))
    np.savetxt(tmp_path / name, np.column_stack([m.points, m.shapes]), delimiter=",", header=f"x,y,{names}",
               comments="", fmt="%.17g")
    np.savetxt(tmp_path / "modes.csv", np.column_stack([m.frequencies_hz, m.damping_ratios]), delimiter=",",
               header="frequency_hz,damping_ratio", comments="", fmt="%.17g")
    return tmp_path / name, tmp_path / "modes.csv"


def bad_cases(measured):
    p, w, f, z = measured.points, measured.shapes, measured.frequencies_hz, measured.damping_ratios
    nan = w.copy()
    nan[17, 1] = np.nan
    outside = p.copy()
    outside[5] = (0.03, 0.01)  # 1 cm behind the trailing edge
    return {
        "too few points": ((p[:9], w[:9], f, z), ("9 distinct points for 2 modes", "need at least 10")),
        "NaN": ((p, nan, f, z), ("not finite", "point 17 (from 0), mode 2")),
        "outside": ((outside, w, f, z), ("outside the wing mesh", "[0.03, 0.01]")),
        "counts": ((p, w, np.r_[f, 99.0], np.r_[z, 0.05]), ("2 mode shapes but 3 frequencies",)),
        "negative frequency": ((p, w, -f, z), ("mode 1", "must be > 0")),
        "damping 1": ((p, w, f, [0.05, 1.0]), ("damping ratio of mode 2 is 1", "[0, 1)")),
        "negative damping": ((p, w, f, [-0.01, 0.05]), ("damping ratio of mode 1 is -0.01",)),
    }


@pytest.mark.parametrize("case", ["too few points", "NaN", "outside", "counts", "negative frequency", "damping 1",
                                  "negative damping"])
def test_bad_measurements_are_one_clear_line(mesh, measured, tmp_path, capsys, case):
    args, needles = bad_cases(measured)[case]
    shapes, table = _write(tmp_path, *args)
    with pytest.raises(ValueError) as info:
        fit_measured_modes(mesh, MATERIAL, read_csv_modes(shapes, table))
    assert "\n" not in str(info.value) and all(n in str(info.value) for n in needles), str(info.value)
    one_error_line(capsys, ["modes-import", meshes.path(), shapes, "--frequencies", table, *MASS_ARGS,
                            "-o", tmp_path / "out.npz"], *needles)
    assert not (tmp_path / "out.npz").exists()


def test_bad_files_and_options_are_one_clear_line(measured, tmp_path, capsys):
    shapes, table = _write(tmp_path, measured.points, measured.shapes, measured.frequencies_hz,
                           measured.damping_ratios)
    base = ["modes-import", meshes.path()]
    out = ["-o", tmp_path / "out.npz"]
    one_error_line(capsys, [*base, shapes, *MASS_ARGS, *out], "need a frequency table", "--frequencies")
    one_error_line(capsys, [*base, shapes, "--frequencies", table, "--density", "235.5", *out], "--thickness")
    one_error_line(capsys, [*base, tmp_path / "none.csv", "--frequencies", table, *MASS_ARGS, *out], "file not found")
    one_error_line(capsys, [*base, tmp_path / "scan.txt", "--frequencies", table, *MASS_ARGS, *out], "unknown suffix")
    (tmp_path / "bad_header.csv").write_text("x,z,w\n" + "0.01,0.02,1\n" * 20)
    one_error_line(capsys, [*base, tmp_path / "bad_header.csv", "--frequencies", table, *MASS_ARGS, *out],
                   "header 'x,y,<mode 1>,...'")
    (tmp_path / "word.csv").write_text("x,y,w\n0.01,0.02,1\n0.01,abc,1\n")
    one_error_line(capsys, [*base, tmp_path / "word.csv", "--frequencies", table, *MASS_ARGS, *out],
                   "line 3, column 2: not a number")
    (tmp_path / "table.csv").write_text("f,zeta\n50,0.05\n")
    one_error_line(capsys, [*base, shapes, "--frequencies", tmp_path / "table.csv", *MASS_ARGS, *out],
                   "frequency_hz,damping_ratio")
    (tmp_path / "garbage.uff").write_text("    -1\n  2411\nnot numbers at all\n    -1\n")
    one_error_line(capsys, [*base, tmp_path / "garbage.uff", *MASS_ARGS, *out], "garbage.uff")
    pyuff.UFF(str(tmp_path / "geometry.uff")).write_sets(pyuff.prepare_15(
        node_nums=[1, 2], def_cs=np.zeros(2, int), disp_cs=np.zeros(2, int), color=np.ones(2, int),
        x=[0.0, 0.01], y=[0.0, 0.01], z=[0.0, 0.0]), mode="add")
    one_error_line(capsys, [*base, tmp_path / "geometry.uff", *MASS_ARGS, *out], "neither mode shapes")
    (tmp_path / "out.npz").write_text("keep me")
    one_error_line(capsys, [*base, shapes, "--frequencies", table, *MASS_ARGS, *out], "exists", "--overwrite")
    assert (tmp_path / "out.npz").read_text() == "keep me"


def test_uff_frfs_need_the_poles(mesh, fe, measured, tmp_path):
    numbers = write_uff_nodes(tmp_path / "scan.uff", measured.points[:12])
    band = np.arange(10.0, 100.0, 1.0)
    for node in numbers:
        pyuff.UFF(str(tmp_path / "scan.uff")).write_sets(pyuff.prepare_58(
            func_type=4, rsp_node=int(node), rsp_dir=3, ref_node=1, ref_dir=3, data=np.ones(band.size, complex),
            x=band, abscissa_spacing=1, abscissa_spec_data_type=18, ordinate_spec_data_type=8,
            orddenom_spec_data_type=13), mode="add")
    with pytest.raises(ValueError, match="give the natural frequencies and damping ratios"):
        read_measured_modes(tmp_path / "scan.uff")
    (tmp_path / "modes.csv").write_text("frequency_hz,damping_ratio\n54.5,0.05\n150,0.05\n")
    with pytest.raises(ValueError, match=r"natural frequency 150 Hz lies outside the FRFs' band \[10, 99\] Hz"):
        read_measured_modes(tmp_path / "scan.uff", tmp_path / "modes.csv")


def validation_table(tmp_path) -> dict:
    """The numbers of VALIDATION.md: per import route, the fit and the flight against the FE modes."""
    mesh_ = modal.read_mesh(meshes.path())
    fe_ = modal.plate_modes(mesh_, MATERIAL, 2)
    reference = fly(fe_, Kinematics.harmonic(), settings=SETTINGS).summary()
    measured_ = noisy_measurement(fe_, scattered_points(mesh_))
    write_csv_modes(measured_, tmp_path / "shapes.csv", tmp_path / "modes.csv")
    write_uff_55(tmp_path / "modes.uff", measured_)
    write_uff_scan(tmp_path / "frf.uff", fe_, measured_.points)
    routes = {"csv": (tmp_path / "shapes.csv", tmp_path / "modes.csv"), "uff 55": (tmp_path / "modes.uff", None),
              "uff 58 (FRFs)": (tmp_path / "frf.uff", tmp_path / "modes.csv")}
    table = {}
    for name, (path, frequencies) in routes.items():
        fit = fit_measured_modes(mesh_, MATERIAL, read_measured_modes(path, frequencies))
        change = relative_changes(fly(fit.model, Kinematics.harmonic(), settings=SETTINGS).summary(), reference)
        table[name] = {"fit_residual": fit.residual.round(4).tolist(),
                       "max_off_diagonal": round(fit.max_off_diagonal, 5),
                       "mass_norm_error": mass_norm_error(fe_, fit.model).round(4).tolist(),
                       **{k: f"{100 * v:.3f} %" for k, v in change.items()}}
    return table


if __name__ == "__main__":  # python tests/test_measured_modes.py: the VALIDATION.md table
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as folder:
        for route, row in validation_table(Path(folder)).items():
            print(route, json.dumps(row))
