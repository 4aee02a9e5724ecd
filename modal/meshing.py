"""Triangular meshes of flat insect wing planforms (gmsh).

:func:`mesh_planform` meshes an :class:`~modal.outline.Outline` (wing-fixed
frame, metres, see :mod:`modal.outline`) with gmsh and returns a
:class:`meshio.Mesh` with the physical groups ``leading_edge`` (dim 1),
``free_edge`` (dim 1) and ``wing`` (dim 2), plus an integer cell-data key
``leading_edge`` (1 on leading-edge line cells, 0 elsewhere) that also
survives formats without physical groups (e.g. ``.vtu``).  The leading-edge
name is :data:`modal.mesh_io.LEADING_EDGE`, the group
:func:`modal.mesh_io.read_mesh` clamps by default.

Veins (``outline.veins``): mesh edges follow every vein exactly.  The outline
and its veins are split into one planar graph
(:attr:`modal.outline.Outline.vein_network`: outline edges and vein segments
cut at every junction, crossing and vertex lying on them); each piece becomes a
gmsh curve, pieces inside the wing are embedded in the surface
(``gmsh.model.mesh.embed``), pieces along the outline are pieces of the
boundary.  So every vein vertex is a mesh node and every vein segment a chain
of mesh edges.  Each vein is written as a dim-1 physical group named after it
(tag :func:`vein_tag`: 101, 102, ... in ``outline.veins`` order), its line
elements in order along the vein; they are extra line cells (a vein along the
edge duplicates boundary line cells), so the boundary lines and the
``leading_edge`` group are as without veins.  Outlines without veins give
exactly the meshes they gave before veins existed.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import meshio
import numpy as np

from .mesh_io import FREE_EDGE, KNOWN_MESH_FORMATS, LEADING_EDGE, MeshError, boundary_edges, check_triangle_mesh
from .outline import Outline, _positive_length, rectangle_outline
from .polygon import counter_clockwise, triangle_areas

__all__ = [
    "LEADING_EDGE",
    "FREE_EDGE",
    "MeshingError",
    "mesh_file_format",
    "WING",
    "PHYSICAL_TAGS",
    "VEIN_TAG_OFFSET",
    "mesh_planform",
    "mesh_rectangle",
    "vein_tag",
]

logger = logging.getLogger(__name__)

# FREE_EDGE (from modal.mesh_io): name of the dim-1 physical group of the rest of the boundary (the
# leading edge's group is modal.mesh_io.LEADING_EDGE).
#: Name of the dim-2 physical group of the wing surface.
WING = "wing"
#: Physical tags used in the meshes, ``name -> (tag, dim)``.  Tags are unique
#: across dimensions so that a tag alone identifies a group.
PHYSICAL_TAGS: Mapping[str, tuple[int, int]] = {
    LEADING_EDGE: (1, 1),
    FREE_EDGE: (2, 1),
    WING: (3, 2),
}

#: Vein ``k`` (0-based, in ``outline.veins`` order) is the dim-1 physical group named after the
#: vein with tag ``VEIN_TAG_OFFSET + 1 + k`` (:func:`vein_tag`).
VEIN_TAG_OFFSET = 100

# Refuse veins whose smallest feature (a near miss, a short piece) is below this times the element size.
_MIN_FEATURE = 1e-3

# Refuse meshes estimated to be larger than this (before calling gmsh).
_MAX_TRIANGLES_ESTIMATE = 5_000_000


class MeshingError(ValueError, RuntimeError):
    """gmsh could not mesh an outline into triangles the plate model accepts: a ValueError (the outline
    is the cause), and still a RuntimeError (as this failure was before)."""


def _check_size(outline: Outline, size: float) -> float:
    """Validate the target element size [m] before any meshing work; return it as float."""
    if not isinstance(outline, Outline):
        raise TypeError(f"outline must be an Outline, got {type(outline).__name__}")
    size = _positive_length("size", size)
    diameter = outline.diameter
    if size >= diameter:
        raise ValueError(
            f"size must be smaller than the planform diameter {diameter:.6g} m, got {size!r}"
        )
    estimate = outline.area / (math.sqrt(3) / 4 * size**2)
    if estimate > _MAX_TRIANGLES_ESTIMATE:
        raise ValueError(
            f"size {size!r} m would give about {estimate:.3g} triangles "
            f"(limit {_MAX_TRIANGLES_ESTIMATE}); use a larger size"
        )
    return size


def _check_veins(outline: Outline, size: float) -> None:
    """Refuse, before meshing, vein names that are the mesh's own group names, and veins that would
    need elements far smaller than ``size`` (a near miss between two veins, or a vein and the edge)."""
    for vein in outline.veins:
        if vein.name in PHYSICAL_TAGS:
            raise ValueError(f"vein name {vein.name!r} is reserved for the mesh group of the "
                             f"{'surface' if vein.name == WING else 'boundary'}; rename the vein")
    if outline.vein_network is not None:
        feature, where = outline.vein_network.smallest_feature()
        if feature < _MIN_FEATURE * size:
            raise ValueError(f"the veins need elements far smaller than size {size:.3g} m: {where}; make veins "
                             "that should meet share a point, or move them apart")


@dataclass(frozen=True)
class _Geometry:
    """What gmsh meshes: nodes (N, 2) [m], the boundary loop (n_b,) of node indices, the outline edge
    (n_b,) each boundary piece lies on, and the interior vein pieces (n_i, 2) node pairs to embed."""

    nodes: np.ndarray
    boundary: np.ndarray
    boundary_outline_edge: np.ndarray
    interior: np.ndarray

    @classmethod
    def of(cls, outline: Outline) -> _Geometry:
        net = outline.vein_network
        if net is None:  # the outline polygon alone, exactly as before veins existed
            k = np.arange(outline.n_vertices)
            return cls(outline.points, k, k, np.zeros((0, 2), dtype=np.int64))
        return cls(net.nodes, net.boundary, net.boundary_outline_edge, net.interior_edges())


@dataclass(frozen=True)
class _GmshMesh:
    """gmsh's output, by gmsh tags.

    node_tags (N,), coords (N, 3) [m]; lines (L, 2) node tags of the boundary line elements in
    boundary order, line_curves (L,) their curve tags (curve j + 1 is boundary piece j); interior
    (list over interior pieces of (k, 2) node tags); point_nodes (n_geometry_nodes,) node tag of each
    geometry node; triangles (T, 3) node tags; surface: the surface tag.
    """

    node_tags: np.ndarray
    coords: np.ndarray
    lines: np.ndarray
    line_curves: np.ndarray
    interior: list
    interior_curves: np.ndarray
    point_nodes: np.ndarray
    triangles: np.ndarray
    surface: int


#: Meshes expected to have more triangles than this are made by gmsh in a child process (about a
#: second to start), which an interruption can end: a gmsh call holds its thread until it returns
#: (10^5 triangles take 5 to 10 s), the child is terminated at once.
CHILD_PROCESS_TRIANGLES = 20_000


def expected_triangles(outline: Outline, size: float) -> float:
    """About how many triangles gmsh makes of ``outline`` at element ``size`` [m]: the area over that of
    an equilateral triangle of side ``size``."""
    return outline.area / (math.sqrt(3.0) / 4.0 * size * size)


def _triangulate(outline: Outline, size: float, geometry: _Geometry) -> _GmshMesh:
    """:func:`_gmsh_triangulate` here for small meshes, in a child interpreter for large ones
    (:data:`CHILD_PROCESS_TRIANGLES`): Ctrl-C or SIGTERM then ends the child and raises here at once.
    The child is a plain ``python -c`` process (not multiprocessing: nothing of the caller's
    ``__main__`` is imported again), its inputs and result pickled through its stdin and stdout."""
    expected = expected_triangles(outline, size)
    if expected <= CHILD_PROCESS_TRIANGLES:
        return _gmsh_triangulate(outline, size, geometry)
    import pickle
    import subprocess
    import sys

    child = subprocess.Popen([sys.executable, "-c", "from flapwing.modal.meshing import _child_main; _child_main()"],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    logger.info("meshing about %.3g triangles in a child process (pid %d)", expected, child.pid)
    try:
        out, err = child.communicate(pickle.dumps((outline, size, geometry)))
    except BaseException:  # an interruption: the child goes at once, whatever gmsh is doing
        child.kill()
        child.wait()
        raise
    if child.returncode != 0 or not out:
        raise MeshingError(f"the meshing process failed (exit status {child.returncode}): "
                           f"{' '.join(err.decode(errors='replace').split())[-300:]}")
    ok, value = pickle.loads(out)
    if not ok:
        raise value
    return value


def _child_main() -> None:
    """The meshing child (:func:`_triangulate`): Ctrl-C is its parent's to handle; (outline, size,
    geometry) from stdin, (True, mesh) or (False, the MeshingError) to stdout."""
    import pickle
    import signal
    import sys

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    outline, size, geometry = pickle.loads(sys.stdin.buffer.read())
    try:
        result = (True, _gmsh_triangulate(outline, size, geometry))
    except MeshingError as exc:
        result = (False, exc)
    sys.stdout.buffer.write(pickle.dumps(result))
    sys.stdout.buffer.flush()


def _gmsh_triangulate(outline: Outline, size: float, geometry: _Geometry) -> _GmshMesh:
    """Mesh the outline polygon with gmsh, the interior vein pieces embedded in the surface."""
    import gmsh

    if gmsh.isInitialized():
        raise RuntimeError(
            "gmsh is already initialized in this process; mesh_planform runs its own "
            "gmsh session and finalizes it, call it outside an active gmsh session"
        )
    gmsh.initialize(readConfigFiles=False, interruptible=False)
    failed = True
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.logger.start()
        for name, value in (
            ("General.NumThreads", 1),
            ("Mesh.Algorithm", 6),  # Frontal-Delaunay
            ("Mesh.RandomSeed", 1),
            ("Mesh.ElementOrder", 1),
            ("Mesh.RecombineAll", 0),
            ("Mesh.MeshSizeMin", 0.0),
            ("Mesh.MeshSizeMax", float(size)),
            ("Mesh.MeshSizeFromPoints", 1),
            ("Mesh.MeshSizeFromCurvature", 0),
            ("Mesh.MeshSizeExtendFromBoundary", 1),
            ("Mesh.Smoothing", 5),
        ):
            gmsh.option.setNumber(name, value)
        try:
            gmsh.model.add("planform")
            geo = gmsh.model.geo
            n = len(geometry.boundary)
            pts = [geo.addPoint(float(x), float(y), 0.0, float(size)) for x, y in geometry.nodes]
            loop = geometry.boundary
            curves = [geo.addLine(pts[loop[k]], pts[loop[(k + 1) % n]]) for k in range(n)]
            inner = [geo.addLine(pts[a], pts[b]) for a, b in geometry.interior]
            surface = geo.addPlaneSurface([geo.addCurveLoop(curves)])
            geo.synchronize()
            if inner:  # mesh edges follow the veins inside the wing
                gmsh.model.mesh.embed(1, inner, 2, surface)
            on_le = outline.leading_edge_segments[geometry.boundary_outline_edge]
            for name, members in (
                (LEADING_EDGE, [c for c, le in zip(curves, on_le) if le]),
                (FREE_EDGE, [c for c, le in zip(curves, on_le) if not le]),
                (WING, [surface]),
            ):
                tag, dim = PHYSICAL_TAGS[name]
                gmsh.model.addPhysicalGroup(dim, members, tag=tag, name=name)
            gmsh.model.mesh.generate(2)
            gmsh.model.mesh.optimize("Laplace2D")
        except Exception as exc:  # the gmsh API raises bare Exception with its last error
            raise MeshingError(f"gmsh could not mesh the outline: {' '.join(str(exc).split())}; "
                               f"{_outline_hint(outline, size)}") from None

        node_tags, coords, _ = gmsh.model.mesh.getNodes()

        def line_elements(c: int, what: str) -> np.ndarray:
            etypes, _, enodes = gmsh.model.mesh.getElements(1, c)
            if list(etypes) != [1]:
                raise MeshingError(f"gmsh produced element types {list(etypes)} on {what}; "
                                   f"{_outline_hint(outline, size)}")
            return np.asarray(enodes[0], dtype=np.int64).reshape(-1, 2)

        lines, line_curves = [], []
        for c in curves:
            seg = line_elements(c, f"outline edge {c - 1}")
            lines.append(seg)
            line_curves.append(np.full(len(seg), c, dtype=np.int64))
        interior = [line_elements(c, "a vein") for c in inner]
        point_nodes = np.array([gmsh.model.mesh.getNodes(0, p)[0][0] for p in pts], dtype=np.int64) \
            if outline.veins else np.zeros(0, dtype=np.int64)
        etypes, _, enodes = gmsh.model.mesh.getElements(2, surface)
        if list(etypes) != [2]:
            raise MeshingError(f"gmsh produced element types {list(etypes)} on the surface; "
                               f"{_outline_hint(outline, size)}")
        triangles = np.asarray(enodes[0], dtype=np.int64).reshape(-1, 3)
        failed = False
        return _GmshMesh(
            np.asarray(node_tags, dtype=np.int64),
            np.asarray(coords, dtype=float).reshape(-1, 3),
            np.concatenate(lines),
            np.concatenate(line_curves),
            interior,
            np.asarray(inner, dtype=np.int64),
            point_nodes,
            triangles,
            surface,
        )
    finally:
        for message in gmsh.logger.get():  # on failure the exception says it all: one message, not a log
            warn = message.startswith(("Warning", "Error")) and not failed
            logger.log(logging.WARNING if warn else logging.DEBUG, "gmsh: %s", message)
        gmsh.logger.stop()
        gmsh.finalize()


def _outline_hint(outline: Outline, size: float) -> str:
    """Where an outline is hard to mesh (its sharpest vertex, a very short edge), for error messages."""
    p = outline.points
    before, after = np.roll(p, 1, axis=0) - p, np.roll(p, -1, axis=0) - p
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.einsum("ij,ij->i", before, after) / (np.hypot(*before.T) * np.hypot(*after.T))
    angle = np.degrees(np.arccos(np.clip(np.nan_to_num(cos), -1.0, 1.0)))
    k = int(np.argmin(angle))
    hint = f"the outline's sharpest vertex is points[{k}] = {p[k].tolist()} ({angle[k]:.3g} deg)"
    edge = np.hypot(*after.T)
    j = int(np.argmin(edge))
    if edge[j] < 0.1 * size:
        hint += f", its shortest edge starts at points[{j}] ({edge[j]:.3g} m, element size {size:.3g} m)"
    return hint + ": remove spikes and slivers from the outline, or mesh it finer (--size)"


def _check_mesh(points: np.ndarray, triangles: np.ndarray, lines: np.ndarray, outline: Outline,
                size: float) -> None:
    """Raise MeshingError if gmsh's output violates the package's mesh requirements.

    The checks are those every mesh meets on reading (:func:`modal.mesh_io.check_triangle_mesh`),
    plus: the boundary line cells are exactly the triangulation's boundary.
    """
    try:
        check_triangle_mesh(points, triangles, source="gmsh output")
    except MeshError as exc:
        raise MeshingError(f"cannot mesh the outline into valid triangles ({exc}); "
                           f"{_outline_hint(outline, size)}") from None
    if not np.array_equal(boundary_edges(triangles), np.unique(np.sort(lines, axis=1), axis=0)):
        raise MeshingError("gmsh output: the boundary line cells do not match the triangulation's boundary; "
                           f"{_outline_hint(outline, size)}")


def mesh_planform(
    outline: Outline, size: float, path: str | os.PathLike | None = None
) -> meshio.Mesh:
    """Mesh a planform outline with linear triangles (gmsh).

    The polygon edges are meshed exactly (every outline vertex is a mesh
    node), so the mesh area equals ``outline.area`` up to rounding; so are
    the veins (see the module docstring).  gmsh
    runs single-threaded with fixed options (Frontal-Delaunay, Laplace
    smoothing), so the result is deterministic for fixed inputs.  gmsh is
    initialized and finalized inside the call; it must not already be
    initialized by the caller.

    Parameters
    ----------
    outline : Outline
        Planform [m], leading edge flagged.
    size : float
        Target element size [m]; positive and smaller than the planform
        diameter.  Outline edges shorter than ``size`` give smaller elements
        locally.
    path : str or os.PathLike, optional
        If given, the mesh is also written there: ``.msh`` as ASCII gmsh 2.2
        (``file_format="gmsh22"``), any other suffix as chosen by meshio.

    Returns
    -------
    meshio.Mesh
        ``points`` (N, 3) [m] with z = 0; ``cells`` ``[("line", (L, 2)),
        ("triangle", (T, 3))]`` with counter-clockwise triangles and the
        boundary lines in counter-clockwise boundary order (with veins:
        ``[("line", (L, 2)), ("line", (V, 2)), ("triangle", (T, 3))]``, the
        second block the veins' line elements, vein after vein, each in order
        along its vein and oriented along it, with physical tag
        ``vein_tag(k)`` and ``field_data[vein.name] = [vein_tag(k), 1]``;
        :func:`modal.mesh_io.vein_edge_groups` gets them by name); ``cell_data``
        ``"gmsh:physical"`` (physical tag per cell), ``"gmsh:geometrical"``
        (gmsh entity tag per cell) and ``"leading_edge"`` (1 on leading-edge
        lines, 0 elsewhere); ``field_data`` ``{"leading_edge": [1, 1],
        "free_edge": [2, 1], "wing": [3, 2]}`` (``[tag, dim]``).  Every node
        belongs to a triangle, there are no duplicate nodes and the mesh is
        connected.

    Raises
    ------
    ValueError
        For an invalid ``size`` or ``path`` (checked before meshing), a vein named like one of the
        mesh's own groups (``leading_edge``, ``free_edge``, ``wing``), veins that would need elements
        smaller than ``size / 1000`` (a near miss of two veins, checked before meshing), or a failed
        write.
    MeshingError
        (a ValueError) If gmsh fails on the outline, or produces a mesh violating the
        requirements above (an outline with a spike or sliver, say); the message names the
        outline's sharpest vertex and shortest edge.
    RuntimeError
        If gmsh is already initialized.
    """
    size = _check_size(outline, size)
    _check_veins(outline, size)
    if path is not None:  # refuse a path the mesh cannot be written to before meshing
        mesh_file_format(path)
        if not Path(path).parent.is_dir():
            raise ValueError(f"cannot write a mesh to {str(path)!r}: folder {str(Path(path).parent)!r} does not exist")
    geometry = _Geometry.of(outline)
    raw = _triangulate(outline, size, geometry)
    node_tags, coords, lines, line_curves, triangles = raw.node_tags, raw.coords, raw.lines, raw.line_curves, \
        raw.triangles

    # Keep the triangle nodes (in gmsh tag order) and renumber from 0.
    order = np.argsort(node_tags)
    node_tags, coords = node_tags[order], coords[order]
    keep = np.isin(node_tags, np.unique(triangles))
    node_tags, coords = node_tags[keep], coords[keep]
    if not np.all(np.isin(lines, node_tags)):
        raise MeshingError(f"gmsh output: boundary line nodes are not triangle nodes; {_outline_hint(outline, size)}")
    lines, triangles = np.searchsorted(node_tags, lines), np.searchsorted(node_tags, triangles)
    points = np.column_stack([coords[:, :2], np.zeros(len(coords))])

    # Orient triangles counter-clockwise as seen from +z.
    triangles = counter_clockwise(triangles, triangle_areas(points[:, :2], triangles))
    _check_mesh(points, triangles, lines, outline, size)

    segment_is_le = outline.leading_edge_segments
    line_is_le = segment_is_le[geometry.boundary_outline_edge[line_curves - 1]]  # curve j + 1 is boundary piece j
    le_tag, fe_tag, wing_tag = (PHYSICAL_TAGS[k][0] for k in (LEADING_EDGE, FREE_EDGE, WING))
    n_tri = len(triangles)
    line_blocks = [lines.astype(np.int64)]
    physical = [np.where(line_is_le, le_tag, fe_tag).astype(np.int32)]
    geometrical = [line_curves.astype(np.int32)]
    field_data = {name: np.array(tag_dim) for name, tag_dim in PHYSICAL_TAGS.items()}
    if outline.veins:
        vein_lines, vein_tags, vein_curves = _vein_lines(outline, raw, node_tags, lines, line_curves, size)
        _check_vein_lines(points, triangles, outline, vein_lines, vein_tags, size)
        line_blocks.append(vein_lines)
        physical.append(vein_tags.astype(np.int32))
        geometrical.append(vein_curves.astype(np.int32))
        field_data.update({v.name: np.array([vein_tag(k), 1]) for k, v in enumerate(outline.veins)})
    cells = [("line", block) for block in line_blocks] + [("triangle", triangles.astype(np.int64))]
    mesh = meshio.Mesh(
        points,
        cells,
        cell_data={
            "gmsh:physical": [*physical, np.full(n_tri, wing_tag, dtype=np.int32)],
            "gmsh:geometrical": [*geometrical, np.full(n_tri, raw.surface, dtype=np.int32)],
            LEADING_EDGE: [line_is_le.astype(np.int32)] + [np.zeros(len(b), dtype=np.int32) for b in line_blocks[1:]]
            + [np.zeros(n_tri, dtype=np.int32)],
        },
        field_data=field_data,
    )
    logger.info(
        "meshed planform (%d vertices, area %.6g m^2, size %.4g m): %d nodes, %d triangles, "
        "%d leading-edge lines",
        outline.n_vertices, outline.area, size, len(points), n_tri, int(line_is_le.sum()),
    )
    if outline.veins:
        logger.info("embedded %d veins in %d line elements", len(outline.veins), len(line_blocks[1]))
    if path is not None:
        _write_mesh(mesh, Path(path))
    return mesh


def vein_tag(k: int) -> int:
    """Physical tag of the ``k``-th vein's line group (0-based): ``VEIN_TAG_OFFSET + 1 + k``."""
    return VEIN_TAG_OFFSET + 1 + k


