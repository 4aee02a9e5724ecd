"""The 3D UVLM's lattice time series (rom/lattice_vtk.py): valid VTK files, the flight's loads, the wing's
surface, the wake's growth and shedding, bad input."""

import base64
import itertools
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from flapwing import modal
from flapwing.rom import lattice_vtk, outputs
from flapwing.rom.blade_element import DBETParameters
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.uvlm3d import UVLM3DParameters

MESH = modal.structured_rectangle(0.05, 0.02, 3, 6)  # chord 0.02 m along x, span 0.05 m along y
PAPER = Kinematics.harmonic()
NC, NS, STEPS = 6, 3, 24
PARAMS = UVLM3DParameters(chordwise_panels=NC, spanwise_panels=NS)
TYPES = {"Float64": "<f8", "Int32": "<i4", "Int64": "<i8"}


def read_vtp(path):
    """An independent reader of the VTK XML PolyData written (inline base64, UInt64 headers):
    points (n, 3), polys (m, k), cell data and field data {name: array}."""
    root = ET.parse(path).getroot()
    assert root.get("type") == "PolyData" and root.get("header_type") == "UInt64"

    def values(da):
        raw = base64.b64decode(da.text or "")
        nbytes = int(np.frombuffer(raw[:8], "<u8")[0])
        assert nbytes == len(raw) - 8
        a = np.frombuffer(raw[8:], TYPES[da.get("type")])
        comps = int(da.get("NumberOfComponents", "1"))
        return a.reshape(-1, comps) if comps > 1 else a

    piece = root.find("PolyData/Piece")
    points = values(piece.find("Points/DataArray"))
    conn, offsets = (values(piece.find(f"Polys/DataArray[@Name='{n}']")) for n in ("connectivity", "offsets"))
    m = int(piece.get("NumberOfPolys"))
    assert points.shape == (int(piece.get("NumberOfPoints")), 3) and offsets.size == m
    polys = conn.reshape(m, -1) if m else np.empty((0, 4), int)
    assert np.array_equal(offsets, np.arange(1, m + 1) * polys.shape[1])
    cells = {da.get("Name"): values(da) for da in piece.findall("CellData/DataArray")}
    assert all(v.shape[0] == m for v in cells.values())
    field = {da.get("Name"): values(da) for da in root.findall("PolyData/FieldData/DataArray")}
    return points, polys, cells, field


def read_pvd(path):
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


@pytest.fixture(scope="module")
def flexible():
    return modal.plate_modes(MESH, modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)


@pytest.fixture(scope="module")
def flight(flexible):
    return fly(flexible, PAPER, PARAMS, settings=FlightSettings(steps_per_wingbeat=STEPS, wingbeats=2))


@pytest.fixture(scope="module")
def series(flexible, flight, tmp_path_factory):
    """lattice.pvd and wing.pvd (one frame per step) of the flight, through write_flight_outputs."""
    out = tmp_path_factory.mktemp("lattice")
    options = outputs.OutputOptions(animate=True, frames=STEPS, plots=False)
    files = outputs.write_flight_outputs(flexible, flight, (PAPER, PARAMS, None), options, out)["files"]
    return out, files


def test_the_files_are_a_time_series_of_the_last_wingbeat(flight, series):
    """One .vtp per step of the last wingbeat, listed in the .pvd at the flight's times (those of
    wing.pvd), every file valid; the hook's files dict names them."""
    out, files = series
    entries = read_pvd(out / "lattice.pvd")
    assert files["lattice_pvd"] == str(out / "lattice.pvd") and len(files["lattice_vtp"]) == STEPS
    assert [f for _, f in entries] == [f"lattice_{k:04d}.vtp" for k in range(STEPS)]
    assert np.allclose([t for t, _ in entries], flight.time, rtol=0, atol=1e-11)
    assert np.allclose([t for t, _ in read_pvd(out / "wing.pvd")], [t for t, _ in entries], rtol=0, atol=1e-11)
    assert not list(out.glob(".*tmp"))  # written whole: no temporary file left
    for k, (_, name) in enumerate(entries):
        _, _, _, field = read_vtp(out / name)
        assert field["step"][0] == STEPS + k and field["time"][0] == pytest.approx(flight.time[k], abs=1e-12)


