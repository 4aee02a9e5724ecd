"""The 3D UVLM's lattice over the last wingbeat as a ParaView time series: bound panels and wake rings.

For a ``uvlm3d`` flight (:mod:`rom.uvlm3d`), ``lattice.pvd`` lists one ``lattice_NNNN.vtp`` (VTK XML
PolyData) per output step of the last wingbeat, at the flight's times, in the inertial frame with
the origin O at the wing root's leading edge: the frame and times of ``wing.pvd``
(:mod:`rom.animation`), so both overlay in ParaView.

**Replay.** The flight keeps the last wingbeat's q, q̇ only, and the lattice (its wake above all)
depends on the whole flight. So the first ``wingbeats_run - 1`` wingbeats are flown again by the
integrator (:func:`rom.integrator.run_loop`, unchanged, deterministic: the same trajectory as the
flight's from rest), which leaves the lattice's state at the start of the last wingbeat; the last
wingbeat is then stepped by :func:`rom.uvlm3d.lattice_step` with the flight's recorded q, q̇ and
angular velocity at each output step (as ``simulate_wing`` does), capturing the lattice after each
step. Every step's total force is compared with the flight's (``FlightResult.force_wing``): a
difference beyond :data:`REPLAY_TOLERANCE` of the peak force is a ValueError (the damping or the
parameters given are not the flight's), so the written loads are the flight's. Cost: about that of
the flight again (its lattice is most of it). A warm-started flight cannot be replayed (refused).

**Each step's file** (step n at t_n, lattice solved there, before its wake is convected):

* bound panels, ``kind`` 0: the ``chordwise_panels x spanwise_panels`` panels as quads, corners
  R_n (x, y, W(x, y, t_n)) with W = Σ φ_k q_k (the modes sampled at the panel corners, as the
  lattice), ordered (i, j) chordwise then spanwise, each quad's corners ordered so that its normal
  (right-hand rule) is the panel normal n (+z_wing on the undeformed wing). Cell data: ``gamma``
  the ring strength Γ_ij [m²/s] (ring (i, j), leading segment at the panel's quarter chord);
  ``force`` the panel force F_ij (3,) [N], inertial frame (the Kutta-Joukowski forces of the ring's
  segments shared with the neighbours, plus the unsteady term: :mod:`rom.uvlm3d`; Σ F_ij is the
  flight's force); ``pressure`` the pressure jump Δp_ij = F_ij · n_ij / A_ij [Pa], A_ij the panel
  area, n_ij its unit normal: positive when the normal force points along +n, i.e. the pressure
  below (-z_wing side) minus the pressure above, the sign convention of ``wing.pvd``'s
  ``pressure`` (Σ Δp A n is the normal part of the force: the in-plane part, leading-edge suction,
  is in ``force`` only); ``normal`` n_ij (3,), inertial frame.
* wake rings, ``kind`` 1: the rings of the solve at t_n, newest first: the newest spans the
  trailing-edge ring line at t_n (:func:`rom.uvlm3d.trailing_edge_ring_line`) and the line shed one
  step before, convected to t_n. Cell data ``gamma`` [m²/s]; ``age`` [steps], the steps since the
  ring was shed (1 for the newest); ``pressure``, ``force`` and ``normal`` are NaN on wake rings and
  ``age`` is 0 on bound panels. The wake grows by one row per step from rest, up to
  ``wake_length`` rows when truncated.

Field data: ``time`` [s], ``t_over_T``, ``step`` (output steps since rest), ``force_inertial`` (3,)
[N] the resultant (inertial frame). Arrays are base64-encoded inline binary (VTK XML, little
endian, UInt64 headers); each file is written whole (a temporary file renamed into place) and the
.pvd last.
"""

from __future__ import annotations

import base64
import logging
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .animation import write_collection

__all__ = ["REPLAY_TOLERANCE", "LatticeStep", "lattice_steps", "write_lattice_series", "write_polydata"]

#: The replayed force of every step must equal the flight's within this fraction of the flight's
#: peak |F| component (the replay is bitwise the flight's in practice: difference 0 in the tests).
REPLAY_TOLERANCE = 1e-9

_VTK_TYPES = {np.dtype(np.float64): "Float64", np.dtype(np.int32): "Int32", np.dtype(np.int64): "Int64"}


