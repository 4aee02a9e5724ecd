"""The 3D lattice as an aerodynamic model of the coupled integrator (:mod:`rom.aero`): its memory
estimate, ``prepare`` (lattice, time-step check, added mass, kernel) and the registered :data:`MODEL`."""

from __future__ import annotations

import logging

import numpy as np

from ..aero import AeroModel, Prepared, no_stage_load
from ..resolution import MemoryEstimate, sample_bytes, section_bytes
from .added_mass import added_mass, mean_trailing_edge_offset
from .lattice import Lattice, trailing_edge_air_velocity, wing_lattice
from .parameters import CORE_LAWS, UVLM3DParameters, freestream_direction
from .segments import segment_count
from .step import Lattice3DKernel, make_kernel, new_state, uvlm3d_step_load

#: the package's logger (flapwing.rom.uvlm3d): the experimental-status warning of :func:`prepare`
log = logging.getLogger(__package__)


def check_time_step(lattice: Lattice, kinematics, params: UVLM3DParameters, dt: float) -> float:
    """Refuse a step in which the trailing edge moves more than its local chord relative to the air
    (a shed ring would then reach across the whole wing); returns the largest travel per step in
    trailing-edge panel lengths (reported in the flight's info)."""
    panel = lattice.corners[0]
    rel = trailing_edge_air_velocity(lattice, kinematics, params)  # (n_t, ns + 1, 3)
    travel = np.linalg.norm(rel, axis=2).max(axis=0) * dt  # (ns + 1,) [m]
    chord = panel[-1, :, 0] - panel[0, :, 0]
    worst = float((travel / chord).max())
    if worst >= 1.0:
        raise ValueError(f"steps_per_wingbeat is too small for uvlm3d: the trailing edge moves {worst:.3g} chords "
                         "relative to the air in one step, so a shed wake ring would reach across the wing; "
                         "use more steps per wingbeat")
    te_panel = (panel[-1, :, 0] - panel[-2, :, 0])
    return float((travel / te_panel).max())


def wake_rows(params: UVLM3DParameters, setup) -> tuple[int, int]:
    """(rows allocated, rows a flight can fill) of the wake: ``wake_length``, or every step of
    ``setup.max_wb`` wingbeats when it is None; the rows filled are at most the steps flown."""
    steps = setup.max_wb * setup.n_steps
    n_max = int(params.wake_length) if params.wake_length is not None else steps
    return n_max, min(n_max, steps)


def memory_estimate(model, params: UVLM3DParameters, setup) -> MemoryEstimate:
    """Bytes a flight of this lattice allocates at most (rom.aero), from sizes only (floats: any size).

    With P = nc ns panels, S = (nc + 1) ns + nc (ns + 1) bound segments and N_w wake rows: the
    influence matrix A (P, P) and, while :func:`.segments.ring_matrix` assembles it, the normal influence of
    every bound segment (P, S > P; A's LU copy in ``np.linalg.solve``, (P, P), is made after that
    is freed), in :func:`.added_mass.added_mass` and at every step; the wake: the state's corner
    lines, strengths and segment table (rows allocated, :func:`.step.new_state`) and each step's wing-frame
    copy, single-precision segments and corner velocities (rows filled); the lattice: corners,
    load points and their modes, each step's deformed lattice, targets and velocities, the
    rotations of the output steps; the modes sampled at the (nc + 1)(ns + 1) corners and the chord
    sections of the ns + 1 stations (:func:`rom.resolution.sample_bytes`, ``section_bytes``).
    """
    nc, ns = float(params.chordwise_panels), float(params.spanwise_panels)
    nm = float(setup.structure.n_modes)
    n_max, n_fill = (float(n) for n in wake_rows(params, setup))
    npan = nc * ns
    n_corner = (nc + 1.0) * (ns + 1.0)
    n_load = nc * ns + nc * (ns + 1.0)
    n_bseg = segment_count(nc, ns)
    n_wing = npan + n_load
    matrix = 8.0 * npan * npan
    table = 8.0 * npan * n_bseg
    wake = (8.0 * (3.0 * (n_max + 1.0) * (ns + 1.0) + n_max * ns + 8.0 * (segment_count(n_max, ns) + n_bseg))
            + 48.0 * (n_fill + 1.0) * (ns + 1.0) + 32.0 * (segment_count(n_fill, ns) + n_bseg))
    lattice = (8.0 * (n_corner * (6.0 * (2.0 + nm) + 8.0) + 16.0 * npan + 12.0 * n_wing + n_load * (nm + 15.0)
                      + 24.0 * n_bseg + 4.0 * npan * nm + 24.0 * setup.n_steps + 4.0 * 256.0 * 3.0 * (ns + 1.0)))
    modes = sample_bytes(model, n_corner) + section_bytes(model, ns + 1.0)
    return MemoryEstimate(f"uvlm3d lattice {params.chordwise_panels} x {params.spanwise_panels} panels", (
        ("influence matrix", matrix), ("segment influences", table),
        ("wake", wake), ("lattice", lattice), ("sampled modes", modes)),
        "use fewer panels, a shorter --wake-length")


