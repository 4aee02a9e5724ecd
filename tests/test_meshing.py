"""Tests of modal.outline, modal.outline_io and modal.meshing (outlines, outline files, gmsh meshing) and the shipped meshes."""

from __future__ import annotations

import importlib
import json

import meshio
import numpy as np
import pytest

from flapwing import meshes
from flapwing.modal.meshing import FREE_EDGE, LEADING_EDGE, WING, mesh_planform, mesh_rectangle
from flapwing.modal.outline import Outline, default_leading_edge, rectangle_outline
from flapwing.modal.outline_io import read_outline, write_outline

SPAN, CHORD, SIZE = 0.05, 0.02, 0.004
#: r2 targeted by meshes/generate.py (Ellington 1984 / published values).
TARGET_R2 = {"hawkmoth": 0.51, "fruitfly": 0.57}


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def triangles(mesh: meshio.Mesh) -> np.ndarray:
    return next(b.data for b in mesh.cells if b.type == "triangle")


def signed_areas(mesh: meshio.Mesh) -> np.ndarray:
    p, t = mesh.points[:, :2], triangles(mesh)
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    u, v = b - a, c - a
    return 0.5 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])


def leading_edge_lines(mesh: meshio.Mesh) -> np.ndarray:
    """(k, 2) node pairs of the line cells in the physical group leading_edge."""
    tag = mesh.field_data[LEADING_EDGE][0]
    i = next(k for k, b in enumerate(mesh.cells) if b.type == "line")
    return mesh.cells[i].data[mesh.cell_data["gmsh:physical"][i] == tag]


def second_moment_radius(mesh: meshio.Mesh) -> float:
    """sqrt(∫ y² dA / (S R²)), R = max y, integrated exactly on linear triangles."""
    y = mesh.points[triangles(mesh), 1]
    area = signed_areas(mesh)
    iyy = np.sum(area / 6.0 * (np.sum(y**2, axis=1) + y[:, 0] * y[:, 1] + y[:, 1] * y[:, 2] + y[:, 2] * y[:, 0]))
    return float(np.sqrt(iyy / (area.sum() * mesh.points[:, 1].max() ** 2)))


def shipped_outline(name: str) -> Outline:
    if name == "rectangle_50x20mm":
        return rectangle_outline(SPAN, CHORD)
    return read_outline(meshes.outline_path(name))


@pytest.fixture(scope="module")
def rect_mesh() -> meshio.Mesh:
    return mesh_rectangle(SPAN, CHORD, SIZE)


# ---------------------------------------------------------------------------
# rectangle mesh
# ---------------------------------------------------------------------------


def test_rectangle_area(rect_mesh):
    assert signed_areas(rect_mesh).sum() == pytest.approx(SPAN * CHORD, rel=1e-12)


def test_rectangle_structure(rect_mesh):
    assert [b.type for b in rect_mesh.cells] == ["line", "triangle"]
    assert rect_mesh.points.shape[1] == 3 and np.all(rect_mesh.points[:, 2] == 0)
    assert rect_mesh.field_data == {
        LEADING_EDGE: pytest.approx([1, 1]), FREE_EDGE: pytest.approx([2, 1]), WING: pytest.approx([3, 2])
    }
    for key in ("gmsh:physical", "gmsh:geometrical", LEADING_EDGE):
        assert [len(d) for d in rect_mesh.cell_data[key]] == [len(b.data) for b in rect_mesh.cells]
    assert np.all(rect_mesh.cell_data["gmsh:physical"][1] == rect_mesh.field_data[WING][0])


def test_triangles_ccw(rect_mesh):
    assert np.all(signed_areas(rect_mesh) > 0)


def test_no_unused_or_duplicate_nodes(rect_mesh):
    t = triangles(rect_mesh)
    assert np.array_equal(np.unique(t), np.arange(len(rect_mesh.points)))
    assert len(np.unique(rect_mesh.points, axis=0)) == len(rect_mesh.points)
    d = rect_mesh.points[:, None, :2] - rect_mesh.points[None, :, :2]
    dist = np.hypot(d[..., 0], d[..., 1]) + np.eye(len(rect_mesh.points))
    assert dist.min() > 1e-6


