"""The deformed wing in 3D (rom/animation.py): ParaView time series read back, GIF frame count."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from flapwing import modal
from flapwing.rom import animation
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics

PAPER_MATERIAL = modal.PlateMaterial(7.3e7, 235.5, 0.17e-3)


@pytest.fixture(scope="module")
def case():
    model = modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 2, 5), modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)
    kin = Kinematics.harmonic()
    return model, kin, fly(model, kin, settings=FlightSettings(wingbeats=2, steps_per_wingbeat=40))


def test_time_series_reads_back_in_the_inertial_frame(case, tmp_path):
    import meshio

    model, kin, r = case
    out = animation.write_time_series(model, r, kin, tmp_path, frames=8)
    root = ET.parse(out["pvd"]).getroot()
    sets = root.findall("./Collection/DataSet")
    assert root.get("type") == "Collection" and len(sets) == 8 == len(out["vtu"])
    times = [float(d.get("timestep")) for d in sets]
    assert np.allclose(np.diff(times), r.period / 8) and times[0] == pytest.approx(r.time[0])
    for k, d in enumerate(sets):
        m = meshio.read(tmp_path / d.get("file"))
        # 8 frames of 40 samples: frame k is sample 5 k, no interpolation
        w = r.q[5 * k] @ model.nodal_shapes.T
        local = np.column_stack([model.mesh.points, w])
        expected = local @ kin.rotation(np.array([5 * k * r.period / 40]))[0].T
        assert np.allclose(m.points, expected, rtol=0, atol=1e-12)
        assert np.allclose(m.point_data["W"], w, rtol=0, atol=1e-15)
        assert {"eps1_upper", "eps1_lower"} <= set(m.point_data)
        assert np.array_equal(m.cells_dict["triangle"], model.mesh.triangles)
        # the root of the leading edge stays at O, the wing's size is unchanged by the rotation
        assert np.allclose(m.points[0], 0.0, atol=1e-15)


@pytest.mark.parametrize("frames", [1, 6])
def test_gif_has_one_frame_per_output_step(case, tmp_path, frames):
    from PIL import Image

    model, kin, r = case
    path = animation.write_gif(model, r, kin, tmp_path / "wing.gif", frames=frames)
    with Image.open(path) as im:
        assert im.n_frames == frames


def test_write_animation_and_bad_frames(case, tmp_path):
    model, kin, r = case
    files = animation.write_animation(model, r, kin, tmp_path, frames=3)
    assert len(files["animation_vtu"]) == 3 and files["animation_gif"].endswith("wing.gif")
    for bad in (0, -2, 2.5, True):
        with pytest.raises(ValueError, match="frames must be a positive integer"):
            animation.wing_frames(model, r, kin, bad)


def _assert_element_loads_sum_to_the_resultant(model, kin, r, tmp_path, stride):
    """Every frame at a sample: Σ force-per-area x area over the .vtu's triangles is the resultant in
    the inertial frame, Σ pressure x area its wing-normal component (conservation, 1e-6 relative)."""
    import meshio

    n_t = r.time.size
    out = animation.write_time_series(model, r, kin, tmp_path, frames=n_t // stride)
    area = model.mesh.areas
    scale = np.abs(r.force_wing).max()
    assert scale > 0
    for k, path in enumerate(out["vtu"]):
        m = meshio.read(path)
        force, pressure = m.cell_data["force"][0], m.cell_data["pressure"][0]
        assert force.shape == (area.size, 3) and pressure.shape == (area.size,)
        assert np.abs(area @ force - r.force_inertial[stride * k]).max() <= 1e-6 * scale
        assert abs(area @ pressure - r.force_wing[stride * k, 2]) <= 1e-6 * scale
    assert np.abs(r.point_loads.sum(axis=1) - r.force_wing).max() <= 1e-12 * scale


def test_dbet_load_per_element_sums_to_the_resultant(case, tmp_path):
    model, kin, r = case
    assert r.point_loads.shape == (r.time.size, 10, 3) and r.load_points.shape == (10, 2)
    _assert_element_loads_sum_to_the_resultant(model, kin, r, tmp_path, stride=5)


def test_uvlm_load_per_element_sums_to_the_resultant(tmp_path):
    """The strip UVLM's panel forces recorded in the loop, on a mesh coarser than the panels (4 x 6 =
    24 panels, 20 triangles): cells without a triangle centroid hand their load on, none is lost."""
    from flapwing.rom.uvlm2d import UVLMParameters

    model = modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 2, 5), PAPER_MATERIAL, 2)
    kin = Kinematics.harmonic()
    r = fly(model, kin, UVLMParameters(n_blades=4, n_panels=6, n_wake=30),
            settings=FlightSettings(wingbeats=2, steps_per_wingbeat=60))
    assert model.mesh.triangles.shape[0] < 24 and r.point_loads.shape == (60, 24, 3)
    _assert_element_loads_sum_to_the_resultant(model, kin, r, tmp_path, stride=6)


def test_a_point_load_lands_on_its_own_cell_only():
    """S @ F: a unit load in one strip's cell is spread over the triangles whose centroids are in that
    strip, as a uniform force per area; nothing elsewhere."""
    from flapwing import meshes

    model = modal.plate_modes(modal.read_mesh(meshes.path("fruitfly")), modal.PlateMaterial(5e9, 1200.0, 2e-6), 2)
    y0, y1 = model.mesh.points[:, 1].min(), model.mesh.points[:, 1].max()
    edges = np.linspace(y0, y1, 5)
    cells = np.column_stack([edges[:-1], edges[1:], np.zeros(4), np.ones(4)])
    points = np.column_stack([np.zeros(4), 0.5 * (edges[:-1] + edges[1:])])
    S = animation.element_load_matrix(model, points, cells).toarray()
    centroid_y = model.mesh.points[model.mesh.triangles, 1].mean(axis=1)
    area = model.mesh.areas
    for p in range(4):
        mine = (centroid_y >= edges[p]) & (centroid_y <= edges[p + 1]) & ~(S[:, :p] > 0).any(axis=1)
        assert mine.any()
        assert np.allclose(S[mine, p], 1.0 / area[mine].sum(), rtol=1e-12) and not S[~mine, p].any()
        assert area @ S[:, p] == pytest.approx(1.0, rel=1e-12)


def test_vacuum_writes_zero_loads(tmp_path):
    import meshio

    model = modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 2, 5), PAPER_MATERIAL, 2)
    kin = Kinematics.harmonic()
    r = fly(model, kin, None, settings=FlightSettings(wingbeats=1, steps_per_wingbeat=40))
    assert r.point_loads is None and r.load_points is None
    m = meshio.read(animation.write_time_series(model, r, kin, tmp_path, frames=2)["vtu"][0])
    assert not m.cell_data["pressure"][0].any() and not m.cell_data["force"][0].any()


def test_gif_blitting_draws_the_same_frames_as_a_full_redraw(case, tmp_path):
    """The GIF's frames restore the static part and draw the moving artists on it (fast path); they
    show what a full redraw of the figure shows (the wing moves: the frames differ among themselves)."""
    from PIL import Image

    model, kin, r = case

    def frames(blit):
        path = animation.write_gif(model, r, kin, tmp_path / f"{blit}.gif", frames=4, blit=blit)
        with Image.open(path) as im:
            return [np.asarray(im.seek(k) or im.convert("RGB"), dtype=int) for k in range(im.n_frames)]

    fast, full = frames(True), frames(False)
    for a, b in zip(fast, full):
        assert (np.abs(a - b).max(axis=-1) > 24).mean() < 1e-3
    assert (np.abs(fast[0] - fast[2]).max(axis=-1) > 24).mean() > 1e-3