def prepare(model, params: UVLM3DParameters, setup) -> Prepared:
    """The lattice of the planform with the retained modes at its corners, the rotation and free
    stream at the output steps, the time-step check and M_a (rom.aero); the flight's memory was
    checked before (:func:`memory_estimate`). Logs the model's experimental status once every input
    is checked, just before the flight runs."""
    nm = setup.structure.n_modes
    lattice = wing_lattice(model, params, nm)
    panels_per_step = check_time_step(lattice, setup.kinematics, params, setup.dt)
    t = np.arange(setup.n_steps) * setup.dt
    rot = setup.kinematics.rotation(t)
    frame = np.concatenate([rot, np.broadcast_to(params.freestream, (setup.n_steps, 1, 3))], axis=1)
    n_max = wake_rows(params, setup)[0]
    nc, ns = lattice.shape
    offset = mean_trailing_edge_offset(lattice, setup.kinematics, params, setup.dt)
    ma = added_mass(lattice.corners, lattice.load_phi, float(params.air_density),
                    params.bound_core * lattice.mean_chord, offset,
                    CORE_LAWS.index(params.bound_core_law)) if params.implicit_added_mass else np.zeros((nm, nm))
    kernel = make_kernel(lattice, frame, params, setup.dt, ma)
    state = new_state(lattice, n_max, nm)
    if params.wake_length is None and params.wake_viscosity == 0.0 and params.freestream_speed == 0.0:
        log.warning("uvlm3d is experimental: in hover its whole free wake turns chaotic once the wing meets the "
                    "wake of its previous wingbeat, so the loads get rough and no periodic state exists; use "
                    "--wake-length 36 (half a wingbeat at 72 steps) or --wake-viscosity 6e-5 (VALIDATION.md)")
    else:
        log.warning("uvlm3d is experimental: validated against PteraSoftware in hover and after an impulsive "
                    "start; see VALIDATION.md for its limits")
    return Prepared(kernel, state, ma, {
        "n_blades": ns, "chordwise_panels": nc, "spanwise_panels": ns, "core_radius": params.core_radius,
        "wake_length": params.wake_length, "freestream_mps": params.freestream.tolist(),
        "wake_panels_per_step": panels_per_step, "added_mass_diagonal": np.diag(ma).tolist()})


def from_config(config) -> UVLM3DParameters:
    return UVLM3DParameters(chordwise_panels=config.chordwise_panels, spanwise_panels=config.spanwise_panels,
                            core_radius=config.core_radius, wake_length=config.wake_length,
                            freestream_speed=config.freestream_speed,
                            freestream_direction=freestream_direction(np.radians(config.freestream_azimuth_deg),
                                                                      np.radians(config.freestream_elevation_deg)),
                            air_density=config.air_density, wake_viscosity=float(config.wake_viscosity))


MODEL = AeroModel("uvlm3d", UVLM3DParameters, 72, Lattice3DKernel, prepare, uvlm3d_step_load, no_stage_load,
                  from_config, "EXPERIMENTAL 3D unsteady ring-vortex lattice with a free wake (Katz & Plotkin 13.12; "
                  "in hover use --wake-length 36, VALIDATION.md)", memory_estimate=memory_estimate)
