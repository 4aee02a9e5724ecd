"""The modal model object: evaluation, save/load, exports."""

import meshio
import numpy as np
import pytest

from flapwing import modal
from flapwing.modal.export import plot_modes, write_vtu

PAPER = modal.PlateMaterial(youngs_modulus=7.3e7, density=235.5, thickness=0.17e-3)


@pytest.fixture(scope="module")
def model():
    mesh = modal.structured_rectangle(0.05, 0.02, 3, 7)
    taper = modal.NodalField(0.17e-3 * (1.0 - 0.3 * mesh.points[:, 1] / 0.05))
    return modal.plate_modes(mesh, modal.PlateMaterial(7.3e7, 235.5, taper, poisson_ratio=0.25), 4)


def _arrays(m: modal.ModalModel) -> dict:
    return {
        "points": m.mesh.points, "triangles": m.mesh.triangles, "leading_edge": m.mesh.leading_edge,
        "omega": m.omega, "dofs": m.dofs, "a": m.a, "b": m.b, "com": m.center_of_mass,
        "inertia": m.inertia, "origin": m.scaling.origin, "thickness": m.material.thickness.values,
    }


def test_save_load_roundtrip_is_bit_for_bit(model, tmp_path):
    path = model.save(tmp_path / "m")
    assert path.endswith("m.npz")
    back = modal.load(path)
    for key, arr in _arrays(model).items():
        other = _arrays(back)[key]
        assert arr.dtype == other.dtype and np.array_equal(arr, other), key
    for attr in ("mass", "orthonormality_error", "stiffness_error", "element"):
        assert getattr(back, attr) == getattr(model, attr)
    assert back.scaling.length == model.scaling.length
    assert back.material.youngs_modulus == model.material.youngs_modulus
    assert back.material.poisson_ratio == model.material.poisson_ratio
    assert isinstance(back.material.thickness, modal.NodalField)
    assert back.material.density == model.material.density
    pts = np.array([[0.011, 0.031], [0.02, 0.05]])
    a, b = model.evaluate(pts), back.evaluate(pts)
    assert np.array_equal(a.phi, b.phi) and np.array_equal(a.dphi_dx, b.dphi_dx)
    assert back.summary() == model.summary()


def test_load_refuses_other_files(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        modal.load(tmp_path / "none.npz")
    other = tmp_path / "other.npz"
    np.savez(other, x=np.arange(3))
    with pytest.raises(ValueError, match="not a flapwing modal model"):
        modal.load(other)
    text = tmp_path / "text.npz"
    text.write_text("hello")
    with pytest.raises(ValueError, match="not a flapwing modal model"):
        modal.load(text)


def test_nodal_shapes_equal_point_evaluation(model):
    at_nodes = model.evaluate(model.mesh.points).phi
    assert np.abs(at_nodes - model.nodal_shapes).max() < 1e-9 * np.abs(at_nodes).max()


def test_evaluation_input_checks(model):
    with pytest.raises(ValueError, match="outside the wing mesh"):
        model.evaluate([[0.03, 0.01]])
    with pytest.raises(ValueError, match=r"\(n, 2\)"):
        model.evaluate(np.zeros((3, 3)))
    single = model.evaluate([0.01, 0.01])
    assert single.phi.shape == (1, 4)


def test_shape_function_matrices_reuse(model):
    pts = np.random.default_rng(1).random((50, 2)) * [0.02, 0.05]
    P, Px, Py = model.shape_function_matrices(pts)
    assert P.shape == (50, model.dofs.shape[0])
    s = model.evaluate(pts)
    assert np.array_equal(P @ model.dofs, s.phi) and np.array_equal(Px @ model.dofs, s.dphi_dx)


def test_vtu_export_is_readable(model, tmp_path):
    path = write_vtu(model, tmp_path / "modes.vtu")
    back = meshio.read(path)
    assert back.points.shape == (model.mesh.n_nodes, 3)
    for k in range(model.n_modes):
        assert np.allclose(back.point_data[f"mode_{k + 1}"], model.nodal_shapes[:, k], rtol=1e-12)
    assert back.point_data["clamped"].sum() == len(model.mesh.leading_edge_nodes)
    assert np.array_equal(back.cells_dict["triangle"], model.mesh.triangles)


def test_mode_plot_is_written(model, tmp_path):
    path = plot_modes(model, tmp_path / "modes.png")
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_summary_is_json_ready(model):
    import json

    s = json.loads(json.dumps(model.summary()))
    assert len(s["frequencies_hz"]) == 4 and np.shape(s["a"]) == (4, 3) and np.shape(s["inertia_tensor"]) == (3, 3)
    assert s["material"]["thickness_m"]["field"] == "nodal"
