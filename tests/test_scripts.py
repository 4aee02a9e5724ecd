"""Scripts are tests: the paper's wings regenerated from their moduli (acceptance of the modal stage), and the
example veined wing."""

import numpy as np
import pytest
from conftest import load_script


def test_paper_wings_frequencies_and_mass():
    """Sec. III / Fig. 6: f1 = 40, 55, 73 Hz and f2 = 74.6, 99 Hz (medium, stiff) within 1.5 %,
    mass 40.0 mg within 0.5 %, on the default mesh. The flexible wing's printed f2 = 52.2 Hz is
    inconsistent with sqrt(E) scaling of the other two (NOTES.md); we check it against the
    scaled value 99 sqrt(7.3e7 / 2.4e8) = 54.6 Hz instead."""
    r = load_script("scripts/paper/paper_wings.py").main()
    w = r["wings"]
    for name in ("flexible", "medium", "stiff"):
        assert abs(w[name]["f1_error"]) < 0.015, (name, w[name])
    for name in ("medium", "stiff"):
        assert abs(w[name]["f2_error"]) < 0.015, (name, w[name])
    assert w["flexible"]["f2_model_hz"] == pytest.approx(99.0 * (7.3e7 / 2.4e8) ** 0.5, rel=0.015)
    assert abs(r["mass_error"]) < 0.005
    # regression pins of this model on this mesh (update deliberately)
    assert w["flexible"]["f1_model_hz"] == pytest.approx(39.8639, rel=1e-4)
    assert w["medium"]["f2_model_hz"] == pytest.approx(74.3083, rel=1e-4)


def test_element_convergence_study_fast():
    r = load_script("scripts/validation/element_convergence.py").main(fast=True)
    arg, mor = r["structured"]["argyris"], r["structured"]["morley"]
    assert 1.2 < arg["rate_f1"] < 2.6 and 1.6 < mor["rate_f1"] < 2.3
    # at equal DOFs (about 700) Argyris is far more accurate than Morley
    assert arg["rows"][-1]["err1"] * 50 < mor["rows"][-1]["err1"]
    assert r["gmsh"][2]["err1"] < 5e-4  # the default size c/5


def test_paper_flights_dbet_reproduces_the_stated_trends():
    """Sec. IV trends that DBET reproduces (VALIDATION.md lists the two it does not): deflection
    and F_x fall with stiffness, power rises with stiffness, tip above root."""
    r = load_script("scripts/paper/paper_flights.py").main("dbet", output=None)["dbet"]
    names = ("flexible", "medium", "stiff")
    tip = [r[n]["tip_te_peak_deflection_m"] for n in names]
    fx = [r[n]["peak_wing_force_n"][0] for n in names]
    power = [r[n]["mean_power_w"] for n in names]
    assert tip[0] > tip[1] > tip[2] and fx[0] > fx[1] > fx[2] and power[0] < power[1] < power[2]
    assert all(r[n]["root_te_peak_deflection_m"] < r[n]["tip_te_peak_deflection_m"] for n in names)
    # regression pins of this model (update deliberately, with VALIDATION.md)
    assert r["flexible"]["tip_te_peak_deflection_m"] == pytest.approx(4.81e-3, rel=2e-3)
    assert r["flexible"]["mean_lift_n"] == pytest.approx(1.659e-3, rel=2e-3)
    assert r["flexible"]["mean_power_w"] == pytest.approx(4.007e-3, rel=2e-3)


# ------------------------------------------------------------------ the example veined wing

def _tube_vein_mass(vein) -> float:
    """∫ ρ A(s) ds of a tapered tube, independently of the FE line quadrature: A = π t (D - t) is
    quadratic in the arc-length fraction for linear D(s), t(s), so Simpson's rule is exact."""
    sec = vein.section
    ends = [v if isinstance(v, tuple) else (v, v) for v in (sec.outer_diameter, sec.wall_thickness)]
    D = np.array([ends[0][0], 0.5 * sum(ends[0]), ends[0][1]])
    t = np.array([ends[1][0], 0.5 * sum(ends[1]), ends[1][1]])
    area = np.pi * t * (D - t)
    length = np.hypot(*np.diff(vein.line.points, axis=0).T).sum()
    return sec.density * length * (area[0] + 4 * area[1] + area[2]) / 6


@pytest.fixture(scope="module")
def veined_example(tmp_path_factory):
    out = tmp_path_factory.mktemp("veined") / "out"
    script = load_script("scripts/examples/veined_wing.py")
    return script, out, script.main(str(out), size=4e-4, wingbeats=3, plots=False)


