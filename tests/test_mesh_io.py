"""Reading meshes and refusing bad input with clear errors, before any solve."""

import re

import meshio
import numpy as np
import pytest

from flapwing import modal
from flapwing.modal import MeshError

SPAN, CHORD = 0.05, 0.02
GOOD = modal.PlateMaterial(youngs_modulus=7.3e7, density=235.5, thickness=0.17e-3)


def grid(nx=2, ny=3, chord=CHORD, span=SPAN):
    m = modal.structured_rectangle(span, chord, nx, ny)
    return np.array(m.points), np.array(m.triangles), np.array(m.leading_edge)


def write_msh(path, points, triangles, le_edges, *, name="leading_edge", z=None):
    pts = np.column_stack([points, np.zeros(len(points)) if z is None else z])
    mesh = meshio.Mesh(
        pts, [("line", le_edges), ("triangle", triangles)],
        cell_data={"gmsh:physical": [np.full(len(le_edges), 1), np.full(len(triangles), 2)],
                   "gmsh:geometrical": [np.full(len(le_edges), 1), np.full(len(triangles), 1)]},
        field_data={name: np.array([1, 1]), "wing": np.array([2, 2])},
    )
    meshio.write(path, mesh, file_format="gmsh22", binary=False)
    return path


def test_named_leading_edge_and_segment_agree(tmp_path):
    p, t, le = grid()
    path = write_msh(tmp_path / "w.msh", p, t, le)
    named = modal.read_mesh(path)
    seg = modal.read_mesh(path, leading_edge=((0.0, 0.0), (0.0, SPAN)))
    assert np.array_equal(np.sort(named.leading_edge, axis=0), np.sort(seg.leading_edge, axis=0))
    assert np.allclose(named.points[named.leading_edge_nodes, 0], 0.0)


@pytest.mark.parametrize("fmt, suffix", [("vtu", ".vtu"), ("abaqus", ".inp")])
def test_other_formats_with_explicit_segment(tmp_path, fmt, suffix):
    p, t, _ = grid()
    path = tmp_path / f"w{suffix}"
    meshio.write(path, meshio.Mesh(np.column_stack([p, np.zeros(len(p))]), [("triangle", t)]), file_format=fmt)
    mesh = modal.read_mesh(path, leading_edge=((0.0, 0.0), (0.0, SPAN)))
    assert len(mesh.leading_edge) == 3
    with pytest.raises(MeshError, match="no leading-edge group named 'leading_edge'"):
        modal.read_mesh(path)


def test_abaqus_node_set_marks_the_leading_edge(tmp_path):
    p, t, le = grid()
    path = tmp_path / "w.inp"
    mesh = meshio.Mesh(np.column_stack([p, np.zeros(len(p))]), [("triangle", t)],
                       point_sets={"leading_edge": np.unique(le)})
    meshio.write(path, mesh, file_format="abaqus")
    assert len(modal.read_mesh(path).leading_edge) == 3


def test_quads_are_split(tmp_path, caplog):
    x, y = np.meshgrid([0.0, CHORD], [0.0, SPAN / 2, SPAN], indexing="ij")
    p = np.column_stack([x.ravel(), y.ravel(), np.zeros(6)])  # index = 3 i + j
    quads = np.array([[0, 3, 4, 1], [1, 4, 5, 2]])
    path = tmp_path / "q.vtu"
    meshio.write(path, meshio.Mesh(p, [("quad", quads)]))
    with caplog.at_level("WARNING"):
        mesh = modal.read_mesh(path, leading_edge=((0, 0), (0, SPAN)))
    assert mesh.n_triangles == 4 and "split 2 quadrilateral" in caplog.text
    assert mesh.areas.sum() == pytest.approx(SPAN * CHORD, rel=1e-12)


def test_clockwise_triangles_are_reoriented():
    p, t, le = grid()
    mesh = modal.planar_mesh(p, t[:, ::-1], le)
    assert np.all(mesh.areas > 0)


