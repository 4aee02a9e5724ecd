"""Side by side: the 3D ring-vortex UVLM (rom/uvlm3d/) and PteraSoftware 5.1 on the paper's rigid wing.

    pip install -e ".[peers]"                                   # PteraSoftware >= 5.1 (best in its own venv)
    python scripts/peers/peer_pterasoftware.py OUT_DIR          # full case, about 5-10 min on 2 cores
    python scripts/peers/peer_pterasoftware.py OUT_DIR --fast   # 10 x 5 panels, 2 wingbeats, one free stream

The case: the rigid, flat 5 x 2 cm rectangle (leading edge on x = 0, root on the flapping axis),
Table I kinematics, which are sinusoidal and so expressed exactly in PteraSoftware: roll
α = 60° sin(2π f t) about the inertial X axis, pitch β = 45° sin(2π f t + 90°) about the once
rotated y axis, f = 10 Hz, rotation point the leading edge of the root (PteraSoftware's
``WingMovement`` angles ``angles_Gs_to_Wn_ixyz``, intrinsic x-y'-z'', the same R = Rx(α) Ry(β) Rz(γ)
as rom/kinematics.py; checked at every step by comparing the two codes' panel corners). 20
chordwise x 10 spanwise uniform panels, 72 steps per wingbeat, 3 wingbeats from rest, free wake,
whole wake kept, ρ = 1.18 kg/m³ (Table II, rom.aero.AIR_DENSITY).

PteraSoftware needs a non-zero free stream (its ``OperatingPoint.vCg__E`` must be positive): it
flies the wing at speed V along its geometry -x, i.e. the air moves along +X, the flapping axis,
which in this project's frames (lift = -F_X) is an axial climb at V. Ours flies the same V in the
same direction (``freestream_direction=(1, 0, 0)``, the CLI's ``--freestream-speed V
--freestream-elevation-deg 90``) and also V = 0 (true hover). V is given as a fraction of the
flapping tip speed U_tip = 2π f Φ L = 3.29 m/s (Φ = 60° in radians, L = 5 cm).

Compared, per wingbeat: mean lift -F_X (inertial) and the peak |F_z| (wing frame, the plate
normal), ours / PteraSoftware - 1 of both, the F_z time histories (CSV and PNG in OUT_DIR, with
summary.json) and the wall time per wingbeat of each code on this machine (PteraSoftware:
``solver.run`` only, its per-step geometry set-up reported apart; ours: the compiled lattice loop
``simulate_wing``, and the whole ``fly(..., UVLM3DParameters)`` of ``flapwing fly --model uvlm3d``
on a 7.3e11 Pa plate).

Diagnostics (ours, at the first free stream) isolate the differences: Ω half a step back,
PteraSoftware's bound-vortex core, PteraSoftware's load formula applied post hoc to our
circulation, other wake cores (VALIDATION.md; scripts/peers/peer_pterasoftware_budget.py takes the
difference apart completely). ``main()`` returns the numbers (dict); plotting and
writing only when ``out`` is given; ``--timing`` only times both codes (BENCHMARKS.md).
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import logging
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from flapwing.rom.aero import AIR_DENSITY
from flapwing.rom.kinematics import TABLE_I, Kinematics
from flapwing.rom.uvlm3d import UVLM3DParameters, planform_lattice, simulate_wing
from flapwing.rom.uvlm3d.segments import segment_count, spanwise_segment
from flapwing.rom.uvlm3d.standalone import velocity_field

SPAN, CHORD = 0.05, 0.02  #: the paper's wing [m]
FREQUENCY_HZ = TABLE_I["frequency_hz"]
#: flapping tip speed 2π f Φ L [m/s] (Φ the roll amplitude [rad])
TIP_SPEED = 2.0 * np.pi * FREQUENCY_HZ * np.radians(TABLE_I["roll_amplitude_deg"]) * SPAN
#: the air's direction in the inertial frame for PteraSoftware's alpha = beta = 0: along +X
FREESTREAM_DIRECTION = (1.0, 0.0, 0.0)
#: PteraSoftware 5.1's initial core radius of every ring vortex, bound and wake, as a fraction of the
#: wing's standard mean chord (``wing_r_c0 = 0.03 * standard_mean_chord`` in its unsteady solver; its
#: wake cores then grow with age, r_c² = r_c0² + 4 λ (ν + a |Γ|) age, λ = 1.25643, a = 1e-4)
PTERA_BOUND_CORE = 0.03


def uvlm3d_sha256() -> str:
    """SHA-256 of the source files of the flapwing.rom.uvlm3d package (by name, in order): provenance."""
    from flapwing.rom import uvlm3d

    digest = hashlib.sha256()
    for path in sorted(Path(uvlm3d.__file__).parent.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def require_pterasoftware():
    """Import PteraSoftware >= 5.1 or raise ImportError saying how to install it."""
    try:
        import pterasoftware as ps
    except ImportError as e:
        raise ImportError('PteraSoftware is not installed: pip install -e ".[peers]" (or pip install '
                          '"pterasoftware>=5.1")') from e
    v = _version("pterasoftware")
    if tuple(int(p) for p in v.split(".")[:2]) < (5, 1):
        raise ImportError(f"PteraSoftware >= 5.1 is needed, found {v}")
    return ps


def _version(name: str) -> str:
    from importlib.metadata import version

    return version(name)


def _check_case(nc: int, ns: int, steps: int, wingbeats: int, speed: float) -> None:
    for name, v in (("chordwise_panels", nc), ("spanwise_panels", ns), ("steps_per_wingbeat", steps),
                    ("wingbeats", wingbeats)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name} must be a positive integer, got {v!r}")
    if not (np.isfinite(speed) and speed >= 0):
        raise ValueError(f"freestream speed must be finite and >= 0 [m/s], got {speed!r}")


def ptera_problem(ps, nc: int, ns: int, steps: int, wingbeats: int, speed: float):
    """The PteraSoftware UnsteadyProblem of the case (module docstring); speed > 0 [m/s]."""
    period = 1.0 / FREQUENCY_HZ
    airfoil = ps.geometry.airfoil.Airfoil("naca0012")  # only its (flat) mean camber line is meshed
    root = ps.geometry.wing_cross_section.WingCrossSection(airfoil=airfoil, num_spanwise_panels=ns, chord=CHORD,
                                                           spanwise_spacing="uniform")
    tip = ps.geometry.wing_cross_section.WingCrossSection(airfoil=airfoil, num_spanwise_panels=None, chord=CHORD,
                                                          Lp_Wcsp_Lpp=(0.0, SPAN, 0.0))
    wing = ps.geometry.wing.Wing(wing_cross_sections=[root, tip], name="paper wing", num_chordwise_panels=nc,
                                 chordwise_spacing="uniform")
    airplane = ps.geometry.airplane.Airplane(wings=[wing], name="rigid paper wing")
    sections = [ps.movements.wing_cross_section_movement.WingCrossSectionMovement(base_wing_cross_section=c)
                for c in (root, tip)]
    flap = ps.movements.wing_movement.WingMovement(
        base_wing=wing, wing_cross_section_movements=sections,
        ampAngles_Gs_to_Wn_ixyz=(TABLE_I["roll_amplitude_deg"], TABLE_I["pitch_amplitude_deg"], 0.0),
        periodAngles_Gs_to_Wn_ixyz=(period, period, 0.0),
        phaseAngles_Gs_to_Wn_ixyz=(TABLE_I["roll_phase_deg"], TABLE_I["pitch_phase_deg"], 0.0))
    plane_motion = ps.movements.airplane_movement.AirplaneMovement(base_airplane=airplane, wing_movements=[flap])
    op = ps.operating_point.OperatingPoint(rho=AIR_DENSITY, vCg__E=speed, alpha=0.0, beta=0.0)
    op_motion = ps.movements.operating_point_movement.OperatingPointMovement(base_operating_point=op)
    movement = ps.movements.movement.Movement(airplane_movements=[plane_motion], operating_point_movement=op_motion,
                                              delta_time=period / steps, num_steps=steps * wingbeats)
    return ps.problems.UnsteadyProblem(movement=movement, only_final_results=False)


def ptera_hover(nc: int, ns: int, steps: int, wingbeats: int, speed: float) -> dict:
    """Fly the case in PteraSoftware (free wake). Returns time (n,) [s], force_inertial (n, 3) [N] (its
    geometry axes = our inertial X-Y-Z), force_wing (n, 3) [N] (its wing axes = our wing frame), the
    panel corners (n, nc + 1, ns + 1, 3) [m], setup_s and run_s [s]."""
    _check_case(nc, ns, steps, wingbeats, speed)
    if speed <= 0:
        raise ValueError(f"PteraSoftware needs a positive free stream, got {speed!r} m/s")
    ps = require_pterasoftware()
    logging.getLogger("pterasoftware").setLevel(logging.ERROR)
    t0 = time.perf_counter()
    problem = ptera_problem(ps, nc, ns, steps, wingbeats, speed)
    solver = ps.unsteady_ring_vortex_lattice_method.UnsteadyRingVortexLatticeMethodSolver(unsteady_problem=problem)
    t1 = time.perf_counter()
    solver.run(prescribed_wake=False, calculate_streamlines=False, show_progress=False)
    t2 = time.perf_counter()
    n = steps * wingbeats
    f_in, f_wing, corners = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, nc + 1, ns + 1, 3))
    for k, sp in enumerate(problem.steady_problems):
        w = sp.airplanes[0].wings[0]
        f = np.sum([p.forces_GP1 for p in np.ravel(w.panels)], axis=0)
        f_in[k] = f
        f_wing[k] = [f @ np.asarray(w.WnX_G), f @ np.asarray(w.WnY_G), f @ np.asarray(w.WnZ_G)]
        corners[k] = panel_corner_grid(w.panels)
    return {"time": np.arange(n) / (steps * FREQUENCY_HZ), "force_inertial": f_in, "force_wing": f_wing,
            "corners": corners, "setup_s": t1 - t0, "run_s": t2 - t1}


def panel_corner_grid(panels) -> np.ndarray:
    """(nc + 1, ns + 1, 3) panel corners [m] from PteraSoftware's (nc, ns) Panels (front-left is the
    leading, inboard corner)."""
    nc, ns = panels.shape
    g = np.zeros((nc + 1, ns + 1, 3))
    for i in range(nc):
        for j in range(ns):
            p = panels[i, j]
            g[i, j], g[i, j + 1] = p.Flpp_GP1_CgP1, p.Frpp_GP1_CgP1
            g[i + 1, j], g[i + 1, j + 1] = p.Blpp_GP1_CgP1, p.Brpp_GP1_CgP1
    return g


def our_case(nc: int, ns: int, steps: int, wingbeats: int, speed: float, core_radius: float = 0.2,
             velocity_lag: float = 0.0, wake_length: int | None = None, wake_viscosity: float = 0.0) -> tuple:
    """Our side of the case: n steps, dt [s], t (n,) [s], R (n, 3, 3) wing -> inertial, Ω (n, 3) [rad/s]
    (wing frame, at t - velocity_lag dt), the rigid flat lattice, UVLM3DParameters (free stream
    ``speed`` [m/s] along +X, wake rows kept ``wake_length``, None: all; ``wake_viscosity`` [m²/s])."""
    _check_case(nc, ns, steps, wingbeats, speed)
    n = steps * wingbeats
    dt = 1.0 / (steps * FREQUENCY_HZ)
    t = np.arange(n) * dt
    kin = Kinematics.harmonic()
    rot = kin.rotation(t)
    omega = kin.evaluate(t - velocity_lag * dt).angular_velocity
    y = np.linspace(0.0, SPAN, ns + 1)
    lattice = planform_lattice(y, np.zeros_like(y), np.full_like(y, CHORD), nc)
    params = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, core_radius=core_radius,
                              freestream_speed=speed, freestream_direction=FREESTREAM_DIRECTION,
                              wake_length=wake_length, wake_viscosity=wake_viscosity)
    return n, dt, t, rot, omega, lattice, params


def ours_hover(nc: int, ns: int, steps: int, wingbeats: int, speed: float, core_radius: float = 0.2,
               velocity_lag: float = 0.0, bound_core: float | None = None, wake_length: int | None = None,
               wake_viscosity: float = 0.0) -> dict:
    """Fly the case in rom/uvlm3d/ on the exactly rigid, flat lattice (``simulate_wing``), free stream
    ``speed`` [m/s] along +X. ``velocity_lag`` (fraction of a step) evaluates Ω at t - lag dt (a
    diagnostic: PteraSoftware's kinematic velocity is the backward difference of the panel positions,
    i.e. taken half a step back). ``bound_core`` (a diagnostic, fraction of the mean chord): the
    bound segments' core (``UVLM3DParameters.bound_core``; PteraSoftware's bound rings have a core of
    0.03 mean chords, :data:`PTERA_BOUND_CORE`). ``wake_length``: wake rows kept (None: all); ``wake_viscosity`` [m²/s]:
    the wake's cores grow with age (UVLM3DParameters). Returns time, force_inertial, force_wing (n, 3) [N], corners (n, nc +
    1, ns + 1, 3) [m] (inertial), run_s [s] (after a warm-up call that loads the compiled kernels)."""
    n, dt, t, rot, omega, lattice, params = our_case(nc, ns, steps, wingbeats, speed, core_radius, velocity_lag,
                                                     wake_length, wake_viscosity)
    if bound_core is not None:
        params = replace(params, bound_core=float(bound_core))
    warm = min(n, steps)  # warm-up, long enough to reach the parallel kernels: load or compile them untimed
    simulate_wing(lattice, dt, warm, rot[:warm], omega=omega[:warm], params=params)
    t0 = time.perf_counter()
    h = simulate_wing(lattice, dt, n, rot, omega=omega, params=params)
    run_s = time.perf_counter() - t0
    corners = np.einsum("tij,abj->tabi", rot, np.concatenate([lattice.corners[0, :, :, :2],
                                                                np.zeros(lattice.corners.shape[1:3] + (1,))], axis=2))
    return {"time": t, "force_inertial": np.einsum("tij,tj->ti", rot, h.force), "force_wing": h.force,
            "corners": corners, "run_s": run_s}



def trailing_edge_recorder(n: int, nc: int, ns: int, params):
    """(callback, (mid, vec, induced)) for :func:`simulate_wing`: the trailing-edge ring line of each step
    (it moves with the step's travel), its segment midpoints and +y vectors (n, ns, 3) [m] from the
    bound segments of the step's solve, and the induced velocity there (n, ns, 3) [m/s]."""
    mid, vec, induced = (np.zeros((n, ns, 3)) for _ in range(3))

    def record(k, state):
        n_wseg = int(state.count[2]) - segment_count(nc, ns)  # the wake's segments at this step's solve
        first = spanwise_segment(n_wseg, ns, nc, 0)  # the bound trailing-edge line's segments
        a, b = state.seg[:3, first:first + ns].T, state.seg[3:6, first:first + ns].T
        mid[k], vec[k] = 0.5 * (a + b), b - a
        induced[k] = velocity_field(state, mid[k], params)

    return record, (mid, vec, induced)

def ptera_force_method(nc: int, ns: int, steps: int, wingbeats: int, speed: float, core_radius: float = 0.2) -> dict:
    """Our lattice's solution with PteraSoftware's load formula, post hoc (a rigid wing's loads do not
    feed back into its circulation, so this is exact for our Γ history): (1) the unsteady term
    ρ ΔS n dΓ_ij/dt with the panel's own ring strength Γ_ij and a first-order backward difference
    (ours: the panel mean (Γ_ij + Γ_i-1,j)/2, second order), (2) plus Kutta-Joukowski on the
    trailing-edge line, whose net strength Γ_TE(t - dt) - Γ_TE(t) is the newly shed vorticity (ours
    gives it no force; PteraSoftware's trailing-edge ring back leg carries it). This assumes our
    explicit shedding (the newest wake ring carries the previous step's trailing-edge strength); with
    an implicit newest ring the trailing-edge line would carry no net strength and (2) would move to
    the newest wake line. Returns time,
    force_inertial, force_wing (n, 3) [N], and the two corrections apart: unsteady_wing, te_wing (n, 3)
    (the flat rigid panels' normal is the wing's z, so the unsteady correction is along z only)."""
    n, dt, t, rot, omega, lattice, params = our_case(nc, ns, steps, wingbeats, speed, core_radius)
    record, (mid, seg, induced) = trailing_edge_recorder(n, nc, ns, params)
    h = simulate_wing(lattice, dt, n, rot, omega=omega, params=params, callback=record)
    rho = params.air_density
    area = (CHORD / nc) * (SPAN / ns)
    g = h.gamma  # (n, nc, ns)
    g_prev = np.concatenate([np.zeros((1, nc, ns)), g[:-1]])
    g_prev2 = np.concatenate([np.zeros((2, nc, ns)), g[:-2]])
    mean = lambda a: 0.5 * (a + np.concatenate([np.zeros_like(a[:, :1]), a[:, :-1]], axis=1))  # noqa: E731
    m0, m1, m2 = mean(g), mean(g_prev), mean(g_prev2)
    ours_rate = (1.5 * m0 - 2.0 * m1 + 0.5 * m2) / dt
    ours_rate[0], ours_rate[1] = m0[0] / dt, (m0[1] - m1[1]) / dt
    ptera_rate = (g - g_prev) / dt
    unsteady = np.zeros((n, 3))
    unsteady[:, 2] = rho * area * (ptera_rate - ours_rate).sum(axis=(1, 2))
    vinf = np.einsum("tji,j->ti", rot, params.freestream)  # R^T V_inf (n, 3)
    u = vinf[:, None, :] - np.cross(omega[:, None, :], mid) + induced  # (n, ns, 3) air rel. to the wing
    strength = g_prev[:, -1, :] - g[:, -1, :]  # (n, ns)
    te = rho * np.einsum("tj,tjc->tc", strength, np.cross(u, seg))
    force = h.force + unsteady + te
    return {"time": t, "force_inertial": np.einsum("tij,tj->ti", rot, force), "force_wing": force,
            "unsteady_wing": unsteady, "te_wing": te, "run_s": float("nan")}


def ours_fly(nc: int, ns: int, steps: int, wingbeats: int, speed: float, core_radius: float = 0.2) -> dict:
    """The same case through ``fly`` (``flapwing fly --model uvlm3d``) on a 7.3e11 Pa plate (2 modes,
    deflections below 1e-6 m): the last wingbeat's force_inertial, force_wing (n, 3) [N] and the
    second flight's loop seconds."""
    from flapwing import modal
    from flapwing.rom.flight import FlightSettings, fly

    logging.getLogger("flapwing.rom.uvlm3d").setLevel(logging.ERROR)
    mesh = modal.structured_rectangle(SPAN, CHORD, 3, 6)
    rigid = modal.plate_modes(mesh, modal.PlateMaterial(7.3e11, 235.5, 0.17e-3), 2)
    params = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, core_radius=core_radius,
                              freestream_speed=speed, freestream_direction=FREESTREAM_DIRECTION)
    for _ in range(2):  # the second flight is timed: the first may compile the loop
        r = fly(rigid, Kinematics.harmonic(), params,
                settings=FlightSettings(steps_per_wingbeat=steps, wingbeats=wingbeats))
    return {"force_inertial": r.force_inertial, "force_wing": r.force_wing, "run_s": r.seconds}


