"""Property-based fuzz of every input reader: meshes, outline files, kinematics files and
sweep specs, from random bytes and from valid files mutated line by line. Each either gives a valid
result or refuses with one clear line (a ValueError/TypeError/OSError with a non-empty one-line
message, or the command line's exit status 2 with one `flapwing: error:` line), never another
exception, and no message repeats a line of the file (a private line planted in the input).

Reproducible: ``derandomize=True`` (the examples are a function of the test), no example database.
"""

import json
import tomllib

import meshio
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from flapwing import modal
from flapwing.modal.outline_io import read_outline
from flapwing.rom.cli import main
from flapwing.rom.kinematics import Kinematics, kinematics_from_dict, read_kinematics
from flapwing.rom.sweep import PARAMETERS, expand, load_spec

SECRET = "s3cret-line-of-a-private-file"
SPAN, CHORD = 0.05, 0.02
SEGMENT = ((0.0, 0.0), (0.0, SPAN))


def fuzz(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture,  # capsys: read out per call
                                           HealthCheck.filter_too_much])


def clear(call, *, secret: bool = True):
    """``call()``'s result, or the ValueError/TypeError/OSError it raised, whose message must be one
    non-empty line without the planted private line. Any other exception fails the test."""
    try:
        result = call()
    except (ValueError, TypeError, OSError) as exc:
        message = str(exc)
        assert message.strip() and len(message.splitlines()) == 1, repr(message)
        assert not secret or SECRET not in message, message
        event(f"refused: {type(exc).__name__}")  # the outcomes: pytest --hypothesis-show-statistics
        return exc
    event("valid")
    return result


