"""Measured modes (scanning laser vibrometry): read them, fit them into the plate's FE space, and
make the :class:`~modal.model.ModalModel` that ``flapwing fly`` flies.

A measurement gives natural frequencies f_k [Hz], viscous damping ratios ζ_k [-] and mode shapes
d_k sampled at scattered points (x_p, y_p) [m] of the wing frame (x chordwise from the leading
edge, y spanwise from the root; out-of-plane displacement in arbitrary units, one scale per mode).

Fit (:func:`fit_measured_modes`). Each shape is fitted in the FE space of the clamped planform
(the Argyris basis with the leading-edge clamp u = T w, :mod:`modal.plate`) by regularised least
squares

    min_w ||N w - d||² + α wᵀ K w,    N (n_points, n_free): the shape functions at the points,

K the clamped plate's stiffness (the bending energy: the smoothest shape consistent with the
samples). With G = N K⁻¹ Nᵀ (n_points, n_points) the minimiser is w = K⁻¹ Nᵀ (G + α I)⁻¹ d (the
push-through identity: one sparse factorisation of K, then a small dense problem per point set,
however fine the mesh). α is chosen per mode by generalised cross-validation (Golub, Heath & Wahba
1979, Technometrics 21, 215) in its modified form: α minimises

    V(α) = n ||(I - H) d||² / (n - γ tr H)²,   H = G (G + α I)⁻¹,   γ = 1.4 (:data:`GCV_GAMMA`),

over α = λ tr(G) / n with λ on a log grid (:data:`REGULARISATION_GRID`) and tr H < n / γ. Plain
GCV (γ = 1) can pick interpolation (tr H = n, every sample fitted) when the noise is not
independent of the signal: with FRF noise proportional to the response (the vibrometer case,
dataset 58 below), the samples near the clamp, where the shape and its noise vanish, make the
interpolation limit look best. γ = 1.4 is the modification of Gu's smoothing splines (Gu 2013,
Smoothing Spline ANOVA Models, Sec. 3.2; the default of the R package gss), and it changes the fit
of independent noise little (tr H 15 to 30 % lower, the flights of VALIDATION.md by < 0.02 %).
This choice is scale-free: it does not change when d, the modulus or the units of K are scaled,
and it needs no noise estimate.
The fitted shapes are mass-normalised with the mesh's mass matrix M (Eq. 7-8 of the paper:
φ_kᵀ M φ_k = 1); the fit reports per mode the relative RMS residual ||N w - d|| / ||d|| (near the
noise level when the FE space holds the true shape) and the mass-orthogonality matrix Φᵀ M Φ of
the fitted modes, whose largest off-diagonal entry measures how far the measured shapes are from
being modes of this mass model (noise, a wrong thickness or density, unmeasured regions). Modes are
not orthogonalised: the file flies the measured shapes.

Linear independence. A measured set must hold different shapes: the model flies each as a mode of
unit modal mass, so a shape measured twice (or one that is a combination of others) is flown twice.
The measure is the smallest eigenvalue λ_min of the shapes' correlation matrix C (unit diagonal),
the smallest squared norm of a combination Σ a_k φ̂_k of the unit-norm shapes with |a| = 1; for two
shapes of correlation c, λ_min = 1 - |c|. After the fit, C = Φᵀ M Φ of the mass-normalised shapes,
and λ_min < :data:`DEPENDENCE_BOUND` = 1e-3 is refused: a pair correlated more than 0.999 (MAC >
0.998), or a combination that cancels to sqrt(1e-3) ≈ 3 % of the shapes' norm, the noise level of a
scan, so that the data cannot tell the shapes apart. Realistic scans lie far from it. The FE modes of
the default wing sampled at 200 random points with 2 % noise give λ_min ≥ 0.98 after the fit (2 or 4
modes); at the fewest points accepted (5 per mode, 2 to 8 modes) with 2 to 5 % noise, ≥ 0.03; only
with 20 % noise at those few points does it come down to 0.004 (the lowest of 240 such scans). At
the points (C_jk = d_j · d_k / |d_j| |d_k|), sampled shapes are far from orthogonal even when they
are exact modes (λ_min down to 0.005 with 5 random points per mode), so there only λ_min <
:data:`POINT_DEPENDENCE_BOUND` = 1e-8 is refused, before the fit: a combination that cancels to 1e-4
of the samples, below a vibrometer's noise and the 6 digits of a UFF file, i.e. shapes that the
measurement itself gives as dependent.

Frequencies and damping come from the measurement; a_k, b_k, mass, centre of mass and I_0 from the
mesh's mass model (density and thickness), through the same code as :func:`modal.plate_modes`
(:func:`modal.model.model_from_dofs`). The stiffness of the plate enters only the regulariser's
shape; the model stores the Young's modulus given, or with ``modulus="equivalent"`` the one whose
Rayleigh quotients of the fitted shapes best match the measured ω² (least squares), reported as
``equivalent_modulus``. The measured damping ratios are saved with the model
(``ModalModel.damping_ratios``); a flight uses them unless a damping ratio is given explicitly
(``flapwing fly --damping``, ``rom.flight.fly(..., damping=...)``).

Formats (:func:`read_measured_modes`)
-------------------------------------
CSV, two files:

* shapes, ``.csv``: a header line ``x,y,<name of mode 1>,<name of mode 2>,...`` (the first two
  columns are x, y [m]; every further column is one mode's out-of-plane displacement, any unit),
  then one line per measured point; lines starting with ``#`` are comments.
* frequencies (``frequencies=FILE``, ``--frequencies FILE``): a header ``frequency_hz,damping_ratio``
  and one line per mode, in the order of the shape columns.

UFF (``.uff``, ``.unv``; universal file format, read with pyuff): node coordinates from dataset
15 or 2411 (x, y in the file's length unit, which its units dataset 164 gives, e.g. millimetres with
length factor 1000; metres if the file has no dataset 164; z is ignored: the wing is planar), and
either

* dataset 55 (data at nodes), analysis type 2 (normal mode: frequency [Hz] and modal viscous
  damping ratio in the set) or 3 (complex eigenvalue λ: f = |λ| / 2π, ζ = -Re λ / |λ|; the shape is
  rotated to its best real approximation), the z component (scalar data: the value) per node; one
  set per mode. This is what modal-analysis software exports after a fit of the scan.
* or dataset 58 (function at a node and direction) holding the scan's frequency response functions
  (function type 4) in z (direction ±3) with one reference, what a scanning vibrometer exports per
  point. The frequencies and damping ratios are then given (``frequencies=FILE``), and each point's
  shape values are its modal constants from a least-squares fit in the frequency domain with these
  poles (LSFD): H(ω) = Σ_k r_k / (ω_k² - ω² + 2 i ζ_k ω_k ω) + R_u - R_l / ω² with real r_k and
  upper and lower residuals R_u, R_l (velocity or acceleration FRFs, ordinate type 11 or 12, are
  divided by iω or -ω² first; unknown types are taken as displacement).

If a file holds both 55 and 58 sets, the 55 sets (identified modes) are used.

A damaged file is refused in one line naming it and the line: a CSV with a ragged row, an empty or
non-numeric cell, NaN or inf, its header repeated, or a frequency table with another number of modes
than the shape columns; a UFF file cut inside a dataset (pyuff would drop that dataset and read the
rest), a dataset 15, 2411 or 55 whose records do not hold what their format says (a missing
frequency, a node without its values, another number of values per node), 55 sets at different
nodes, or a 58 set with another number of values than frequencies. A file cut exactly between two
datasets is a valid file with fewer of them: it cannot be told apart.
"""