def last_wingbeat(run: dict, steps: int) -> dict:
    """Mean lift -F_X [N] and peak |F_z|, |F_y|, |F_x| [N] (wing frame) over the last ``steps`` samples;
    per_wingbeat: mean lift and peak |F_z| of every complete wingbeat (k, 2) [N]."""
    fi, fw = run["force_inertial"][-steps:], run["force_wing"][-steps:]
    n = run["force_wing"].shape[0] // steps
    beats = [(float(-run["force_inertial"][k * steps:(k + 1) * steps, 0].mean()),
              float(np.abs(run["force_wing"][k * steps:(k + 1) * steps, 2]).max())) for k in range(n)]
    return {"mean_lift_n": float(-fi[:, 0].mean()), "peak_fz_n": float(np.abs(fw[:, 2]).max()),
            "peak_fy_n": float(np.abs(fw[:, 1]).max()), "peak_fx_n": float(np.abs(fw[:, 0]).max()),
            "per_wingbeat": beats}


def history_difference(a: dict, b: dict, steps: int) -> float:
    """RMS of the F_z difference over the last wingbeat, relative to b's peak |F_z|."""
    fa, fb = a["force_wing"][-steps:, 2], b["force_wing"][-steps:, 2]
    return float(np.sqrt(np.mean((fa - fb) ** 2)) / np.abs(fb).max())


