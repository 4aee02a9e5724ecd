"""The flapping, deforming wing in 3D over the last wingbeat: a ParaView time series and a GIF.

Frame k of ``frames`` is at t_k = t_0 + k T / frames of the last wingbeat; the modal coordinates are
interpolated linearly (periodically) from the flight's samples (exact when ``frames`` equals the
steps per wingbeat), the rotation R(t_k) = Rx(α) Ry(β) Rz(γ) (wing -> inertial) comes from the
kinematics. The wing's nodes are at R(t) (x, y, W(x, y, t)) in the inertial frame, the origin O at
the wing root's leading edge.

**Load per element.** When the flight's model gives its load distribution (``FlightResult.point_loads``
at ``load_points``, with the planform ``load_cells`` they stand for: DBET's blade strips, the strip
UVLM's panels; :class:`rom.aero.LoadDistribution`), each triangle takes the load of the cell that
contains its centroid (a strip y_0 <= y <= y_1 and a chord fraction ξ_0 <= ξ <= ξ_1 of the local
chord there; the first such cell), spread evenly over the cell: force per area f = F_p / A_p with
A_p the area of the triangles assigned to cell p (not the cell's nominal c dy), so that Σ f A over
the triangles equals the resultant exactly, on any mesh. A cell that holds no triangle centroid
(points finer than the mesh) hands its load to the triangle whose centroid is nearest its point.
The point loads are interpolated in time as q is. Cell data of every step: ``force`` f (3,) [N m^-2]
in the inertial frame and ``pressure`` [Pa], the component of f along the wing's normal +z_wing
(the pressure below minus above); both zero without a load distribution (vacuum, the 3D UVLM).
The resultant force (inertial frame) is field data of every step.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .probes import nodal_curvature, nodal_thickness, principal_strains, surface_strain

__all__ = ["WingFrames", "element_load_matrix", "wing_frames", "write_animation", "write_collection", "write_gif",
           "write_time_series"]


@dataclass(frozen=True, eq=False)
class WingFrames:
    """The deformed wing at ``frames`` instants (SI units).

    time (n_f,) [s]; t_over_T (n_f,); points (n_f, n_nodes, 3) inertial frame [m]; w (n_f, n_nodes)
    [m]; eps1_upper, eps1_lower (n_f, n_nodes) largest principal strain at z = +h/2 and -h/2 [-];
    force_inertial (n_f, 3) aerodynamic resultant, inertial frame [N]; triangles (n_tri, 3);
    force_per_area (n_f, n_tri, 3) the load per element, inertial frame [N m^-2], and pressure
    (n_f, n_tri) [Pa] its wing-normal component (module docstring), None without a load distribution.
    """

    time: np.ndarray
    t_over_T: np.ndarray
    points: np.ndarray
    w: np.ndarray
    eps1_upper: np.ndarray
    eps1_lower: np.ndarray
    force_inertial: np.ndarray
    triangles: np.ndarray
    force_per_area: np.ndarray | None = None
    pressure: np.ndarray | None = None


def _periodic(phase: np.ndarray, s: np.ndarray, values: np.ndarray) -> np.ndarray:
    """values (n_t, ...) sampled at the ascending phases s (n_t,) of one period, linearly and
    periodically interpolated at ``phase`` (n_f,) -> (n_f, ...) (exact at the samples)."""
    n = s.size
    ends = np.append(s, s[0] + 1.0)
    p = np.mod(phase - s[0], 1.0) + s[0]
    j = np.clip(np.searchsorted(ends, p, side="right") - 1, 0, n - 1)
    weight = ((p - ends[j]) / (ends[j + 1] - ends[j])).reshape((-1,) + (1,) * (values.ndim - 1))
    return values[j] + weight * (values[(j + 1) % n] - values[j])


def element_load_matrix(model, points: np.ndarray, cells: np.ndarray):
    """S (n_tri, n_p), sparse: the force per area [N m^-2] of the triangles is S @ F for point loads F
    (n_p, ...) [N] (module docstring: the cell containing each centroid, spread over the area of its
    triangles; Σ_t A_t S[t, p] = 1 for every point p). points (n_p, 2) [m]; cells (n_p, 4)."""
    from scipy.sparse import csr_matrix

    mesh = model.mesh
    centroid = mesh.points[mesh.triangles].mean(axis=1)  # (n_tri, 2) [m]
    area = mesh.areas
    x_le, x_te = mesh.chord_sections(centroid[:, 1])
    xi = (centroid[:, 0] - x_le) / (x_te - x_le)  # (n_tri,) chord fraction [-]
    y0, y1, xi0, xi1 = (cells[:, k][None, :] for k in range(4))
    yc, xc = centroid[:, 1:2], xi[:, None]
    inside = (yc >= y0) & (yc <= y1) & (xc >= xi0) & (xc <= xi1)  # (n_tri, n_p)
    tri = np.flatnonzero(inside.any(axis=1))
    owner = np.argmax(inside[tri], axis=1)
    empty = np.setdiff1d(np.arange(points.shape[0]), owner)
    if empty.size:  # a cell without a centroid: its point's nearest triangle carries it
        near = np.argmin(((centroid[None, :, :] - points[empty, None, :]) ** 2).sum(axis=-1), axis=1)
        tri, owner = np.concatenate([tri, near]), np.concatenate([owner, empty])
    patch_area = np.bincount(owner, weights=area[tri], minlength=points.shape[0])
    return csr_matrix((1.0 / patch_area[owner], (tri, owner)), shape=(mesh.triangles.shape[0], points.shape[0]))


def wing_frames(model, result, kinematics, frames: int = 50) -> WingFrames:
    """The deformed, rotated wing at ``frames`` equally spaced instants of the last wingbeat."""
    if isinstance(frames, bool) or int(frames) != frames or frames < 1:
        raise ValueError(f"frames must be a positive integer, got {frames!r}")
    frames = int(frames)
    nm = result.q.shape[1]
    s = (result.time - result.time[0]) / result.period
    phase = np.arange(frames) / frames
    q = _periodic(phase, s, result.q)  # (n_f, n_modes)
    w = q @ model.nodal_shapes[:, :nm].T  # (n_f, n_nodes)
    local = np.concatenate([np.broadcast_to(model.mesh.points, w.shape + (2,)), w[..., None]], axis=-1)
    rot = kinematics.rotation(phase * result.period)  # (n_f, 3, 3), periodic kinematics
    points = np.einsum("fij,fnj->fni", rot, local)
    strain = surface_strain(nodal_curvature(model, q), nodal_thickness(model))  # (n_f, n_nodes, 2, 3)
    e1 = principal_strains(strain)[0]  # (n_f, n_nodes, 2)
    per_area = pressure = None
    if getattr(result, "point_loads", None) is not None:
        S = element_load_matrix(model, result.load_points, result.load_cells)
        loads = _periodic(phase, s, result.point_loads)  # (n_f, n_p, 3) [N], wing frame
        n_p = loads.shape[1]
        wing = (S @ loads.transpose(1, 0, 2).reshape(n_p, -1)).reshape(S.shape[0], frames, 3).transpose(1, 0, 2)
        pressure = wing[..., 2].copy()
        per_area = np.einsum("fij,fnj->fni", rot, wing)
    return WingFrames(time=result.time[0] + phase * result.period, t_over_T=phase, points=points, w=w,
                      eps1_upper=e1[..., 0], eps1_lower=e1[..., 1],
                      force_inertial=_periodic(phase, s, result.force_inertial),
                      triangles=np.asarray(model.mesh.triangles), force_per_area=per_area, pressure=pressure)


def write_time_series(model, result, kinematics, out_dir, frames: int = 50, stem: str = "wing",
                      wing: WingFrames | None = None) -> dict:
    """``<stem>.pvd`` (ParaView's time-series collection) and one ``<stem>_NNNN.vtu`` per frame: the
    wing in the inertial frame [m] with point data ``W`` [m], ``eps1_upper``, ``eps1_lower`` [-], cell
    data ``force`` [N m^-2] (inertial frame) and ``pressure`` [Pa] (the load per element, module
    docstring) and field data ``time`` [s], ``t_over_T``, ``force_inertial`` [N]. Returns {"pvd": path,
    "vtu": [paths]}."""
    import meshio

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    f = wing_frames(model, result, kinematics, frames) if wing is None else wing
    n_tri = f.triangles.shape[0]
    paths, entries = [], []
    for k in range(len(f.time)):
        name = f"{stem}_{k:04d}.vtu"
        per_area = np.zeros((n_tri, 3)) if f.force_per_area is None else f.force_per_area[k]
        pressure = np.zeros(n_tri) if f.pressure is None else f.pressure[k]
        mesh = meshio.Mesh(f.points[k], [("triangle", f.triangles)],
                           point_data={"W": f.w[k].copy(), "eps1_upper": f.eps1_upper[k].copy(),
                                       "eps1_lower": f.eps1_lower[k].copy()},
                           cell_data={"force": [per_area.copy()], "pressure": [pressure.copy()]},
                           field_data={"time": np.array([f.time[k]]), "t_over_T": np.array([f.t_over_T[k]]),
                                       "force_inertial": f.force_inertial[k].copy()})
        meshio.write(out / name, mesh, file_format="vtu")
        paths.append(str(out / name))
        entries.append((float(f.time[k]), name))
    pvd = write_collection(out / f"{stem}.pvd", entries)
    return {"pvd": pvd, "vtu": paths}


def write_collection(path, datasets) -> str:
    """ParaView's time-series collection ``path`` (.pvd) of ``datasets``, (time [s], file name
    relative to the .pvd's folder) pairs; written whole (a temporary file renamed into place), so
    write it after the files it lists. Returns the path."""
    path = Path(path)
    lines = [f'    <DataSet timestep="{t:.12g}" group="" part="0" file={quoteattr(name)}/>' for t, name in datasets]
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
                   "  <Collection>\n" + "\n".join(lines) + "\n  </Collection>\n</VTKFile>\n")
    os.replace(tmp, path)
    return str(path)


def write_gif(model, result, kinematics, path, frames: int = 50, fps: float = 20.0,
              wing: WingFrames | None = None, *, blit: bool = True) -> str:
    """Animated GIF (matplotlib, written by Pillow) of the flapping, deforming wing in the inertial
    frame, one frame per instant, coloured by W, with the time t/T as text and a bar.

    One figure for all frames: its static part (axes, panes, ticks, labels, scale) is drawn once and
    each frame restores it and draws the moving artists on top (``blit``; a full redraw per frame
    with ``blit=False``, the same picture, about 5 times slower: BENCHMARKS.md, "Animation")."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection
    from PIL import Image

    path = os.fspath(path)
    f = wing_frames(model, result, kinematics, frames) if wing is None else wing
    mm = f.points * 1e3
    tri = f.triangles
    lo, hi = mm.reshape(-1, 3).min(axis=0), mm.reshape(-1, 3).max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo).max() * 1.05
    wmax = max(float(np.abs(f.w).max()), 1e-30)
    colour = plt.get_cmap("RdBu_r")(0.5 + 0.5 * f.w[:, tri].mean(axis=2) / wmax)  # (n_f, n_tri, 4)
    fig = plt.figure(figsize=(4.8, 4.4), dpi=80)
    try:
        ax = fig.add_subplot(projection="3d")
        ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half),
               zlim=(centre[2] - half, centre[2] + half), xlabel="X [mm]", ylabel="Y [mm]", zlabel="Z [mm]")
        ax.set_box_aspect((1, 1, 1))
        ax.computed_zorder = False  # the wing over the panes and grid, the origin over the wing
        poly = Poly3DCollection(mm[0][tri], edgecolor="none", linewidth=0, zorder=3)
        ax.add_collection3d(poly)
        (origin,) = ax.plot([0], [0], [0], "k.", ms=6, zorder=4)
        text = fig.text(0.03, 0.95, "", fontsize=10, family="monospace")
        bar = fig.add_axes((0.15, 0.04, 0.7, 0.025))
        bar.set(xlim=(0, 1), ylim=(0, 1), xticks=[0, 0.5, 1], yticks=[])
        bar.tick_params(labelsize=7)
        marker = bar.axvline(0.0, color="C3", lw=3)
        fig.text(0.5, 0.9, f"W colour scale ±{wmax * 1e3:.3g} mm (red +z)", ha="center", fontsize=8)
        moving = ((ax, poly), (ax, origin), (fig, text), (bar, marker))
        canvas = fig.canvas
        if blit:
            for _, artist in moving:
                artist.set_animated(True)
            canvas.draw()  # the static part, and the 3D projection of the fixed view
            background = canvas.copy_from_bbox(fig.bbox)
        images = []
        for k in range(len(f.time)):
            poly.set_verts(mm[k][tri])
            poly.set_facecolor(colour[k])
            text.set_text(f"t/T = {f.t_over_T[k]:.3f}  t = {f.time[k]:.5g} s")
            marker.set_xdata([f.t_over_T[k]] * 2)
            if blit:
                canvas.restore_region(background)
                poly.do_3d_projection()
                for parent, artist in moving:
                    parent.draw_artist(artist)
            else:
                canvas.draw()
            rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())).convert("RGB")
            # fast octree palette per frame: 3-4 times faster than Pillow's default median cut
            images.append(rgb.quantize(256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE))
    finally:
        plt.close(fig)
    images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
    return path


def write_animation(model, result, kinematics, out_dir, frames: int = 50, stem: str = "wing") -> dict:
    """Both outputs of ``--animate``: {"animation_pvd": ..., "animation_vtu": [...], "animation_gif": ...}."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wing = wing_frames(model, result, kinematics, frames)
    series = write_time_series(model, result, kinematics, out, frames, stem, wing=wing)
    gif = write_gif(model, result, kinematics, out / f"{stem}.gif", frames, wing=wing)
    return {"animation_pvd": series["pvd"], "animation_vtu": series["vtu"], "animation_gif": gif}