def _ordered_chain(pairs: np.ndarray, start: int, end: int) -> np.ndarray:
    """The line elements ``pairs`` (m, 2) of one curve as a path from node ``start`` to ``end``:
    (m, 2), consecutive, each pair oriented along the path. MeshingError if they are not one."""
    nxt: dict[int, list[int]] = {}
    for a, b in pairs.tolist():
        nxt.setdefault(a, []).append(b)
        nxt.setdefault(b, []).append(a)
    path, prev, node = [start], -1, start
    while node != end and len(path) <= len(pairs):
        step = [m for m in nxt.get(node, []) if m != prev]
        if len(step) != 1:
            break
        prev, node = node, step[0]
        path.append(node)
    if node != end or len(path) != len(pairs) + 1:
        raise MeshingError("gmsh output: the line elements along a vein do not form one path between its points")
    return np.column_stack([path[:-1], path[1:]]).astype(np.int64)


def _vein_lines(outline: Outline, raw: _GmshMesh, node_tags: np.ndarray, lines: np.ndarray,
                line_curves: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Line elements of every vein, in order along each vein and oriented along it.

    Returns ``(pairs (m, 2) node indices, tags (m,) the vein's physical tag, curves (m,) gmsh curve)``.
    """
    net = outline.vein_network
    boundary_piece = {frozenset(pair): j for j, pair in enumerate(net.boundary_pieces().tolist())}
    interior_piece = {frozenset(pair): j for j, pair in enumerate(net.interior_edges().tolist())}
    if not np.all(np.isin(raw.point_nodes, node_tags)):
        raise MeshingError(f"gmsh output: a vein point is not a triangle node; {_outline_hint(outline, size)}")
    point_node = np.searchsorted(node_tags, raw.point_nodes)  # geometry node -> mesh node
    interior = [np.searchsorted(node_tags, seg) for seg in raw.interior]
    pairs, tags, curves = [], [], []
    for k in range(len(outline.veins)):
        for a, b in net.vein_pieces(k).tolist():
            key = frozenset((a, b))
            if key in boundary_piece:
                j = boundary_piece[key]
                seg, curve = lines[line_curves == j + 1], j + 1
            else:
                j = interior_piece[key]
                seg, curve = interior[j], int(raw.interior_curves[j])
            chain = _ordered_chain(seg, int(point_node[a]), int(point_node[b]))
            pairs.append(chain)
            tags.append(np.full(len(chain), vein_tag(k), dtype=np.int64))
            curves.append(np.full(len(chain), curve, dtype=np.int64))
    return np.concatenate(pairs), np.concatenate(tags), np.concatenate(curves)


def _check_vein_lines(points: np.ndarray, triangles: np.ndarray, outline: Outline, pairs: np.ndarray,
                      tags: np.ndarray, size: float) -> None:
    """MeshingError unless every vein's line elements are triangle edges covering the vein's length."""
    edges = {tuple(e) for e in np.sort(triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1).tolist()}
    for k, vein in enumerate(outline.veins):
        mine = pairs[tags == vein_tag(k)]
        if any(tuple(sorted(e)) not in edges for e in mine.tolist()):
            raise MeshingError(f"gmsh output: a line element of vein {vein.name!r} is not a triangle edge; "
                               f"{_outline_hint(outline, size)}")
        length = float(np.hypot(*(points[mine[:, 1], :2] - points[mine[:, 0], :2]).T).sum())
        if abs(length - vein.length) > 1e-9 * vein.length:
            raise MeshingError(f"gmsh output: the mesh edges along vein {vein.name!r} measure {length:.9g} m, "
                               f"the vein {vein.length:.9g} m")


def mesh_file_format(path: str | os.PathLike) -> str:
    """The meshio format :func:`mesh_planform` writes ``path`` in (``gmsh22`` for ``.msh``).

    Raises ValueError for a folder, or an extension meshio has no writer for.
    """
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"cannot write a mesh to {str(path)!r}: it is a folder; give a file name such as "
                         f"{str(path / 'wing.msh')!r}")
    if path.suffix.lower() == ".msh":
        return "gmsh22"
    formats, ext = [], ""
    for suffix in reversed(path.suffixes):
        ext = (suffix + ext).lower()
        formats += meshio.extension_to_filetypes.get(ext, [])
    if not formats:
        what = f"unknown file extension {path.suffix!r}" if path.suffix else "no file extension"
        raise ValueError(f"cannot write a mesh to {str(path)!r}: {what} ({KNOWN_MESH_FORMATS})")
    return formats[0]


def _write_mesh(mesh: meshio.Mesh, path: Path) -> None:
    """Write ``mesh``: ASCII gmsh 2.2 for ``.msh``, meshio's choice otherwise; all or nothing.

    The files are written into a temporary folder next to ``path`` and moved into place once
    complete (a format may write companion files, as XDMF its ``.h5``), so a failed write leaves
    nothing behind. In ``.msh`` files the leading edge is carried by the physical groups
    (``$PhysicalNames`` + element tags), so the redundant ``leading_edge``
    cell data is not written there: meshio 5.3.5 writes extra cell data as
    ASCII ``$ElementData`` with ``repr()`` of numpy scalars, which under
    numpy 2 gives ``np.int32(0)`` and a file neither meshio nor gmsh reads.
    """
    import shutil
    import tempfile

    fmt = mesh_file_format(path)
    if fmt == "gmsh22":
        tags = {k: v for k, v in mesh.cell_data.items() if k.startswith("gmsh:")}
        mesh = meshio.Mesh(mesh.points, mesh.cells, cell_data=tags, field_data=mesh.field_data)
    stage = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent))
    try:
        try:
            meshio.write(stage / path.name, mesh, file_format=fmt, **({"binary": False} if fmt == "gmsh22" else {}))
        except Exception as exc:  # meshio's writers raise many types (and need optional packages)
            text = " ".join(str(exc).split())[:200]
            raise ValueError(f"cannot write the mesh to {str(path)!r} (format {fmt}): "
                             f"{type(exc).__name__}: {text}") from None
        for written in stage.iterdir():
            os.replace(written, path.parent / written.name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    logger.info("wrote mesh to %s", path)


def mesh_rectangle(
    span: float, chord: float, size: float, path: str | os.PathLike | None = None
) -> meshio.Mesh:
    """Mesh a rectangular planform; see :func:`mesh_planform`.

    Parameters
    ----------
    span : float
        Wing length [m] (y direction).
    chord : float
        Chord [m] (x direction).
    size : float
        Target element size [m].
    path : str or os.PathLike, optional
        Output file, see :func:`mesh_planform`.

    Returns
    -------
    meshio.Mesh
        Mesh of ``rectangle_outline(span, chord)``.
    """
    return mesh_planform(rectangle_outline(span, chord), size, path)