from __future__ import annotations

import csv
import logging
import os
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np

from . import material as _material
from .material import PlateMaterial
from .mesh_io import PlanarMesh
from .model import ModalModel, model_from_dofs, plate_operators, sample_matrices
from .plate import ElementName, check_fields, spd_factor

log = logging.getLogger(__name__)

#: The plate materials the fit takes (isotropic, and orthotropic where the package has it).
_MATERIALS = getattr(_material, "MATERIALS", (PlateMaterial,))

#: At least this many points per mode, and :data:`MIN_POINTS` in all: a mode with a few nodal lines
#: needs several samples per half-wave, else the fit shows the regulariser, not the measurement.
POINTS_PER_MODE = 5
MIN_POINTS = 10
#: λ = α n / tr(G) searched by generalised cross-validation (log-spaced, 12 per decade).
REGULARISATION_GRID = np.logspace(-12.0, 2.0, 169)
#: γ of the modified GCV score (module docstring).
GCV_GAMMA = 1.4
#: Smallest eigenvalue of the fitted shapes' mass correlation Φᵀ M Φ accepted (module docstring).
DEPENDENCE_BOUND = 1e-3
#: Smallest eigenvalue of the sampled shapes' correlation accepted before the fit (module docstring).
POINT_DEPENDENCE_BOUND = 1e-8
UFF_SUFFIXES = (".uff", ".unv")


@dataclass(frozen=True, eq=False)
class MeasuredModes:
    """Measured modes: each shape sampled at the same scattered points.

    Attributes
    ----------
    points : (n_points, 2) x, y [m] in the wing frame.
    shapes : (n_points, n_modes) out-of-plane displacement, any unit (one scale per mode).
    frequencies_hz : (n_modes,) natural frequencies [Hz], > 0.
    damping_ratios : (n_modes,) viscous damping ratios ζ_k in [0, 1).
    source : where they came from (a file name), used in error messages.

    Refused (ValueError, one line): non-finite values, frequencies <= 0, damping ratios outside [0, 1),
    too few distinct points, a shape that is zero at every point, and shapes that are linearly dependent
    at the points (smallest eigenvalue of their correlation matrix below :data:`POINT_DEPENDENCE_BOUND`;
    module docstring).
    """

    points: np.ndarray
    shapes: np.ndarray
    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    source: str = "the measured modes"

    def __post_init__(self) -> None:
        src = self.source
        pts, shapes = np.asarray(self.points, float), np.asarray(self.shapes, float)
        freq = np.asarray(self.frequencies_hz, float).reshape(-1)
        zeta = np.asarray(self.damping_ratios, float).reshape(-1)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"{src}: points must be an (n, 2) array of x, y [m], got shape {pts.shape}")
        if shapes.ndim == 1:
            shapes = shapes[:, None]
        if shapes.ndim != 2 or shapes.shape[0] != pts.shape[0]:
            raise ValueError(f"{src}: {pts.shape[0]} points but mode shapes of shape {shapes.shape}: expected "
                             f"({pts.shape[0]}, n_modes)")
        n_modes = shapes.shape[1]
        if n_modes == 0:
            raise ValueError(f"{src}: no mode shapes")
        if freq.size != n_modes or zeta.size != n_modes:
            raise ValueError(f"{src}: {n_modes} mode shapes but {freq.size} frequencies and {zeta.size} damping "
                             "ratios: give one of each per mode")
        for name, arr, where in (("coordinate", pts, lambda i, j: f"point {i} (from 0), {'xy'[j]}"),
                                 ("mode shape value", shapes, lambda i, j: f"point {i} (from 0), mode {j + 1}"),
                                 ("frequency", freq[:, None], lambda i, j: f"mode {i + 1}"),
                                 ("damping ratio", zeta[:, None], lambda i, j: f"mode {i + 1}")):
            bad = np.argwhere(~np.isfinite(arr))
            if len(bad):
                raise ValueError(f"{src}: a {name} is not finite (NaN or inf) at {where(*map(int, bad[0]))} "
                                 f"({len(bad)} such values)")
        if np.any(freq <= 0):
            k = int(np.flatnonzero(freq <= 0)[0])
            raise ValueError(f"{src}: frequency of mode {k + 1} is {freq[k]:g} Hz; natural frequencies must be > 0")
        if np.any((zeta < 0) | (zeta >= 1)):
            k = int(np.flatnonzero((zeta < 0) | (zeta >= 1))[0])
            raise ValueError(f"{src}: damping ratio of mode {k + 1} is {zeta[k]:g}; expected a ratio in [0, 1) "
                             "(0.05 is 5 %)")
        need = max(MIN_POINTS, POINTS_PER_MODE * n_modes)
        n_distinct = len(np.unique(pts, axis=0))
        if n_distinct < need:
            raise ValueError(f"{src}: {n_distinct} distinct points for {n_modes} modes; need at least {need} "
                             f"({POINTS_PER_MODE} per mode, {MIN_POINTS} in all)")
        zero = np.flatnonzero(np.abs(shapes).max(axis=0) == 0)
        if len(zero):
            raise ValueError(f"{src}: mode {int(zero[0]) + 1} is zero at every point")
        dependent = _dependence(_correlation(shapes), POINT_DEPENDENCE_BOUND, np.arange(1, n_modes + 1), freq,
                                "at the measured points")
        if dependent:
            raise ValueError(f"{src}: {dependent}; a measured set must be linearly independent")
        for name, arr in (("points", pts), ("shapes", shapes), ("frequencies_hz", freq), ("damping_ratios", zeta)):
            arr = np.array(arr)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def n_modes(self) -> int:
        return self.shapes.shape[1]

    @property
    def n_points(self) -> int:
        return self.points.shape[0]


def _correlation(shapes: np.ndarray) -> np.ndarray:
    """C_jk = d_j · d_k / (|d_j| |d_k|) (n_modes, n_modes) of nonzero columns d_k of ``shapes`` (n, n_modes)."""
    unit = shapes / np.abs(shapes).max(axis=0)  # first to O(1): no under- or overflow in the norm
    unit = unit / np.linalg.norm(unit, axis=0)
    return unit.T @ unit


