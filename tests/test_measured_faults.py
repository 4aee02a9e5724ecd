"""Broken measured-mode datasets (modal/measured.py, ``flapwing modes-import``) are refused in one line
that names the file, the dataset or line, and what is wrong, from the Python API and from the CLI
(exit 2, one ``flapwing: error:`` line, no output written): UFF files cut inside a dataset or with
damaged records, CSV files with ragged rows, empty or non-numeric cells, NaN/inf, a repeated header or a
frequency table of another length, and measured shapes that are the same, nearly the same, or a
combination of others. The data are the FE modes of the default 20 x 50 mm wing sampled at 60
scattered points, written here; the same data with 3 % noise stay accepted, far from the bound."""

import re

import numpy as np
import pytest

from flapwing import meshes, modal
from flapwing.modal.measured import (DEPENDENCE_BOUND, POINT_DEPENDENCE_BOUND, fit_measured_modes,
                                     import_measured_modes, read_measured_modes)
from flapwing.rom.cli import main

pyuff = pytest.importorskip("pyuff")

MATERIAL = modal.PlateMaterial(1.365e8, 235.5, 0.17e-3, 0.3)  # f1 = 54.5 Hz on the default mesh
MASS_ARGS = ["--density", "235.5", "--thickness", "0.00017"]
N_POINTS = 60
SCALES = np.array([3.0e3, -2.0e2, 5.0e1, 1.0e3])  # arbitrary units and a sign per mode
NOISE = 0.03  # standard deviation of the noise / RMS of each mode's samples


@pytest.fixture(scope="module")
def mesh():
    return modal.read_mesh(meshes.path())


@pytest.fixture(scope="module")
def fe(mesh):
    return modal.plate_modes(mesh, MATERIAL, 4)


@pytest.fixture(scope="module")
def points(mesh):
    lo, hi = mesh.points.min(axis=0), mesh.points.max(axis=0)
    return lo + (hi - lo) * np.random.default_rng(0).random((N_POINTS, 2))


@pytest.fixture(scope="module")
def phi(fe, points):
    """The 4 FE modes at the points in arbitrary units (N_POINTS, 4), noise-free."""
    return fe.evaluate(points).phi * SCALES


def with_noise(shapes, noise=NOISE, seed=1):
    rms = np.sqrt(np.mean(shapes**2, axis=0))
    return shapes + noise * rms * np.random.default_rng(seed).standard_normal(shapes.shape)


# ------------------------------------------------------------------------------------------ writers

def write_csv(folder, points, shapes, frequencies, damping=0.05):
    """shapes.csv (x, y, w_1...) and modes.csv (frequency_hz, damping_ratio), unchecked, full precision."""
    names = ",".join(f"w_{k + 1}" for k in range(shapes.shape[1]))
    np.savetxt(folder / "shapes.csv", np.column_stack([points, shapes]), delimiter=",", header=f"x,y,{names}",
               comments="", fmt="%.17g")
    frequencies = np.asarray(frequencies, float)
    np.savetxt(folder / "modes.csv", np.column_stack([frequencies, np.full(frequencies.size, damping)]),
               delimiter=",", header="frequency_hz,damping_ratio", comments="", fmt="%.17g")
    return folder / "shapes.csv", folder / "modes.csv"


def write_uff(path, points, shapes, frequencies, damping=0.05, geometry=15):
    """Node coordinates (dataset 15 or 2411) and one dataset 55 (normal mode, z) per mode."""
    numbers, zeros = np.arange(1, len(points) + 1), np.zeros(len(points), int)
    uff = pyuff.UFF(str(path))
    prepare = pyuff.prepare_15 if geometry == 15 else pyuff.prepare_2411
    uff.write_sets(prepare(node_nums=numbers, def_cs=zeros, disp_cs=zeros, color=zeros + 1, x=points[:, 0],
                           y=points[:, 1], z=np.zeros(len(points))), mode="add")
    for k in range(shapes.shape[1]):
        uff.write_sets(pyuff.prepare_55(
            model_type=1, analysis_type=2, data_ch=2, spec_data_type=8, data_type=2, n_data_per_node=3,
            r1=zeros * 0.0, r2=zeros * 0.0, r3=shapes[:, k], load_case=1, mode_n=k + 1, freq=float(frequencies[k]),
            modal_m=1.0, modal_damp_vis=damping, modal_damp_his=0.0, node_nums=numbers), mode="add")
    return path


