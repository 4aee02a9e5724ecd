"""Parametric planforms: the families' geometry, their errors, the mesh command, morphology sweeps."""

import json
import logging

import numpy as np
import pytest

from flapwing import meshes
from flapwing.modal import planforms
from flapwing.modal.outline_io import read_outline
from flapwing.modal.planforms import ParametricPlanform, ellington, polygon_r2, rectangle, tapered
from flapwing.rom.cli import main
from flapwing.rom.sweep import case_id, expand, run_sweep, store
from flapwing.rom.sweep.cases import PLANFORM, _structural_key

SPAN = 0.05


def span_of(outline) -> float:
    return float(np.ptp(outline.points[:, 1]))


@pytest.mark.parametrize("aspect_ratio", [2.0, 3.5, 8.0])
@pytest.mark.parametrize("r2", [0.46, 0.51, 0.6, 0.66])
def test_ellington_area_span_aspect_ratio_r2(aspect_ratio, r2):
    o = ellington(SPAN, aspect_ratio, r2)
    assert span_of(o) == SPAN and o.points[:, 1].min() == 0.0
    assert SPAN**2 / o.area == pytest.approx(aspect_ratio, rel=1e-12)       # S = R² / AR exactly
    assert polygon_r2(o.points) == pytest.approx(r2, abs=1e-10)              # Brent, xtol 1e-12
    assert o.leading_edge[0] and o.leading_edge[int(np.argmax(o.points[:, 1]))]  # root to tip


def test_ellington_is_the_shipped_construction():
    """The family with the hawkmoth's parameters gives the shipped outline: bit for bit on the
    machine that wrote it, within 1e-15 m elsewhere (the last bits of the root finder and the math
    library: 6e-17 m on an AMD EPYC against the file written on an Intel Xeon)."""
    shipped = read_outline(meshes.outline_path("hawkmoth"))
    o = ellington(48.5e-3, 2.65, 0.51)
    assert o.points.shape == shipped.points.shape
    assert np.abs(o.points - shipped.points).max() <= 1e-15
    assert np.array_equal(o.leading_edge, shipped.leading_edge)


@pytest.mark.parametrize("family, kwargs, area", [
    ("rectangle", {"chord": 0.02}, SPAN * 0.02),
    ("rectangle", {"aspect_ratio": 2.5}, SPAN * 0.02),
    ("tapered", {"chord": 0.02, "taper": 0.5}, SPAN * 0.015),
    ("tapered", {"aspect_ratio": 4.0, "taper": 0.25}, SPAN**2 / 4.0),
    ("ellington", {"aspect_ratio": 3.0, "r2": 0.55}, SPAN**2 / 3.0),
])
def test_family_area_span_and_mean_chord(family, kwargs, area):
    p = ParametricPlanform(family, SPAN, **kwargs)
    o = p.outline()
    assert o.area == pytest.approx(area, rel=1e-12) and p.area == pytest.approx(area, rel=1e-12)
    assert span_of(o) == pytest.approx(SPAN, rel=1e-15)
    assert p.mean_chord == pytest.approx(o.area / SPAN, rel=1e-12)
    assert o.points[0].tolist() == [0.0, 0.0] and o.leading_edge[0]


def test_tapered_and_rectangle_shapes():
    t = tapered(SPAN, 0.02, 0.4)
    assert t.points.tolist() == [[0.0, 0.0], [0.02, 0.0], [0.4 * 0.02, SPAN], [0.0, SPAN]]
    assert t.leading_edge.tolist() == [True, False, False, True]
    assert np.array_equal(tapered(SPAN, 0.02, 1.0).points, rectangle(SPAN, 0.02).points)