def test_panel_and_wake_counts_and_the_wake_grows_one_row_per_step(series):
    """nc ns bound quads, ns wake rings per row, a row more every step (the flight's second wingbeat:
    STEPS + k rows at its step k), ages 1..rows; the wake's lines are ns + 1 points wide."""
    out, _ = series
    for k in (0, 1, STEPS - 1):
        points, polys, cells, _ = read_vtp(out / f"lattice_{k:04d}.vtp")
        rows = STEPS + k
        assert np.count_nonzero(cells["kind"] == 0) == NC * NS
        assert np.count_nonzero(cells["kind"] == 1) == rows * NS
        assert points.shape[0] == (NC + 1) * (NS + 1) + (rows + 1) * (NS + 1)
        assert polys.shape[1] == 4 and polys.max() == points.shape[0] - 1
        wake = cells["kind"] == 1
        assert np.array_equal(cells["age"][wake], np.repeat(np.arange(1, rows + 1), NS))
        assert np.all(np.isnan(cells["pressure"][wake])) and np.all(np.isfinite(cells["pressure"][~wake]))


def test_panel_forces_sum_to_the_flights_force_and_pressure_is_the_normal_force(flight, series):
    """Σ F_panel (inertial) = the flight's force_inertial at every step (1e-9 relative: the written loads
    are the flight's); Δp A n from the file's own quads (area and normal of the diagonals) is the
    normal part of each panel force, and Σ Δp A ≈ F_z,wing (a nearly flat wing: the normal is about
    +z_wing, the sign convention below minus above)."""
    out, _ = series
    scale = np.abs(flight.force_inertial).max()
    for k in range(STEPS):
        points, polys, cells, field = read_vtp(out / f"lattice_{k:04d}.vtp")
        bound = cells["kind"] == 0
        total = cells["force"][bound].sum(axis=0)
        assert np.abs(total - flight.force_inertial[k]).max() <= 1e-9 * scale
        assert np.abs(field["force_inertial"] - flight.force_inertial[k]).max() <= 1e-9 * scale
        quad = points[polys[bound]]  # (nc ns, 4, 3)
        cross = np.cross(quad[:, 2] - quad[:, 0], quad[:, 3] - quad[:, 1])
        area = 0.5 * np.linalg.norm(cross, axis=1)
        normal = cross / (2 * area[:, None])
        assert normal == pytest.approx(cells["normal"][bound], abs=1e-12)
        f = cells["force"][bound]
        dp_a_n = (cells["pressure"][bound] * area)[:, None] * normal
        normal_part = np.einsum("pc,pc->p", f, normal)[:, None] * normal
        assert dp_a_n == pytest.approx(normal_part, rel=1e-12, abs=1e-15 * scale)
        assert (cells["pressure"][bound] * area).sum() == pytest.approx(flight.force_wing[k, 2],
                                                                          abs=0.03 * np.abs(flight.force_wing).max())


def test_lattice_corners_lie_on_the_deformed_wing(flexible, flight, series):
    """The panel corners are R(t) (x, y, Σ φ_k(x, y) q_k) with the FE modes evaluated there (the
    lattice samples them at its corners: no interpolation error), and the planform's corners are
    wing.pvd's nodes at the same time step (the same frame and origin)."""
    out, _ = series
    x_le, x_te = MESH.chord_sections(np.linspace(0.0, 0.05, NS + 1))
    frac = np.linspace(0.0, 1.0, NC + 1)
    x = x_le[None, :] + frac[:, None] * (x_te - x_le)[None, :]
    y = np.broadcast_to(np.linspace(0.0, 0.05, NS + 1), x.shape)
    xy = np.column_stack([x.ravel(), y.ravel()])
    w = flexible.evaluate(xy).phi[:, :2]
    import meshio

    for k in (0, 7, 19):
        points, _, _, _ = read_vtp(out / f"lattice_{k:04d}.vtp")
        rot = PAPER.rotation(np.array([flight.time[k]]))[0]
        wing = np.column_stack([xy, w @ flight.q[k]]) @ rot.T
        assert points[:xy.shape[0]] == pytest.approx(wing, rel=0, abs=1e-12)
        assert np.abs(w @ flight.q[k]).max() > 1e-4  # a deflected wing: the test can see W
        fe = meshio.read(out / f"wing_{k:04d}.vtu").points
        for corner in ((0, 0), (0, NS), (NC, 0), (NC, NS)):
            p = (NS + 1) * corner[0] + corner[1]
            node = np.argmin(((MESH.points - xy[p]) ** 2).sum(axis=1))
            assert np.allclose(MESH.points[node], xy[p], atol=1e-12)
            assert fe[node] == pytest.approx(points[p], abs=1e-9)