@pytest.fixture(scope="module")
def uff_lines(tmp_path_factory, points, phi, fe):
    """The lines of a valid 4-mode UFF file (with their ends) and the indices (from 0) of its '-1' lines:
    [0, i1] the geometry, then [i_2k, i_2k+1] mode k."""
    path = write_uff(tmp_path_factory.mktemp("uff") / "scan.uff", points, with_noise(phi), fe.frequencies_hz)
    lines = path.read_text().splitlines(True)
    tags = [i for i, line in enumerate(lines) if line.rstrip("\r\n") == "    -1"]
    assert len(tags) == 10 and tags[0] == 0 and tags[-1] == len(lines) - 1
    return lines, tags


# ------------------------------------------------------------------------------------------- checks

def refused(capsys, tmp_path, mesh, measurement, frequencies, needles, stage="read"):
    """The Python API raises one ValueError line holding every needle, in reading (``stage="read"``:
    before the fit) or in the fit; ``flapwing modes-import`` exits 2 with that one line and writes
    nothing."""
    if stage == "read":
        with pytest.raises(ValueError) as info:
            read_measured_modes(measurement, frequencies)
    else:
        measured = read_measured_modes(measurement, frequencies)
        with pytest.raises(ValueError) as info:
            fit_measured_modes(mesh, MATERIAL, measured)
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message, message
    for needle in needles:
        assert needle in message, (needle, message)
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):  # read and fit in one call: the same
        import_measured_modes(mesh, MATERIAL, measurement, frequencies)
    output = tmp_path / "out.npz"
    argv = ["modes-import", meshes.path(), measurement, *(["--frequencies", frequencies] if frequencies else []),
            *MASS_ARGS, "-o", output]
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("flapwing: error: ") and "Traceback" not in err, err
    assert message in lines[0], (message, lines[0])
    assert not output.exists()
    return message


# ------------------------------------------------------------------------------- UFF cut short

def _cut(lines, tags, case):
    """(the text of the file cut as ``case`` says, needles of its message)."""
    mode_opens = {k: tags[2 * k] for k in range(1, 5)}  # mode k's opening '-1' line (index from 0)
    if case == "inside the geometry":
        keep = 20
        return "".join(lines[:keep]), ["dataset 15 at line 1 is truncated", f"ends at line {keep} inside it"]
    if case == "inside mode 1's node data":
        keep = mode_opens[1] + 40
        return "".join(lines[:keep]), [f"dataset 55 at line {mode_opens[1] + 1} (mode 1) is truncated",
                                       f"ends at line {keep} inside it"]
    if case == "inside mode 2's header":
        keep = mode_opens[2] + 9  # record 8, the frequency, is lost
        return "".join(lines[:keep]), [f"dataset 55 at line {mode_opens[2] + 1} (mode 2) is truncated"]
    if case == "in the middle of a line of mode 3":
        keep = mode_opens[3] + 31
        return "".join(lines[:keep]) + lines[keep][:20], [
            f"dataset 55 at line {mode_opens[3] + 1} (mode 3) is truncated", f"ends at line {keep + 1} inside it"]
    if case == "mode 4 without its closing line":
        return "".join(lines[:-1]), [f"dataset 55 at line {mode_opens[4] + 1} (mode 4) is truncated"]
    if case == "just after mode 4's opening line":
        keep = mode_opens[4] + 1
        return "".join(lines[:keep]), [f"ends at line {keep} with the opening '-1' line of a dataset (line {keep})",
                                       "truncated"]
    if case == "the first 46 % of its lines":  # as 370 of 803 lines: inside one of the modes
        keep = int(0.46 * len(lines))
        k = max(k for k, opens in mode_opens.items() if opens < keep)
        assert tags[2 * k + 1] >= keep  # inside mode k, not at its end
        return "".join(lines[:keep]), [f"dataset 55 at line {mode_opens[k] + 1} (mode {k}) is truncated",
                                       f"ends at line {keep} inside it"]
    raise KeyError(case)