def test_leading_edge_nodes_on_x0(rect_mesh):
    lines = leading_edge_lines(rect_mesh)
    nodes = np.unique(lines)
    p = rect_mesh.points[nodes]
    assert np.all(np.abs(p[:, 0]) <= 1e-12)
    assert p[:, 1].min() == pytest.approx(0.0, abs=1e-12)
    assert p[:, 1].max() == pytest.approx(SPAN, abs=1e-12)
    # every node on x = 0 is on the leading edge, and the flag agrees with the group
    on_x0 = np.flatnonzero(np.abs(rect_mesh.points[:, 0]) <= 1e-12)
    assert np.array_equal(on_x0, nodes)
    assert np.array_equal(rect_mesh.cell_data[LEADING_EDGE][0] == 1,
                          rect_mesh.cell_data["gmsh:physical"][0] == rect_mesh.field_data[LEADING_EDGE][0])
    assert np.all(rect_mesh.cell_data[LEADING_EDGE][1] == 0)
    # segment lengths add up to the span
    seg = np.diff(rect_mesh.points[lines][:, :, 1], axis=1)
    assert np.abs(seg).sum() == pytest.approx(SPAN, rel=1e-12)


def test_msh_round_trip_keeps_leading_edge_group(tmp_path):
    path = tmp_path / "rect.msh"
    mesh = mesh_rectangle(SPAN, CHORD, SIZE, path)
    back = meshio.read(path, file_format="gmsh")
    np.testing.assert_allclose(back.points, mesh.points, rtol=0, atol=1e-12)
    assert np.array_equal(triangles(back), triangles(mesh))
    assert np.array_equal(back.field_data[LEADING_EDGE], [1, 1])
    le_tag = back.field_data[LEADING_EDGE][0]
    i = next(k for k, b in enumerate(back.cells) if b.type == "line")
    phys = back.cell_data["gmsh:physical"][i]
    is_le = mesh.cell_data[LEADING_EDGE][0] == 1
    assert np.array_equal(phys[is_le], np.full(is_le.sum(), le_tag))
    assert np.all(phys[~is_le] != le_tag)
    assert np.array_equal(leading_edge_lines(back), leading_edge_lines(mesh))


def test_vtu_round_trip_keeps_leading_edge_cell_data(tmp_path):
    path = tmp_path / "rect.vtu"
    mesh = mesh_rectangle(SPAN, CHORD, SIZE, path)
    back = meshio.read(path)
    assert [b.type for b in back.cells] == ["line", "triangle"]
    flags = back.cell_data[LEADING_EDGE]
    assert np.issubdtype(flags[0].dtype, np.integer)
    assert np.array_equal(flags[0], mesh.cell_data[LEADING_EDGE][0])
    assert np.all(flags[1] == 0)
    np.testing.assert_allclose(back.points, mesh.points, rtol=0, atol=1e-12)


def test_refinement_increases_triangle_count():
    counts = [len(triangles(mesh_rectangle(SPAN, CHORD, h))) for h in (0.008, 0.004, 0.002)]
    assert counts[0] < counts[1] < counts[2]


def test_determinism():
    outline = shipped_outline("hawkmoth")
    a, b = (mesh_planform(outline, 0.005) for _ in range(2))
    assert np.array_equal(a.points, b.points)
    for ba, bb in zip(a.cells, b.cells):
        assert ba.type == bb.type and np.array_equal(ba.data, bb.data)
    for key in a.cell_data:
        for da, db in zip(a.cell_data[key], b.cell_data[key]):
            assert np.array_equal(da, db)


def test_non_convex_outline_mesh():
    # notch cut into the trailing edge; leading edge x = 0
    pts = [(0, 0), (0.02, 0), (0.02, 0.02), (0.01, 0.025), (0.02, 0.03), (0.02, 0.05), (0, 0.05)]
    outline = Outline(np.array(pts, float), [True, False, False, False, False, False, True])
    mesh = mesh_planform(outline, 0.003)
    assert signed_areas(mesh).sum() == pytest.approx(outline.area, rel=1e-12)
    assert np.all(signed_areas(mesh) > 0)
    assert np.all(mesh.points[np.unique(leading_edge_lines(mesh)), 0] == 0)


