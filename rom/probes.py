"""Probes on the wing and the surface bending strain of the Kirchhoff plate, over the last wingbeat.

A probe is a named point (x, y) [m] of the wing frame (for instance a campaniform sensillum). From a
flight's modal coordinates q(t) and the mass-normalised modes φ_k (:meth:`modal.ModalModel.evaluate`
with ``second=True``) :func:`probe_histories` gives at every probe

* W = Σ φ_k q_k [m], dW/dt = Σ φ_k q̇_k [m/s] and the slopes ∂W/∂x, ∂W/∂y [-];
* the curvatures κ = (W_xx, W_yy, W_xy) [1/m] and the Kirchhoff surface strain
  ε_αβ = -z κ_αβ at z = +h/2 (the upper surface, +z side) and z = -h/2 (lower), h the local
  thickness (:func:`local_thickness`; thickness fields of :mod:`modal.material` included). ε_xy is
  the tensor shear strain (the engineering shear strain γ_xy is 2 ε_xy);
* the principal surface strains ε_1 >= ε_2 = (ε_xx + ε_yy)/2 ± sqrt(((ε_xx - ε_yy)/2)² + ε_xy²) and
  the direction of ε_1, θ_1 = ½ atan2(2 ε_xy, ε_xx - ε_yy) from the x axis [rad], in (-π/2, π/2].

:func:`peak_strain_map` is the largest principal surface strain magnitude over the wing (the mesh
nodes, where the Argyris curvatures are single-valued) in the last wingbeat, for a PNG
(:func:`plot_strain_map`) and a VTU point field (:func:`write_strain_vtu`). :mod:`rom.outputs` holds the
command-line hooks (``--probe``, ``--probes``, ``--animate``). Axes: (n_t, n_p, surface, component) with surfaces (upper, lower). SI units.
Validation: ``tests/test_probes.py`` (Euler-Bernoulli root strain of a wide clamped plate in
cylindrical bending, finite differences, probes at nodes against the nodal history).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Probe", "ProbeHistory", "StrainMap", "check_probes", "local_thickness", "peak_strain_map", "plot_strain_map",
           "principal_strains", "probe_histories", "probes_from_points", "read_probes", "surface_strain",
           "write_probes_csv", "write_strain_vtu"]

SURFACES = ("upper", "lower")  #: z = +h/2, z = -h/2


@dataclass(frozen=True)
class Probe:
    """A named point of the wing frame [m]."""

    name: str
    x: float
    y: float


def probes_from_points(points, names=None) -> list[Probe]:
    """Probes from (n, 2) points [m]; default names ``p1``, ``p2``, ... Values are checked by
    :func:`check_probes`, not here (so a NaN gets its probe's name in the message)."""
    xy = np.asarray(points, dtype=float).reshape(-1, 2)
    names = [f"p{i + 1}" for i in range(len(xy))] if names is None else [str(n) for n in names]
    if len(names) != len(xy):
        raise ValueError(f"{len(names)} probe names for {len(xy)} points")
    return [Probe(n, float(x), float(y)) for n, (x, y) in zip(names, xy)]


def read_probes(path: str | os.PathLike) -> list[Probe]:
    """Probes from a CSV file of lines ``name,x,y`` [m]; an optional header line ``name,x,y``, blank
    lines and lines starting with ``#`` are skipped. Raises ValueError naming the file, the line and
    the probe for a malformed line."""
    path = os.fspath(path)
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ValueError(f"probes file {path!r}: {exc.strerror or exc}") from None
    probes = []
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        cells = [c.strip() for c in row]
        if not cells or not any(cells) or cells[0].startswith("#"):
            continue
        if [c.lower() for c in cells] == ["name", "x", "y"]:
            continue
        name = cells[0] or f"line {lineno}"
        if len(cells) != 3:
            raise ValueError(f"probes file {path!r}, line {lineno}: probe {name!r}: expected 'name,x,y' "
                             f"(3 fields), got {len(cells)}: {','.join(cells)!r}")
        try:
            x, y = float(cells[1]), float(cells[2])
        except ValueError:
            raise ValueError(f"probes file {path!r}, line {lineno}: probe {name!r}: x, y must be numbers [m], "
                             f"got {cells[1]!r}, {cells[2]!r}") from None
        probes.append(Probe(name, x, y))
    if not probes:
        raise ValueError(f"probes file {path!r} has no probes (expected lines 'name,x,y' [m])")
    return probes


def _containing_triangles(mesh, xy: np.ndarray, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Triangle index (n,) and barycentric coordinates (n, 3) of each point; index -1 outside the
    mesh (by more than ``tol`` of the wing size)."""
    p, t = mesh.points, mesh.triangles
    a, b, c = (p[t[:, v]] for v in range(3))  # each (n_tri, 2)
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    r = xy[:, None, :]  # (n, 1, 2)
    l1 = ((r[..., 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (r[..., 1] - a[:, 1]) * (c[:, 0] - a[:, 0])) / det
    l2 = ((b[:, 0] - a[:, 0]) * (r[..., 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (r[..., 0] - a[:, 0])) / det
    lam = np.stack([1.0 - l1 - l2, l1, l2], axis=-1)  # (n, n_tri, 3)
    score = lam.min(axis=-1)
    best = np.argmax(score, axis=1)
    rows = np.arange(len(xy))
    inside = score[rows, best] >= -tol
    return np.where(inside, best, -1), lam[rows, best]


def check_probes(model, probes: list[Probe]) -> np.ndarray:
    """(n, 2) points [m] of ``probes``; ValueError naming the first bad probe (not finite, outside
    the wing, duplicate name)."""
    if not probes:
        raise ValueError("no probes given")
    seen = set()
    for pr in probes:
        if pr.name in seen:
            raise ValueError(f"probe {pr.name!r}: duplicate name")
        seen.add(pr.name)
        if not (math.isfinite(pr.x) and math.isfinite(pr.y)):
            raise ValueError(f"probe {pr.name!r}: x, y must be finite [m], got ({pr.x}, {pr.y})")
    xy = np.array([[pr.x, pr.y] for pr in probes])
    cells, _ = _containing_triangles(model.mesh, xy, tol=1e-9)
    if (cells < 0).any():
        pr = probes[int(np.flatnonzero(cells < 0)[0])]
        lo, hi = model.mesh.points.min(axis=0), model.mesh.points.max(axis=0)
        raise ValueError(f"probe {pr.name!r} at ({pr.x:.6g}, {pr.y:.6g}) m lies outside the wing (x in "
                         f"[{lo[0]:.6g}, {hi[0]:.6g}], y in [{lo[1]:.6g}, {hi[1]:.6g}] m, wing frame)")
    return xy


def local_thickness(model, points) -> np.ndarray:
    """Plate thickness h [m] at ``points`` (n, 2) [m]: the material's value, a nodal field
    interpolated linearly in the containing triangle, or an element field's value there."""
    from flapwing.modal.material import NodalField

    h = model.material.thickness
    xy = np.asarray(points, dtype=float).reshape(-1, 2)
    if isinstance(h, float):
        return np.full(len(xy), h)
    cells, lam = _containing_triangles(model.mesh, xy, tol=1e-6)
    if (cells < 0).any():
        raise ValueError(f"point {xy[np.flatnonzero(cells < 0)[0]].tolist()} m lies outside the wing")
    if isinstance(h, NodalField):
        return (h.values[model.mesh.triangles[cells]] * lam).sum(axis=1)
    return h.values[cells].copy()


def nodal_thickness(model) -> np.ndarray:
    """(n_nodes,) thickness [m] at the mesh nodes; for an element field, the thickest adjacent
    triangle (the conservative value for a peak strain)."""
    from flapwing.modal.material import NodalField

    h = model.material.thickness
    if isinstance(h, float):
        return np.full(model.mesh.n_nodes, h)
    if isinstance(h, NodalField):
        return h.values.copy()
    out = np.zeros(model.mesh.n_nodes)
    np.maximum.at(out, model.mesh.triangles.reshape(-1), np.repeat(h.values, 3))
    return out


def surface_strain(curvature: np.ndarray, thickness: np.ndarray) -> np.ndarray:
    """Kirchhoff surface strain ε = -z κ at z = (+h/2, -h/2).

    curvature (..., n_p, 3) (W_xx, W_yy, W_xy) [1/m]; thickness (n_p,) [m].
    Returns (..., n_p, 2, 3): surfaces (upper, lower), components (ε_xx, ε_yy, ε_xy) [-].
    """
    z = 0.5 * np.asarray(thickness)[:, None] * np.array([1.0, -1.0])  # (n_p, 2) [m]
    return -z[..., None] * curvature[..., None, :]


def principal_strains(strain: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ε_1 >= ε_2 and the direction θ_1 of ε_1 from the x axis [rad] of in-plane strains (..., 3)
    (ε_xx, ε_yy, ε_xy tensor components); each result has the shape (...)."""
    exx, eyy, exy = strain[..., 0], strain[..., 1], strain[..., 2]
    mean, half = 0.5 * (exx + eyy), 0.5 * (exx - eyy)
    radius = np.hypot(half, exy)
    return mean + radius, mean - radius, 0.5 * np.arctan2(2.0 * exy, exx - eyy)


@dataclass(frozen=True, eq=False)
class ProbeHistory:
    """Histories at the probes over the last wingbeat (SI units).

    names (n_p,); points (n_p, 2) [m]; thickness (n_p,) [m]; time (n_t,) [s]; period [s];
    w, dw_dt, slope_x, slope_y (n_t, n_p) [m], [m/s], [-], [-]; curvature (n_t, n_p, 3)
    (W_xx, W_yy, W_xy) [1/m]; strain (n_t, n_p, 2, 3) surfaces (upper z = +h/2, lower z = -h/2) x
    (ε_xx, ε_yy, ε_xy); principal (n_t, n_p, 2, 2) (ε_1, ε_2) per surface; angle (n_t, n_p, 2)
    direction of ε_1 from the x axis [rad].
    """

    names: tuple
    points: np.ndarray
    thickness: np.ndarray
    time: np.ndarray
    period: float
    w: np.ndarray
    dw_dt: np.ndarray
    slope_x: np.ndarray
    slope_y: np.ndarray
    curvature: np.ndarray
    strain: np.ndarray
    principal: np.ndarray
    angle: np.ndarray


def probe_histories(model, result, probes: list[Probe]) -> ProbeHistory:
    """W, dW/dt, slopes, curvatures and surface strains at ``probes`` over ``result``'s last wingbeat.

    model : the :class:`modal.ModalModel` the result was flown with (its first q.shape[1] modes).
    result : :class:`rom.flight.FlightResult`.
    probes : list of :class:`Probe` (checked by :func:`check_probes`).
    """
    xy = check_probes(model, probes)
    nm = result.q.shape[1]
    s = model.evaluate(xy, second=True)
    q, dq = result.q, result.dq  # (n_t, n_modes)
    kappa = np.stack([q @ s.d2phi_dx2[:, :nm].T, q @ s.d2phi_dy2[:, :nm].T, q @ s.d2phi_dxdy[:, :nm].T], axis=-1)
    h = local_thickness(model, xy)
    strain = surface_strain(kappa, h)  # (n_t, n_p, 2, 3)
    e1, e2, theta = principal_strains(strain)
    return ProbeHistory(
        names=tuple(p.name for p in probes), points=xy, thickness=h, time=result.time.copy(),
        period=float(result.period), w=q @ s.phi[:, :nm].T, dw_dt=dq @ s.phi[:, :nm].T,
        slope_x=q @ s.dphi_dx[:, :nm].T, slope_y=q @ s.dphi_dy[:, :nm].T, curvature=kappa, strain=strain,
        principal=np.stack([e1, e2], axis=-1), angle=theta,
    )


#: Columns of probes.csv after probe, x, y, h, t, t_over_T (one row per probe and time sample).
CSV_COLUMNS = (["W", "dW_dt", "dW_dx", "dW_dy", "kappa_xx", "kappa_yy", "kappa_xy"]
               + [f"{c}_{s}" for s in SURFACES for c in ("eps_xx", "eps_yy", "eps_xy", "eps_1", "eps_2",
                                                           "theta_1_deg")])


def write_probes_csv(history: ProbeHistory, path: str | os.PathLike) -> str:
    """``probes.csv``: a header line, then one row per probe and time sample (probe-major), columns
    probe, x, y [m], h [m], t [s], t_over_T, then :data:`CSV_COLUMNS` (SI; θ_1 in degrees).
    ``pandas.read_csv(path)`` reads it; ``df[df.probe == "p1"]`` is one probe's history."""
    path = os.fspath(path)
    n_t, n_p = history.w.shape
    phase = (history.time - history.time[0]) / history.period
    per_surface = [np.concatenate([history.strain[:, :, s], history.principal[:, :, s],
                                   np.degrees(history.angle[:, :, s])[..., None]], axis=-1) for s in range(2)]
    values = np.concatenate([np.stack([history.w, history.dw_dt, history.slope_x, history.slope_y], axis=-1),
                             history.curvature, *per_surface], axis=-1)  # (n_t, n_p, n_columns)
    header = ["probe", "x", "y", "h", "t", "t_over_T", *CSV_COLUMNS]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for j, name in enumerate(history.names):
            x, y = history.points[j]
            for i in range(n_t):
                w.writerow([name, *(f"{v:.10e}" for v in (x, y, history.thickness[j], history.time[i], phase[i])),
                            *(f"{v:.10e}" for v in values[i, j])])
    return path


@dataclass(frozen=True, eq=False)
class StrainMap:
    """Peak principal surface strain magnitude over the last wingbeat at the mesh nodes.

    values (n_nodes,) max over time and both surfaces of max(|ε_1|, |ε_2|) [-]; time_index (n_nodes,)
    the sample where it occurs; peak, x, y [m], time [s]: the largest value over the wing, where and
    when; thickness (n_nodes,) [m] used.
    """

    values: np.ndarray
    time_index: np.ndarray
    peak: float
    x: float
    y: float
    time: float
    thickness: np.ndarray

    def summary(self) -> dict:
        return {"peak_surface_strain": self.peak, "peak_surface_strain_x_m": self.x,
                "peak_surface_strain_y_m": self.y, "peak_surface_strain_time_s": self.time}


def nodal_curvature(model, q: np.ndarray) -> np.ndarray:
    """(n_t, n_nodes, 3) curvatures (W_xx, W_yy, W_xy) [1/m] at the mesh nodes of modal coordinates
    ``q`` (n_t, n_modes) (the first q.shape[1] modes)."""
    nm = q.shape[1]
    s = model.evaluate(model.mesh.points, second=True)
    return np.stack([q @ s.d2phi_dx2[:, :nm].T, q @ s.d2phi_dy2[:, :nm].T, q @ s.d2phi_dxdy[:, :nm].T], axis=-1)


def peak_strain_map(model, result) -> StrainMap:
    """The largest principal surface strain magnitude at every node over ``result``'s last wingbeat.

    At a node both surfaces have the same principal magnitudes (ε = ∓ h/2 κ), so the value is
    h/2 max_t (|κ_mean| + sqrt(((κ_xx - κ_yy)/2)² + κ_xy²)).
    """
    kappa = nodal_curvature(model, result.q)
    h = nodal_thickness(model)
    mean, radius = 0.5 * (kappa[..., 0] + kappa[..., 1]), np.hypot(0.5 * (kappa[..., 0] - kappa[..., 1]), kappa[..., 2])
    mag = 0.5 * h * (np.abs(mean) + radius)  # (n_t, n_nodes)
    it = np.argmax(mag, axis=0)
    values = mag[it, np.arange(mag.shape[1])]
    node = int(np.argmax(values))
    x, y = model.mesh.points[node]
    return StrainMap(values, it, float(values[node]), float(x), float(y), float(result.time[it[node]]), h)


def plot_strain_map(model, strain_map: StrainMap, path: str | os.PathLike, label: str | None = None) -> str:
    """PNG of the peak principal surface strain over the wing [µstrain], the clamped edge in black."""
    from matplotlib.tri import Triangulation

    from .plots import _pyplot, _save

    plt = _pyplot()
    p = model.mesh.points * 1e3
    tri = Triangulation(p[:, 0], p[:, 1], model.mesh.triangles)
    extent = np.ptp(p, axis=0)
    width = 4.2
    fig, ax = plt.subplots(figsize=(width + 1.4, width * extent[1] / extent[0] + 1.0) if extent[0] > extent[1]
                           else (width * extent[0] / extent[1] * 1.6 + 2.0, width + 0.8), layout="constrained")
    cs = ax.tripcolor(tri, strain_map.values * 1e6, shading="gouraud", cmap="viridis")
    for a, b in model.mesh.leading_edge:
        ax.plot(p[[a, b], 0], p[[a, b], 1], "k-", lw=2.5)
    ax.plot(strain_map.x * 1e3, strain_map.y * 1e3, "r+", ms=10, mew=2)
    ax.set(aspect="equal", xlabel="x [mm]", ylabel="y [mm]")
    fig.colorbar(cs, ax=ax, label="peak principal surface strain [µε]", shrink=0.9)
    name = f" ({label})" if label else ""
    ax.set_title(f"Peak surface strain, last wingbeat{name}\nmax {strain_map.peak * 1e6:.4g} µε (red +)", fontsize=9)
    return _save(fig, path)


def write_strain_vtu(model, strain_map: StrainMap, path: str | os.PathLike) -> str:
    """VTU of the wing (z = 0) with point data ``peak_surface_strain`` [-] and ``thickness`` [m]."""
    import meshio

    path = os.fspath(path)
    points = np.column_stack([model.mesh.points, np.zeros(model.mesh.n_nodes)])
    mesh = meshio.Mesh(points, [("triangle", model.mesh.triangles)],
                       point_data={"peak_surface_strain": strain_map.values.copy(),
                                   "thickness": strain_map.thickness.copy()})
    meshio.write(path, mesh, file_format="vtu")
    return path