def main(out: str | Path | None = None, nc: int = 20, ns: int = 10, steps: int = 72, wingbeats: int = 3,
         fractions=(1e-4, 1e-3, 1e-2), fast: bool = False, diagnostics: bool = True, with_fly: bool = True,
         core_radii=(0.1, 0.3)) -> dict:
    """Run the comparison (module docstring) at each free stream (fractions of the tip speed), plus
    ours in true hover and, at the first fraction, the diagnostics that isolate the differences:
    our Ω half a step back, PteraSoftware's bound core, PteraSoftware's load formula on our
    solution, other wake cores; and the same flight through ``fly``. ``fast``: 10 x 5 panels, 72
    steps, 2 wingbeats, one free stream (1e-2), no diagnostics, no ``fly``.

    Returns {"case", "metrics": {run: last_wingbeat(...)}, "ratios": {fraction: ours / Ptera - 1 of
    the last wingbeat's mean lift and peak F_z, per wingbeat, F_z history RMS}, "seconds_per_wingbeat",
    "geometry_max_m" (largest difference of the two codes' panel corners), provenance}; with ``out``
    also writes fz_history.csv, fz_history.png and summary.json there."""
    if fast:
        nc, ns, steps, wingbeats, fractions, diagnostics, with_fly = 10, 5, 72, 2, (1e-2,), False, False
    fractions = tuple(float(f) for f in fractions)
    if not fractions or any(not (np.isfinite(f) and f > 0) for f in fractions):
        raise ValueError(f"freestream fractions of the tip speed must be positive, got {fractions!r}")
    _check_case(nc, ns, steps, wingbeats, 0.0)
    require_pterasoftware()  # fail before any long run
    ptera_hover(2, 2, 8, 1, fractions[0] * TIP_SPEED)  # warm-up: PteraSoftware's numba kernels compile untimed
    runs = {}
    for f in fractions:
        runs[f"ptera {f:g}"] = ptera_hover(nc, ns, steps, wingbeats, f * TIP_SPEED)
        runs[f"ours {f:g}"] = ours_hover(nc, ns, steps, wingbeats, f * TIP_SPEED)
    runs["ours hover"] = ours_hover(nc, ns, steps, wingbeats, 0.0)
    f0, v0 = fractions[0], fractions[0] * TIP_SPEED
    if diagnostics:
        runs[f"ours {f0:g}, Ω at t - dt/2"] = ours_hover(nc, ns, steps, wingbeats, v0, velocity_lag=0.5)
        runs[f"ours {f0:g}, bound core {PTERA_BOUND_CORE:g}"] = ours_hover(nc, ns, steps, wingbeats, v0,
                                                                        bound_core=PTERA_BOUND_CORE)
        runs[f"ours {f0:g}, Ptera's load formula"] = ptera_force_method(nc, ns, steps, wingbeats, v0)
        for rc in core_radii:
            runs[f"ours {f0:g}, wake core {rc:g}"] = ours_hover(nc, ns, steps, wingbeats, v0, core_radius=rc)
    if with_fly:
        runs[f"ours {f0:g}, fly()"] = ours_fly(nc, ns, steps, wingbeats, v0)
    metrics = {k: last_wingbeat(r, steps) for k, r in runs.items()}
    ratios = {}
    for f in fractions:
        p, o = metrics[f"ptera {f:g}"], metrics[f"ours {f:g}"]
        ratios[f"{f:g}"] = {"mean_lift": o["mean_lift_n"] / p["mean_lift_n"] - 1.0,
                            "peak_fz": o["peak_fz_n"] / p["peak_fz_n"] - 1.0,
                            "per_wingbeat": (np.asarray(o["per_wingbeat"]) / np.asarray(p["per_wingbeat"])
                                             - 1.0).tolist(),
                            "fz_history_rms": history_difference(runs[f"ours {f:g}"], runs[f"ptera {f:g}"], steps)}
    geometry = max(float(np.abs(runs[f"ptera {f:g}"]["corners"] - runs[f"ours {f:g}"]["corners"]).max())
                   for f in fractions)
    seconds = {k: r["run_s"] / wingbeats for k, r in runs.items() if np.isfinite(r["run_s"])}
    seconds.update({f"{k} set-up": r["setup_s"] / wingbeats for k, r in runs.items() if "setup_s" in r})
    import os

    result = {"uvlm3d_sha256": uvlm3d_sha256(),
              "pterasoftware": _version("pterasoftware"), "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
              "load_average": os.getloadavg()[0],
              "case": {"chordwise_panels": nc, "spanwise_panels": ns, "steps_per_wingbeat": steps,
                       "wingbeats": wingbeats, "tip_speed_mps": TIP_SPEED, "fractions": list(fractions)},
              "metrics": metrics, "ratios": ratios, "seconds_per_wingbeat": seconds, "geometry_max_m": geometry}
    if out is not None:
        write_outputs(Path(out), runs, result, steps)
    return result