def cli(capsys, *argv, statuses=(0, 2)):
    """main(argv): a status in ``statuses``; on failure exactly one stderr line, without the private line."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    event(f"exit status {code}")
    assert code in statuses, (code, err)
    if code != 0:
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("flapwing: error: "), err
        assert SECRET not in err and out == ""
    return code


# ------------------------------------------------------------------------------------------ strategies

TOKENS = ["", "0", "-1", "1", "2", "3", "7", "nan", "inf", "-inf", "1e309", "1e-320", "abc", "$EndNodes",
          "$Elements", "$EndElements", "<", ">", '"', "'", "999999999", "2.5", "-0", "\x00", "é", "{", "]", "=",
          "[grid]", "[[cases]]"]


@st.composite
def mutated(draw, text: str) -> str:
    """``text`` with 0-4 line edits: delete, duplicate, swap, replace a word, insert a token or the
    private line, truncate."""
    lines = text.splitlines(keepends=True)
    for _ in range(draw(st.integers(0, 4))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["delete", "duplicate", "swap", "word", "insert", "secret", "truncate"]))
        if op == "delete":
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "word":
            words = lines[i].rstrip("\n").split(" ")
            words[draw(st.integers(0, len(words) - 1))] = draw(st.sampled_from(TOKENS))
            lines[i] = " ".join(words) + "\n"
        elif op == "insert":
            lines.insert(i, draw(st.sampled_from(TOKENS)) + "\n")
        elif op == "secret":
            lines.insert(i, SECRET + "\n")
        else:
            lines = lines[:i] + [lines[i][: draw(st.integers(0, len(lines[i])))]]
    return "".join(lines)


def planted(data: st.SearchStrategy) -> st.SearchStrategy:
    """Random bytes with the private line somewhere in them."""
    return st.tuples(data, data).map(lambda ab: ab[0] + b"\n" + SECRET.encode() + b"\n" + ab[1])


SCALAR = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(),
                   st.text(st.characters(blacklist_categories=("Cs",)), max_size=5))
JSON = st.recursive(SCALAR, lambda inner: st.lists(inner, max_size=4)
                    | st.dictionaries(st.text(max_size=5), inner, max_size=3), max_leaves=12)
TEXT = st.text(st.characters(blacklist_categories=("Cs",)), max_size=200)


# ------------------------------------------------------------------------------------------ meshes

@pytest.fixture(scope="module", autouse=True)
def short_read_deadline():
    """Readers that can loop forever on a truncated file get 0.5 s here (the fuzz makes many)."""
    from flapwing.modal import mesh_io

    before, mesh_io.READ_TIMEOUT_S = mesh_io.READ_TIMEOUT_S, 0.5
    yield
    mesh_io.READ_TIMEOUT_S = before


@pytest.fixture(scope="module")
def mesh_files(tmp_path_factory):
    """Valid text mesh files of a 2 x 3 rectangle, {suffix: (text, leading edge to ask for)}."""
    folder = tmp_path_factory.mktemp("valid")
    m = modal.structured_rectangle(SPAN, CHORD, 2, 3)
    points, le, tri = np.column_stack([m.points, np.zeros(m.n_nodes)]), m.leading_edge, m.triangles
    named = meshio.Mesh(points, [("line", le), ("triangle", tri)],
                        cell_data={"gmsh:physical": [np.full(len(le), 1), np.full(len(tri), 3)],
                                   "gmsh:geometrical": [np.full(len(le), 1), np.full(len(tri), 1)]},
                        field_data={"leading_edge": np.array([1, 1]), "wing": np.array([3, 2])})
    flagged = meshio.Mesh(points, [("line", le), ("triangle", tri)],
                          cell_data={"leading_edge": [np.ones(len(le), int), np.zeros(len(tri), int)]})
    plain = meshio.Mesh(points, [("triangle", tri)])
    files = {}
    for suffix, fmt, mesh, kw, leading_edge in [
        (".msh", "gmsh22", named, {"binary": False}, "leading_edge"),
        (".vtu", "vtu", flagged, {"binary": False}, "leading_edge"),
        (".vtk", "vtk", flagged, {"binary": False}, "leading_edge"),
        (".inp", "abaqus", plain, {}, SEGMENT),
        (".obj", "obj", plain, {}, SEGMENT),
        (".stl", "stl", plain, {"binary": False}, SEGMENT),
        (".off", "off", plain, {}, SEGMENT),
        (".ply", "ply", plain, {"binary": False}, SEGMENT),
    ]:
        path = folder / f"wing{suffix}"
        meshio.write(path, mesh, file_format=fmt, **kw)
        assert isinstance(modal.read_mesh(path, leading_edge), modal.PlanarMesh)
        files[suffix] = (path.read_text(), leading_edge)
    return files


MESH_SUFFIXES = [".msh", ".vtu", ".vtk", ".inp", ".obj", ".stl", ".off", ".ply", ".xdmf", ".mesh", ".dat",
                 ".su2", ".bdf", ".xml", ".npz", ".txt", ""]


@fuzz(100)
@given(content=planted(st.binary(max_size=300)), suffix=st.sampled_from(MESH_SUFFIXES))
def test_random_bytes_as_a_mesh(tmp_path_factory, content, suffix):
    path = tmp_path_factory.getbasetemp() / f"random{suffix}"
    path.write_bytes(content)
    result = clear(lambda: modal.read_mesh(path, SEGMENT))
    assert isinstance(result, (modal.PlanarMesh, modal.MeshError)), result


@fuzz(100)
@given(data=st.data(), suffix=st.sampled_from([".msh", ".vtu", ".vtk", ".inp", ".obj", ".stl", ".off", ".ply"]))
def test_mutated_mesh_files(tmp_path_factory, mesh_files, data, suffix):
    text, leading_edge = mesh_files[suffix]
    path = tmp_path_factory.getbasetemp() / f"mutated{suffix}"
    path.write_text(data.draw(mutated(text)), encoding="utf-8")
    result = clear(lambda: modal.read_mesh(path, leading_edge))
    assert isinstance(result, (modal.PlanarMesh, modal.MeshError)), result


@fuzz(25)
@given(data=st.data())
def test_mutated_mesh_through_the_command_line(tmp_path_factory, mesh_files, capsys, data):
    folder = tmp_path_factory.getbasetemp()
    path = folder / "cli.msh"
    path.write_text(data.draw(mutated(mesh_files[".msh"][0])), encoding="utf-8")
    code = cli(capsys, "modes", path, "--modulus", 7.3e7, "--density", 235.5, "--thickness", 1.7e-4, "--modes", 1,
               "-o", folder / "cli.npz", "--overwrite")
    assert code == 2 or modal.load(folder / "cli.npz").n_modes == 1


# ------------------------------------------------------------------------------------------ outlines

COORD = st.one_of(st.floats(0, 0.05), st.floats(), st.integers(-10**400, 10**400),
                  st.sampled_from([0, 1, -1, 10**400, -10**309]))  # JSON integers have no size limit
FIELD = st.one_of(COORD.map(repr), st.sampled_from(["", " ", "nan", "0", "1", "x", "y", "leading_edge", "#", "1e400",
                                                     "0x10", "1_000", SECRET]),
                  st.text(st.characters(blacklist_categories=("Cs",)), max_size=6))
ROW = st.lists(FIELD, max_size=4).map(",".join)
CSV = st.builds(lambda header, rows: "\n".join([header, *rows]) + "\n",
                st.sampled_from(["x,y", "x,y,leading_edge", "X , Y", "x,y,z", "", "# comment", SECRET]) | ROW,
                st.lists(ROW, max_size=8)) | mutated("x,y,leading_edge\n0,0,1\n0.02,0,0\n0.02,0.05,0\n0,0.05,1\n")
OUTLINE_JSON = st.one_of(
    st.lists(st.tuples(COORD, COORD).map(list), min_size=3, max_size=6).map(lambda p: json.dumps({"points": p})),
    st.fixed_dictionaries({"points": st.lists(st.tuples(COORD, COORD).map(list), max_size=8)
                           | st.lists(st.lists(COORD | SCALAR, max_size=3), max_size=8) | JSON},
                          optional={"leading_edge": st.lists(st.integers(-2, 9) | st.booleans(), max_size=6) | JSON,
                                    "units": st.sampled_from(["m", "mm", 1, None]), "source": TEXT,
                                    "metadata": JSON}).map(json.dumps),
    JSON.map(json.dumps), TEXT, mutated('{"points": [[0, 0], [0.02, 0], [0.02, 0.05], [0, 0.05]],\n'
                                        '"leading_edge": [0, 3],\n"units": "m"}\n'))


@fuzz(100)
@given(csv=CSV, text=OUTLINE_JSON, raw=planted(st.binary(max_size=200)))
def test_outline_files(tmp_path_factory, csv, text, raw):
    folder = tmp_path_factory.getbasetemp()
    for name, content in (("o.csv", csv), ("o.json", text)):
        (folder / name).write_text(content, encoding="utf-8")
        result = clear(lambda: read_outline(folder / name))
        assert isinstance(result, (modal.outline.Outline, ValueError)), result
    for name in ("r.csv", "r.json"):
        (folder / name).write_bytes(raw)
        clear(lambda: read_outline(folder / name))


POLYGON = st.lists(st.tuples(st.floats(0, 0.05), st.floats(0, 0.05)), min_size=3, max_size=7)


@fuzz(25)
@given(points=POLYGON, flags=st.none() | st.lists(st.booleans(), min_size=3, max_size=7))
def test_outline_through_the_command_line(tmp_path_factory, capsys, points, flags):
    """Random polygons (mostly self-intersecting; some with spikes and slivers gmsh cannot mesh)."""
    folder = tmp_path_factory.getbasetemp()
    spec = {"points": [list(p) for p in points]}
    if flags is not None:
        spec["leading_edge"] = [i for i, f in enumerate(flags[:len(points)]) if f]
    (folder / "poly.json").write_text(json.dumps(spec))
    cli(capsys, "mesh", "outline", folder / "poly.json", "-o", folder / "poly.msh", "--size", 0.004, "--overwrite")


# ------------------------------------------------------------------------------------------ kinematics

NUMBER = st.one_of(st.floats(-1e3, 1e3), st.integers(-720, 720), SCALAR)
NUMBERS = st.lists(NUMBER, max_size=8) | JSON
MATCHED_SAMPLES = st.integers(0, 8).flatmap(lambda n: st.fixed_dictionaries({
    "t": st.lists(st.floats(0, 0.09), min_size=n, max_size=n).map(sorted),
    "deg": st.lists(st.floats(-90, 90), min_size=n, max_size=n)}))
ANGLE = st.one_of(
    st.dictionaries(st.sampled_from(["amplitude_deg", "phase_deg", "offset_deg", "amp"]), NUMBER, max_size=3),
    st.fixed_dictionaries({"fourier": st.dictionaries(st.sampled_from(["cos_deg", "sin_deg", "offset_deg", "n"]),
                                                      NUMBERS | NUMBER, max_size=3) | JSON}),
    st.fixed_dictionaries({"samples": MATCHED_SAMPLES | st.dictionaries(st.sampled_from(["t", "deg", "period"]),
                                                                        NUMBERS, max_size=3) | JSON}),
    st.fixed_dictionaries({"fourier": st.just({"sin_deg": [10.0]}), "amplitude_deg": NUMBER}),
    JSON)
DEGREES = st.floats(-90, 90)
VALID_ANGLE = st.one_of(
    st.fixed_dictionaries({}, optional={k: DEGREES for k in ("amplitude_deg", "phase_deg", "offset_deg")}),
    st.fixed_dictionaries({"fourier": st.fixed_dictionaries({}, optional={
        "cos_deg": st.lists(DEGREES, max_size=4), "sin_deg": st.lists(DEGREES, max_size=4), "offset_deg": DEGREES})}),
    st.fixed_dictionaries({"samples": st.integers(4, 8).flatmap(lambda n: st.fixed_dictionaries({
        "t": st.just([0.09 * i / n for i in range(n)]), "deg": st.lists(DEGREES, min_size=n, max_size=n)}))}))
KINEMATICS = st.one_of(
    st.fixed_dictionaries({"frequency_hz": st.floats(1, 100)},
                          optional={"roll": VALID_ANGLE, "pitch": VALID_ANGLE, "yaw": VALID_ANGLE}),
    st.fixed_dictionaries({}, optional={"frequency_hz": st.floats(1, 100) | NUMBER, "roll": ANGLE, "pitch": ANGLE,
                                        "yaw": ANGLE, "extra": JSON}),
    JSON)


@fuzz(100)
@given(spec=KINEMATICS, text=mutated(json.dumps({"frequency_hz": 10, "roll": {"fourier": {"sin_deg": [60, 0, 5]}},
                                                  "pitch": {"amplitude_deg": 45, "phase_deg": 90},
                                                  "yaw": {"samples": {"t": [0, 0.025, 0.05, 0.075],
                                                                      "deg": [0, 2, 0, -2]}}}, indent=1)))
def test_kinematics(tmp_path_factory, spec, text):
    result = clear(lambda: kinematics_from_dict(spec), secret=False)
    if isinstance(result, Kinematics):
        with np.errstate(all="ignore"):
            state = result.evaluate(np.linspace(0.0, result.period, 5))
        assert state.angles.shape == (5, 3)
    else:
        assert isinstance(result, ValueError), result
    path = tmp_path_factory.getbasetemp() / "k.json"
    for content in (json.dumps(spec), text):
        path.write_text(content, encoding="utf-8")
        result = clear(lambda: read_kinematics(path))
        assert isinstance(result, (Kinematics, ValueError)), result


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "wing.npz"
    modal.plate_modes(modal.structured_rectangle(SPAN, CHORD, 2, 3), modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2
                      ).save(path)
    return path


@fuzz(20)
@given(spec=KINEMATICS)
def test_kinematics_through_the_command_line(tmp_path_factory, capsys, model_file, spec):
    folder = tmp_path_factory.getbasetemp()
    (folder / "k.json").write_text(json.dumps(spec))
    cli(capsys, "fly", model_file, "--kinematics", folder / "k.json", "--vacuum", "--wingbeats", 1,
        "--steps-per-wingbeat", 48, "--no-plots", "-o", folder / "flight", "--overwrite", statuses=(0, 2, 3))


# ------------------------------------------------------------------------------------------ sweep specs

README_TOML = """[base]
model = "dbet"
mass_mg = 60.0