def test_the_newest_wake_ring_carries_the_previous_steps_trailing_edge_strength(flexible, flight):
    """Shedding (Kutta): the wake's newest ring at step k has the strength of the bound trailing-edge
    row at step k - 1, every older ring the strength it had a step before; the newest line is the
    trailing-edge ring line of the step (a quarter of the trailing edge's travel relative to the air
    behind it, from the written trailing edge and the flight's Ω, q̇). Python API: lattice_steps."""
    from flapwing.rom.uvlm3d import trailing_edge_ring_line

    steps = list(lattice_vtk.lattice_steps(flexible, flight, PAPER, PARAMS))
    assert len(steps) == STEPS
    dt = flight.period / STEPS
    y = np.linspace(0.0, 0.05, NS + 1)
    phi_te = flexible.evaluate(np.column_stack([MESH.chord_sections(y)[1], y])).phi[:, :2]
    for k, (a, b) in enumerate(itertools.pairwise(steps), start=1):
        assert b.wake_gamma[0] == pytest.approx(a.gamma[-1], rel=1e-13)
        assert b.wake_gamma[1:] == pytest.approx(a.wake_gamma, rel=1e-13)
        rot = PAPER.rotation(np.array([flight.time[k]]))[0]
        te = b.panel_points[-1] @ rot  # wing frame
        line = np.empty_like(te)
        trailing_edge_ring_line(te, phi_te @ flight.dq[k], np.zeros(3), flight.omega_wing[k], dt, line)
        assert b.wake_points[0] == pytest.approx(line @ rot.T, abs=1e-12)
        assert np.linalg.norm(line - te, axis=1).max() > 0.1 * 0.02 / NC  # behind the edge, visibly


def test_a_truncated_wake_keeps_its_length(flexible, tmp_path):
    """wake_length = 10: every step of the last wingbeat has 10 rings per column, and the replay
    still reproduces the flight's force."""
    params = UVLM3DParameters(chordwise_panels=NC, spanwise_panels=NS, wake_length=10)
    r = fly(flexible, PAPER, params, settings=FlightSettings(steps_per_wingbeat=STEPS, wingbeats=2))
    files = lattice_vtk.write_lattice_series(flexible, r, PAPER, params, tmp_path)
    for k in (0, STEPS - 1):
        _, _, cells, field = read_vtp(files["vtp"][k])
        assert np.count_nonzero(cells["kind"] == 1) == 10 * NS
        assert np.abs(field["force_inertial"] - r.force_inertial[k]).max() <= 1e-9 * np.abs(r.force_inertial).max()


def test_bad_input_is_refused_in_one_line(flexible, flight, tmp_path):
    """A flight of another model, parameters that are not the flight's (or not the 3D UVLM's), and a
    replay with another damping (its force differs: nothing is written, no .pvd)."""
    dbet = fly(flexible, PAPER, DBETParameters(), settings=FlightSettings(steps_per_wingbeat=STEPS, wingbeats=1))
    with pytest.raises(TypeError, match="params must be the flight's UVLM3DParameters, got DBETParameters"):
        lattice_vtk.lattice_steps(flexible, flight, PAPER, DBETParameters())
    cases = [((dbet, PARAMS), {}, "needs a flight of the uvlm3d model"),
             ((flight, UVLM3DParameters(chordwise_panels=5, spanwise_panels=NS)), {}, "params.chordwise_panels = 5"),
             ((flight, PARAMS), {"damping": 0.3}, "does not reproduce the flight's force")]
    for (result, params), kw, match in cases:
        with pytest.raises(ValueError, match=match) as e:
            lattice_vtk.write_lattice_series(flexible, result, PAPER, params, tmp_path, **kw)
        assert "\n" not in str(e.value)
    assert not (tmp_path / "lattice.pvd").exists()