def _and(items: list[str]) -> str:
    return items[0] if len(items) == 1 else f"{', '.join(items[:-1])} and {items[-1]}"


def _dependence(correlation: np.ndarray, bound: float, labels: np.ndarray, frequencies_hz: np.ndarray,
                where: str) -> str | None:
    """What makes shapes nearly linearly dependent, from their correlation matrix (n_modes, n_modes, unit
    diagonal): None if its smallest eigenvalue is >= ``bound``, else which modes (``labels``: their numbers,
    ``frequencies_hz`` [Hz]) and how, ``where`` ("at the measured points") in the sentence.

    The pair most alike is named when a pair alone fails the bound (1 - |c| < bound, with every mode as
    alike to one of them); otherwise the fewest modes, taken by their weight in the eigenvector of the
    smallest eigenvalue, whose correlation matrix fails it."""
    C = 0.5 * (correlation + correlation.T)
    n = C.shape[0]
    if n < 2 or np.linalg.eigvalsh(C)[0] >= bound:
        return None

    def modes(subset) -> str:
        subset = sorted((int(i) for i in subset), key=lambda i: labels[i])
        hz = _and([f"{frequencies_hz[i]:.4g}" for i in subset])
        return f"modes {_and([str(int(labels[i])) for i in subset])} ({hz} Hz)"

    alike = np.abs(C) > 1.0 - bound
    np.fill_diagonal(alike, False)
    if alike.any():
        j, k = np.unravel_index(np.argmax(np.where(alike, np.abs(C), -1.0)), C.shape)
        group, grown = {int(j), int(k)}, True
        while grown:  # every mode as alike as the bound to one of the group
            more = set(np.flatnonzero(alike[sorted(group)].any(axis=0)).tolist()) - group
            group, grown = group | more, bool(more)
        members = sorted(group)
        values = np.abs(C[np.ix_(members, members)][np.triu_indices(len(members), 1)])
        spread = f"{values.min():.6g}" if f"{values.min():.6g}" == f"{values.max():.6g}" else \
            f"{values.min():.6g} to {values.max():.6g}"
        what = f"correlation {C[j, k]:.6g}" if len(members) == 2 else f"|correlations| {spread}"
        return f"{modes(members)} are nearly the same shape {where} ({what})"
    weight = np.abs(np.linalg.eigh(C)[1][:, 0])
    ranked = np.argsort(-weight, kind="stable")
    for m in range(3, n):
        subset = np.sort(ranked[:m])
        smallest = float(np.linalg.eigvalsh(C[np.ix_(subset, subset)])[0])
        if smallest < bound:
            break
    else:
        subset, smallest = np.arange(n), float(np.linalg.eigvalsh(C)[0])
    return (f"{modes(subset)} are nearly linearly dependent {where} (smallest eigenvalue {max(smallest, 0.0):.2g} of "
            f"their correlation matrix, at least {bound:g} needed)")


# ------------------------------------------------------------------------------------------- readers