def test_gmsh_session_is_closed_and_foreign_session_refused():
    import gmsh

    mesh_rectangle(SPAN, CHORD, 0.01)
    assert not gmsh.isInitialized()
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    try:
        with pytest.raises(RuntimeError, match="already initialized"):
            mesh_rectangle(SPAN, CHORD, 0.01)
    finally:
        gmsh.finalize()


@pytest.mark.parametrize(
    "size, match",
    [(0.0, "size must be a positive finite"), (-0.001, "size must be a positive finite"),
     (float("nan"), "size must be a positive finite"), (float("inf"), "size must be a positive finite"),
     (0.06, "smaller than the planform diameter"), ("0.004", "size must be a number"),
     (1e-7, "triangles")],
)
def test_bad_size(size, match):
    with pytest.raises(ValueError, match=match):
        mesh_rectangle(SPAN, CHORD, size)


def test_mesh_planform_needs_outline():
    with pytest.raises(TypeError, match="Outline"):
        mesh_planform(np.zeros((4, 2)), 0.01)


# ---------------------------------------------------------------------------
# Outline
# ---------------------------------------------------------------------------


def test_rectangle_outline():
    o = rectangle_outline(SPAN, CHORD)
    assert np.array_equal(o.points, [[0, 0], [CHORD, 0], [CHORD, SPAN], [0, SPAN]])
    assert np.array_equal(o.leading_edge, [True, False, False, True])
    assert np.array_equal(o.leading_edge_indices, [3, 0])
    assert np.array_equal(o.leading_edge_segments, [False, False, False, True])
    assert o.area == pytest.approx(SPAN * CHORD, rel=1e-15)
    assert o.diameter == pytest.approx(np.hypot(SPAN, CHORD))


@pytest.mark.parametrize("span, chord", [(0, 0.02), (-0.05, 0.02), (0.05, float("nan")), (float("inf"), 0.02), (0.05, "a"), (True, 0.02)])
def test_rectangle_outline_bad(span, chord):
    with pytest.raises(ValueError, match="span|chord"):
        rectangle_outline(span, chord)


def test_outline_is_read_only_and_hashable():
    o = rectangle_outline(SPAN, CHORD)
    with pytest.raises(ValueError):
        o.points[0, 0] = 1.0
    with pytest.raises(ValueError):
        o.leading_edge[0] = False
    with pytest.raises(AttributeError):
        o.points = np.zeros((3, 2))
    assert o == rectangle_outline(SPAN, CHORD) and hash(o) == hash(rectangle_outline(SPAN, CHORD))


def test_outline_copies_input():
    pts = np.array([[0, 0], [1, 0], [1, 2], [0, 2]], float)
    flags = np.array([True, False, False, True])
    o = Outline(pts, flags)
    pts[0, 0], flags[0] = 5.0, False
    assert o.points[0, 0] == 0.0 and o.leading_edge[0]


def test_clockwise_input_stored_ccw_with_flags():
    ccw = np.array([[0, 0], [0.02, 0], [0.02, 0.05], [0.01, 0.055], [0, 0.05]])
    flags = np.array([True, False, False, False, True])
    cw_pts, cw_flags = ccw[::-1], flags[::-1]  # (0,0.05) LE, ..., (0,0) LE
    o = Outline(cw_pts, cw_flags)
    assert o.area > 0
    assert np.array_equal(o.points[0], cw_pts[0])  # first vertex kept
    # same vertices and the same vertices flagged
    assert {tuple(p) for p in o.points} == {tuple(p) for p in ccw}
    assert {tuple(p) for p in o.points[o.leading_edge]} == {(0.0, 0.0), (0.0, 0.05)}
    assert o == Outline(np.roll(ccw, -4, axis=0), np.roll(flags, -4))


def test_integer_flags_accepted():
    o = Outline(np.array([[0, 0], [1, 0], [1, 2], [0, 2]], float), [1, 0, 0, 1])
    assert o.leading_edge.dtype == bool


SQUARE = [[0, 0], [1, 0], [1, 1], [0, 1]]
SQ_FLAGS = [True, False, False, True]


