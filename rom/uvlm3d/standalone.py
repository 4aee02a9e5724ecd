"""The lattice driven by prescribed motion, outside the coupled integrator (validation, peers)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .biot_savart import block_velocities
from .lattice import Lattice
from .parameters import CORE_LAWS, UVLM3DParameters
from .segments import segment_count
from .step import lattice_step, make_kernel, new_state


@dataclass(frozen=True, eq=False)
class WingHistory:
    """Standalone results (:func:`simulate_wing`): time (n_t,) [s]; force (n_t, 3) [N] and moment
    about O (n_t, 3) [N m], wing frame; panel (n_t, nc, ns, 3) panel forces [N], wing frame; gamma
    (n_t, nc, ns) bound ring strengths [m²/s]; shed (n_t, ns) the strength of the ring shed at each
    step; state: the lattice state after the last step (its ``seg`` are the segments of the last
    solve, wing frame at the last t_n: :func:`velocity_field`)."""

    time: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    panel: np.ndarray
    gamma: np.ndarray
    shed: np.ndarray
    state: tuple


def simulate_wing(lattice: Lattice, dt: float, n_steps: int, rotation=None, freestream=None, omega=None,
                  params: UVLM3DParameters = UVLM3DParameters(), q=None, dq=None, callback=None) -> WingHistory:
    """Drive the lattice with prescribed motion (rigid unless q, q̇ (n_t, n_modes) are given).

    rotation (n_t, 3, 3) wing -> inertial (None: identity); freestream (n_t, 3) or (3,) the air's
    velocity in the inertial frame [m/s] (None: params.freestream; a time-varying uniform stream is a
    plunge); omega (n_t, 3) [rad/s] wing frame (None: 0). Uses params' cores, wake length, air
    density and free_wake. ``callback(k, state)`` after every step (diagnostics).
    """
    n_steps = int(n_steps)
    rotation = np.broadcast_to(np.eye(3), (n_steps, 3, 3)) if rotation is None else np.asarray(rotation, float)
    v = params.freestream if freestream is None else np.asarray(freestream, float)
    v = np.broadcast_to(v, (n_steps, 3))
    frame = np.concatenate([rotation, v[:, None, :]], axis=1)
    nm = lattice.corners.shape[3] - 2
    om = np.zeros((n_steps, 3)) if omega is None else np.asarray(omega, float)
    q = np.zeros((n_steps, nm)) if q is None else np.asarray(q, float)
    dq = np.zeros((n_steps, nm)) if dq is None else np.asarray(dq, float)
    n_max = n_steps if params.wake_length is None else int(params.wake_length)
    kernel = make_kernel(lattice, frame, params, dt, np.zeros((nm, nm)))
    st = new_state(lattice, n_max, nm)
    nc, ns = lattice.shape
    force, moment = np.zeros((n_steps, 3)), np.zeros((n_steps, 3))
    panel, gamma, shed = np.zeros((n_steps, nc, ns, 3)), np.zeros((n_steps, nc, ns)), np.zeros((n_steps, ns))
    Q, total = np.zeros(nm), np.zeros(6)
    for k in range(n_steps):
        lattice_step(kernel, st, np.ascontiguousarray(q[k]), np.ascontiguousarray(dq[k]),
                     (float(om[k, 0]), float(om[k, 1]), float(om[k, 2])), k, Q, total)
        force[k], moment[k] = total[:3], total[3:]
        panel[k], gamma[k], shed[k] = st.panel, st.gamma[1], st.wake_gamma[0]
        if callback is not None:
            callback(k, st)
    return WingHistory(np.arange(n_steps) * dt, force, moment, panel, gamma, shed, st)


def velocity_field(state, points, params: UVLM3DParameters = UVLM3DParameters()) -> np.ndarray:
    """Velocity (n, 3) [m/s] induced at ``points`` (n, 3) [m] by the bound and wake segments of the
    state's last solve, wing frame at that step's time (before the wake was convected), with the
    core laws of ``params`` (the flight's)."""
    pts = np.ascontiguousarray(points, dtype=float)
    out = np.zeros_like(pts)
    nc, ns = state.gamma.shape[1:]
    n_all = int(state.count[2])
    n_wseg = n_all - segment_count(nc, ns)
    laws = tuple(CORE_LAWS.index(law) for law in (params.newest_line_law, params.core_law, params.bound_core_law))
    block_velocities(laws, (ns if n_wseg > 0 else 0, n_wseg, n_all), pts, state.seg, out)
    return out