def _csv_rows(path: str, what: str) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Header names, the (n_rows, n_columns) numbers and the (n_rows,) line numbers (from 1) of a
    comma-separated file (``#`` comments). Ragged rows, empty cells, words, and the header repeated
    further down (two tables appended) are refused naming the line."""
    if os.path.isdir(path):
        raise ValueError(f"cannot read the {what} {path!r}: it is a folder")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            lines = [(i + 1, row) for i, row in enumerate(csv.reader(f))
                     if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#")]
    except FileNotFoundError:
        raise ValueError(f"cannot read the {what} {path!r}: file not found") from None
    except UnicodeDecodeError:
        raise ValueError(f"cannot read the {what} {path!r}: not UTF-8 text") from None
    except (OSError, csv.Error) as exc:
        raise ValueError(f"cannot read the {what} {path!r}: {getattr(exc, 'strerror', None) or exc}") from None
    if not lines:
        raise ValueError(f"the {what} {path!r} is empty")
    header = [c.strip() for c in lines[0][1]]
    rows = []
    for number, row in lines[1:]:
        if [c.strip().lower() for c in row] == [h.lower() for h in header]:
            raise ValueError(f"{path!r} line {number} repeats the header of line {lines[0][0]}: one table per file "
                             "(two files appended?)")
        if len(row) != len(header):
            raise ValueError(f"{path!r} line {number}: {len(row)} values, the header has {len(header)} columns")
        try:
            rows.append([float(c) for c in row])
        except ValueError:  # the file's content is not repeated (it may be private)
            column = next(i for i, c in enumerate(row) if not _is_float(c))
            problem = "empty, every column needs a number" if not row[column].strip() else "not a number"
            raise ValueError(f"{path!r} line {number}, column {column + 1}: {problem}") from None
    numbers = np.array([number for number, _ in lines[1:]], int)
    return header, np.array(rows, float).reshape(len(rows), len(header)), numbers


def _is_float(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def _frequency_table(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frequencies [Hz], damping ratios, line numbers) (n_modes,) of a frequency table, each value checked."""
    header, rows, numbers = _csv_rows(path, "frequency table")
    if [h.lower() for h in header] != ["frequency_hz", "damping_ratio"]:
        raise ValueError(f"the frequency table {path!r} must have the header 'frequency_hz,damping_ratio' (its "
                         f"first line has {len(header)} other columns)")
    if len(rows) == 0:
        raise ValueError(f"the frequency table {path!r} has no modes")
    bad = np.argwhere(~np.isfinite(rows))
    if len(bad):
        k, column = map(int, bad[0])
        name = ("frequency", "damping ratio")[column]
        raise ValueError(f"the frequency table {path!r} line {numbers[k]}: the {name} of mode {k + 1} is not finite "
                         f"({float(rows[k, column])})")
    for k, (f, zeta) in enumerate(rows):
        if f <= 0:
            raise ValueError(f"the frequency table {path!r} line {numbers[k]}: frequency of mode {k + 1} is {f:g} Hz; "
                             "natural frequencies must be > 0")
        if not 0 <= zeta < 1:
            raise ValueError(f"the frequency table {path!r} line {numbers[k]}: damping ratio of mode {k + 1} is "
                             f"{zeta:g}; expected a ratio in [0, 1) (0.05 is 5 %)")
    return rows[:, 0], rows[:, 1], numbers


def read_frequency_table(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies [Hz], damping ratios) (n_modes,) from a CSV file with the header
    ``frequency_hz,damping_ratio`` and one line per mode (frequencies > 0, ratios in [0, 1))."""
    return _frequency_table(os.fspath(path))[:2]


def read_csv_modes(path: str | os.PathLike, frequencies: str | os.PathLike) -> MeasuredModes:
    """Measured modes from a shapes CSV (``x,y,w_1,...``) and a frequency table (module docstring).

    A defect is refused naming the file and its line: a ragged row, an empty or non-numeric cell, NaN
    or inf, a repeated header, or a table with another number of modes than the shape columns."""
    path, table = os.fspath(path), os.fspath(frequencies)
    header, rows, numbers = _csv_rows(path, "mode shapes")
    if len(header) < 3 or [h.lower() for h in header[:2]] != ["x", "y"]:
        raise ValueError(f"the mode shapes {path!r} must have the header 'x,y,<mode 1>,...' (x, y [m], then one "
                         f"column per mode; its first line has {len(header)} columns, not starting with x,y)")
    bad = np.argwhere(~np.isfinite(rows))
    if len(bad):
        i, column = map(int, bad[0])
        what = f"a coordinate is not finite (NaN or inf) at point {i} (from 0), {'xy'[column]}" if column < 2 else \
            f"a mode shape value is not finite (NaN or inf) at point {i} (from 0), mode {column - 1}"
        raise ValueError(f"{path!r} line {numbers[i]}, column {column + 1}: {what} ({len(bad)} such "
                         f"value{'' if len(bad) == 1 else 's'})")
    freq, zeta, table_lines = _frequency_table(table)
    n_modes = len(header) - 2
    if freq.size != n_modes:
        extra = f"its line {table_lines[n_modes]} has no shape column" if freq.size > n_modes else \
            f"shape column {freq.size + 3} ({header[freq.size + 2] or 'unnamed'}) has no line in the table"
        raise ValueError(f"{path!r} with {table!r}: {n_modes} mode shapes but {freq.size} frequencies ({extra}): "
                         "give one table line per shape column, in their order")
    return MeasuredModes(rows[:, :2], rows[:, 2:], freq, zeta, source=f"{path!r} with {table!r}")


def write_csv_modes(measured: MeasuredModes, shapes_path: str | os.PathLike,
                    frequencies_path: str | os.PathLike) -> None:
    """Write ``measured`` in the CSV layout :func:`read_csv_modes` reads (full double precision)."""
    names = ",".join(f"w_{k + 1}" for k in range(measured.n_modes))
    np.savetxt(shapes_path, np.column_stack([measured.points, measured.shapes]), delimiter=",",
               header=f"x,y,{names}", comments="", fmt="%.17g")
    np.savetxt(frequencies_path, np.column_stack([measured.frequencies_hz, measured.damping_ratios]),
               delimiter=",", header="frequency_hz,damping_ratio", comments="", fmt="%.17g")


def _pyuff():
    try:
        import pyuff
    except ImportError:
        raise ValueError("reading UFF files needs the pyuff package: pip install pyuff") from None
    return pyuff


#: The line pyuff splits a universal file at: "    -1", then the end of the line or blanks to column 80.
_UFF_TAG = b"    -1"
#: Dataset 55, record 8 (13-column fields): the numbers pyuff needs, by analysis type.
_RECORD_8 = {2: ("frequency [Hz]", "modal mass", "viscous damping ratio", "hysteretic damping ratio"),
             3: ("eigenvalue's real part", "eigenvalue's imaginary part", "modal A's real part",
                 "modal A's imaginary part")}


def _uff_blocks(data: bytes, path: str) -> list[tuple[int, int, int, int]]:
    """The datasets of a universal file's bytes as pyuff splits them: (type, line of the opening ``-1``
    (from 1), start, end byte offsets with the opening tag, without the closing one) per dataset.

    pyuff pairs the ``-1`` lines in order and drops an unpaired last one with what follows it: a file
    cut inside a dataset would be read without that dataset, silently, so an unpaired tag is refused
    naming the dataset it opens."""
    tags, at = [], data.find(_UFF_TAG)
    while at != -1:
        after = at + len(_UFF_TAG)
        if after == len(data) or data[after] in (10, 13) or (
                at + 80 < len(data) and data[after:at + 80] == b" " * (80 - len(_UFF_TAG))):
            tags.append(at)
        at = data.find(_UFF_TAG, at + 1)
    lines, counted, previous = [], 1, 0
    for at in tags:
        counted += data.count(b"\n", previous, at)
        lines.append(counted)
        previous = at

    def kind(at: int) -> int:
        second = data[at:at + 200].splitlines()[1:2]
        try:
            return int(second[0][:6])
        except (IndexError, ValueError):
            return 0

    if len(tags) % 2:
        opened, line = tags[-1], lines[-1]
        n_lines = data.count(b"\n") + (0 if data.endswith(b"\n") else 1)
        if not data[opened + len(_UFF_TAG):].strip():
            raise ValueError(f"the UFF file {path!r} ends at line {n_lines} with the opening '-1' line of a dataset "
                             f"(line {line}) and nothing after it: truncated?")
        opened_kind = kind(opened)
        mode = sum(kind(tags[i]) == 55 for i in range(0, len(tags) - 1, 2)) + 1
        raise ValueError(f"the UFF file {path!r}: dataset {opened_kind} at line {line}"
                         f"{f' (mode {mode})' if opened_kind == 55 else ''} is truncated: the file ends at line "
                         f"{n_lines} inside it (no closing '-1' line)")
    return [(kind(tags[i]), lines[i], tags[i], tags[i + 1]) for i in range(0, len(tags), 2)]


def _check_uff_block(text: str, kind: int, line: int, path: str, mode: int) -> None:
    """Refuse a dataset 15, 2411 or 55 (``text``: from its opening ``-1`` line, decoded) whose records do
    not hold what pyuff reads from them (it would read shifted values, or fail naming no line); ``mode``:
    the dataset 55's number among them. Messages name the line, never repeat its text."""
    where = f"the UFF file {path!r}: dataset {kind} at line {line}" + (f" (mode {mode})" if kind == 55 else "")
    records = text.splitlines()
    if kind == 15:  # one line per node: label, 3 integers, x, y, z
        for i, record in enumerate(records[2:], 2):
            fields = record.split()
            if fields and (len(fields) != 7 or not all(map(_is_float, fields)) or not _is_int(fields[0])):
                raise ValueError(f"{where}: line {line + i} is not a node record (node label, 3 integers, x, y, z: "
                                 f"7 numbers; it has {len(fields)} field{'' if len(fields) == 1 else 's'})")
        return
    if kind == 2411:  # two lines per node: label and 3 integers, then x, y, z
        first = True  # the next non-blank line is a node's record 1
        for i, record in enumerate(records[2:], 2):
            fields = record.replace("D", "E").replace("d", "E").split()
            if not fields:
                continue
            if first and (len(fields) != 4 or not all(map(_is_int, fields))):
                raise ValueError(f"{where}: line {line + i} is not a node record 1 (node label and 3 integers)")
            if not first and (len(fields) != 3 or not all(map(_is_float, fields))):
                raise ValueError(f"{where}: line {line + i} is not a node record 2 (x, y, z: 3 numbers)")
            first = not first
        if not first:
            raise ValueError(f"{where}: ends with a node label without its coordinates line (2 lines per node)")
        return
    if len(records) < 10:
        raise ValueError(f"{where}: its header ends at line {line + len(records) - 1}; it needs 9 lines (the type, 5 "
                         "ID lines, records 6 to 8) before the node data")
    fields6 = [records[7][i:i + 10].strip() for i in range(0, 60, 10)]
    if not all(map(_is_int, fields6)):
        raise ValueError(f"{where}: line {line + 7} (record 6) must hold 6 integers in 10-column fields (model type, "
                         "analysis type, data characteristic, specific data type, data type, values per node)")
    analysis, data_type, per_node = int(fields6[1]), int(fields6[4]), int(fields6[5])
    if analysis not in _RECORD_8:
        raise ValueError(f"{where}: analysis type {analysis} (line {line + 7}); expected 2 (normal mode) or 3 "
                         "(complex eigenvalue)")
    if data_type not in (2, 5) or per_node not in (3, 6) or (data_type, per_node) == (5, 6):
        raise ValueError(f"{where}: data type {data_type} with {per_node} values per node (line {line + 7}); expected "
                         "3 real (2) or complex (5) values, or 6 real ones, per node")
    if not all(_is_int(records[8][i:i + 10].strip()) for i in (20, 30)):
        raise ValueError(f"{where}: line {line + 8} (record 7) has no load case and mode number (fields 3 and 4)")
    for field, name in enumerate(_RECORD_8[analysis]):
        value = records[9][13 * field:13 * field + 13].strip()
        if not _is_float(value):
            raise ValueError(f"{where}: line {line + 9} (record 8): the {name} is "
                             f"{'missing' if not value else 'not a number'} (field {field + 1}, 13 columns)")
    n_values = per_node * (2 if data_type == 5 else 1)
    body = text.splitlines(True)[10:]  # pyuff's reading: node number, then its values, in 13-column fields
    if not body:
        raise ValueError(f"{where}: no node data after its header (line {line + 9})")
    seen: set[int] = set()
    for i in range(0, len(body), 2):
        number = line + 10 + i
        if not _is_int(body[i].strip()):
            raise ValueError(f"{where}: line {number} is not a node number (the values of one node are one line; "
                             "a line is missing or extra)")
        node = int(body[i])
        if node in seen:
            raise ValueError(f"{where}: node {node} has values twice (line {number})")
        seen.add(node)
        if i + 1 == len(body):
            raise ValueError(f"{where}: node {node} (line {number}) has no values: the dataset ends there")
        values = body[i + 1]
        fields = [values[j:j + 13] for j in range(0, 13 * (len(values) // 13), 13)]
        if len(fields) != n_values or not all(map(_is_float, fields)) or len(values.split()) != n_values:
            raise ValueError(f"{where}: line {number + 1}: the values of node {node} are not {n_values} numbers in "
                             f"13-column fields ({len(values.split())} field{'' if len(values.split()) == 1 else 's'})")


def _is_int(text: str) -> bool:
    try:
        int(text)
        return True
    except ValueError:
        return False


def _uff_sets(path: str) -> list[dict]:
    """pyuff's datasets of a universal file, each with the line of its opening ``-1`` as ``"_line"``, after
    the structure checks of :func:`_uff_blocks` and :func:`_check_uff_block`."""
    if os.path.isdir(path):
        raise ValueError(f"cannot read the UFF file {path!r}: it is a folder")
    if not os.path.isfile(path):
        raise ValueError(f"cannot read the UFF file {path!r}: file not found")
    pyuff = _pyuff()
    try:
        with open(path, "rb") as f:
            data = f.read()
    except MemoryError:
        raise ValueError(f"cannot read the UFF file {path!r}: it is larger than the memory") from None
    except OSError as exc:
        raise ValueError(f"cannot read the UFF file {path!r}: {exc.strerror or exc}") from None
    blocks = _uff_blocks(data, path)
    modes = 0
    for kind, line, start, end in blocks:
        if kind in (15, 2411, 55):
            modes += kind == 55
            _check_uff_block(data[start:end].decode("utf-8", errors="replace"), kind, line, path, modes)
    del data
    uff = pyuff.UFF(path)
    try:
        sets = uff.read_sets()
    except MemoryError:
        raise ValueError(f"cannot read the UFF file {path!r}: it is larger than the memory") from None
    except Exception as exc:  # pyuff raises many types on a malformed file
        for i, (kind, line, _, _) in enumerate(blocks):  # name the first dataset it cannot read
            try:
                uff.read_sets(i)
            except Exception:
                raise ValueError(f"cannot read the UFF file {path!r}: dataset {kind} at line {line} is not readable "
                                 f"({type(exc).__name__})") from None
        raise ValueError(f"cannot read the UFF file {path!r}: not a readable universal file "
                         f"({type(exc).__name__})") from None
    sets = [sets] if isinstance(sets, dict) else list(sets)
    if len(sets) == len(blocks):
        for s, (_, line, _, _) in zip(sets, blocks):
            s["_line"] = line
    return sets


def _at(s: dict) -> str:
    """" at line N" of a dataset from :func:`_uff_sets` (empty if unknown)."""
    return f" at line {s['_line']}" if "_line" in s else ""


def _uff_length_unit(sets: list[dict], path: str) -> float:
    """The file's length unit in metres from its units dataset 164 (1 without one: SI assumed).

    Dataset 164 stores the factor that converts SI to the file's units (1000 for millimetres), so
    a length in the file divided by it is in metres."""
    factors = {float(s["length"]) for s in sets if s.get("type") == 164 and "length" in s}
    if not factors:
        return 1.0
    if len(factors) > 1:
        raise ValueError(f"the UFF file {path!r} has {len(factors)} units datasets (164) with different length "
                         f"factors {sorted(factors)}; expected one")
    factor = factors.pop()
    if not np.isfinite(factor) or factor <= 0.0:
        raise ValueError(f"the UFF file {path!r}: units dataset 164 has length factor {factor!r}; expected a "
                         "positive number (1 for metres, 1000 for millimetres)")
    return 1.0 / factor


def _uff_nodes(sets: list[dict], path: str) -> dict[int, tuple[float, float]]:
    unit = _uff_length_unit(sets, path)
    nodes: dict[int, tuple[float, float]] = {}
    for s in sets:
        if s.get("type") in (15, 2411):
            for n, x, y in zip(np.asarray(s["node_nums"]).astype(int), np.asarray(s["x"], float),
                               np.asarray(s["y"], float)):
                nodes[int(n)] = (float(x) * unit, float(y) * unit)
    if not nodes:
        raise ValueError(f"the UFF file {path!r} has no node coordinates (dataset 15 or 2411)")
    return nodes


def _coordinates(nodes: dict, numbers: np.ndarray, path: str) -> np.ndarray:
    missing = [int(n) for n in numbers if int(n) not in nodes]
    if missing:
        raise ValueError(f"the UFF file {path!r}: node {missing[0]} has data but no coordinates in dataset 15 or "
                         f"2411 ({len(missing)} such nodes)")
    return np.array([nodes[int(n)] for n in numbers], float).reshape(-1, 2)


def _real_shape(values: np.ndarray) -> np.ndarray:
    """The real vector closest to a complex mode shape up to a phase: Re(v e^{-iθ}), θ = ½ arg Σ v²."""
    if not np.iscomplexobj(values):
        return values.astype(float)
    theta = 0.5 * np.angle(np.sum(values**2))
    return np.real(values * np.exp(-1j * theta))


def _modes_from_55(sets: list[dict], nodes: dict, path: str) -> MeasuredModes:
    numbers, shapes, freq, zeta = None, [], [], []
    for s in sets:
        where = f"the UFF file {path!r}: dataset 55{_at(s)} (mode {len(shapes) + 1})"
        analysis = s.get("analysis_type")
        if analysis not in (2, 3):
            raise ValueError(f"{where} has analysis type {analysis}; expected 2 (normal mode) or 3 (complex "
                             "eigenvalue)")
        values = np.asarray(s["r1"] if s.get("data_ch") == 1 else s["r3"])  # scalar, or the z component
        order = np.argsort(np.asarray(s["node_nums"]).astype(int))
        these = np.asarray(s["node_nums"]).astype(int)[order]
        if values.shape != these.shape:
            raise ValueError(f"{where}: {values.size} values for {these.size} nodes")
        if numbers is None:
            numbers, first = these, _at(s)
        elif not np.array_equal(numbers, these):
            raise ValueError(f"{where} has values at {these.size} nodes, mode 1 (dataset 55{first}) at "
                             f"{numbers.size}{'' if these.size != numbers.size else ' other ones'}; every mode needs "
                             "the same nodes")
        shapes.append(_real_shape(values[order]))
        if analysis == 2:
            freq.append(float(s["freq"]))
            zeta.append(float(s["modal_damp_vis"]))
        else:
            lam = complex(s["eig"])
            freq.append(abs(lam) / (2.0 * np.pi))
            zeta.append(-lam.real / abs(lam) if lam != 0 else np.nan)
        if not (np.isfinite(freq[-1]) and freq[-1] > 0):
            raise ValueError(f"{where}: frequency {freq[-1]:g} Hz; natural frequencies must be > 0")
        if not 0 <= zeta[-1] < 1:
            raise ValueError(f"{where}: damping ratio {zeta[-1]:g}; expected a ratio in [0, 1) (0.05 is 5 %)")
    return MeasuredModes(_coordinates(nodes, numbers, path), np.column_stack(shapes), freq, zeta, source=repr(path))


#: Ordinate specific data types of dataset 58 -> the power p of iω dividing it to a displacement FRF.
_ORDINATE_POWER = {0: 0, 1: 0, 8: 0, 11: 1, 12: 2}


def modal_constants(frequency_hz: np.ndarray, frf: np.ndarray, frequencies_hz: np.ndarray,
                    damping_ratios: np.ndarray) -> np.ndarray:
    """Real modal constants r (n_points, n_modes) of receptance FRFs ``frf`` (n_freq, n_points) sampled at
    ``frequency_hz`` (n_freq,) [Hz], for given poles (natural frequencies [Hz], damping ratios):
    least squares of H(ω) = Σ_k r_k / (ω_k² - ω² + 2 i ζ_k ω_k ω) + R_u - R_l / ω² (LSFD), real and
    imaginary parts together. Samples at ω = 0 are left out."""
    w = 2.0 * np.pi * np.asarray(frequency_hz, float)
    keep = w > 0
    w, H = w[keep], np.asarray(frf)[keep]
    wk, zk = 2.0 * np.pi * np.asarray(frequencies_hz, float), np.asarray(damping_ratios, float)
    columns = 1.0 / (wk[None, :] ** 2 - w[:, None] ** 2 + 2j * zk[None, :] * wk[None, :] * w[:, None])
    A = np.column_stack([columns, np.ones_like(w), -1.0 / w**2])  # (n_freq, n_modes + 2)
    A_real = np.concatenate([A.real, A.imag])
    H_real = np.concatenate([H.real, H.imag])
    coefficients = np.linalg.lstsq(A_real, H_real, rcond=None)[0]
    return coefficients[: wk.size].T


def _modes_from_58(sets: list[dict], nodes: dict, path: str, frequencies) -> MeasuredModes:
    if frequencies is None:
        raise ValueError(f"the UFF file {path!r} holds frequency response functions (dataset 58), not mode shapes: "
                         "give the natural frequencies and damping ratios (--frequencies FILE, a CSV with "
                         "frequency_hz,damping_ratio per mode)")
    freq, zeta = read_frequency_table(frequencies)
    z_sets = [s for s in sets if s.get("func_type") == 4 and abs(int(s.get("rsp_dir", 0))) == 3]
    if not z_sets:
        raise ValueError(f"the UFF file {path!r} has no frequency response function (dataset 58, function type 4) "
                         "in the z direction (response direction 3)")
    refs = {(int(s.get("ref_node", 0)), int(s.get("ref_dir", 0))) for s in z_sets}
    if len(refs) > 1:
        raise ValueError(f"the UFF file {path!r}: FRFs of {len(refs)} references {sorted(refs)[:3]}; expected one")
    x = np.asarray(z_sets[0]["x"], float)
    numbers, columns = [], []
    for s in z_sets:
        node = int(s["rsp_node"])
        if node in numbers:
            raise ValueError(f"the UFF file {path!r}: node {node} has two FRFs in z")
        xs = np.asarray(s["x"], float)
        declared = s.get("num_pts")
        if declared is not None and np.size(s["data"]) != int(declared):  # pyuff takes the count it finds
            raise ValueError(f"the UFF file {path!r}: dataset 58{_at(s)} (the FRF of node {node}) has "
                             f"{np.size(s['data'])} values; its record 7 declares {int(declared)}")
        if np.shape(s["data"]) != xs.shape:
            raise ValueError(f"the UFF file {path!r}: dataset 58{_at(s)} (the FRF of node {node}) has "
                             f"{np.size(s['data'])} values at {xs.size} frequencies")
        if xs.shape != x.shape or not np.allclose(xs, x, rtol=1e-6, atol=0.0):
            raise ValueError(f"the UFF file {path!r}: the FRF of node {node} (dataset 58{_at(s)}) has other "
                             "frequencies than the first")
        kind = int(s.get("ordinate_spec_data_type", 0))
        if kind not in _ORDINATE_POWER:
            raise ValueError(f"the UFF file {path!r}: FRF of node {node} has ordinate type {kind}; expected "
                             "displacement (8), velocity (11) or acceleration (12)")
        with np.errstate(divide="ignore", invalid="ignore"):
            h = np.asarray(s["data"], complex) / (2j * np.pi * x) ** _ORDINATE_POWER[kind]
        numbers.append(node)
        columns.append(np.sign(s["rsp_dir"]) * h)
    lo, hi = x[x > 0].min(initial=np.inf), x.max()
    outside = [f for f in freq if not lo <= f <= hi]
    if outside:
        raise ValueError(f"the UFF file {path!r}: natural frequency {outside[0]:g} Hz lies outside the FRFs' band "
                         f"[{lo:g}, {hi:g}] Hz")
    points = _coordinates(nodes, np.array(numbers), path)
    if np.isfinite(freq).all() and np.isfinite(zeta).all():
        shapes = modal_constants(x, np.column_stack(columns), freq, zeta)
    else:
        shapes = np.full((len(numbers), len(freq)), np.nan)  # MeasuredModes names the bad value
    return MeasuredModes(points, shapes, freq, zeta, source=repr(path))


def read_uff_modes(path: str | os.PathLike, frequencies: str | os.PathLike | None = None) -> MeasuredModes:
    """Measured modes from a universal file (module docstring: datasets 15/2411 with 55 or 58)."""
    path = os.fspath(path)
    sets = _uff_sets(path)
    nodes = _uff_nodes(sets, path)
    modes = [s for s in sets if s.get("type") == 55]
    frfs = [s for s in sets if s.get("type") == 58]
    if modes and frequencies is not None:
        raise ValueError(f"the UFF file {path!r} has mode shapes with their frequencies and damping (dataset 55); "
                         "give no frequency table")
    if not modes and not frfs:
        raise ValueError(f"the UFF file {path!r} has neither mode shapes (dataset 55) nor frequency response "
                         "functions (dataset 58)")
    try:
        return _modes_from_55(modes, nodes, path) if modes else _modes_from_58(frfs, nodes, path, frequencies)
    except (KeyError, TypeError, IndexError) as exc:  # a set without the fields its type needs
        kind = 55 if modes else 58
        raise ValueError(f"the UFF file {path!r}: a dataset {kind} is incomplete ({type(exc).__name__})") from None


def read_measured_modes(path: str | os.PathLike, frequencies: str | os.PathLike | None = None) -> MeasuredModes:
    """Measured modes from ``path``: ``.uff``/``.unv`` (:func:`read_uff_modes`) or ``.csv``
    (:func:`read_csv_modes`, which needs the ``frequencies`` table)."""
    path = os.fspath(path)
    suffix = os.path.splitext(path)[1].lower()
    if suffix in UFF_SUFFIXES:
        return read_uff_modes(path, frequencies)
    if suffix == ".csv":
        if frequencies is None:
            raise ValueError(f"the mode shapes {path!r} (CSV) need a frequency table: --frequencies FILE, a CSV "
                             "with frequency_hz,damping_ratio per mode")
        return read_csv_modes(path, frequencies)
    raise ValueError(f"measured modes {path!r}: unknown suffix {suffix!r}, expected .csv, .uff or .unv")


# ----------------------------------------------------------------------------------------------- fit

@dataclass(frozen=True, eq=False)
class MeasuredFit:
    """The measured modes fitted into the plate's FE space (module docstring).

    Attributes
    ----------
    model : the modal model (measured frequencies and damping ratios, fitted mass-normalised shapes).
    residual : (n_modes,) relative RMS fit residual ||N w - d|| / ||d|| [-].
    regularisation : (n_modes,) λ = α n / tr(G) chosen by generalised cross-validation [-].
    effective_dofs : (n_modes,) tr H, the parameters the fit used [-].
    mass_gram : (n_modes, n_modes) Φᵀ M Φ of the fitted modes (unit diagonal).
    rayleigh_frequencies_hz : (n_modes,) sqrt(φ_kᵀ K φ_k) / 2π with the stored material [Hz].
    stiffness_factor : the factor on the stored material's K whose Rayleigh quotients best match the measured
        ω² (least squares; 1 with ``modulus="equivalent"``) [-].
    equivalent_modulus : that factor times an isotropic plate's Young's modulus [Pa] (None otherwise).
    """

    model: ModalModel
    residual: np.ndarray
    regularisation: np.ndarray
    effective_dofs: np.ndarray
    mass_gram: np.ndarray
    rayleigh_frequencies_hz: np.ndarray
    stiffness_factor: float
    equivalent_modulus: float | None

    @property
    def max_off_diagonal(self) -> float:
        """Largest |(Φᵀ M Φ)_jk|, j ≠ k [-] (0 for exactly mass-orthogonal modes)."""
        n = self.mass_gram.shape[0]
        return float(np.abs(self.mass_gram - np.diag(np.diag(self.mass_gram))).max()) if n > 1 else 0.0

    def summary(self) -> dict:
        """JSON-friendly report (SI units)."""
        return {"fit_residual": self.residual.tolist(), "regularisation": self.regularisation.tolist(),
                "effective_dofs": self.effective_dofs.tolist(),
                "mass_orthogonality": self.mass_gram.tolist(),
                "mass_orthogonality_max_off_diagonal": self.max_off_diagonal,
                "rayleigh_frequencies_hz": self.rayleigh_frequencies_hz.tolist(),
                "stiffness_factor": self.stiffness_factor, "equivalent_modulus_pa": self.equivalent_modulus}


def _gcv_fit(G: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per column of d (n, n_modes): (G + α I)⁻¹ d with α by modified GCV (module docstring); returns the
    coefficients (n, n_modes), λ, tr H (n_modes,) and the fitted values H d (n, n_modes)."""
    s, U = np.linalg.eigh(G)
    s = np.clip(s, 0.0, None)
    n = G.shape[0]
    scale = s.sum() / n
    alphas = REGULARISATION_GRID * scale  # (n_grid,)
    c = U.T @ d  # (n, n_modes)
    damp = alphas[:, None] / (s[None, :] + alphas[:, None])  # (n_grid, n): eigenvalues of I - H
    residual2 = np.einsum("gi,im->gm", damp**2, c**2)  # (n_grid, n_modes)
    room = n - GCV_GAMMA * (n - damp.sum(axis=1))  # n - γ tr H, (n_grid,)
    gcv = np.where(room[:, None] > 0, n * residual2 / np.where(room > 0, room, 1.0)[:, None] ** 2, np.inf)
    best = np.argmin(gcv, axis=0)  # (n_modes,)
    alpha = alphas[best]
    coefficients = U @ (c / (s[:, None] + alpha[None, :]))
    fitted = U @ (c * (s[:, None] / (s[:, None] + alpha[None, :])))
    trace_h = (s[:, None] / (s[:, None] + alpha[None, :])).sum(axis=0)
    return coefficients, REGULARISATION_GRID[best], trace_h, fitted


def fit_measured_modes(mesh: PlanarMesh, material: PlateMaterial, measured: MeasuredModes,
                       element: ElementName = "argyris", modulus: Literal["given", "equivalent"] = "given",
                       veins=()) -> MeasuredFit:
    """Fit ``measured`` into the clamped plate's FE space on ``mesh`` and build its modal model.

    Parameters
    ----------
    mesh : the wing's checked planar mesh [m] with its clamped leading edge (:func:`modal.read_mesh`).
    material : the plate's mass model (density, thickness [SI], fields allowed); its stiffness sets the
        regulariser only (a :class:`PlateMaterial`, or an orthotropic plate with ``modulus="given"``).
    measured : the measured modes (points must lie on the mesh).
    element : the FE space, ``"argyris"`` (default) or ``"morley"``.
    modulus : store the material's Young's modulus (``"given"``) or the equivalent modulus (isotropic).
    veins : :class:`~modal.veins.Vein` beams along mesh edges (Argyris only): their mass is in the mass
        model, their stiffness in the regulariser (as in :func:`modal.plate_modes`).

    Returns a :class:`MeasuredFit`; modes are sorted by frequency. Fitted shapes whose mass correlation
    Φᵀ M Φ has an eigenvalue below :data:`DEPENDENCE_BOUND` (nearly linearly dependent, module docstring)
    are refused with a ValueError naming the modes (their numbers in ``measured``).
    """
    if not isinstance(mesh, PlanarMesh):
        raise TypeError(f"mesh must be a PlanarMesh (see modal.read_mesh), got {type(mesh).__name__}")
    if not isinstance(material, _MATERIALS):
        raise TypeError(f"material must be a plate material ({', '.join(m.__name__ for m in _MATERIALS)}), got "
                        f"{type(material).__name__}")
    if not isinstance(measured, MeasuredModes):
        raise TypeError(f"measured must be MeasuredModes, got {type(measured).__name__}")
    if element not in ("argyris", "morley"):
        raise ValueError(f"element must be 'argyris' or 'morley', got {element!r}")
    if modulus not in ("given", "equivalent"):
        raise ValueError(f"modulus must be 'given' or 'equivalent', got {modulus!r}")
    if modulus == "equivalent" and not isinstance(material, PlateMaterial):
        raise ValueError(f"modulus='equivalent' needs an isotropic PlateMaterial, got {type(material).__name__}")
    check_fields(mesh, material)
    if veins:
        from .veins import check_veins

        veins = check_veins(veins, mesh.points, mesh.triangles)
        if element != "argyris":
            raise ValueError(f"veins need the C1 Argyris element (element='argyris'), got {element!r}")
    t0 = time.perf_counter()
    order = np.argsort(measured.frequencies_hz, kind="stable")
    d = measured.shapes[:, order]
    freq, zeta = measured.frequencies_hz[order], measured.damping_ratios[order]
    fe = plate_operators(mesh, material, element, tuple(veins))
    try:
        P = sample_matrices(fe.basis, fe.scaling, measured.points)[0]  # (n_points, n_dofs)
    except ValueError as exc:
        raise ValueError(f"{measured.source}: {exc}") from None
    T = fe.clamp
    N = (P @ T).toarray()  # (n_points, n_free)
    K_r = (T.T @ fe.ops.stiffness @ T).tocsc()
    lu = spd_factor(K_r)
    X = np.column_stack([lu.solve(row) for row in N])  # K⁻¹ Nᵀ (n_free, n_points); by column: SuperLU's
    # multi-column solve was 10 times slower here
    G = N @ X
    G = 0.5 * (G + G.T)
    coefficients, lam, trace_h, fitted = _gcv_fit(G, d)
    residual = np.linalg.norm(fitted - d, axis=0) / np.linalg.norm(d, axis=0)
    dofs = T @ (X @ coefficients)  # (n_dofs, n_modes)
    modal_mass = np.einsum("ik,ik->k", dofs, fe.ops.mass @ dofs)
    dofs = dofs / np.sqrt(modal_mass)
    mass_correlation = dofs.T @ (fe.ops.mass @ dofs)  # unit diagonal to round-off
    dependent = _dependence(mass_correlation, DEPENDENCE_BOUND, order + 1, freq, "after the fit into the FE space")
    if dependent:
        raise ValueError(f"{measured.source}: {dependent}; a measured set must be linearly independent")
    omega = 2.0 * np.pi * freq
    rayleigh = np.einsum("ik,ik->k", dofs, fe.ops.stiffness @ dofs)  # ω² of the fitted shapes with this K
    factor = float(np.sum(omega**2 * rayleigh) / np.sum(rayleigh**2))  # least squares of ω² = factor × rayleigh
    equivalent = material.youngs_modulus * factor if isinstance(material, PlateMaterial) else None
    if modulus == "equivalent":
        material = PlateMaterial(youngs_modulus=equivalent, poisson_ratio=material.poisson_ratio,
                                 density=material.density, thickness=material.thickness)
        fe = plate_operators(mesh, material, element, tuple(veins))
        rayleigh = np.einsum("ik,ik->k", dofs, fe.ops.stiffness @ dofs)
        factor = float(np.sum(omega**2 * rayleigh) / np.sum(rayleigh**2))  # 1 to round-off
    gram = dofs.T @ (fe.ops.mass @ dofs)
    rayleigh_hz = np.sqrt(rayleigh) / (2.0 * np.pi)
    info = {"source": "measured", "measurement": measured.source, "n_points": measured.n_points,
            "n_dofs": int(fe.basis.N), "n_free_dofs": int(T.shape[1]), "skfem_element": type(fe.basis.elem).__name__,
            "fit_residual": residual.tolist(), "regularisation": lam.tolist(),
            "mass_orthogonality_max_off_diagonal": float(np.abs(gram - np.diag(np.diag(gram))).max()),
            "seconds": time.perf_counter() - t0}
    model = model_from_dofs(fe, omega, dofs, info, damping_ratios=zeta.copy())
    log.info("%d measured modes at %d points fitted: residual %s", measured.n_modes, measured.n_points,
             np.array2string(residual, precision=3))
    return MeasuredFit(model, residual, lam, trace_h, model.dofs.T @ (fe.ops.mass @ model.dofs), rayleigh_hz,
                       factor, equivalent)


def import_measured_modes(mesh: PlanarMesh, material: PlateMaterial, path: str | os.PathLike,
                          frequencies: str | os.PathLike | None = None, element: ElementName = "argyris",
                          modulus: Literal["given", "equivalent"] = "given", veins=()) -> MeasuredFit:
    """:func:`read_measured_modes` then :func:`fit_measured_modes` (every check before the fit)."""
    return fit_measured_modes(mesh, material, read_measured_modes(path, frequencies), element, modulus, veins)
