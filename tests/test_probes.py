"""Probes and surface strain (rom/probes.py): Euler-Bernoulli cylindrical bending, finite
differences, probes at nodes against the flight history, bad probes."""

import csv
import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from flapwing import modal
from flapwing.modal.plate import assemble_plate, clamp_transform
from flapwing.rom import outputs
from flapwing.rom import probes as pr
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics

MATERIAL = modal.PlateMaterial(7.3e7, 235.5, 0.17e-3)
D_PLATE = 7.3e7 * 0.17e-3**3 / (12 * (1 - 0.3**2))  # flexural rigidity D [N m]
RHO_H = 235.5 * 0.17e-3  # [kg m^-2]


@pytest.fixture(scope="module")
def rect():
    return modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 4, 10), MATERIAL, 4)


@pytest.fixture(scope="module")
def flight(rect):
    return fly(rect, Kinematics.harmonic(), settings=FlightSettings(wingbeats=2))


def _history(q, dq=None):
    q = np.atleast_2d(np.asarray(q, float))
    return SimpleNamespace(q=q, dq=np.zeros_like(q) if dq is None else dq, time=np.arange(len(q)) * 1e-3,
                           period=len(q) * 1e-3, model="test")


# -- independent truth: Euler-Bernoulli root strain of a wide clamped plate in cylindrical bending --

CHORD, SPAN = 0.01, 0.1  # cantilever length c (chordwise, clamped at x = 0), width 10 c


@pytest.fixture(scope="module")
def wide():
    mesh = modal.structured_rectangle(SPAN, CHORD, 4, 20)
    model = modal.plate_modes(mesh, MATERIAL, 1)
    basis = model.basis
    ops = assemble_plate(basis, MATERIAL, model.scaling)
    T = clamp_transform(basis, mesh, "argyris")
    return model, ops, T


def _static(wide, f):
    """Static deflection DOFs u of K u = f, clamped leading edge, as a one-'mode' model (q = 1)."""
    from scipy.sparse.linalg import spsolve

    model, ops, T = wide
    u = T @ spsolve((T.T @ ops.stiffness @ T).tocsc(), T.T @ f)
    return dataclasses.replace(model, dofs=u[:, None], omega=np.ones(1), a=model.a[:1], b=model.b[:1])


def _tip_line_load(wide, P):
    """Load vector of a line load P [N/m] along the free edge x = c."""
    from skfem import FacetBasis, LinearForm, asm

    model, _, _ = wide
    basis, L = model.basis, model.scaling.length
    xc = (CHORD - model.scaling.origin[0]) / L
    fb = FacetBasis(basis.mesh, basis.elem, facets=basis.mesh.facets_satisfying(lambda x: np.isclose(x[0], xc)),
                    intorder=8)
    return P * L * asm(LinearForm(lambda v, w: v), fb)


def _root_strain(static_model):
    h = pr.probe_histories(static_model, _history([[1.0]]), [pr.Probe("root", 0.0, SPAN / 2)])
    return h.strain[0, 0], h.principal[0, 0], h.angle[0, 0]


def test_tip_line_load_root_strain_matches_euler_bernoulli(wide):
    P = 0.2  # [N/m]
    strain, principal, angle = _root_strain(_static(wide, _tip_line_load(wide, P)))
    D, h = D_PLATE, MATERIAL.thickness
    eb = 0.5 * h * P * CHORD / D  # root moment P c per unit width, M = D w_xx in cylindrical bending
    assert strain[1, 0] == pytest.approx(eb, rel=1e-2)  # lower surface in tension
    assert strain[0, 0] == pytest.approx(-eb, rel=1e-2)  # upper in compression
    assert abs(strain[0, 1]) < 1e-12 * eb  # clamped: W_yy = 0 on x = 0
    assert principal[1, 0] == pytest.approx(eb, rel=1e-2) and abs(angle[1]) < 1e-6


def test_uniform_pressure_root_strain_matches_euler_bernoulli(wide):
    p = 1.0  # [Pa]; ∫ p v dA = p / (ρh) M · 1 (w = 1: value DOFs 1, derivative DOFs 0)
    model, ops, _ = wide
    one = np.zeros(model.basis.N)
    one[model.basis.nodal_dofs[0]] = 1.0
    f = p / RHO_H * (ops.mass @ one)
    strain, _, _ = _root_strain(_static(wide, f))
    eb = 0.5 * MATERIAL.thickness * p * CHORD**2 / 2 / D_PLATE
    assert strain[1, 0] == pytest.approx(eb, rel=1e-2)