def _bad_arrays():
    p, t, le = grid()
    cases = {}
    p3 = np.column_stack([p, np.zeros(len(p))])
    p3[4, 2] = 1e-3
    cases["non-planar"] = (p3, t, le, "not planar")
    cases["unused node"] = (np.vstack([p, [[0.5, 0.5]]]), t, le, "unused nodes")
    pdup = np.vstack([p, p[4]])
    tdup = t.copy()
    first = np.flatnonzero((t == 4).any(axis=1))[0]
    tdup[first][tdup[first] == 4] = len(p)
    cases["duplicate node"] = (pdup, tdup, le, "duplicate nodes")
    tz = t.copy()
    tz[0] = [tz[0, 0], tz[0, 0], tz[0, 1]]
    cases["repeated node"] = (p, tz, le, "repeated node")
    pf = p.copy()
    inner = 5  # an interior node of the 2 x 3 grid (x = c/2, y = L/3)
    pf[inner] = [CHORD * 1.4, SPAN / 5]  # dragged across the trailing edge: its triangles fold
    cases["inverted"] = (pf, t, le, "inverted triangles")
    two = np.vstack([p, p + [0.1, 0.0]])
    cases["disconnected"] = (two, np.vstack([t, t + len(p)]), le, "2 disconnected pieces")
    cases["bad index"] = (p, np.vstack([t, [[0, 1, 99]]]), le, "node indices must be in")
    cases["nan"] = (np.where(np.arange(len(p))[:, None] == 2, np.nan, p), t, le, "finite")
    cases["no clamp"] = (p, t, np.zeros((0, 2), int), "clamp set is empty")
    cases["interior clamp"] = (p, t, np.array([[1, 4]]), "not boundary edges")
    return cases


@pytest.mark.parametrize("case", list(_bad_arrays()))
def test_bad_meshes_are_refused(case):
    p, t, le, match = _bad_arrays()[case]
    with pytest.raises(MeshError, match=match):
        modal.planar_mesh(p, t, le)


def test_degenerate_triangle_is_refused():
    p = np.array([[0, 0], [CHORD, 0], [CHORD, SPAN], [0, SPAN], [CHORD / 2, 0]], float)
    t = np.array([[0, 4, 2], [4, 1, 2], [0, 2, 3], [0, 1, 4]])  # the last has zero area
    with pytest.raises(MeshError, match="degenerate"):
        modal.planar_mesh(p, t, np.array([[0, 3]]))


def test_segment_missing_the_mesh_gives_empty_clamp():
    p, t, _ = grid()
    with pytest.raises(MeshError, match="clamp set is empty"):
        modal.planar_mesh(p, t, ((CHORD / 2, 0.0), (CHORD / 2, SPAN)))


def test_bad_structured_rectangle():
    for kwargs in ({"span": True}, {"n_chord": True}, {"n_span": 2.5}, {"chord": "0.02"}, {"n_span": float("inf")}):
        with pytest.raises(ValueError, match="must be"):
            modal.structured_rectangle(**{"span": SPAN, "chord": CHORD, "n_chord": 2, "n_span": 3, **kwargs})


@pytest.mark.parametrize("segment", [((0, 0), (0, 0)), "nonsense", ((0, np.nan), (0, 1)), ((0, 0), (False, True))])
def test_bad_segment(segment):
    p, t, _ = grid()
    with pytest.raises(ValueError, match="segment"):
        modal.planar_mesh(p, t, segment)


def test_file_errors(tmp_path):
    with pytest.raises(MeshError, match="not found"):
        modal.read_mesh(tmp_path / "missing.msh")
    junk = tmp_path / "junk.msh"
    junk.write_text("this is not a mesh\n")
    with pytest.raises(MeshError, match="cannot read .* as a mesh"):
        modal.read_mesh(junk)
    lines = tmp_path / "lines.vtu"
    meshio.write(lines, meshio.Mesh(np.eye(3), [("line", np.array([[0, 1], [1, 2]]))]))
    with pytest.raises(MeshError, match="no triangle"):
        modal.read_mesh(lines)
    tri6 = tmp_path / "tri6.vtu"
    meshio.write(tri6, meshio.Mesh(np.random.default_rng(0).random((6, 3)), [("triangle6", np.arange(6)[None])]))
    with pytest.raises(MeshError, match="unsupported cell types"):
        modal.read_mesh(tri6)


def test_wrong_group_name_lists_available(tmp_path):
    p, t, le = grid()
    path = write_msh(tmp_path / "w.msh", p, t, le, name="root")
    with pytest.raises(MeshError, match=r"groups in the file: \['root', 'wing'\]"):
        modal.read_mesh(path)
    assert len(modal.read_mesh(path, leading_edge="root").leading_edge) == 3