def test_the_written_lattice_satisfies_non_penetration(flexible, flight, series):
    """The file's bound and wake rings are the system the flight solved at that step: the velocity
    they induce (Biot-Savart from the written corners and strengths, wing frame) plus the wing's own
    -Ω × r - Ẇ e_z has no normal component at the collocation points: 1e-6 of the wing's speed
    (measured 3e-8; the flight sums the wake's velocities on the wing, but for its newest line, in
    single precision, and this check in double: 4e-14 when the flight summed them in double)."""
    from flapwing.rom import uvlm3d

    out, _ = series
    lat = uvlm3d.wing_lattice(flexible, PARAMS, 2)
    rc, rc_bound = PARAMS.core_radius * lat.mean_chord, uvlm3d.BOUND_CORE * lat.mean_chord
    for k in (0, 11, STEPS - 1):
        points, _, cells, _ = read_vtp(out / f"lattice_{k:04d}.vtp")
        rot = PAPER.rotation(np.array([flight.time[k]]))[0]
        nb, kind = (NC + 1) * (NS + 1), cells["kind"]
        wake = np.ascontiguousarray((points[nb:] @ rot).reshape(-1, NS + 1, 3))  # wing frame
        nw = wake.shape[0] - 1
        pos, _, col, vcol, nrm, _ = uvlm3d.deformed_lattice(lat.corners, flight.q[k], flight.dq[k])
        bound = np.ascontiguousarray((points[:nb] @ rot).reshape(NC + 1, NS + 1, 3))
        assert np.allclose(bound, pos[0], rtol=0, atol=1e-13)
        ring = uvlm3d.ring_corners(bound)
        ring[NC] = wake[0]  # the trailing-edge ring line is the wake's newest line
        seg = np.zeros((8, (nw + 1) * NS + nw * (NS + 1) + (NC + 1) * NS + NC * (NS + 1)))
        n = uvlm3d.grid_segments(wake, np.ascontiguousarray(cells["gamma"][kind == 1].reshape(nw, NS)), nw, seg, 0,
                                 rc, rc_bound)
        n = uvlm3d.grid_segments(ring, np.ascontiguousarray(cells["gamma"][kind == 0].reshape(NC, NS)), NC, seg, n,
                                 rc_bound, rc_bound)
        targets = np.ascontiguousarray(col.reshape(-1, 3))
        v = np.zeros_like(targets)
        uvlm3d.induced_velocity_serial(targets, seg, n, v)
        u = v - np.cross(flight.omega_wing[k], targets) - np.outer(vcol.ravel(), [0.0, 0.0, 1.0])
        speed = np.linalg.norm(np.cross(flight.omega_wing[k], targets), axis=1).max()
        assert np.abs(np.einsum("pc,pc->p", u, nrm.reshape(-1, 3))).max() < 1e-6 * speed
        assert np.abs(np.einsum("pc,pc->p", v, nrm.reshape(-1, 3))).max() > 0.1 * speed  # the rings do work


def test_a_uvlm3d_sweep_animates_the_lattice_too(tmp_path):
    """`flapwing sweep --animate` on uvlm3d cases: each case's folder holds lattice.pvd and one .vtp
    per step of its last wingbeat, the sum of whose panel forces is that case's flight's force."""
    from flapwing.rom.sweep import run_sweep
    from flapwing.rom.sweep.cases import expand, case_id

    spec = {"base": {"model": "uvlm3d", "chordwise_panels": 3, "spanwise_panels": 2, "steps_per_wingbeat": STEPS,
                     "wingbeats": 2},
            "grid": {"f1_hz": [45.0]}}
    out = tmp_path / "s"
    s = run_sweep(spec, out, workers=1, progress=False, animate_frames=2)
    assert s.completed == 1
    (case,) = expand(spec)
    folder = out / "animations" / case_id(case)
    entries = read_pvd(folder / "lattice.pvd")
    assert len(entries) == STEPS and all((folder / name).exists() for _, name in entries)
    _, _, cells, field = read_vtp(folder / entries[5][1])
    bound = cells["kind"] == 0
    assert bound.sum() == 3 * 2
    assert np.allclose(cells["force"][bound].sum(axis=0), field["force_inertial"].ravel(), rtol=1e-9,
                       atol=1e-12 * np.abs(field["force_inertial"]).max())
