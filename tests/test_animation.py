"""The deformed wing in 3D (rom/animation.py): ParaView time series read back, GIF frame count."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from flapwing import modal
from flapwing.rom import animation
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics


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