@pytest.mark.parametrize("case", ["inside the geometry", "inside mode 1's node data", "inside mode 2's header",
                                  "in the middle of a line of mode 3", "mode 4 without its closing line",
                                  "just after mode 4's opening line", "the first 46 % of its lines"])
def test_uff_cut_inside_a_dataset_is_refused(capsys, tmp_path, mesh, uff_lines, case):
    """pyuff drops a dataset without its closing '-1' line and reads the rest: a 4-mode scan cut inside
    mode 3 was a 2-mode model. Now the file, the dataset, its line and the mode are named."""
    text, needles = _cut(*uff_lines, case)
    (tmp_path / "cut.uff").write_text(text)
    refused(capsys, tmp_path, mesh, tmp_path / "cut.uff", None, ["'" + str(tmp_path / "cut.uff") + "'", *needles])


def test_uff_cut_between_datasets_is_a_valid_shorter_file(tmp_path, uff_lines):
    """The limit of what can be seen: cut exactly after a dataset's closing line, the file is a valid
    file with fewer modes (nothing in a universal file says how many datasets follow)."""
    lines, tags = uff_lines
    (tmp_path / "two.uff").write_text("".join(lines[:tags[5] + 1]))
    assert read_measured_modes(tmp_path / "two.uff").n_modes == 2


# ------------------------------------------------------------------------------- UFF damaged records

def _damage(lines, tags, case):
    """(the lines of the file with the damage ``case``, needles of its message)."""
    lines = list(lines)
    m2, m3 = tags[4], tags[6]  # the opening '-1' lines of modes 2 and 3 (index from 0)
    at2 = f"dataset 55 at line {m2 + 1} (mode 2)"
    at3 = f"dataset 55 at line {m3 + 1} (mode 3)"
    if case == "missing frequency":
        lines[m2 + 9] = " " * 13 + lines[m2 + 9][13:]  # record 8, field 1 blank
        return lines, [at2, f"line {m2 + 10} (record 8): the frequency [Hz] is missing"]
    if case == "a node's values cut short":
        lines[m3 + 13] = lines[m3 + 13][:26] + "\n"  # node 2 of mode 3: 2 of its 3 values
        return lines, [at3, f"line {m3 + 14}: the values of node 2 are not 3 numbers", "(2 fields)"]
    if case == "a node's values line missing":
        del lines[m3 + 13]
        return lines, [at3, f"line {m3 + 14}: the values of node 2 are not 3 numbers"]
    if case == "a node missing in one mode":  # consistent in itself: another node count than mode 1
        del lines[m2 + 12:m2 + 14]
        return lines, [at2, f"has values at {N_POINTS - 1} nodes, mode 1 (dataset 55 at line {tags[2] + 1}) at "
                            f"{N_POINTS}", "every mode needs the same nodes"]
    if case == "a node twice":
        lines[m2 + 12] = lines[m2 + 10]
        return lines, [at2, f"node 1 has values twice (line {m2 + 13})"]
    if case == "a word for a node number":
        lines[m3 + 12] = "     seven\n"
        return lines, [at3, f"line {m3 + 13} is not a node number"]
    if case == "zero frequency":
        lines[m3 + 9] = f"{0.0:13.5e}" + lines[m3 + 9][13:]
        return lines, [at3, "frequency 0 Hz; natural frequencies must be > 0"]
    if case == "record 6 cut short":
        lines[m2 + 7] = lines[m2 + 7][:30] + "\n"
        return lines, [at2, f"line {m2 + 8} (record 6) must hold 6 integers"]
    if case == "a geometry line cut short":
        lines[4] = lines[4][:50] + "\n"
        return lines, ["dataset 15 at line 1: line 5 is not a node record", "it has 5 fields"]
    raise KeyError(case)


@pytest.mark.parametrize("case", ["missing frequency", "a node's values cut short", "a node's values line missing",
                                  "a node missing in one mode", "a node twice", "a word for a node number",
                                  "zero frequency", "record 6 cut short", "a geometry line cut short"])
def test_uff_damaged_records_are_refused(capsys, tmp_path, mesh, uff_lines, case):
    lines, needles = _damage(*uff_lines, case)
    (tmp_path / "bad.uff").write_text("".join(lines))
    message = refused(capsys, tmp_path, mesh, tmp_path / "bad.uff", None, ["bad.uff", *needles])
    assert "seven" not in message  # the file's text is not repeated