@pytest.mark.parametrize(
    "points, flags, match",
    [
        ([[0, 0], [1, 0]], [True, True], "at least 3 vertices"),
        ([[0, 0], [1, 0], [1, np.nan], [0, 1]], SQ_FLAGS, "non-finite"),
        ([[0, 0], [1, 0], [1, np.inf], [0, 1]], SQ_FLAGS, "non-finite"),
        ([0, 1, 2, 3], SQ_FLAGS, r"shape \(n, 2\)"),
        ([["a", "b"], [1, 0], [1, 1]], [True, True, False], "numeric"),
        ([[0, 0], [2, 0], [0, 1], [2, 2]], SQ_FLAGS, "self-intersecting"),
        ([[0, 0], [2, 0], [2, 2], [1, -1], [0, 2]], [True, False, False, False, True], "self-intersecting"),
        ([[0, 0], [1, 0], [2, 0]], [True, True, False], "zero area"),
        ([[0, 0], [1, 0], [1, 0], [1, 1], [0, 1]], [True, False, False, False, True], "repeated consecutive"),
        ([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], [True, False, False, True, True], "repeated consecutive"),
        (SQUARE, [True, False, True, False], "one contiguous run"),
        (SQUARE, [False, True, False, False], "at least 2 vertices"),
        (SQUARE, [False, False, False, False], "at least 2 vertices"),
        (SQUARE, [True, True, True, True], "every vertex"),
        (SQUARE, [True, False, True], r"shape \(4,\)"),
        (SQUARE, [2, 0, 0, 1], "0/1"),
    ],
    ids=["too-few", "nan", "inf", "flat-array", "non-numeric", "bowtie", "crossing", "zero-area",
         "repeated", "closing-point-repeated", "two-runs", "one-vertex", "no-vertex", "all-vertices",
         "flags-length", "flags-values"],
)
def test_bad_outline(points, flags, match):
    with pytest.raises(ValueError, match=match):
        Outline(points, flags)


@pytest.mark.parametrize("points", [
    [[0, 0], [1, 0], [1, 1], [0, True]],
    np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=bool),
    [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (np.False_, 1.0)],
])
def test_outline_points_are_not_booleans(points):
    with pytest.raises(ValueError, match="booleans"):
        Outline(points, [True, False, False, True])


def test_meshing_failures_are_value_errors(tmp_path):
    """gmsh's failures on an outline are ValueErrors (MeshingError; still RuntimeErrors for old callers),
    and a path that cannot be written is refused before meshing, leaving nothing behind."""
    from flapwing.modal.meshing import MeshingError

    assert issubclass(MeshingError, ValueError) and issubclass(MeshingError, RuntimeError)
    spike = np.array([[0, 0], [0.02, 0], [0.02, 0.02], [0.01 + 1e-9, 0.02], [0.01, 0.06], [0.01 - 1e-9, 0.02],
                      [0, 0.02]])
    with pytest.raises(MeshingError, match=r"degenerate.*sharpest vertex is points\[4\]"):
        mesh_planform(Outline(spike, [True] + [False] * 5 + [True]), 0.0013, tmp_path / "s.msh")
    for path, match in ((tmp_path / "w.xyz", "unknown file extension '.xyz'"), (tmp_path, "is a folder"),
                        (tmp_path / "no" / "w.msh", "does not exist"), (tmp_path / "w", "no file extension")):
        with pytest.raises(ValueError, match=match):
            mesh_rectangle(SPAN, CHORD, 0.01, path)
    assert list(tmp_path.iterdir()) == []
    mesh_rectangle(SPAN, CHORD, 0.01, tmp_path / "w.vtu")
    assert [p.name for p in tmp_path.iterdir()] == ["w.vtu"]  # no temporary folder left


def test_touching_vertex_is_self_intersection():
    # figure-eight sharing the vertex (1, 1)
    pts = [[0, 0], [1, 1], [2, 0], [2, 2], [1, 1], [0, 2]]
    with pytest.raises(ValueError, match="self-intersecting"):
        Outline(np.array(pts, float), [True, False, False, False, False, True])