# -- finite differences ------------------------------------------------------------------------

def test_slopes_curvatures_and_strain_equal_finite_differences_of_w(rect):
    rng = np.random.default_rng(1)
    q = rng.normal(0, 1e-3, (3, rect.n_modes))
    p0 = np.array([0.0131, 0.0313])  # inside one triangle (the stencil too)
    d = 1e-6
    h = pr.probe_histories(rect, _history(q), [pr.Probe("a", *p0)])

    def W(dx, dy):
        return q @ rect.evaluate(p0 + [dx, dy]).phi[0]

    fd = {"x": (W(d, 0) - W(-d, 0)) / (2 * d), "y": (W(0, d) - W(0, -d)) / (2 * d),
          "xx": (W(d, 0) - 2 * W(0, 0) + W(-d, 0)) / d**2, "yy": (W(0, d) - 2 * W(0, 0) + W(0, -d)) / d**2,
          "xy": (W(d, d) - W(d, -d) - W(-d, d) + W(-d, -d)) / (4 * d * d)}
    got = {"x": h.slope_x[:, 0], "y": h.slope_y[:, 0], "xx": h.curvature[:, 0, 0], "yy": h.curvature[:, 0, 1],
           "xy": h.curvature[:, 0, 2]}
    for k in fd:
        scale = np.abs(got[k]).max()
        assert np.abs(got[k] - fd[k]).max() < 1e-4 * scale, k
    eps_fd = -0.5 * MATERIAL.thickness * fd["xx"]
    assert np.abs(h.strain[:, 0, 0, 0] - eps_fd).max() < 1e-4 * np.abs(eps_fd).max()
    assert np.array_equal(h.strain[:, 0, 1], -h.strain[:, 0, 0])  # lower = -upper


def test_principal_strains_diagonalise_the_tensor():
    rng = np.random.default_rng(2)
    e = rng.normal(size=(50, 3))
    e1, e2, th = pr.principal_strains(e)
    c, s = np.cos(th), np.sin(th)
    # rotate into the principal axes: normal strain along θ_1 is ε_1, shear is 0
    assert np.allclose(e[:, 0] * c * c + e[:, 1] * s * s + 2 * e[:, 2] * s * c, e1)
    assert np.allclose((e[:, 1] - e[:, 0]) * s * c + e[:, 2] * (c * c - s * s), 0.0, atol=1e-12)
    assert np.allclose(e1 + e2, e[:, 0] + e[:, 1]) and (e1 >= e2).all()


# -- probes against the flight -----------------------------------------------------------------

def test_probes_at_nodes_reproduce_the_history(rect, flight):
    nodes = [0, 7, 23, int(np.argmax(rect.mesh.points[:, 0] + rect.mesh.points[:, 1]))]
    probes = pr.probes_from_points(rect.mesh.points[nodes])
    h = pr.probe_histories(rect, flight, probes)
    w = flight.q @ rect.nodal_shapes[nodes, :flight.q.shape[1]].T
    assert np.abs(h.w - w).max() <= 1e-10 * np.abs(w).max()
    assert np.abs(h.dw_dt - flight.dq @ rect.nodal_shapes[nodes, :2].T).max() <= 1e-10 * np.abs(h.dw_dt).max()
    tip = pr.probe_histories(rect, flight, [pr.Probe("te_tip", *flight.stations[1])])
    assert np.abs(tip.w[:, 0] - flight.deflection_te_tip).max() <= 1e-14 * np.abs(flight.deflection_te_tip).max()


def test_peak_strain_map_is_the_largest_probe_strain(rect, flight):
    smap = pr.peak_strain_map(rect, flight)
    node = int(np.argmax(smap.values))
    h = pr.probe_histories(rect, flight, [pr.Probe("peak", *rect.mesh.points[node])])
    assert np.abs(h.principal).max() == pytest.approx(smap.peak, rel=1e-10)
    assert (smap.x, smap.y) == tuple(rect.mesh.points[node]) and smap.values.shape == (rect.mesh.n_nodes,)


def test_probes_csv_round_trip(rect, flight, tmp_path):
    probes = [pr.Probe("root te", 0.02, 0.0), pr.Probe("mid", 0.01, 0.025)]
    h = pr.probe_histories(rect, flight, probes)
    path = pr.write_probes_csv(h, tmp_path / "probes.csv")
    rows = list(csv.DictReader(open(path)))
    assert len(rows) == 2 * flight.time.size and rows[0]["probe"] == "root te"
    mid = [r for r in rows if r["probe"] == "mid"]
    assert np.allclose([float(r["W"]) for r in mid], h.w[:, 1], rtol=1e-9, atol=0)
    assert np.allclose([float(r["eps_1_lower"]) for r in mid], h.principal[:, 1, 1, 0], rtol=1e-9, atol=1e-30)


