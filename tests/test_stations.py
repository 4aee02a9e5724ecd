"""Deflection stations that exist on any planform, and the wing-wide peak |W|."""

import numpy as np
import pytest

from flapwing import meshes, modal
from flapwing.rom.blade_element import DBETParameters
from flapwing.rom.flight import STATION_CHORD_FRACTION, FlightSettings, deflection_peak, fly, station_points
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.uvlm2d import UVLMParameters

PAPER = modal.PlateMaterial(7.3e7, 235.5, 0.17e-3)
AEROS = {"dbet": DBETParameters(), "uvlm": UVLMParameters(n_blades=8, n_panels=8, n_wake=40)}


def pointed_mesh(tmp_path):
    """A 50 mm wing whose root and tip end in a point on the straight clamped leading edge x = 0."""
    from flapwing.modal.meshing import mesh_planform
    from flapwing.modal.outline import Outline

    y = np.linspace(0.0, 0.05, 11)
    chord = 0.02 * np.sin(np.pi * y / 0.05) ** 0.7
    points = np.vstack([[[0.0, 0.0]], np.column_stack([chord[1:-1], y[1:-1]]), [[0.0, 0.05]]])
    flags = np.zeros(len(points), bool)
    flags[[0, -1]] = True
    path = tmp_path / "pointed.msh"
    mesh_planform(Outline(points, flags), 0.004, path)
    return modal.read_mesh(path)


WINGS = {  # mesh, material, flapping frequency [Hz]
    "pointed": (pointed_mesh, PAPER, 10.0),
    "fruitfly": (lambda _: modal.read_mesh(meshes.path("fruitfly")), modal.PlateMaterial(5e9, 1200, 2e-6), 200.0),
    "hawkmoth": (lambda _: modal.read_mesh(meshes.path("hawkmoth")), modal.PlateMaterial(5e9, 1200, 1e-4), 25.0),
}


def test_rectangle_stations_are_the_trailing_edge_corners():
    model = modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 4, 10), PAPER, 2)
    assert station_points(model) == pytest.approx(np.array([[0.02, 0.0], [0.02, 0.05]]), abs=1e-15)


def test_stations_where_the_chord_is_half_the_largest(tmp_path):
    model = modal.plate_modes(pointed_mesh(tmp_path), PAPER, 2)
    st = station_points(model)
    x_le, x_te = model.mesh.chord_sections(st[:, 1])
    y = np.linspace(0, 0.05, 5001)
    cmax = np.subtract(*model.mesh.chord_sections(y)[::-1]).max()
    assert x_te - x_le == pytest.approx(STATION_CHORD_FRACTION * cmax, rel=1e-9)
    assert np.allclose(x_te, st[:, 0]) and 0 < st[0, 1] < 0.01 and 0.04 < st[1, 1] < 0.05


@pytest.mark.parametrize("aero", list(AEROS))
@pytest.mark.parametrize("wing", list(WINGS))
def test_root_and_tip_deflections_are_of_the_order_of_the_wing_peak(tmp_path, wing, aero):
    mesh, material, f = WINGS[wing]
    model = modal.plate_modes(mesh(tmp_path), material, 2)
    r = fly(model, Kinematics.harmonic(frequency=f), AEROS[aero],
            settings=FlightSettings(wingbeats=2, steps_per_wingbeat=100))
    s = r.summary()
    peak = s["peak_deflection_m"]
    for end in ("root", "tip"):
        assert 0.1 < s[f"{end}_te_peak_deflection_m"] / peak <= 1.0, end
    # the old definition (trailing edge at the mesh's extreme y) is on the clamped leading edge here
    # (or next to it: the fruit fly's and hawkmoth's tips, the pointed wing's both ends)
    y = model.mesh.points[:, 1]
    old = np.array([[model.mesh.chord_sections([y.max()])[1][0], y.max()]])
    assert np.abs(r.q @ model.evaluate(old).phi.T).max() < 1e-9 * peak
    assert s["tip_station_m"] == r.stations[1].tolist() and s["root_station_y_m"] < s["tip_station_y_m"]


def test_peak_is_the_largest_nodal_w_and_close_to_a_finer_sample():
    from matplotlib.tri import Triangulation, UniformTriRefiner

    model = modal.plate_modes(modal.read_mesh(meshes.path("fruitfly")), modal.PlateMaterial(5e9, 1200, 2e-6), 2)
    r = fly(model, Kinematics.harmonic(frequency=200.0), settings=FlightSettings(wingbeats=2))
    w = r.q @ model.nodal_shapes.T
    assert abs(r.peak.value) == np.abs(w).max() and abs(r.peak.value) >= np.abs(r.deflection_te_tip).max()
    node = np.flatnonzero((model.mesh.points == [r.peak.x, r.peak.y]).all(axis=1))
    assert node.size == 1 and r.peak.time in r.time
    p = model.mesh.points
    fine = UniformTriRefiner(Triangulation(p[:, 0], p[:, 1], model.mesh.triangles)).refine_triangulation(subdiv=2)
    w_fine = r.q @ model.evaluate(np.column_stack([fine.x, fine.y])).phi.T
    assert abs(r.peak.value) <= np.abs(w_fine).max() * (1 + 1e-8) < abs(r.peak.value) * 1.01
    s = r.summary()
    assert s["peak_deflection_m"] == abs(r.peak.value) and s["peak_deflection_t_over_T"] < 1.0
    assert {"peak_deflection_x_m", "peak_deflection_y_m", "peak_deflection_time_s", "station_chord_fraction",
            "tip_te_peak_deflection_m", "root_te_peak_deflection_m"} <= set(s)


def test_deflection_peak_picks_node_and_time():
    model = modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 2, 4), PAPER, 2)
    q = np.zeros((5, 2))
    q[3] = [0.0, -1e-3]
    p = deflection_peak(model, np.arange(5) * 0.01 + 1.0, q, 0.05)
    w = q[3] @ model.nodal_shapes.T
    k = int(np.argmax(np.abs(w)))
    assert (p.value, p.x, p.y, p.time) == (w[k], *model.mesh.points[k], 1.03) and p.t_over_T == pytest.approx(0.6)