def test_default_leading_edge_rule():
    # rectangle, shifted start and clockwise: LE = x = 0 side from the root to the tip
    pts = np.array([[CHORD, SPAN], [CHORD, 0], [0, 0], [0, SPAN]])  # clockwise
    flags = default_leading_edge(pts)
    assert np.array_equal(flags, [False, False, True, True])
    # polygon with a curved small-x side: root (0, 0), tip = largest y
    pts = np.array([[0, 0], [0.02, 0], [0.02, 0.03], [0.01, 0.05], [0.002, 0.04], [0.0, 0.02]])
    assert np.array_equal(default_leading_edge(pts), [True, False, False, True, True, True])


def test_default_leading_edge_root_is_tip():
    with pytest.raises(ValueError, match="tip"):
        default_leading_edge(np.array([[0, 0], [1, -2], [2, -1]], float))


# ---------------------------------------------------------------------------
# outline files
# ---------------------------------------------------------------------------


def test_read_outline_csv_with_flags(tmp_path):
    path = tmp_path / "wing.csv"
    path.write_text("# test wing\nx,y,leading_edge\n0,0,1\n0.02,0,0\n0.02,0.05,0\n\n# tip\n0,0.05,1\n")
    o = read_outline(path)
    assert o == rectangle_outline(SPAN, CHORD)


def test_read_outline_csv_without_flags_uses_default_rule(tmp_path):
    path = tmp_path / "wing.csv"
    path.write_text("x, y\n0.02,0.05\n0.02,0\n0,0\n0,0.05\n")  # clockwise, spaces
    o = read_outline(path)
    assert o.area == pytest.approx(SPAN * CHORD)
    assert {tuple(p) for p in o.points[o.leading_edge]} == {(0.0, 0.0), (0.0, SPAN)}


def test_read_outline_json(tmp_path):
    path = tmp_path / "wing.json"
    path.write_text(json.dumps({
        "points": [[0, 0], [0.02, 0], [0.02, 0.05], [0, 0.05]], "leading_edge": [3, 0],
        "source": "test", "units": "m",
    }))
    assert read_outline(path) == rectangle_outline(SPAN, CHORD)
    path.write_text(json.dumps({"points": [[0, 0], [0.02, 0], [0.02, 0.05], [0, 0.05]]}))
    assert read_outline(path) == rectangle_outline(SPAN, CHORD)  # default rule


def test_write_read_outline_round_trip(tmp_path):
    o = shipped_outline("fruitfly")
    path = write_outline(o, tmp_path / "o.json", source="round trip", metadata={"a": 1})
    back = read_outline(path)
    assert back == o  # exact
    data = json.loads(path.read_text())
    assert data["source"] == "round trip" and data["units"] == "m" and data["metadata"] == {"a": 1}


@pytest.mark.parametrize(
    "name, text, match",
    [
        ("a.csv", "", "no header"),
        ("a.csv", "# only a comment\n", "no header"),
        ("a.csv", "x,z\n0,0\n1,0\n0,1\n", "wrong columns"),
        ("a.csv", "x,y\n", "no points"),
        ("a.csv", "x,y\n0,0\n1,zero\n0,1\n", "non-numeric"),
        ("a.csv", "x,y\n0,0\n1,0,1\n0,1\n", "expected 2 columns"),
        ("a.csv", "x,y,leading_edge\n0,0,1\n1,0,2\n0,1,1\n", "0 or 1"),
        ("a.csv", "x,y\n0,0\n1,0\n", "at least 3 vertices"),
        ("a.json", "{not json", "invalid JSON"),
        ("a.json", "[1, 2]", "'points'"),
        ("a.json", '{"points": [[0, 0], [1, 0, 3], [0, 1]]}', r"\[x, y\] pairs"),
        ("a.json", '{"points": [[0, 0], [1, "a"], [0, 1]]}', "non-numeric"),
        ("a.json", '{"points": [[0, 0], [1, 0], [0, 1%s]]}' % ("0" * 400), "too large for a float"),
        ("a.json", '{"points": [[0, 0], [1, 0], [0, true]]}', "non-numeric"),
        ("a.json", "[" * 100000, "unreadable"),
        ("a.json", '{"points": [[0, 0], [1, 0], [0, 1]], "units": "mm"}', "units"),
        ("a.json", '{"points": [[0, 0], [1, 0], [1, 1], [0, 1]], "leading_edge": [0, 7]}', "indices"),
        ("a.json", '{"points": [[0, 0], [1, 0], [1, 1], [0, 1]], "leading_edge": "0,3"}', "vertex indices"),
        ("a.txt", "x,y\n", "unsupported"),
    ],
)
def test_read_outline_errors(tmp_path, name, text, match):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        read_outline(path)