@pytest.mark.parametrize("kwargs, match", [
    ({"youngs_modulus": 0.0}, "youngs_modulus must be positive"),
    ({"youngs_modulus": -1.0}, "youngs_modulus must be positive"),
    ({"density": 0.0}, "density must be positive"),
    ({"thickness": -1e-4}, "thickness must be positive"),
    ({"thickness": float("nan")}, "thickness must be positive"),
    ({"poisson_ratio": 0.5}, r"poisson_ratio must be in \(-1, 0.5\)"),
    ({"poisson_ratio": -1.0}, r"poisson_ratio must be in \(-1, 0.5\)"),
    ({"thickness": modal.NodalField}, "thickness must be a positive number"),
    # booleans and strings are not numbers here (True would pass as 1 Pa, "7e7" as 7e7)
    ({"youngs_modulus": True}, r"youngs_modulus must be a positive number .*got True \(bool\)"),
    ({"youngs_modulus": np.True_}, r"youngs_modulus must be a positive number .*\(bool\)"),
    ({"youngs_modulus": "7.3e7"}, r"youngs_modulus must be a positive number .*\(str\)"),
    ({"density": False}, r"density must be a positive number .*\(bool\)"),
    ({"thickness": True}, r"thickness must be a positive number .*\(bool\)"),
    ({"poisson_ratio": True}, r"poisson_ratio must be a number, got True"),
    ({"poisson_ratio": "0.3"}, r"poisson_ratio must be a number"),
    ({"youngs_modulus": 10**400}, "youngs_modulus must be finite"),
])
def test_bad_material(kwargs, match):
    base = {"youngs_modulus": 7.3e7, "density": 235.5, "thickness": 0.17e-3}
    with pytest.raises((ValueError, TypeError), match=match):
        modal.PlateMaterial(**{**base, **kwargs})


def test_bad_fields():
    with pytest.raises(ValueError, match="entry 1 is -1.0"):
        modal.NodalField([1.0, -1.0])
    for values, match in (([1.0, True], "entry 1 is True"), (np.array([True, False]), "array of bool"),
                          (["1e-4", "2e-4"], "entry 0 is '1e-4'"), (np.array(["1e-4"]), "array of <U4"),
                          ([1.0, None], "entry 1 is None"), ([[1e-4], [1e-4, 2e-4]], "entry 0 is [0.0001]")):
        with pytest.raises(TypeError, match=re.escape(match)):
            modal.ElementField(values)
    assert modal.NodalField(np.array([1, 2], np.int32)).values.tolist() == [1.0, 2.0]  # integers are numbers
    assert modal.PlateMaterial(np.float32(7e7), np.int64(200), np.array(1e-4)).thickness == 1e-4
    mesh = modal.structured_rectangle(SPAN, CHORD, 2, 3)
    wrong = modal.PlateMaterial(7.3e7, 235.5, modal.NodalField(np.ones(5) * 1e-4))
    with pytest.raises(ValueError, match="thickness field has 5 values; the mesh has 12 nodes"):
        modal.plate_modes(mesh, wrong)


def test_chord_sections_of_rectangle_and_trapezoid():
    rect = modal.structured_rectangle(SPAN, CHORD, 2, 3)
    le, te = rect.chord_sections([0.0, 0.01, SPAN / 3, SPAN])
    assert np.allclose(le, 0.0) and np.allclose(te, CHORD)
    # trapezoid: chord tapering from 0.02 at the root to 0.01 at the tip, straight leading edge
    p = np.array([[0, 0], [0.02, 0], [0.01, SPAN], [0, SPAN]], float)
    trap = modal.planar_mesh(p, np.array([[0, 1, 2], [0, 2, 3]]), np.array([[0, 3]]))
    y = np.linspace(0, SPAN, 11)
    le, te = trap.chord_sections(y)
    assert np.allclose(le, 0.0, atol=1e-15) and np.allclose(te, 0.02 - 0.01 * y / SPAN, rtol=1e-12)
    with pytest.raises(ValueError, match="span"):
        trap.chord_sections([0.06])


def test_node_set_may_include_interior_nodes_numbered_last():
    """A node set marks nodes; interior ones (here the highest-numbered node) select no edge."""
    x, y = np.meshgrid([0.0, CHORD / 2, CHORD], [0.0, SPAN / 2, SPAN], indexing="ij")
    p = np.column_stack([x.ravel(), y.ravel()])
    order = [0, 1, 2, 3, 5, 6, 7, 8, 4]  # the centre node (old 4) becomes node 8
    p = p[order]
    new = {old: i for i, old in enumerate(order)}
    t_old = [[0, 3, 4], [0, 4, 1], [1, 4, 5], [1, 5, 2], [3, 6, 7], [3, 7, 4], [4, 7, 8], [4, 8, 5]]
    t = np.array([[new[v] for v in tri] for tri in t_old])
    marks = np.array([[i, i] for i in range(len(p)) if p[i, 0] == 0.0] + [[8, 8]])
    mesh = modal.planar_mesh(p, t, marks)
    assert len(mesh.leading_edge) == 2 and np.all(mesh.points[mesh.leading_edge_nodes, 0] == 0.0)