def test_veined_wing_example_masses_stiffness_and_flight(veined_example):
    """Mass of membrane and veins against closed forms (ρ h S; tapered tubes), veins stiffen every
    mode, the static point stiffness from the modal series Σ φ²/ω² (a lower bound of the compliance,
    converging to it), the flight's time step, and regression pins (coarse mesh, 3 wingbeats)."""
    from flapwing import meshes, modal
    from flapwing.modal.outline_io import read_outline
    from flapwing.modal.veins import read_veins

    script, out, r = veined_example
    source = meshes.outline_path("fruitfly_veined")
    outline, veins = read_outline(source), read_veins(source)
    m = script.MEMBRANE
    assert r["mass_kg"]["membrane"] == pytest.approx(m.density * m.thickness * outline.area, rel=1e-9)
    assert r["mass_kg"]["veins"] == pytest.approx(sum(_tube_vein_mass(v) for v in veins), rel=1e-9)
    f_v, f_m = np.array(r["modes"]["veined_hz"]), np.array(r["modes"]["membrane_hz"])
    assert np.all(f_v > 1.5 * f_m)  # stiff tubes, a light membrane: every mode stiffer (2-3.4 times)

    mesh = modal.read_mesh(out / "wing.msh")
    point = np.array([r["point_stiffness"]["point_m"]])
    many = modal.plate_modes(mesh, m, 40, veins=veins)
    series = np.sum(many.evaluate(point).phi[0] ** 2 / many.omega**2)  # compliance [m/N] of 40 modes
    static = 1.0 / r["point_stiffness"]["veined_n_per_m"]
    assert 0.9 * static < series <= static * (1 + 1e-9)
    # same order as the fruit-fly measurement (0.6 N/m, Wehmann et al. 2019): illustrative properties
    assert 0.2 < r["point_stiffness"]["veined_n_per_m"] < 3.0

    veined = r["flight"]["veined"]
    assert veined["steps_per_wingbeat"] == 100 and veined["substeps"] >= 1
    assert r["resolution_check"]["max_relative_change"] < 1e-2
    assert abs(veined["lift_vs_rigid"]) < 0.05  # the stiff veined wing flies nearly as a rigid one
    # regression pins of this example (update deliberately)
    assert f_v[0] == pytest.approx(1732.0, rel=2e-3) and f_m[0] == pytest.approx(614.1, rel=2e-3)
    assert veined["mean_lift_n"] == pytest.approx(4.39e-6, rel=0.02)
    assert veined["tip_te_peak_deflection_m"] == pytest.approx(8.4e-6, rel=0.05)


def test_veined_wing_example_writes_and_refuses_a_full_folder(veined_example):
    script, out, r = veined_example
    names = {p.name for p in out.iterdir()}
    assert {"summary.json", "wing.msh", "history_veined.csv", "history_membrane_only.csv"} <= names
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert summary["modes"]["veined_hz"] == r["modes"]["veined_hz"] and "flight_full" in summary
    with pytest.raises(ValueError, match="not empty"):
        script.main(str(out), size=4e-4, wingbeats=3)
    with pytest.raises(ValueError, match="model"):
        script.main(str(out.parent / "new"), model="vlm")


def test_modes_figure_draws_the_veins_on_every_panel():
    """One line per vein on every mode panel (gid ``vein:NAME``); a model without veins: none, and
    its title as before."""
    import matplotlib.pyplot as plt

    from flapwing import modal
    from flapwing.modal.export import modes_figure
    from flapwing.modal.vein_lines import VeinLine
    from flapwing.modal.veins import BeamSection, Vein

    mesh = modal.structured_rectangle(0.05, 0.02, 2, 5)
    material = modal.PlateMaterial(7.3e7, 235.5, 0.17e-3)
    veins = [Vein(VeinLine("te", [[0.02, 0.0], [0.02, 0.05]]), BeamSection(1e-6, 1e-6, 1e-5)),
             Vein(VeinLine("mid", [[0.01, 0.0], [0.01, 0.05]]), BeamSection(1e-6, 1e-6, 1e-5))]
    for model, expected in ((modal.plate_modes(mesh, material, 3, veins=veins), ["vein:te", "vein:mid"]),
                            (modal.plate_modes(mesh, material, 3), [])):
        fig = modes_figure(model)
        panels = [ax for ax in fig.axes if ax.get_title()]
        assert len(panels) == 3
        for ax in panels:
            drawn = [line.get_gid() for line in ax.get_lines() if (line.get_gid() or "").startswith("vein:")]
            assert drawn == expected
        te = [line for line in panels[0].get_lines() if line.get_gid() == "vein:te"]
        if te:
            assert np.allclose(te[0].get_xydata(), [[20.0, 0.0], [20.0, 50.0]])  # mm
        title = fig._suptitle.get_text()
        plt.close(fig)
        assert title.endswith("orange: veins") == bool(expected)