@dataclass(frozen=True, eq=False)
class LatticeStep:
    """The lattice at one output step of the last wingbeat (SI units, inertial frame).

    time [s], t_over_T [-] within the wingbeat, step: output steps since rest; panel_points
    (nc + 1, ns + 1, 3) panel corners [m]; gamma (nc, ns) ring strengths [m²/s]; force (nc, ns, 3)
    panel forces [N]; normal (nc, ns, 3) unit panel normals; area (nc, ns) [m²]; pressure (nc, ns)
    Δp = F · n / A [Pa] (module docstring: below minus above); wake_points (n_w + 1, ns + 1, 3) the
    wake's corner lines, newest first [m] ((0, ns + 1, 3) before the first ring is shed);
    wake_gamma (n_w, ns) [m²/s]; force_total (3,) [N].
    """

    time: float
    t_over_T: float
    step: int
    panel_points: np.ndarray
    gamma: np.ndarray
    force: np.ndarray
    normal: np.ndarray
    area: np.ndarray
    pressure: np.ndarray
    wake_points: np.ndarray
    wake_gamma: np.ndarray
    force_total: np.ndarray

    @property
    def n_wake(self) -> int:
        """Wake rings per spanwise column at this step."""
        return self.wake_gamma.shape[0]


class _Quiet(logging.Filter):
    """Drops the records of the replay's second ``prepare`` (the flight has logged them once)."""

    def filter(self, record) -> bool:
        return False


def _check_inputs(model, result, kinematics, params) -> None:
    from .uvlm3d import UVLM3DParameters

    name = getattr(result, "model", None)
    if name != "uvlm3d":
        raise ValueError(f"the lattice time series needs a flight of the uvlm3d model (--model uvlm3d), "
                         f"got a {name!r} flight")
    if not isinstance(params, UVLM3DParameters):
        raise TypeError(f"params must be the flight's UVLM3DParameters, got {type(params).__name__}")
    info = result.info
    for key in ("chordwise_panels", "spanwise_panels", "core_radius", "wake_length"):
        if key in info and info[key] != getattr(params, key):
            raise ValueError(f"params.{key} = {getattr(params, key)!r} is not the flight's {key} = {info[key]!r}")
    if "freestream_mps" in info and not np.allclose(info["freestream_mps"], params.freestream, rtol=1e-12, atol=0):
        raise ValueError(f"params.freestream = {params.freestream.tolist()} m/s is not the flight's "
                         f"{info['freestream_mps']} m/s")
    if info.get("warm_start"):
        raise ValueError("the lattice of a warm-started flight cannot be replayed (its wake came from another "
                         "flight): fly it from rest")
    if not np.isclose(kinematics.period, result.period, rtol=1e-12):
        raise ValueError(f"kinematics period {kinematics.period!r} s is not the flight's {result.period!r} s")
    if result.q.shape[1] > model.n_modes:
        raise ValueError(f"the flight retained {result.q.shape[1]} modes, the modal model has {model.n_modes}")


def lattice_steps(model, result, kinematics, params, *, damping=None) -> Iterator[LatticeStep]:
    """The lattice at every output step of a uvlm3d flight's last wingbeat, one :class:`LatticeStep`
    at a time (module docstring: the replay).

    model, kinematics: the flight's; result its :class:`rom.flight.FlightResult`; params its
    :class:`rom.uvlm3d.UVLM3DParameters`; damping as given to :func:`rom.flight.fly` (None: the
    model's measured ratios, else the paper's 0.05; only the first wingbeats' replay uses it). Bad
    input is a ValueError here, before anything runs; a replay that does not reproduce the flight's
    force is a ValueError at the first step that differs.
    """
    _check_inputs(model, result, kinematics, params)
    return _replay(model, result, kinematics, params, damping)