def timing(nc: int = 20, ns: int = 10, steps: int = 72, wingbeats: int = 3, fraction: float = 1e-2,
           repeat: int = 3, wake_length: int | None = None) -> dict:
    """Wall time per wingbeat [s] of both codes in one process, one after the other: PteraSoftware's
    ``solver.run`` once (after a small warm-up case), ours (``simulate_wing``) the best of ``repeat``
    with the whole wake and, if ``wake_length`` is given, with that many wake rows kept (then also
    the mean lift of both of ours over the run and its change); with the load average before and
    after (other work on the machine slows both)."""
    import os

    load0 = os.getloadavg()
    ptera_hover(2, 2, 8, 1, fraction * TIP_SPEED)
    p = ptera_hover(nc, ns, steps, wingbeats, fraction * TIP_SPEED)
    runs = [ours_hover(nc, ns, steps, wingbeats, fraction * TIP_SPEED) for _ in range(repeat)]
    ours = min(r["run_s"] for r in runs)
    res = {"ptera_s_per_wingbeat": p["run_s"] / wingbeats, "ptera_setup_s_per_wingbeat": p["setup_s"] / wingbeats,
           "ours_s_per_wingbeat": ours / wingbeats, "speed_ratio": p["run_s"] / ours,
           "numba_threads": int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count())),
           "load_average_before": load0[0]}
    if wake_length is not None:
        cut = [ours_hover(nc, ns, steps, wingbeats, fraction * TIP_SPEED, wake_length=wake_length)
               for _ in range(repeat)]
        lift = [float(-r["force_inertial"][:, 0].mean()) for r in (runs[0], cut[0])]
        truncated = min(r["run_s"] for r in cut)
        res.update({"wake_length": wake_length, "ours_truncated_s_per_wingbeat": truncated / wingbeats,
                    "speed_ratio_truncated": p["run_s"] / truncated,
                    "mean_lift_whole_wake_n": lift[0], "mean_lift_truncated_n": lift[1],
                    "mean_lift_change": lift[1] / lift[0] - 1.0,
                    "ptera_mean_lift_n": float(-p["force_inertial"][:, 0].mean())})
    res["load_average_after"] = os.getloadavg()[0]
    return res