@pytest.mark.parametrize("case", ["cut inside the geometry", "a coordinates line missing"])
def test_uff_2411_geometry_faults_are_refused(capsys, tmp_path, mesh, points, phi, fe, case):
    """Dataset 2411 (two lines per node: label and 3 integers, then x, y, z in D25.16)."""
    write_uff(tmp_path / "scan.unv", points, with_noise(phi), fe.frequencies_hz, geometry=2411)
    lines = (tmp_path / "scan.unv").read_text().splitlines(True)
    if case == "cut inside the geometry":
        lines, needles = lines[:31], ["dataset 2411 at line 1 is truncated", "ends at line 31 inside it"]
    else:
        del lines[5]  # node 2's coordinates: node 3's label line where they belong
        needles = ["dataset 2411 at line 1: line 6 is not a node record 2 (x, y, z: 3 numbers)"]
    (tmp_path / "scan.unv").write_text("".join(lines))
    refused(capsys, tmp_path, mesh, tmp_path / "scan.unv", None, ["scan.unv", *needles])


@pytest.mark.parametrize("case", ["cut inside an FRF", "an FRF line missing"])
def test_uff_frf_scan_faults_are_refused(capsys, tmp_path, mesh, points, fe, case):
    """A vibrometer's scan (dataset 58: one receptance FRF per point, from the 4 FE modes with 5 %
    damping) cut inside an FRF, or with a line of one FRF lost (pyuff reads the values it finds)."""
    band = np.arange(20.0, 260.0, 2.0)  # [Hz]
    w, wk, phi_ = 2 * np.pi * band[:, None, None], fe.omega, fe.evaluate(points).phi
    frf = (phi_[None] * phi_[0] / (wk**2 - w**2 + 2j * 0.05 * wk * w)).sum(-1)  # (n_freq, n_points), force at 0
    numbers, zeros = np.arange(1, N_POINTS + 1), np.zeros(N_POINTS, int)
    uff = pyuff.UFF(str(tmp_path / "frf.uff"))
    uff.write_sets(pyuff.prepare_15(node_nums=numbers, def_cs=zeros, disp_cs=zeros, color=zeros + 1,
                                    x=points[:, 0], y=points[:, 1], z=np.zeros(N_POINTS)), mode="add")
    for p, node in enumerate(numbers):
        uff.write_sets(pyuff.prepare_58(
            func_type=4, rsp_node=int(node), rsp_dir=3, ref_node=1, ref_dir=3, data=frf[:, p], x=band,
            abscissa_spacing=1, abscissa_spec_data_type=18, ordinate_spec_data_type=8, orddenom_spec_data_type=13),
            mode="add")
    table = tmp_path / "modes.csv"
    table.write_text("frequency_hz,damping_ratio\n" + "".join(f"{float(f)!r},0.05\n" for f in fe.frequencies_hz))
    assert read_measured_modes(tmp_path / "frf.uff", table).n_points == N_POINTS  # the valid scan
    lines = (tmp_path / "frf.uff").read_text().splitlines(True)
    tags = [i for i, line in enumerate(lines) if line.rstrip("\r\n") == "    -1"]
    third = tags[6]  # the opening '-1' line of node 3's FRF
    if case == "cut inside an FRF":
        lines, needles = lines[:third + 40], [f"dataset 58 at line {third + 1} is truncated"]
    else:
        del lines[third + 30]  # two of its 120 complex values
        needles = [f"dataset 58 at line {third + 1} (the FRF of node 3) has 118 values; its record 7 declares 120"]
    (tmp_path / "frf.uff").write_text("".join(lines))
    refused(capsys, tmp_path, mesh, tmp_path / "frf.uff", table, ["frf.uff", *needles])


# ---------------------------------------------------------------------------------------- CSV defects