def _replay(model, result, kinematics, params, damping) -> Iterator[LatticeStep]:
    from . import uvlm3d
    from .flight import FlightSettings
    from .integrator import flight_setup, run_loop
    from .models import model_for

    aero = model_for(params)
    n, nm, wingbeats = result.q.shape[0], result.q.shape[1], int(result.wingbeats_run)
    setup = flight_setup(model, kinematics, nm, damping, FlightSettings(steps_per_wingbeat=n, wingbeats=wingbeats),
                         aero.default_steps)  # sized for the whole flight (the wake of every wingbeat)
    quiet = _Quiet()
    uvlm3d.log.addFilter(quiet)
    try:
        prepared = aero.prepare(model, params, setup)
    finally:
        uvlm3d.log.removeFilter(quiet)
    if wingbeats > 1:
        before = flight_setup(model, kinematics, nm, damping,
                              FlightSettings(steps_per_wingbeat=n, wingbeats=wingbeats - 1), aero.default_steps)
        run_loop(before, prepared, cache=aero.cacheable, model=aero.name)
    kernel, st = prepared.kernel, prepared.state
    ns = st.gamma.shape[2]
    omega = setup.kin_half.angular_velocity  # the integrator's samples: index 2 n_sub i is t_i
    Q, total = np.zeros(nm), np.zeros(6)
    peak = float(np.abs(result.force_wing).max())
    for i in range(n):
        step = (wingbeats - 1) * n + i
        nw = int(st.count[0])
        old_lines, old_gamma = st.wake[1:nw + 1].copy(), st.wake_gamma[:nw].copy()  # convected to t_i
        q, dq = np.ascontiguousarray(result.q[i]), np.ascontiguousarray(result.dq[i])
        w = omega[2 * setup.n_sub * i]
        uvlm3d.lattice_step(kernel, st, q, dq, (float(w[0]), float(w[1]), float(w[2])), step, Q, total)
        diff = float(np.abs(total[:3] - result.force_wing[i]).max())
        if not diff <= REPLAY_TOLERANCE * peak:
            raise ValueError(f"the replayed lattice does not reproduce the flight's force at step {i} of the last "
                             f"wingbeat (difference {diff:.3g} N, peak {peak:.3g} N): give the damping and the "
                             "uvlm3d parameters the flight was flown with")
        rot = kernel.frame[step % kernel.frame.shape[0], :3]  # the rotation the lattice used (wake: inertial)
        pos, _, _, _, nrm, area = uvlm3d.deformed_lattice(kernel.corners, q, dq)
        force = st.panel @ rot.T
        normal = nrm @ rot.T
        # st.wake[0] is the trailing-edge ring line at t_i (inertial), the wake's newest line
        wake = np.concatenate([st.wake[:1], old_lines]) if nw else np.empty((0, ns + 1, 3))
        yield LatticeStep(time=float(result.time[i]), t_over_T=i / n, step=step, panel_points=pos[0] @ rot.T,
                          gamma=st.gamma[0].copy(), force=force, normal=normal, area=area.copy(),
                          pressure=np.einsum("ijc,ijc->ij", force, normal) / area, wake_points=wake,
                          wake_gamma=old_gamma, force_total=rot @ total[:3])


def _grid_quads(n_rows: int, n_cols: int, start: int = 0) -> np.ndarray:
    """Quads (n_rows n_cols, 4) of a grid of (n_rows + 1) x (n_cols + 1) points numbered row-major
    from ``start``: corners (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1) (normal row x column)."""
    i, j = np.meshgrid(np.arange(n_rows), np.arange(n_cols), indexing="ij")
    a = start + i * (n_cols + 1) + j
    return np.stack([a, a + n_cols + 1, a + n_cols + 2, a + 1], axis=-1).reshape(-1, 4)


def _data_array(name: str | None, values: np.ndarray, indent: str, field: bool = False) -> str:
    """A DataArray element, base64 inline binary with a UInt64 byte-count header (as meshio writes);
    ``field``: a field-data array (NumberOfTuples, one component)."""
    a = np.ascontiguousarray(values)
    if a.dtype not in _VTK_TYPES:
        raise TypeError(f"no VTK type for {a.dtype}")
    a = a.astype(a.dtype.newbyteorder("<"), copy=False)
    raw = a.tobytes()
    text = base64.b64encode(np.array(len(raw), "<u8").tobytes() + raw).decode()
    size = f'NumberOfTuples="{a.size}"' if field else \
        f'NumberOfComponents="{1 if a.ndim == 1 else int(np.prod(a.shape[1:]))}"'
    label = "" if name is None else f" Name={quoteattr(name)}"
    return f'{indent}<DataArray type="{_VTK_TYPES[a.dtype]}"{label} {size} format="binary">{text}</DataArray>\n'


