"""The flapping, deforming wing in 3D over the last wingbeat: a ParaView time series and a GIF.

Frame k of ``frames`` is at t_k = t_0 + k T / frames of the last wingbeat; the modal coordinates are
interpolated linearly (periodically) from the flight's samples (exact when ``frames`` equals the
steps per wingbeat), the rotation R(t_k) = Rx(α) Ry(β) Rz(γ) (wing -> inertial) comes from the
kinematics. The wing's nodes are at R(t) (x, y, W(x, y, t)) in the inertial frame, the origin O at
the wing root's leading edge.

The flight result holds the aerodynamic resultant only (no load per element), so the time series
carries the resultant force (inertial frame) as field data per step, not a load per element.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .probes import nodal_curvature, nodal_thickness, principal_strains, surface_strain

__all__ = ["WingFrames", "wing_frames", "write_animation", "write_gif", "write_time_series"]


@dataclass(frozen=True, eq=False)
class WingFrames:
    """The deformed wing at ``frames`` instants (SI units).

    time (n_f,) [s]; t_over_T (n_f,); points (n_f, n_nodes, 3) inertial frame [m]; w (n_f, n_nodes)
    [m]; eps1_upper, eps1_lower (n_f, n_nodes) largest principal strain at z = +h/2 and -h/2 [-];
    force_inertial (n_f, 3) aerodynamic resultant, inertial frame [N]; triangles (n_tri, 3).
    """

    time: np.ndarray
    t_over_T: np.ndarray
    points: np.ndarray
    w: np.ndarray
    eps1_upper: np.ndarray
    eps1_lower: np.ndarray
    force_inertial: np.ndarray
    triangles: np.ndarray


def _periodic(phase: np.ndarray, s: np.ndarray, values: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(phase, s, values[:, k], period=1.0) for k in range(values.shape[1])])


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
    return WingFrames(time=result.time[0] + phase * result.period, t_over_T=phase, points=points, w=w,
                      eps1_upper=e1[..., 0], eps1_lower=e1[..., 1],
                      force_inertial=_periodic(phase, s, result.force_inertial),
                      triangles=np.asarray(model.mesh.triangles))


def write_time_series(model, result, kinematics, out_dir, frames: int = 50, stem: str = "wing",
                      wing: WingFrames | None = None) -> dict:
    """``<stem>.pvd`` (ParaView's time-series collection) and one ``<stem>_NNNN.vtu`` per frame: the
    wing in the inertial frame [m] with point data ``W`` [m], ``eps1_upper``, ``eps1_lower`` [-] and
    field data ``time`` [s], ``t_over_T``, ``force_inertial`` [N]. Returns {"pvd": path, "vtu": [paths]}."""
    import meshio

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    f = wing_frames(model, result, kinematics, frames) if wing is None else wing
    paths, entries = [], []
    for k in range(len(f.time)):
        name = f"{stem}_{k:04d}.vtu"
        mesh = meshio.Mesh(f.points[k], [("triangle", f.triangles)],
                           point_data={"W": f.w[k].copy(), "eps1_upper": f.eps1_upper[k].copy(),
                                       "eps1_lower": f.eps1_lower[k].copy()},
                           field_data={"time": np.array([f.time[k]]), "t_over_T": np.array([f.t_over_T[k]]),
                                       "force_inertial": f.force_inertial[k].copy()})
        meshio.write(out / name, mesh, file_format="vtu")
        paths.append(str(out / name))
        entries.append(f'    <DataSet timestep="{f.time[k]:.12g}" group="" part="0" file={quoteattr(name)}/>')
    pvd = out / f"{stem}.pvd"
    pvd.write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
                   "  <Collection>\n" + "\n".join(entries) + "\n  </Collection>\n</VTKFile>\n")
    return {"pvd": str(pvd), "vtu": paths}


def write_gif(model, result, kinematics, path, frames: int = 50, fps: float = 20.0,
              wing: WingFrames | None = None) -> str:
    """Animated GIF (matplotlib, PillowWriter) of the flapping, deforming wing in the inertial frame,
    one frame per instant, coloured by W, with the time t/T as text and a bar."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    path = os.fspath(path)
    f = wing_frames(model, result, kinematics, frames) if wing is None else wing
    mm = f.points * 1e3
    tri = f.triangles
    lo, hi = mm.reshape(-1, 3).min(axis=0), mm.reshape(-1, 3).max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo).max() * 1.05
    wmax = max(float(np.abs(f.w).max()), 1e-30)
    cmap = plt.get_cmap("RdBu_r")
    fig = plt.figure(figsize=(4.8, 4.4), dpi=80)
    ax = fig.add_subplot(projection="3d")
    ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half),
           zlim=(centre[2] - half, centre[2] + half), xlabel="X [mm]", ylabel="Y [mm]", zlabel="Z [mm]")
    ax.set_box_aspect((1, 1, 1))
    ax.plot([0], [0], [0], "k.", ms=6)
    poly = Poly3DCollection(mm[0][tri], edgecolor="none", linewidth=0)
    ax.add_collection3d(poly)
    text = fig.text(0.03, 0.95, "", fontsize=10, family="monospace")
    bar = fig.add_axes((0.15, 0.04, 0.7, 0.025))
    bar.set(xlim=(0, 1), ylim=(0, 1), xticks=[0, 0.5, 1], yticks=[])
    bar.tick_params(labelsize=7)
    marker = bar.axvline(0.0, color="C3", lw=3)
    fig.text(0.5, 0.9, f"W colour scale ±{wmax * 1e3:.3g} mm (red +z)", ha="center", fontsize=8)

    def draw(k):
        poly.set_verts(mm[k][tri])
        poly.set_facecolor(cmap(0.5 + 0.5 * f.w[k][tri].mean(axis=1) / wmax))
        text.set_text(f"t/T = {f.t_over_T[k]:.3f}  t = {f.time[k]:.5g} s")
        marker.set_xdata([f.t_over_T[k]] * 2)
        return poly, text, marker

    anim = FuncAnimation(fig, draw, frames=len(f.time), blit=False)
    anim.save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path


def write_animation(model, result, kinematics, out_dir, frames: int = 50, stem: str = "wing") -> dict:
    """Both outputs of ``--animate``: {"animation_pvd": ..., "animation_vtu": [...], "animation_gif": ...}."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wing = wing_frames(model, result, kinematics, frames)
    series = write_time_series(model, result, kinematics, out, frames, stem, wing=wing)
    gif = write_gif(model, result, kinematics, out / f"{stem}.gif", frames, wing=wing)
    return {"animation_pvd": series["pvd"], "animation_vtu": series["vtu"], "animation_gif": gif}
