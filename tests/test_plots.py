"""Flight figures: every plot writes a PNG (Agg backend, no windows)."""

import numpy as np
import pytest

from flapwing import modal
from flapwing.rom import plots
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def flight():
    model = modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 2, 5), modal.PlateMaterial(7.3e7, 235.5, 0.17e-3),
                              4)
    settings = FlightSettings(wingbeats=2)
    kin = Kinematics.harmonic()
    return model, {"dbet": fly(model, kin, settings=settings), "vacuum": fly(model, kin, None, settings=settings)}


def _assert_png(path):
    with open(path, "rb") as f:
        data = f.read()
    assert data[:8] == PNG and len(data) > 1000


@pytest.mark.parametrize("plot", [plots.plot_deflection, plots.plot_wing_forces, plots.plot_moments,
                                  plots.plot_inertial_forces, plots.plot_power])
def test_time_history_plots_write_png(flight, plot, tmp_path):
    path = plot(flight[1], tmp_path / "f.png")
    assert path == str(tmp_path / "f.png")
    _assert_png(path)


def test_contours_write_png(flight, tmp_path):
    model, results = flight
    _assert_png(plots.plot_deflection_contours(model, results["dbet"], tmp_path / "c.png", n_frames=3))
    with pytest.raises(ValueError, match="n_frames"):
        plots.plot_deflection_contours(model, results["dbet"], tmp_path / "c.png", n_frames=0)


def test_write_flight_plots_returns_every_figure(flight, tmp_path):
    model, results = flight
    paths = plots.write_flight_plots(model, results, tmp_path / "figs")
    assert set(paths) == {"deflection", "wing_forces", "moments", "inertial_forces", "power",
                          "deflection_contours_dbet", "deflection_contours_vacuum"}
    for name, path in paths.items():
        assert path == str(tmp_path / "figs" / f"{name}.png")
        _assert_png(path)
    with pytest.raises(ValueError, match="non-empty"):
        plots.write_flight_plots(model, {}, tmp_path)


def test_frame_titles():
    assert [plots._frame_title(k, 8) for k in (0, 1, 2, 3)] == ["t = 0", "t = T/8", "t = T/4", "t = 3T/8"]


def test_wing_forces_show_fy_only_when_nonzero(flight, tmp_path, monkeypatch):
    seen = []
    monkeypatch.setattr(plots, "_time_panels", lambda results, path, panels, title: seen.append(len(panels)))
    _, results = flight
    plots.plot_wing_forces(results, tmp_path / "a.png")
    r = results["dbet"]
    assert np.all(r.force_wing[:, 1] == 0)
    fake = type("R", (), {"force_wing": r.force_wing + [0.0, 1e-6, 0.0]})()
    plots.plot_wing_forces({"fy": fake}, tmp_path / "b.png")
    assert seen == [2, 3]


@pytest.mark.parametrize("n, aspect, grid", [(6, 0.4, (1, 6)), (12, 0.4, (2, 6)), (5, 4.0, (5, 1)), (1, 0.4, (1, 1)),
                                             (4, 1.0, (2, 2))])
def test_mode_grid_follows_count_and_aspect(n, aspect, grid):
    from flapwing.modal.export import mode_grid

    assert mode_grid(n, aspect) == grid


@pytest.mark.parametrize("span, chord, n_modes", [(0.05, 0.02, 6), (0.05, 0.02, 12), (0.01, 0.04, 5)])
def test_mode_titles_fit_and_do_not_collide(span, chord, n_modes):
    """Issue 10: 'mode 6: 262.6 Hz' ran off the figure; every title inside the figure, none overlapping."""
    import matplotlib.pyplot as plt

    from flapwing.modal.export import modes_figure

    model = modal.plate_modes(modal.structured_rectangle(span, chord, 4, 6), modal.PlateMaterial(7.3e7, 235.5, 0.17e-3),
                              n_modes)
    fig = modes_figure(model)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    boxes = [ax.title.get_window_extent(renderer) for ax in fig.axes if ax.get_title()]
    plt.close(fig)
    assert len(boxes) == n_modes
    frame = fig.bbox
    for i, b in enumerate(boxes):
        assert frame.x0 <= b.x0 and b.x1 <= frame.x1 and b.y1 <= frame.y1
        assert not any(b.overlaps(c) for c in boxes[i + 1:])