[grid]
f1_hz = {start = 30.0, stop = 60.0, step = 5.0}
pitch_amplitude_deg = [30.0, 45.0]

[[cases]]
f1_hz = 100.0
cd0 = 0.2
"""
NAMES = st.sampled_from(sorted(PARAMETERS) + ["f1", "Model", ""])
VALUE = st.one_of(st.floats(0.0, 120.0), st.integers(-3, 200), st.sampled_from(["dbet", "uvlm", "vacuum", "cfd",
                                                                                 "slope", "rectangle_50x20mm"]),
                  SCALAR)
RANGE = st.fixed_dictionaries({"start": st.floats(30, 40), "stop": st.floats(30, 45), "step": st.floats(0.5, 20)}) \
    | st.dictionaries(st.sampled_from(["start", "stop", "step", "by"]), SCALAR, max_size=4)
SPEC = st.fixed_dictionaries({}, optional={
    "base": st.dictionaries(NAMES, VALUE, max_size=3) | JSON,
    "grid": st.dictionaries(NAMES, st.lists(VALUE, max_size=3) | RANGE | VALUE, max_size=2) | JSON,
    "cases": st.lists(st.dictionaries(NAMES, VALUE, max_size=3), max_size=3) | JSON,
    "name": TEXT, "extra": JSON}) | JSON


@fuzz(100)
@given(spec=SPEC, toml=mutated(README_TOML), raw=planted(st.binary(max_size=100)))
def test_sweep_specs(tmp_path_factory, spec, toml, raw):
    folder = tmp_path_factory.getbasetemp()
    files = {"s.json": json.dumps(spec).encode(), "s.toml": toml.encode(), "r.toml": raw, "r.json": raw}
    for name, content in files.items():
        (folder / name).write_bytes(content)
        loaded = clear(lambda: load_spec(folder / name))
        if not isinstance(loaded, Exception):
            cases = clear(lambda: expand(loaded, max_cases=200), secret=False)
            assert isinstance(cases, (list, ValueError)), cases
    assert isinstance(clear(lambda: expand(spec, max_cases=200), secret=False), (list, ValueError))


def test_the_fuzz_reaches_valid_results(mesh_files, tmp_path):
    """The strategies' valid starting points are valid (so the fuzz explores near them, not only junk)."""
    assert len(expand(tomllib.loads(README_TOML))) == 7 * 2 + 1
    (tmp_path / "w.msh").write_text(mesh_files[".msh"][0])
    assert modal.read_mesh(tmp_path / "w.msh").n_triangles == 12
    (tmp_path / "o.csv").write_text("x,y,leading_edge\n0,0,1\n0.02,0,0\n0.02,0.05,0\n0,0.05,1\n")
    assert read_outline(tmp_path / "o.csv").n_vertices == 4