def write_outputs(out: Path, runs: dict, result: dict, steps: int) -> None:
    """fz_history.csv (every run's F_z, wing frame, and lift -F_X [N] at every step), summary.json
    and fz_history.png (:func:`plot_histories`) in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    hist = {k: r for k, r in runs.items() if "time" in r}
    t = next(iter(hist.values()))["time"]
    with open(out / "fz_history.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s"] + [f"fz_n [{k}]" for k in hist] + [f"lift_n [{k}]" for k in hist])
        for i in range(t.size):
            w.writerow([f"{t[i]:.6e}"] + [f"{r['force_wing'][i, 2]:.6e}" for r in hist.values()]
                       + [f"{-r['force_inertial'][i, 0]:.6e}" for r in hist.values()])
    (out / "summary.json").write_text(json.dumps(result, indent=2))
    plot_histories(out / "fz_history.csv", out / "fz_history.png", result["case"])


def plot_histories(csv_path: Path, png_path: Path, case: dict) -> None:
    """F_z (wing frame) and lift against t f from fz_history.csv: PteraSoftware solid and ours dashed in
    one colour per free stream, ours in true hover and with PteraSoftware's bound core; the start
    transient (about -15 mN in the first steps) is clipped."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, data = rows[0], np.array(rows[1:], float)
    col = {h: i for i, h in enumerate(head)}
    tf = data[:, 0] * FREQUENCY_HZ
    fig, ax = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    curves = []
    for n, f in enumerate(case["fractions"]):
        curves += [(f"ptera {f:g}", dict(color=colours[n % 10], ls="-")),
                   (f"ours {f:g}", dict(color=colours[n % 10], ls="--"))]
    f0 = case["fractions"][0]
    curves += [("ours hover", dict(color="k", ls=":")),
               (f"ours {f0:g}, bound core {PTERA_BOUND_CORE:g}", dict(color="0.5", ls="-."))]
    for name, style in curves:
        if f"fz_n [{name}]" not in col:
            continue
        ax[0].plot(tf, 1e3 * data[:, col[f"fz_n [{name}]"]], lw=1, label=name, **style)
        ax[1].plot(tf, 1e3 * data[:, col[f"lift_n [{name}]"]], lw=1, label=name, **style)
    ax[0].set_ylim(-6, 6)
    ax[1].set_ylim(-0.5, 5)
    ax[0].set_ylabel("F_z, wing frame [mN]")
    ax[1].set_ylabel("lift -F_X [mN]")
    ax[1].set_xlabel("t f (wingbeats from rest)")
    ax[0].set_title(f"rigid paper wing, Table I, {case['chordwise_panels']} x {case['spanwise_panels']} panels, "
                    f"{case['steps_per_wingbeat']} steps per wingbeat; solid: PteraSoftware 5.1, dashed: ours\n"
                    f"label: free stream along +X as a fraction of the tip speed {TIP_SPEED:.2f} m/s", fontsize=10)
    ax[0].legend(fontsize=7, ncol=3, loc="lower left")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    plt.close(fig)