def _csv_defect(folder, points, shapes, frequencies, case):
    """Write shapes.csv and modes.csv with the defect ``case``; returns (shapes, table, needles)."""
    shapes_csv, table = write_csv(folder, points, shapes, frequencies)
    lines = shapes_csv.read_text().splitlines(True)  # line 1 the header, line n + 1 point n - 1 (from 0)
    table_lines = table.read_text().splitlines(True)

    def cell(line, column, text):
        cells = lines[line - 1].rstrip("\n").split(",")
        cells[column - 1] = text
        lines[line - 1] = ",".join(cells) + "\n"

    needles = {
        "ragged row": ["line 10: 5 values, the header has 6 columns"],
        "cut in the middle of a row": ["line 31: 3 values, the header has 6 columns"],
        "empty cell": ["line 12, column 4: empty"],
        "word": ["line 12, column 4: not a number"],
        "NaN": ["line 14, column 5: a mode shape value is not finite (NaN or inf) at point 12 (from 0), mode 3"],
        "inf coordinate": ["line 14, column 1: a coordinate is not finite (NaN or inf) at point 12 (from 0), x"],
        "two scans appended": [f"line {N_POINTS + 2} repeats the header of line 1", "two files appended"],
        "a frequency missing": ["4 mode shapes but 3 frequencies", "shape column 6 (w_4) has no line in the table"],
        "a frequency too many": ["4 mode shapes but 5 frequencies", "its line 6 has no shape column"],
        "NaN frequency": ["modes.csv' line 3: the frequency of mode 2 is not finite"],
        "table cut in the middle of a row": ["modes.csv' line 5: 1 values, the header has 2 columns"],
    }[case]
    if case == "ragged row":
        lines[9] = ",".join(lines[9].split(",")[:-1]) + "\n"
    elif case == "cut in the middle of a row":
        lines = lines[:30] + [",".join(lines[30].split(",")[:3])]
    elif case == "empty cell":
        cell(12, 4, "")
    elif case == "word":
        cell(12, 4, "n/a")
    elif case == "NaN":
        cell(14, 5, "nan")
    elif case == "inf coordinate":
        cell(14, 1, "inf")
    elif case == "two scans appended":
        lines = lines + lines
    elif case == "a frequency missing":
        table_lines = table_lines[:-1]
    elif case == "a frequency too many":
        table_lines = table_lines + ["500.0,0.05\n"]
    elif case == "NaN frequency":
        table_lines[2] = "nan,0.05\n"
    elif case == "table cut in the middle of a row":
        table_lines[4] = table_lines[4].split(",")[0]
    shapes_csv.write_text("".join(lines))
    table.write_text("".join(table_lines))
    return shapes_csv, table, needles


CSV_DEFECTS = ["ragged row", "cut in the middle of a row", "empty cell", "word", "NaN", "inf coordinate",
               "two scans appended", "a frequency missing", "a frequency too many", "NaN frequency",
               "table cut in the middle of a row"]


@pytest.mark.parametrize("case", CSV_DEFECTS)
def test_csv_defects_are_refused_naming_the_line(capsys, tmp_path, mesh, points, phi, fe, case):
    shapes, table, needles = _csv_defect(tmp_path, points, with_noise(phi), fe.frequencies_hz, case)
    refused(capsys, tmp_path, mesh, shapes, table, needles)


# ---------------------------------------------------------------------------------- dependent shapes

def _dependent(phi, frequencies, case):
    """(shapes (N_POINTS, 4), frequencies [Hz] in the file's order, the stage that refuses, needles)."""
    f = np.asarray(frequencies, float)
    unit = phi / np.abs(phi).max(axis=0)
    if case == "four identical shapes":  # the reported file: one mode written four times
        return np.column_stack([phi[:, 0]] * 4), np.full(4, f[0]), "read", [
            "modes 1, 2, 3 and 4", "nearly the same shape at the measured points", "|correlations| 1)"]
    if case == "a mode copied, scaled and negated":
        shapes = np.column_stack([phi[:, 0], phi[:, 1], -40.0 * phi[:, 1], phi[:, 3]])
        return shapes, f, "read", ["modes 2 and 3 (74.31 and 125.7 Hz)", "correlation -1)"]
    if case == "a nearly dependent pair":  # a noisy copy; modes out of frequency order: named as in the file
        order = [3, 0, 1, 2]  # the file lists 215, 54.5, 74.3, 126 Hz
        shapes = with_noise(phi)[:, order]
        shapes[:, 3] = with_noise(-40.0 * shapes[:, [1]], 0.01, seed=5)[:, 0]
        return shapes, f[order], "fit", ["modes 2 and 4 (54.51 and 125.7 Hz)",
                                         "nearly the same shape after the fit into the FE space", "correlation -0.9999"]
    if case == "a combination of the others":
        shapes = np.column_stack([phi[:, :3], unit[:, 0] + unit[:, 1] - unit[:, 2]])
        return shapes, f, "read", ["modes 1, 2, 3 and 4", "nearly linearly dependent at the measured points",
                                   f"at least {POINT_DEPENDENCE_BOUND:g} needed"]
    if case == "nearly a combination of two others":
        shapes = with_noise(phi)
        shapes[:, 3] = with_noise((unit[:, 0] - 2.0 * unit[:, 1])[:, None], 0.01, seed=7)[:, 0]
        return shapes, f, "fit", ["modes 1, 2 and 4 (54.51, 74.31 and 215.1 Hz)",
                                  "nearly linearly dependent after the fit into the FE space",
                                  f"at least {DEPENDENCE_BOUND:g} needed"]
    if case == "an exactly zero shape":
        shapes = with_noise(phi)
        shapes[:, 2] = 0.0
        return shapes, f, "read", ["mode 3 is zero at every point"]
    raise KeyError(case)