def test_thickness_fields_enter_the_strain(rect):
    nodal = modal.NodalField(1e-4 + 1e-3 * rect.mesh.points[:, 0])
    m = dataclasses.replace(rect, material=dataclasses.replace(MATERIAL, thickness=nodal))
    xy = np.array([[0.011, 0.02], [0.02, 0.05]])
    assert pr.local_thickness(m, xy) == pytest.approx(1e-4 + 1e-3 * xy[:, 0], rel=1e-12)
    elem = modal.ElementField(np.arange(1, rect.mesh.n_triangles + 1) * 1e-5)
    m2 = dataclasses.replace(rect, material=dataclasses.replace(MATERIAL, thickness=elem))
    h = pr.local_thickness(m2, [[0.0131, 0.0313]])
    assert h[0] in elem.values


# -- bad probes: one clear ValueError naming the probe ------------------------------------------

@pytest.mark.parametrize("probe, match", [
    (pr.Probe("outside", 0.03, 0.01), "probe 'outside' .* outside the wing"),
    (pr.Probe("nan", float("nan"), 0.01), "probe 'nan': x, y must be finite"),
    (pr.Probe("inf", 0.01, float("inf")), "probe 'inf': x, y must be finite"),
])
def test_bad_probe_is_named(rect, flight, probe, match):
    with pytest.raises(ValueError, match=match):
        pr.probe_histories(rect, flight, [pr.Probe("ok", 0.01, 0.01), probe])


@pytest.mark.parametrize("text, match", [
    ("name,x,y\na,0.01,0.02\nb,0.01\n", "line 3: probe 'b': expected 'name,x,y'"),
    ("a,0.01,zero\n", "line 1: probe 'a': x, y must be numbers"),
    ("# nothing\n", "has no probes"),
])
def test_malformed_probes_file_is_named(tmp_path, text, match):
    path = tmp_path / "p.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        pr.read_probes(path)


def test_probes_file_and_options(tmp_path, rect):
    import argparse

    path = tmp_path / "p.csv"
    path.write_text("# sensilla\nname,x,y\n\nd1, 0.005, 0.01\nd2,0.015,0.04\n")
    parser = argparse.ArgumentParser()
    outputs.add_output_options(parser)
    args = parser.parse_args(["--probe", "0.01", "0.02", "--probes", str(path)])
    probes = list(outputs.OutputOptions.from_cli(args).probes)
    assert [p.name for p in probes] == ["p1", "d1", "d2"] and probes[1] == pr.Probe("d1", 0.005, 0.01)
    assert pr.check_probes(rect, probes).shape == (3, 2)
    with pytest.raises(ValueError, match="probe 'p1'"):
        outputs.OutputOptions.from_cli(parser.parse_args(["--probe", "a", "0"]))
    with pytest.raises(ValueError, match="probe 'd1': duplicate"):
        pr.check_probes(rect, probes + [pr.Probe("d1", 0.01, 0.01)])


def test_write_flight_outputs_writes_what_the_options_ask(rect, flight, tmp_path):
    import argparse

    parser = argparse.ArgumentParser()
    outputs.add_output_options(parser)
    parser.add_argument("--no-plots", action="store_true")
    options = outputs.OutputOptions.from_cli(parser.parse_args(["--probe", "0.02", "0.05", "--animate", "--frames", "3"]))
    out = outputs.write_flight_outputs(rect, flight, (Kinematics.harmonic(), None, None), options, tmp_path)
    files = out["files"]
    assert {"peak_strain_vtu", "peak_strain_png", "probes", "animation_pvd", "animation_gif"} <= set(files)
    assert all((tmp_path / name).exists() for name in ("probes.csv", "wing.pvd", "wing_0002.vtu", "wing.gif"))
    assert out["peak_surface_strain"] == pytest.approx(pr.peak_strain_map(rect, flight).peak)
    plain = outputs.write_flight_outputs(rect, flight, (Kinematics.harmonic(), None, None),
                                         outputs.OutputOptions.from_cli(parser.parse_args(["--no-plots"])), tmp_path / "b")
    assert set(plain["files"]) == {"peak_strain_vtu"}
    with pytest.raises(ValueError, match="--frames must be a positive integer"):
        outputs.OutputOptions.from_cli(parser.parse_args(["--animate", "--frames", "0"]))