@pytest.mark.parametrize("kwargs, match", [
    ({"family": "ellington", "span": SPAN, "aspect_ratio": 3.0, "r2": 0.7}, r"r2 must be in \[0.46, 0.66\].*got 0.7"),
    ({"family": "ellington", "span": SPAN, "aspect_ratio": 3.0, "r2": 0.3}, r"r2 must be in .*got 0.3"),
    ({"family": "ellington", "span": SPAN, "aspect_ratio": 0.0, "r2": 0.5}, r"aspect_ratio must be positive.*got 0.0"),
    ({"family": "ellington", "span": SPAN, "aspect_ratio": -2.0, "r2": 0.5}, r"aspect_ratio must be positive"),
    ({"family": "ellington", "span": SPAN, "aspect_ratio": 3.0}, r"'ellington' needs r2"),
    ({"family": "ellington", "span": -1.0, "aspect_ratio": 3.0, "r2": 0.5}, r"span must be a positive length.*-1.0"),
    ({"family": "rectangle", "span": SPAN, "chord": 0.02, "r2": 0.5}, r"'rectangle' takes no r2"),
    ({"family": "rectangle", "span": SPAN, "chord": 0.02, "aspect_ratio": 2.0}, r"one of chord or aspect_ratio, not both"),
    ({"family": "tapered", "span": SPAN, "chord": 0.02, "taper": 1.5}, r"taper must be in \(0, 1\].*1.5"),
    ({"family": "tapered", "span": SPAN, "chord": 0.02, "taper": 0.0}, r"taper must be in"),
    ({"family": "tapered", "span": SPAN, "chord": 0.02}, r"'tapered' needs taper"),
    ({"family": "oval", "span": SPAN}, r"unknown planform family 'oval'"),
    ({"family": "ellington", "span": float("nan"), "aspect_ratio": 3.0, "r2": 0.5}, r"span must be"),
])
def test_bad_parameters_one_clear_line(kwargs, match):
    with pytest.raises(ValueError, match=match) as info:
        ParametricPlanform(**kwargs)
    assert "\n" not in str(info.value)


def test_r2_range_is_where_the_beta_model_has_a_finite_tapering_chord():
    lo, hi = planforms.R2_RANGE
    for r2 in (lo, hi):
        _, p, q = planforms.beta_exponents(r2)
        assert p >= 1.0 and q > 1.0  # c(r) -> 0 at both ends (before the root cut)
    assert planforms.beta_exponents(lo - 0.01)[1] < 1.0


# ------------------------------------------------------------------------------------------ the CLI

def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_mesh_ellington_and_tapered(capsys, tmp_path):
    target = tmp_path / "wing.msh"
    argv = ("mesh", "ellington", "--span", SPAN, "--aspect-ratio", 3.0, "--r2", 0.55, "-o", target, "--json")
    code, out, _ = run(capsys, *argv)
    res = json.loads(out)
    assert code == 0 and target.exists() and res["n_triangles"] > 100
    assert res["area_m2"] == pytest.approx(SPAN**2 / 3.0, rel=1e-12)
    assert res["element_size_m"] == pytest.approx(SPAN / 3.0 / 5, rel=1e-12)
    code, _, err = run(capsys, *argv)
    assert code == 2 and "--overwrite" in err and len(err.strip().splitlines()) == 1
    assert run(capsys, *argv, "--overwrite")[0] == 0
    code, out, _ = run(capsys, "mesh", "tapered", "--span", SPAN, "--chord", 0.02, "--taper", 0.5, "-o",
                       tmp_path / "t.msh", "--json")
    assert code == 0 and json.loads(out)["area_m2"] == pytest.approx(SPAN * 0.015, rel=1e-12)


@pytest.mark.parametrize("argv, match", [
    (("ellington", "--span", SPAN, "--aspect-ratio", 3.0, "--r2", 0.8), "mesh ellington: --r2 must be in [0.46, 0.66]"),
    (("ellington", "--span", SPAN, "--aspect-ratio", 3.0), "mesh ellington: planform 'ellington' needs r2"),
    (("ellington", "--aspect-ratio", 3.0, "--r2", 0.5), "mesh ellington needs --span, --aspect-ratio and --r2"),
    (("tapered", "--span", SPAN, "--chord", 0.02, "--taper", 2.0), "mesh tapered: --taper must be in (0, 1]"),
    (("rectangle", "--span", SPAN, "--chord", 0.02, "--r2", 0.5), "'rectangle' takes no r2"),
])
def test_mesh_family_errors_are_one_line(capsys, tmp_path, argv, match):
    code, _, err = run(capsys, "mesh", *argv, "-o", tmp_path / "w.msh")
    assert code == 2 and match in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "w.msh").exists()


# ------------------------------------------------------------------------------------------ sweeps

MORPHOLOGY = {"base": {"model": "dbet", "planform": "ellington", "span": SPAN, "wingbeats": 2, "max_wingbeats": 2,
                       "retain": 2},
              "grid": {"aspect_ratio": [3.0, 4.0], "r2": [0.5, 0.56]}}