DEPENDENT = ["four identical shapes", "a mode copied, scaled and negated", "a nearly dependent pair",
             "a combination of the others", "nearly a combination of two others", "an exactly zero shape"]


@pytest.mark.parametrize("case", DEPENDENT)
def test_dependent_shapes_are_refused_from_csv(capsys, tmp_path, mesh, phi, points, fe, case):
    shapes, frequencies, stage, needles = _dependent(phi, fe.frequencies_hz, case)
    shapes_csv, table = write_csv(tmp_path, points, shapes, frequencies)
    if case != "an exactly zero shape":
        needles = [*needles, "; a measured set must be linearly independent"]
    refused(capsys, tmp_path, mesh, shapes_csv, table, needles, stage)


@pytest.mark.parametrize("case", ["four identical shapes", "a nearly dependent pair"])
def test_dependent_shapes_are_refused_from_uff(capsys, tmp_path, mesh, phi, points, fe, case):
    shapes, frequencies, stage, needles = _dependent(phi, fe.frequencies_hz, case)
    path = write_uff(tmp_path / "scan.uff", points, shapes, frequencies)
    refused(capsys, tmp_path, mesh, path, None, ["scan.uff", needles[0], needles[1]], stage)


# ------------------------------------------------------------------------- realistic data accepted

def test_realistic_scans_are_accepted_far_from_the_bound(capsys, tmp_path, mesh, points, phi, fe):
    """The FE modes with 3 % noise at 60 points (2.5 times the fewest accepted): at the points their
    correlation matrix is far from identity (sampling, not physics), after the fit they are nearly
    mass-orthogonal: both far above the bounds, through CSV, UFF and the CLI."""
    shapes = with_noise(phi)
    unit = shapes / np.linalg.norm(shapes, axis=0)
    at_points = np.linalg.eigvalsh(unit.T @ unit)[0]
    assert 0.05 < at_points < 0.9  # not orthogonal at the points, yet 1e6 times the bound
    shapes_csv, table = write_csv(tmp_path, points, shapes, fe.frequencies_hz)
    uff = write_uff(tmp_path / "scan.uff", points, shapes, fe.frequencies_hz)
    for measurement, frequencies in ((shapes_csv, table), (uff, None)):
        fit = import_measured_modes(mesh, MATERIAL, measurement, frequencies)
        smallest = np.linalg.eigvalsh(fit.mass_gram)[0]
        assert smallest > 300 * DEPENDENCE_BOUND, smallest
        argv = ["modes-import", meshes.path(), measurement, *(["--frequencies", frequencies] if frequencies else []),
                *MASS_ARGS, "--modulus", "1.365e8", "-o", tmp_path / f"{measurement.stem}.npz"]
        assert main([str(a) for a in argv]) == 0, capsys.readouterr().err
        assert np.array_equal(modal.load(tmp_path / f"{measurement.stem}.npz").dofs, fit.model.dofs)


def test_bounds_are_the_documented_ones():
    assert (DEPENDENCE_BOUND, POINT_DEPENDENCE_BOUND) == (1e-3, 1e-8)  # module docstring: update together
