"""Flying a wing: the modal structure coupled to an aerodynamic model, to a periodic steady state.

:func:`fly` is the entry point: it picks the registered aerodynamic model (:mod:`rom.models`) by
the type of its parameters (DBET, the strip UVLM, vacuum, ...), lets it prepare its geometry, runs
the coupled integrator (:mod:`rom.integrator`) and assembles the last wingbeat's outputs
(:class:`FlightResult`): deflections, the structure's inertial moment M_0 (Eq. 15), forces in the
wing and inertial frames and the power (Eq. 28). Time-step convergence: fourth order,
``tests/test_flight.py``. DBET runs at about 0.4 ms per wingbeat for the paper's case
(BENCHMARKS.md).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np

from .blade_element import DBETParameters
from .integrator import FlightSettings, FlightSetup, LoopResult, WarmStart, flight_setup, run_loop
from .kinematics import Kinematics, period_rotation, period_samples
from .memo import per_mesh
from .models import model_for
from .resolution import MemoryEstimate, check_total_memory, memory_estimate
from .structure import PAPER_RETAINED_MODES, inertial_moment, modal_acceleration, period_mean
from .vacuum import Vacuum

__all__ = ["DeflectionPeak", "DivergenceError", "FlightResult", "FlightSettings", "STATION_CHORD_FRACTION", "fly",
           "station_points"]

log = logging.getLogger(__name__)

#: The root and tip deflection stations are the trailing edge at the innermost and outermost y where
#: the local chord is at least this fraction of the wing's largest chord: "where the chord is real".
#: On the rectangle (and any wing whose end sections are wide) they are the trailing-edge corners
#: y = 0 and y = L of the paper's Fig. 7, unchanged; on a rounded or pointed tip the mesh's extreme y
#: is a point of the clamped leading edge (W = 0), and a fixed span fraction (e.g. 95 %) still has
#: a small chord there (W ∝ chord², so ~1 % of the wing's peak on a pointed taper).
STATION_CHORD_FRACTION = 0.5


@dataclass(frozen=True)
class DeflectionPeak:
    """The largest |W| over the wing (the mesh nodes) in the last wingbeat, signed value and where.

    value [m] (signed W there), x, y [m] (wing frame), time [s], t_over_T [-] (within the wingbeat).
    """

    value: float
    x: float
    y: float
    time: float
    t_over_T: float


class DivergenceError(RuntimeError):
    """The simulation blew up (NaN or runaway deflection); the message says when, which mode, why."""


@dataclass(frozen=True, eq=False)
class FlightResult:
    """Histories of the last wingbeat (n_t samples) and the run's bookkeeping. SI units.

    time (n_t,) [s]; q, dq, ddq (n_t, n_modes); deflection_te_root, deflection_te_tip (n_t,) [m]: W
    at the trailing edge of the root and tip stations ``stations`` (2, 2) [m] (rows root, tip; columns
    x, y; :func:`station_points`: the innermost and outermost y where the chord is half the largest
    chord, y = 0 and L on a rectangle; not the mesh's extreme y, which on a pointed tip is on the
    clamped leading edge); ``peak`` the largest |W| over the wing (:class:`DeflectionPeak`);
    force_wing (n_t, 3) aerodynamic force on the wing, wing frame [N]; force_inertial (n_t, 3)
    the same in the inertial frame [N]; moment_inertial M_0, moment_aero, moment_total (n_t, 3)
    about O, wing frame [N m]; power M_total · Ω (n_t,) [W]; omega_wing (n_t, 3) [rad/s];
    convergence (wingbeats_run,) relative change of q per wingbeat; load_points (n_p, 2) [m],
    point_loads (n_t, n_p, 3) [N] (wing frame), load_cells (n_p, 4): the model's load distribution
    over the last wingbeat (:class:`rom.aero.LoadDistribution`: DBET's blade forces at the strips'
    quarter chord, the strip UVLM's panel forces at the vortex points; they sum to ``force_wing``),
    None for a model without one (vacuum, the 3D UVLM); final_state where the flight ended
    (:class:`rom.integrator.WarmStart`: the start of another flight; None for a model without warm
    starts or a run that diverged).
    """

    time: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    deflection_te_root: np.ndarray
    deflection_te_tip: np.ndarray
    force_wing: np.ndarray
    force_inertial: np.ndarray
    moment_inertial: np.ndarray
    moment_aero: np.ndarray
    moment_total: np.ndarray
    power: np.ndarray
    omega_wing: np.ndarray
    convergence: np.ndarray
    wingbeats_run: int
    converged: bool
    seconds: float
    period: float
    model: str
    info: dict = field(default_factory=dict)
    stations: np.ndarray | None = None
    peak: DeflectionPeak | None = None
    load_points: np.ndarray | None = None
    point_loads: np.ndarray | None = None
    load_cells: np.ndarray | None = None
    final_state: WarmStart | None = None

    def summary(self) -> dict:
        """The JSON summary of ``flapwing fly`` (SI units)."""
        return {
            "model": self.model,
            "tip_te_peak_deflection_m": float(np.abs(self.deflection_te_tip).max()),
            "root_te_peak_deflection_m": float(np.abs(self.deflection_te_root).max()),
            **self._deflection_summary(),
            "peak_wing_force_n": np.abs(self.force_wing).max(axis=0).tolist(),
            "mean_inertial_force_n": period_mean(self.force_inertial).tolist(),
            "mean_lift_n": float(-period_mean(self.force_inertial)[0]),
            "mean_power_w": float(period_mean(self.power)),
            "peak_inertial_moment_nm": np.abs(self.moment_inertial).max(axis=0).tolist(),
            "peak_total_moment_nm": np.abs(self.moment_total).max(axis=0).tolist(),
            "wingbeats_run": int(self.wingbeats_run),
            "converged": bool(self.converged),
            "final_change": float(self.convergence[-1]),
            "convergence": self.convergence.tolist(),
            "seconds": self.seconds,
            "seconds_per_wingbeat": self.seconds / self.wingbeats_run,
            "flapping_frequency_hz": 1.0 / self.period,
            **self.info,
        }

    def _deflection_summary(self) -> dict:
        out = {}
        if self.stations is not None:
            out.update({"root_station_m": self.stations[0].tolist(), "tip_station_m": self.stations[1].tolist(),
                        "root_station_y_m": float(self.stations[0, 1]), "tip_station_y_m": float(self.stations[1, 1]),
                        "station_chord_fraction": STATION_CHORD_FRACTION})
        if self.peak is not None:
            p = self.peak
            out.update({"peak_deflection_m": abs(p.value), "peak_deflection_signed_m": p.value,
                        "peak_deflection_x_m": p.x, "peak_deflection_y_m": p.y, "peak_deflection_time_s": p.time,
                        "peak_deflection_t_over_T": p.t_over_T})
        return out

    def table(self) -> tuple[list[str], np.ndarray]:
        """Column names and the (n_t, n_columns) array written by :meth:`save_history`."""
        n = self.q.shape[1]
        cols = (["t", "t_over_T"] + [f"q{k + 1}" for k in range(n)] + ["w_te_root", "w_te_tip"]
                + ["Fx", "Fy", "Fz", "M0x", "M0y", "M0z", "Maero_x", "Maero_y", "Maero_z",
                   "Mtotal_x", "Mtotal_y", "Mtotal_z", "FX", "FY", "FZ", "power"])
        t0 = self.time[0]
        data = np.column_stack([self.time, (self.time - t0) / self.period, self.q, self.deflection_te_root,
                                self.deflection_te_tip, self.force_wing, self.moment_inertial, self.moment_aero,
                                self.moment_total, self.force_inertial, self.power])
        return cols, data

    def save_history(self, path) -> str:
        """CSV with a header line: ``numpy.genfromtxt(path, delimiter=',', names=True)`` or
        ``pandas.read_csv(path)`` read it in one line."""
        cols, data = self.table()
        np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10e")
        return str(path)


def flight_result(model, setup: FlightSetup, settings: FlightSettings, loop: LoopResult, label: str,
                  info: dict) -> FlightResult:
    """Assemble the last wingbeat's outputs (or raise DivergenceError) from the integrator's loop."""
    s, n_steps, dt, period, kinematics = setup.structure, setup.n_steps, setup.dt, setup.period, setup.kinematics
    run, changes = loop.run, loop.history.changes
    if loop.status in (1, 2):
        raise DivergenceError(_divergence_message(s, kinematics, loop.status, run, loop.step, loop.mode, period, dt))
    if loop.status == 3 and settings.wingbeats is None:
        log.warning("no periodic steady state after %d wingbeats (last change %.3g > tolerance %.3g)",
                    run, changes[run - 1], setup.tol)
    hist_q, hist_dq = loop.history.q, loop.history.dq
    force, m_aero = loop.history.loads[:, :3].copy(), loop.history.loads[:, 3:].copy()
    t_out = (run - 1) * period + np.arange(n_steps) * dt
    kin_out = period_samples(kinematics, n_steps, dt)
    W, dW = kin_out.angular_velocity, kin_out.angular_acceleration
    ddq = modal_acceleration(s, W, dW, hist_q, hist_dq, loop.history.Q)
    m0 = inertial_moment(s, W, dW, hist_q, hist_dq, ddq)
    m_total = m0 - m_aero
    rot = period_rotation(kinematics, n_steps, dt)  # at the samples above, not a second evaluation
    stations = station_points(model)
    phi_te = model.evaluate(stations).phi[:, :s.n_modes]
    return FlightResult(
        time=t_out, q=hist_q.copy(), dq=hist_dq.copy(), ddq=ddq,
        deflection_te_root=hist_q @ phi_te[0], deflection_te_tip=hist_q @ phi_te[1],
        force_wing=force, force_inertial=np.einsum("tij,tj->ti", rot, force),
        moment_inertial=m0, moment_aero=m_aero, moment_total=m_total,
        power=np.einsum("ti,ti->t", m_total, W), omega_wing=W.copy(), convergence=changes[:run].copy(),
        wingbeats_run=run, converged=bool(changes[run - 1] < settings.tolerance), seconds=loop.seconds,
        period=period, model=label,
        info={"n_modes": s.n_modes, "substeps": setup.n_sub, "steps_per_wingbeat": n_steps, **info},
        stations=stations, peak=deflection_peak(model, t_out, hist_q, period), final_state=loop.final,
    )


def deflection_peak(model, time: np.ndarray, q: np.ndarray, period: float) -> DeflectionPeak:
    """The largest |W| = |Σ_k φ_k(node) q_k(t)| over the mesh nodes and the samples ``time`` (n_t,) [s]
    of the modal coordinates ``q`` (n_t, n_modes), with its node and time (first of equal maxima).

    Nodes, not a finer sample: the nodal values are DOFs (no evaluation), and on the shipped meshes
    the peak of a refined sample exceeds it by much less than the temporal sampling error
    (``tests/test_stations.py``).
    """
    phi = model.nodal_shapes[:, :q.shape[1]]  # (n_nodes, n_modes)
    w = q @ phi.T  # (n_t, n_nodes) [m]
    it, node = np.unravel_index(int(np.argmax(np.abs(w))), w.shape)
    x, y = model.mesh.points[node]
    return DeflectionPeak(float(w[it, node]), float(x), float(y), float(time[it]),
                          float((time[it] - time[0]) / period))


def fly(model, kinematics: Kinematics, aero=DBETParameters(), *, n_modes: int | None = PAPER_RETAINED_MODES,
        damping=None, settings: FlightSettings = FlightSettings(),
        start: WarmStart | None = None) -> FlightResult:
    """Fly a :class:`modal.ModalModel` with prescribed ``kinematics``.

    Parameters
    ----------
    model : modal model (from :func:`modal.load` or :func:`modal.plate_modes`).
    kinematics : roll, pitch, yaw signals (:class:`rom.kinematics.Kinematics`).
    aero : the parameters of a registered aerodynamic model: :class:`DBETParameters` (default,
        Table II), :class:`rom.uvlm2d.UVLMParameters` for the quasi-3D UVLM, or None (or
        :class:`rom.vacuum.Vacuum`) for a flight in vacuum.
    n_modes : retained modes (paper: 2); None keeps all modes of the model.
    damping : modal damping ratio ζ, one value or one per mode; None (default): the model's measured
        ratios (a modal file of ``flapwing modes-import``), else the paper's 0.05.
    settings : time integration (:class:`FlightSettings`); steps per wingbeat default to the model's
        Table II value (100 for DBET and vacuum, 200 for UVLM).
    start : a warm start, another flight's ``final_state`` (e.g. a neighbouring case of a sweep, or
        :meth:`rom.integrator.WarmStart.blend` of two): the run begins from that periodic state, not
        from rest, and still runs to ``settings.tolerance``, its first wingbeat measured against the
        orbit the start predicts (``convergence[0]``; one wingbeat when the prediction holds). Ignored
        (from rest) when it does not fit this flight (another model, steps per wingbeat, number of
        modes or lattice size), for a fixed number of ``settings.wingbeats`` (counted from rest), or
        when the model takes none (the 3D UVLM for now).
    """
    params = Vacuum() if aero is None else aero
    aero_model = model_for(params)
    setup = flight_setup(model, kinematics, n_modes, damping, settings, default_steps=aero_model.default_steps)
    check_flight_memory(aero_model, model, params, setup, settings.max_memory_gb)
    prepared = aero_model.prepare(model, params, setup)
    loop = run_loop(setup, prepared, cache=aero_model.cacheable, model=aero_model.name,
                    warm_start=aero_model.warm_start, start=start)
    result = flight_result(model, setup, settings, loop, aero_model.name,
                           {**prepared.info, "warm_start": loop.warm})
    dist = aero_model.load_distribution(prepared, setup, result) if aero_model.load_distribution else None
    if dist is None:
        return result
    return replace(result, load_points=dist.points, point_loads=dist.loads, load_cells=dist.cells)


def result_memory_estimate(model, setup: FlightSetup) -> float:
    """Bytes :func:`flight_result` allocates beyond the integrator's share of the result's columns
    (:func:`rom.resolution.memory_estimate`): the output-step kinematics and rotations, q, q̇ and q̈
    again, the moments' temporaries, and |W| at every mesh node and output step for the peak
    deflection (:func:`deflection_peak`, (n_steps, n_nodes) twice)."""
    n_nodes = float(np.shape(model.mesh.points)[0])
    return 8.0 * setup.n_steps * (30.0 + 4.0 * setup.structure.n_modes + 2.0 * n_nodes)


def check_flight_memory(aero_model, model, params, setup: FlightSetup, limit_gb: float) -> float:
    """Refuse (ValueError, one line naming --max-memory-gb) a flight whose estimated peak memory exceeds
    ``limit_gb`` GiB, before the model allocates anything; returns the estimate [B]. The sum of the
    integrator's arrays (:func:`rom.resolution.memory_estimate`), the result's
    (:func:`result_memory_estimate`) and the model's (:attr:`rom.aero.AeroModel.memory_estimate`,
    from sizes only)."""
    own = aero_model.memory_estimate(model, params, setup) if aero_model.memory_estimate is not None else None
    if own is not None and not isinstance(own, MemoryEstimate):
        own = MemoryEstimate(aero_model.name, (("model", float(own)),))
    loop = MemoryEstimate("integrator and results", (
        ("kinematics samples and histories", memory_estimate(setup.n_steps, setup.n_sub, setup.structure.n_modes)),
        ("results", result_memory_estimate(model, setup))))
    return check_total_memory([own, loop], limit_gb)


def station_points(model, chord_fraction: float = STATION_CHORD_FRACTION) -> np.ndarray:
    """(2, 2) trailing-edge points [m] of the root and tip deflection stations (rows root, tip; columns
    x, y): the innermost and outermost y where the local chord is ``chord_fraction`` of the largest
    chord (the mesh's extreme y where the end section is wider), and x the largest x of the planform
    there (:meth:`modal.PlanarMesh.chord_sections`). The chord is piecewise linear in y between the
    boundary vertices' y, so the crossings are exact. Remembered per mesh (the scaled wings of a
    sweep share theirs)."""
    mesh = model.mesh
    if not 0.0 < chord_fraction <= 1.0:
        raise ValueError(f"chord_fraction must be in (0, 1], got {chord_fraction!r}")
    return per_mesh(mesh, ("stations", chord_fraction), lambda m: _station_points(m, chord_fraction)).copy()


def _station_points(mesh, chord_fraction: float) -> np.ndarray:
    yb = np.unique(mesh.points[np.unique(mesh.boundary_edges()), 1])  # (n,) breakpoints, ascending
    x_le, x_te = mesh.chord_sections(yb)
    chord = x_te - x_le
    target = chord_fraction * chord.max()
    ok = np.flatnonzero(chord >= target * (1.0 - 1e-12))

    def crossing(i, j):  # y between breakpoints i (chord >= target) and j (chord < target)
        return yb[i] + (target - chord[i]) / (chord[j] - chord[i]) * (yb[j] - yb[i])

    i0, i1 = ok[0], ok[-1]
    ys = np.array([yb[i0] if i0 == 0 else crossing(i0, i0 - 1),
                   yb[i1] if i1 == yb.size - 1 else crossing(i1, i1 + 1)])
    _, x_station = mesh.chord_sections(ys)
    return np.column_stack([x_station, ys])


def _divergence_message(structure, kinematics, status, wingbeat, step, mode, period, dt) -> str:
    t = wingbeat * period + (step + 1) * dt
    what = "non-finite state (NaN/inf)" if status == 1 else "runaway deflection (larger than the wing)"
    kin = kinematics.evaluate(np.linspace(0, period, 400, endpoint=False))
    soft = structure.softened_stiffness(kin.angular_velocity)  # (n_t, n_modes)
    spin = float(np.sqrt((kin.angular_velocity[:, :2] ** 2).sum(axis=1)).max())
    unstable = [k for k in range(structure.n_modes) if soft[:, k].min() < 0]
    if unstable:
        k = mode if mode in unstable else unstable[0]
        why = (f"centrifugal softening: ω_{k + 1}² - (Ω_x² + Ω_y²) < 0 during {100 * np.mean(soft[:, k] < 0):.0f} % "
               f"of the stroke (ω_{k + 1} = {structure.omega[k]:.4g} rad/s < max sqrt(Ω_x² + Ω_y²) = {spin:.4g} "
               "rad/s): the wing is too soft for these kinematics")
    else:
        why = (f"every mode stays stiffer than the flapping spin (max sqrt(Ω_x² + Ω_y²) = {spin:.4g} rad/s), so "
               "the loads are too large for this wing (the small-deflection model no longer holds, e.g. near "
               "a resonance) or the coupling is unstable: try more steps per wingbeat")
    return f"simulation diverged at t = {t:.6g} s (wingbeat {wingbeat + 1}), mode {mode + 1}: {what}; {why}"