def test_read_outline_unreadable_bytes(tmp_path):
    path = tmp_path / "a.csv"
    path.write_bytes(b"\xff\xfe\x00x,y\n")
    with pytest.raises(ValueError, match="unreadable"):
        read_outline(path)


def test_read_outline_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        read_outline(tmp_path / "missing.csv")


# ---------------------------------------------------------------------------
# shipped meshes
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(meshes.PLANFORMS))
def test_shipped_mesh(name):
    path = meshes.path(name)
    assert path.is_file() and path.suffix == ".msh"
    mesh = meshio.read(path, file_format="gmsh")
    outline = shipped_outline(name)
    assert signed_areas(mesh).sum() == pytest.approx(outline.area, rel=1e-9)
    assert np.all(signed_areas(mesh) > 0)
    assert np.array_equal(np.unique(triangles(mesh)), np.arange(len(mesh.points)))
    le_nodes = mesh.points[np.unique(leading_edge_lines(mesh))]
    assert len(le_nodes) >= 2
    # leading edge runs from the root (0, 0) to the tip (largest y)
    assert np.min(np.hypot(le_nodes[:, 0], le_nodes[:, 1])) <= 1e-12
    assert le_nodes[:, 1].max() == pytest.approx(mesh.points[:, 1].max(), abs=1e-12)
    assert set(mesh.field_data) == {LEADING_EDGE, FREE_EDGE, WING}


@pytest.mark.parametrize("name", sorted(TARGET_R2))
def test_insect_r2(name):
    mesh = meshio.read(meshes.path(name), file_format="gmsh")
    assert abs(second_moment_radius(mesh) - TARGET_R2[name]) < 0.02
    info = json.loads(meshes.outline_path(name).read_text())
    assert info["metadata"]["r2"] == TARGET_R2[name]
    assert "Ellington" in info["source"] and 60 <= len(info["points"]) <= 120


def test_insect_outline_shape():
    for name, (r_min, r_max) in {"hawkmoth": (0.048, 0.050), "fruitfly": (0.0024, 0.0026)}.items():
        o = shipped_outline(name)
        span = o.points[:, 1].max()
        assert r_min <= span <= r_max
        assert o.points[:, 1].min() == 0.0 and o.points[0].tolist() == [0.0, 0.0]
        root = o.points[o.points[:, 1] == 0.0]
        assert np.ptp(root[:, 0]) > 0  # finite root chord
        ratio = span**2 / o.area  # R / mean chord
        assert ratio == pytest.approx({"hawkmoth": 2.65, "fruitfly": 3.0}[name], rel=1e-9)


def test_registry():
    assert meshes.DEFAULT == "rectangle_50x20mm"
    assert set(meshes.PLANFORMS) == {"rectangle_50x20mm", "hawkmoth", "fruitfly"}
    assert meshes.path() == meshes.path("rectangle_50x20mm")
    assert meshes.outline_path("hawkmoth").name == "hawkmoth.json"
    with pytest.raises(ValueError, match="rectangle_50x20mm.*hawkmoth.*fruitfly"):
        meshes.path("dragonfly")
    with pytest.raises(ValueError, match="no shipped outline"):
        meshes.outline_path("rectangle_50x20mm")


def test_shipped_rectangle_matches_generator():
    shipped = meshio.read(meshes.path("rectangle_50x20mm"), file_format="gmsh")
    fresh = mesh_rectangle(SPAN, CHORD, SIZE)
    assert np.array_equal(shipped.points, fresh.points)
    assert np.array_equal(triangles(shipped), triangles(fresh))


@pytest.mark.parametrize("module", ["meshing", "outline", "outline_io", "polygon"])
def test_module_exports(module):
    mod = importlib.import_module(f"flapwing.modal.{module}")
    for name in mod.__all__:
        assert hasattr(mod, name)
