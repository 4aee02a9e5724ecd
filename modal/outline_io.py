"""Reading and writing planform outline files (CSV and JSON).

Outline file formats (:func:`read_outline`, :func:`write_outline`)
------------------------------------------------------------------
CSV (``.csv``)
    Lines starting with ``#`` and blank lines are ignored.  The first other
    line is the header, either ``x,y`` or ``x,y,leading_edge``; every
    following line holds one vertex in metres and, optionally, a leading-edge
    flag ``0``/``1``::

        # rectangle 50 mm x 20 mm
        x,y,leading_edge
        0.0,0.0,1
        0.02,0.0,0
        0.02,0.05,0
        0.0,0.05,1

JSON (``.json``)
    An object ``{"points": [[x, y], ...], "leading_edge": [i, j, ...],
    "source": "...", "units": "m"}``.  ``leading_edge`` (optional) lists the
    indices of the leading-edge vertices; ``units``, if present, must be
    ``"m"``; ``source`` is free text; other keys (e.g. ``metadata``) are
    ignored.

In both formats the polygon is given without repeating the first point at the
end, in either orientation.  If no leading-edge information is given, the
rule of :func:`modal.outline.default_leading_edge` is applied.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .mesh_io import LEADING_EDGE
from .outline import Outline, default_leading_edge

__all__ = ["read_outline", "write_outline"]

logger = logging.getLogger(__name__)


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: unreadable outline file (not UTF-8 text): {exc}") from None


def _parse_csv(text: str, path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Parse the CSV outline format; return points (n, 2) and flags (n,) or None."""
    rows = [
        (lineno, [field.strip() for field in line.split(",")])
        for lineno, line in enumerate(text.splitlines(), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not rows:
        raise ValueError(f"{path}: no header line found (expected 'x,y' or 'x,y,leading_edge')")
    # messages give line and column numbers, never the file's text (it may not be an outline at all)
    header_line, header = rows[0]
    header = [h.lower() for h in header]
    if header not in (["x", "y"], ["x", "y", LEADING_EDGE]):
        raise ValueError(
            f"{path}:{header_line}: wrong columns: the header line (the first line not blank or '#') "
            f"must be 'x,y' or 'x,y,leading_edge', got {len(header)} columns named otherwise"
        )
    values = []
    for lineno, fields in rows[1:]:
        if len(fields) != len(header):
            raise ValueError(
                f"{path}:{lineno}: expected {len(header)} columns {','.join(header)}, got {len(fields)}"
            )
        row = []
        for column, f in enumerate(fields, start=1):
            try:
                row.append(float(f))
            except ValueError:
                raise ValueError(f"{path}:{lineno}: non-numeric value in column {column} ({header[column - 1]})") from None
        values.append(row)
    if not values:
        raise ValueError(f"{path}: no points after the header")
    data = np.array(values)
    flags = None
    if len(header) == 3:
        col = data[:, 2]
        if not np.all(np.isin(col, (0.0, 1.0))):
            bad = [rows[1 + k][0] for k in np.flatnonzero(~np.isin(col, (0.0, 1.0)))]
            raise ValueError(f"{path}: leading_edge must be 0 or 1 (lines {bad})")
        flags = col == 1.0
    return data[:, :2], flags


def _brief(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, for messages."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _parse_json(text: str, path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Parse the JSON outline format; return points (n, 2) and flags (n,) or None."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: unreadable outline file (invalid JSON: {exc})") from None
    except RecursionError:
        raise ValueError(f"{path}: unreadable outline file (JSON nested too deeply)") from None
    if not isinstance(data, dict) or "points" not in data:
        raise ValueError(f"{path}: expected a JSON object with a 'points' key")
    units = data.get("units", "m")
    if units != "m":
        raise ValueError(f"{path}: units must be 'm', got {_brief(units)}")
    raw = data["points"]
    if not isinstance(raw, list) or not all(isinstance(p, list) and len(p) == 2 for p in raw):
        raise ValueError(f"{path}: 'points' must be a list of [x, y] pairs")
    for k, p in enumerate(raw):
        if not all(_is_number(v) for v in p):
            raise ValueError(f"{path}: non-numeric value in points[{k}] = {_brief(p)}")
    try:
        points = np.array(raw, dtype=float).reshape(-1, 2)
    except OverflowError:  # JSON integers have no size limit
        raise ValueError(f"{path}: 'points' has a number too large for a float") from None
    if LEADING_EDGE not in data or data[LEADING_EDGE] is None:
        return points, None
    idx = data[LEADING_EDGE]
    if not isinstance(idx, list) or not all(isinstance(i, int) and not isinstance(i, bool) for i in idx):
        raise ValueError(f"{path}: 'leading_edge' must be a list of vertex indices, got {_brief(idx)}")
    if any(not 0 <= i < len(points) for i in idx) or len(set(idx)) != len(idx):
        raise ValueError(
            f"{path}: 'leading_edge' indices must be unique and in 0..{len(points) - 1}, got {_brief(idx)}"
        )
    flags = np.zeros(len(points), dtype=bool)
    flags[idx] = True
    return points, flags


_READERS = {".csv": _parse_csv, ".json": _parse_json}


def read_outline(path: str | os.PathLike) -> Outline:
    """Read a planform outline from a CSV or JSON file.

    See the module docstring for the file formats.  Without leading-edge
    information the rule of :func:`default_leading_edge` is applied.

    Parameters
    ----------
    path : str or os.PathLike
        ``.csv`` or ``.json`` file with (x, y) vertices in metres.

    Returns
    -------
    Outline
        Counter-clockwise outline.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        For an unsupported suffix, unreadable content, wrong columns,
        non-numeric values or an invalid polygon / leading edge.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"outline file not found: {p}")
    parser = _READERS.get(p.suffix.lower())
    if parser is None:
        raise ValueError(f"{p}: unsupported outline file suffix {p.suffix!r}, expected .csv or .json")
    points, flags = parser(_read_text(p), p)
    try:
        if flags is None:
            flags = default_leading_edge(points)
            logger.info("%s: no leading-edge flags, default rule flagged %d vertices", p, flags.sum())
        return Outline(points, flags)
    except ValueError as exc:
        raise ValueError(f"{p}: {exc}") from None


def write_outline(
    outline: Outline,
    path: str | os.PathLike,
    *,
    source: str = "",
    metadata: Mapping[str, Any] | None = None,
) -> Path:
    """Write an outline in the JSON format read by :func:`read_outline`.

    Coordinates are written with full float precision, so reading the file
    back gives an identical :class:`Outline`.

    Parameters
    ----------
    outline : Outline
        Outline to write (points [m], counter-clockwise).
    path : str or os.PathLike
        Destination ``.json`` file.
    source : str, optional
        Free text describing where the outline comes from.
    metadata : Mapping, optional
        JSON-serialisable extra information, stored under ``"metadata"``.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    if not isinstance(outline, Outline):
        raise TypeError(f"outline must be an Outline, got {type(outline).__name__}")
    p = Path(path)
    if p.suffix.lower() != ".json":
        raise ValueError(f"write_outline writes JSON; use a .json path, got {p.name!r}")
    points = ",\n".join(f"    {json.dumps([float(x), float(y)])}" for x, y in outline.points)
    parts = [
        f'  "source": {json.dumps(str(source))}',
        '  "units": "m"',
        f'  "points": [\n{points}\n  ]',
        f'  "{LEADING_EDGE}": {json.dumps(np.flatnonzero(outline.leading_edge).tolist())}',
    ]
    if metadata:
        meta = json.dumps(dict(metadata), indent=2, sort_keys=False).replace("\n", "\n  ")
        parts.append(f'  "metadata": {meta}')
    p.write_text("{\n" + ",\n".join(parts) + "\n}\n", encoding="utf-8")
    logger.info("wrote outline with %d vertices to %s", outline.n_vertices, p)
    return p