def write_polydata(path, points, polys, cell_data=None, point_data=None, field_data=None) -> str:
    """VTK XML PolyData (.vtp) ``path``: ``points`` (n, 3) [m], ``polys`` (m, k) polygons of k points
    each (indices), ``cell_data`` / ``point_data`` {name: (m, ...) / (n, ...) array} (float64 or
    int32/int64), ``field_data`` {name: 1D array}. Written whole (temporary file renamed)."""
    path = Path(path)
    points = np.asarray(points, float).reshape(-1, 3)
    polys = np.asarray(polys, np.int64)
    n, m = points.shape[0], polys.shape[0]
    ind = "      "
    out = ['<?xml version="1.0"?>\n',
           '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n',
           "  <PolyData>\n"]
    if field_data:
        out.append("    <FieldData>\n")
        for name, v in field_data.items():
            out.append(_data_array(name, np.ravel(v), ind, field=True))
        out.append("    </FieldData>\n")
    out.append(f'    <Piece NumberOfPoints="{n}" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" '
               f'NumberOfPolys="{m}">\n')
    for tag, data, size in (("PointData", point_data, n), ("CellData", cell_data, m)):
        out.append(f"    <{tag}>\n")
        for name, v in (data or {}).items():
            v = np.asarray(v)
            if v.shape[0] != size:
                raise ValueError(f"{tag} {name!r} has {v.shape[0]} values, expected {size}")
            out.append(_data_array(name, v, ind))
        out.append(f"    </{tag}>\n")
    out += ["    <Points>\n", _data_array(None, points, ind), "    </Points>\n", "    <Polys>\n",
            _data_array("connectivity", polys.ravel(), ind),
            _data_array("offsets", np.arange(1, m + 1, dtype=np.int64) * polys.shape[1], ind),
            "    </Polys>\n", "    </Piece>\n", "  </PolyData>\n", "</VTKFile>\n"]
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text("".join(out))
    os.replace(tmp, path)
    return str(path)


def _step_polydata(s: LatticeStep, path) -> str:
    """One step's file (module docstring)."""
    nc, ns = s.gamma.shape
    nw = s.n_wake
    nb = nc * ns
    points = np.concatenate([s.panel_points.reshape(-1, 3), s.wake_points.reshape(-1, 3)])
    quads = np.concatenate([_grid_quads(nc, ns), _grid_quads(nw, ns, (nc + 1) * (ns + 1))])
    nan3 = np.full((nw * ns, 3), np.nan)
    cells = {"kind": np.repeat(np.array([0, 1], np.int32), [nb, nw * ns]),
             "gamma": np.concatenate([s.gamma.ravel(), s.wake_gamma.ravel()]),
             "pressure": np.concatenate([s.pressure.ravel(), np.full(nw * ns, np.nan)]),
             "force": np.concatenate([s.force.reshape(-1, 3), nan3]),
             "normal": np.concatenate([s.normal.reshape(-1, 3), nan3]),
             "age": np.concatenate([np.zeros(nb, np.int32), np.repeat(np.arange(1, nw + 1, dtype=np.int32), ns)])}
    field = {"time": np.array([s.time]), "t_over_T": np.array([s.t_over_T]), "step": np.array([s.step], np.int64),
             "force_inertial": s.force_total}
    return write_polydata(path, points, quads, cells, None, field)


def write_lattice_series(model, result, kinematics, params, out_dir, *, damping=None, stem: str = "lattice") -> dict:
    """``<stem>.pvd`` and one ``<stem>_NNNN.vtp`` per output step of a uvlm3d flight's last wingbeat
    in ``out_dir`` (module docstring; arguments as :func:`lattice_steps`). Returns {"pvd": path,
    "vtp": [paths]}; the .pvd is written last, only when every step replayed and was written."""
    steps = lattice_steps(model, result, kinematics, params, damping=damping)  # checks now
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths, entries = [], []
    for k, s in enumerate(steps):
        name = f"{stem}_{k:04d}.vtp"
        paths.append(_step_polydata(s, out / name))
        entries.append((s.time, name))
    return {"pvd": write_collection(out / f"{stem}.pvd", entries), "vtp": paths}
