"""Triangular meshes of flat insect wing planforms (gmsh).

:func:`mesh_planform` meshes an :class:`~modal.outline.Outline` (wing-fixed
frame, metres, see :mod:`modal.outline`) with gmsh and returns a
:class:`meshio.Mesh` with the physical groups ``leading_edge`` (dim 1),
``free_edge`` (dim 1) and ``wing`` (dim 2), plus an integer cell-data key
``leading_edge`` (1 on leading-edge line cells, 0 elsewhere) that also
survives formats without physical groups (e.g. ``.vtu``).  The leading-edge
name is :data:`modal.mesh_io.LEADING_EDGE`, the group
:func:`modal.mesh_io.read_mesh` clamps by default.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Mapping
from pathlib import Path

import meshio
import numpy as np

from .mesh_io import KNOWN_MESH_FORMATS, LEADING_EDGE, MeshError, boundary_edges, check_triangle_mesh
from .outline import Outline, _positive_length, rectangle_outline
from .polygon import counter_clockwise, triangle_areas

__all__ = [
    "LEADING_EDGE",
    "FREE_EDGE",
    "MeshingError",
    "mesh_file_format",
    "WING",
    "PHYSICAL_TAGS",
    "mesh_planform",
    "mesh_rectangle",
]

logger = logging.getLogger(__name__)

#: Name of the dim-1 physical group of the rest of the boundary (the leading
#: edge's group is :data:`modal.mesh_io.LEADING_EDGE`).
FREE_EDGE = "free_edge"
#: Name of the dim-2 physical group of the wing surface.
WING = "wing"
#: Physical tags used in the meshes, ``name -> (tag, dim)``.  Tags are unique
#: across dimensions so that a tag alone identifies a group.
PHYSICAL_TAGS: Mapping[str, tuple[int, int]] = {
    LEADING_EDGE: (1, 1),
    FREE_EDGE: (2, 1),
    WING: (3, 2),
}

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


def _gmsh_triangulate(
    outline: Outline, size: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """Mesh the outline polygon with gmsh.

    Returns
    -------
    node_tags : np.ndarray
        (N,) gmsh node tags.
    coords : np.ndarray
        (N, 3) node coordinates [m].
    lines : np.ndarray
        (L, 2) node tags of the boundary line elements, in boundary order.
    line_curves : np.ndarray
        (L,) gmsh curve tag of each line element (curve k+1 is outline edge k).
    triangles : np.ndarray
        (T, 3) node tags of the triangles.
    surface : int
        gmsh surface tag.
    """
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
            n = outline.n_vertices
            pts = [geo.addPoint(float(x), float(y), 0.0, float(size)) for x, y in outline.points]
            curves = [geo.addLine(pts[k], pts[(k + 1) % n]) for k in range(n)]
            surface = geo.addPlaneSurface([geo.addCurveLoop(curves)])
            geo.synchronize()
            on_le = outline.leading_edge_segments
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
        lines, line_curves = [], []
        for c in curves:
            etypes, _, enodes = gmsh.model.mesh.getElements(1, c)
            if list(etypes) != [1]:
                raise MeshingError(f"gmsh produced element types {list(etypes)} on outline edge {c - 1}; "
                                   f"{_outline_hint(outline, size)}")
            seg = np.asarray(enodes[0], dtype=np.int64).reshape(-1, 2)
            lines.append(seg)
            line_curves.append(np.full(len(seg), c, dtype=np.int64))
        etypes, _, enodes = gmsh.model.mesh.getElements(2, surface)
        if list(etypes) != [2]:
            raise MeshingError(f"gmsh produced element types {list(etypes)} on the surface; "
                               f"{_outline_hint(outline, size)}")
        triangles = np.asarray(enodes[0], dtype=np.int64).reshape(-1, 3)
        failed = False
        return (
            np.asarray(node_tags, dtype=np.int64),
            np.asarray(coords, dtype=float).reshape(-1, 3),
            np.concatenate(lines),
            np.concatenate(line_curves),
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
    node), so the mesh area equals ``outline.area`` up to rounding.  gmsh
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
        boundary lines in counter-clockwise boundary order; ``cell_data``
        ``"gmsh:physical"`` (physical tag per cell), ``"gmsh:geometrical"``
        (gmsh entity tag per cell) and ``"leading_edge"`` (1 on leading-edge
        lines, 0 elsewhere); ``field_data`` ``{"leading_edge": [1, 1],
        "free_edge": [2, 1], "wing": [3, 2]}`` (``[tag, dim]``).  Every node
        belongs to a triangle, there are no duplicate nodes and the mesh is
        connected.

    Raises
    ------
    ValueError
        For an invalid ``size`` or ``path`` (checked before meshing), or a failed write.
    MeshingError
        (a ValueError) If gmsh fails on the outline, or produces a mesh violating the
        requirements above (an outline with a spike or sliver, say); the message names the
        outline's sharpest vertex and shortest edge.
    RuntimeError
        If gmsh is already initialized.
    """
    size = _check_size(outline, size)
    if path is not None:  # refuse a path the mesh cannot be written to before meshing
        mesh_file_format(path)
        if not Path(path).parent.is_dir():
            raise ValueError(f"cannot write a mesh to {str(path)!r}: folder {str(Path(path).parent)!r} does not exist")
    node_tags, coords, lines, line_curves, triangles, surface = _gmsh_triangulate(outline, size)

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
    line_is_le = segment_is_le[line_curves - 1]  # curve tags are 1 + edge index
    le_tag, fe_tag, wing_tag = (PHYSICAL_TAGS[k][0] for k in (LEADING_EDGE, FREE_EDGE, WING))
    n_tri = len(triangles)
    mesh = meshio.Mesh(
        points,
        [("line", lines.astype(np.int64)), ("triangle", triangles.astype(np.int64))],
        cell_data={
            "gmsh:physical": [
                np.where(line_is_le, le_tag, fe_tag).astype(np.int32),
                np.full(n_tri, wing_tag, dtype=np.int32),
            ],
            "gmsh:geometrical": [
                line_curves.astype(np.int32),
                np.full(n_tri, surface, dtype=np.int32),
            ],
            LEADING_EDGE: [line_is_le.astype(np.int32), np.zeros(n_tri, dtype=np.int32)],
        },
        field_data={name: np.array(tag_dim) for name, tag_dim in PHYSICAL_TAGS.items()},
    )
    logger.info(
        "meshed planform (%d vertices, area %.6g m^2, size %.4g m): %d nodes, %d triangles, "
        "%d leading-edge lines",
        outline.n_vertices, outline.area, size, len(points), n_tri, int(line_is_le.sum()),
    )
    if path is not None:
        _write_mesh(mesh, Path(path))
    return mesh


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