def test_planform_defaults_keep_old_case_ids_and_cache_keys():
    case = expand({"cases": [{"f1_hz": 40.0}]})[0]  # pinned in test_sweep.py since version 0.1
    assert case["planform"] == "mesh" and all(case[k] is None for k in PLANFORM if k != "planform")
    old = {k: v for k, v in case.items() if k not in PLANFORM}
    assert case_id(case) == case_id(old) == "8554dee60ed2c2da"
    assert _structural_key(case) == _structural_key(old)
    aspect = [c for c in expand(MORPHOLOGY)]
    assert len({_structural_key(c) for c in aspect}) == 4
    coarser = expand({**MORPHOLOGY, "base": {**MORPHOLOGY["base"], "element_size": 0.005}})
    assert not {_structural_key(c) for c in aspect} & {_structural_key(c) for c in coarser}


@pytest.mark.parametrize("case, match", [
    ({"r2": 0.5}, "r2 set, but planform = 'mesh'"),
    ({"planform": "ellington", "span": SPAN, "aspect_ratio": 3.0}, "'ellington' needs r2"),
    ({"planform": "ellington", "span": SPAN, "aspect_ratio": 3.0, "r2": 0.9}, "r2 must be in"),
    ({"planform": "ellipse", "span": SPAN}, "planform = 'ellipse', expected 'mesh'"),
    ({"planform": "tapered", "span": SPAN, "chord": -0.01, "taper": 0.5}, "chord = -0.01, expected a positive"),
])
def test_bad_planform_cases_refused_before_running(case, match):
    with pytest.raises(ValueError, match=match.replace("(", r"\(").replace(")", r"\)")):
        expand({"cases": [case]})


def test_morphology_sweep_caches_each_geometry_once_and_resumes(tmp_path, monkeypatch, caplog):
    out = tmp_path / "morph"
    s = run_sweep(MORPHOLOGY, out, workers=1, progress=False)
    assert (s.cases, s.completed, s.failed) == (4, 4, 0)
    cached = sorted((out / "modal").glob("*.npz"))
    assert len(cached) == 4
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 5 and "aspect_ratio" in rows[0] and "ellington" in rows[1]
    # every case's record is dropped: the resume flies them again, but solves nothing
    for p in (out / "cases").iterdir():
        p.unlink()
    stamps = {p: p.stat().st_mtime_ns for p in cached}

    def no_solve(*_):
        raise AssertionError("a cached wing was solved again")

    monkeypatch.setattr(store, "modal_model_for", no_solve)
    again = run_sweep(MORPHOLOGY, out, workers=1, progress=False)
    assert (again.completed, again.skipped) == (4, 0)
    assert stamps == {p: p.stat().st_mtime_ns for p in cached}
    # a damaged cache file is solved again (with a warning), the others are not
    monkeypatch.undo()
    cached[0].write_bytes(b"not a model")
    for p in (out / "cases").iterdir():
        p.unlink()
    with caplog.at_level(logging.WARNING):
        run_sweep(MORPHOLOGY, out, workers=1, progress=False)
    assert "unusable" in caplog.text and cached[0].name in caplog.text
    assert {p: p.stat().st_mtime_ns for p in cached[1:]} == {p: stamps[p] for p in cached[1:]}


def test_wings_solved_on_a_pool_equal_those_solved_here(tmp_path, monkeypatch):
    cases = expand(MORPHOLOGY)
    (tmp_path / "a" / "modal").mkdir(parents=True)
    (tmp_path / "b" / "modal").mkdir(parents=True)
    here = store._base_models(tmp_path / "a", cases, workers=1)
    monkeypatch.setattr(store, "PARALLEL_SOLVES", 2)
    pooled = store._base_models(tmp_path / "b", cases, workers=2)
    assert list(here) == list(pooled) == sorted(_structural_key(c) for c in cases)
    for key in here:
        assert np.array_equal(here[key].omega, pooled[key].omega)
        assert np.array_equal(here[key].dofs, pooled[key].dofs)
        assert here[key].info["planform"] == pooled[key].info["planform"]
    assert sorted(p.name for p in (tmp_path / "b" / "modal").iterdir()) == \
        sorted(p.name for p in (tmp_path / "a" / "modal").iterdir())  # no temporary files left