def table(r: dict) -> str:
    """Markdown tables of ``main``'s result (VALIDATION.md)."""
    nb = r["case"]["wingbeats"]
    head = " | ".join(f"wingbeat {k + 1}: mean lift, peak F_z [mN]" for k in range(nb))
    rows = [f"| run | {head} | peak F_y, last [mN] | s per wingbeat |", "|---" * (nb + 3) + "|"]
    for k, m in r["metrics"].items():
        beats = " | ".join(["-"] * (nb - len(m["per_wingbeat"]))  # fly() keeps only the last wingbeat
                           + [f"{1e3 * a:.3f}, {1e3 * b:.2f}" for a, b in m["per_wingbeat"]])
        sec = r["seconds_per_wingbeat"].get(k)
        rows.append(f"| {k} | {beats} | {1e3 * m['peak_fy_n']:.2f} | {'-' if sec is None else f'{sec:.3g}'} |")
    head = " | ".join(f"wingbeat {k + 1}" for k in range(nb))
    rows += ["", f"| free stream / U_tip | ours / Ptera - 1, mean lift and peak F_z: {head} | "
             "F_z history RMS difference, last wingbeat / Ptera peak |", "|---" * (nb + 2) + "|"]
    for f, q in r["ratios"].items():
        beats = " | ".join(f"{100 * a:+.1f} %, {100 * b:+.1f} %" for a, b in q["per_wingbeat"])
        rows.append(f"| {f} | {beats} | {100 * q['fz_history_rms']:.1f} % |")
    rows.append(f"\nlargest difference of the two codes' panel corners over all steps: {r['geometry_max_m']:.2e} m")
    return "\n".join(rows)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", help="folder for fz_history.csv, fz_history.png, summary.json")
    ap.add_argument("--fast", action="store_true", help="10 x 5 panels, 72 steps, 2 wingbeats, one free stream")
    ap.add_argument("--fractions", default="0.0001,0.001,0.01",
                    help="free stream speeds as fractions of the tip speed, comma separated")
    ap.add_argument("--wingbeats", type=int, default=3)
    ap.add_argument("--timing", action="store_true", help="only the wall time per wingbeat of both codes "
                    "(20 x 10, 72 steps, free stream 1e-2 of the tip speed), JSON to OUT/timing.json")
    ap.add_argument("--wake-length", type=int, default=None,
                    help="with --timing: also time ours with this many wake rows kept, and its mean lift change")
    a = ap.parse_args()
    if a.timing:
        res = timing(wingbeats=a.wingbeats, wake_length=a.wake_length)
        Path(a.out).mkdir(parents=True, exist_ok=True)
        (Path(a.out) / "timing.json").write_text(json.dumps(res, indent=2))
        print(json.dumps(res, indent=2))
    else:
        res = main(a.out, wingbeats=a.wingbeats, fractions=[float(x) for x in a.fractions.split(",")], fast=a.fast)
        print(table(res))
