"""The coupled integrator: one compiled wingbeat loop for every aerodynamic model.

The modal state (q, q̇) of Eq. 9 is advanced by the classical fourth-order Runge-Kutta method with a
fixed step: ``steps_per_wingbeat`` output steps per wingbeat, each split into ``n_sub`` sub-steps
so that ω_max h <= 0.3 (accuracy of the fastest retained mode; RK4's stability limit is 2.8). At
every stage the acceleration solves

    (I + M_a) q̈ = [Eq. 9 terms] + G + Q_stage,

where the aerodynamic model (:mod:`rom.aero`) supplies G once per output step (``step_load``: a
lattice advanced once per step, with its implicit added mass folded in), Q_stage at every stage
(``stage_load``: DBET, a monolithic explicit scheme) and the constant modal added mass M_a.

Wingbeats run from rest (q = q̇ = 0 at t = 0), or from another flight's final state
(:class:`WarmStart`, its first wingbeat compared with the orbit the start predicts), until the
largest change of q between two consecutive wingbeats, relative to max |q|, falls below
``tolerance`` (after at least ``min_wingbeats``), or for exactly ``wingbeats`` when that is given; the run stops at the first
non-finite or runaway state. The loop records the last wingbeat's q, q̇, the generalised force the
structure felt, Q = G + Q_stage - M_a q̈, and the model's force and moment about O, sampled at
the output steps t_i = t_0 + i T / n, i = 0..n-1 (a period without its end).

Kernel arguments are grouped in named tuples (:data:`Structure`, :data:`Control`,
:data:`History`, and the model's own ``kernel`` and ``state``).
"""

from __future__ import annotations

import logging
import time
from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit

from .aero import Prepared, stage_load, step_load
from .interrupts import call_stoppable
from .kinematics import Kinematics, period_samples
from .resolution import check_memory, check_steps, substeps
from .structure import ModalStructure, eq9_acceleration, modal_table

MAX_STAGE_PHASE = 0.3  #: ω_max h per RK4 sub-step

log = logging.getLogger(__name__)

#: The retained modes: modes (n, 8) the table of rom.structure.modal_table (ω, ζ, a, b); added_mass
#: M_a and inverse_mass (I + M_a)⁻¹ (n, n); q_limit (n,) |q_k| beyond which the wing deflects more
#: than its size.
Structure = namedtuple("Structure", ["modes", "added_mass", "inverse_mass", "q_limit"])
#: Time stepping: n_steps output steps per wingbeat of n_sub RK4 sub-steps h [s]; kinematics
#: (2 n_sub n_steps, 2, 3) Ω and dΩ/dt at t = k h / 2 over one period; wingbeat limits, tolerance;
#: the start: modal state q0, dq0 (n,) at t = 0 (zeros from rest), the step count the model's
#: hooks see first (0 from rest; a warm start continues its neighbour's count, :class:`WarmStart`)
#: and previous (n_steps, n), the q samples the first wingbeat's change is measured against (zeros
#: from rest; a warm start's predicted periodic orbit).
#: abort (1,) int64: set to 1 from outside (an interruption, :func:`rom.interrupts.call_stoppable`),
#: the loop returns at the start of its next output step.
Control = namedtuple("Control", ["n_steps", "n_sub", "h", "kinematics", "min_wingbeats", "max_wingbeats",
                                 "tolerance", "q0", "dq0", "start_step", "previous", "abort"])
#: Outputs (last wingbeat): q, dq, Q (n_steps, n); loads (n_steps, 6) force and moment about O;
#: changes (max_wingbeats,) relative change of q per wingbeat; final (2, n) q and q̇ at the end of
#: the last wingbeat (the start of the next: what a warm start continues from).
History = namedtuple("History", ["q", "dq", "Q", "loads", "changes", "final"])


@dataclass(frozen=True)
class FlightSettings:
    """Time integration. ``wingbeats`` fixes the count; otherwise run to ``tolerance``."""

    steps_per_wingbeat: int | None = None  #: None: the model's Table II value
    wingbeats: int | None = None
    tolerance: float = 1e-6
    min_wingbeats: int = 3
    max_wingbeats: int = 200
    max_memory_gb: float = 4.0  #: refuse a run needing more (rom.resolution.memory_estimate)

    def __post_init__(self) -> None:
        for name in ("steps_per_wingbeat", "wingbeats", "min_wingbeats", "max_wingbeats"):
            v = getattr(self, name)
            if v is None and name in ("steps_per_wingbeat", "wingbeats"):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, np.integer, float)) or int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if isinstance(self.tolerance, bool) or not (np.isfinite(self.tolerance) and self.tolerance > 0):
            raise ValueError(f"tolerance must be positive, got {self.tolerance!r}")
        if self.min_wingbeats > self.max_wingbeats:
            raise ValueError("min_wingbeats must not exceed max_wingbeats")
        if isinstance(self.max_memory_gb, bool) or not (np.isfinite(self.max_memory_gb) and self.max_memory_gb > 0):
            raise ValueError(f"max_memory_gb must be positive, got {self.max_memory_gb!r}")


@dataclass(frozen=True, eq=False)
class FlightSetup:
    """What every model's time loop shares: retained modes, steps, kinematics samples."""

    structure: ModalStructure
    kinematics: Kinematics
    period: float
    n_steps: int
    dt: float
    n_sub: int
    h: float
    kin_half: object  # KinematicState at t = k h / 2, k = 0 .. 2 n_sub n_steps - 1 (one period)
    q_limit: np.ndarray  # (n_modes,) |q| beyond which the deflection exceeds the wing's size
    min_wb: int
    max_wb: int
    tol: float


def flight_setup(model, kinematics: Kinematics, n_modes, damping, settings: FlightSettings,
                 default_steps: int) -> FlightSetup:
    """Validate the inputs of a flight and sample what its loop needs."""
    if not isinstance(kinematics, Kinematics):
        raise TypeError(f"kinematics must be a rom.kinematics.Kinematics, got {type(kinematics).__name__}")
    if not isinstance(settings, FlightSettings):
        raise TypeError(f"settings must be FlightSettings, got {type(settings).__name__}")
    structure = ModalStructure.from_model(model, n_modes, damping)
    nm = structure.n_modes
    period = kinematics.period
    n_steps = int(settings.steps_per_wingbeat or default_steps)
    check_steps(n_steps, kinematics)
    dt = period / n_steps
    n_sub = substeps(structure.omega.max(), dt, MAX_STAGE_PHASE)
    check_memory(n_steps, n_sub, nm, settings.max_memory_gb)
    h = dt / n_sub
    kin = period_samples(kinematics, 2 * n_sub * n_steps, h / 2)
    extent = float(np.ptp(model.mesh.points, axis=0).max())
    q_limit = extent / np.abs(model.nodal_shapes[:, :nm]).max(axis=0)
    if settings.wingbeats is not None:
        min_wb = max_wb = int(settings.wingbeats)
        tol = -1.0
    else:
        min_wb, max_wb, tol = int(settings.min_wingbeats), int(settings.max_wingbeats), float(settings.tolerance)
    return FlightSetup(structure, kinematics, period, n_steps, dt, n_sub, h, kin, q_limit, min_wb, max_wb, tol)


@njit(cache=True)
def state_status(q, dq, q_limit):
    """(status, mode): 0 fine, 1 non-finite, 2 deflection beyond the wing's size (|q_m| > q_limit_m)."""
    for m in range(q.size):
        if not (np.isfinite(q[m]) and np.isfinite(dq[m])):
            return 1, m
        if abs(q[m]) > q_limit[m]:
            return 2, m
    return 0, 0


@njit(cache=True)
def wingbeat_change(hist_q, prev):
    """max |q - q(previous wingbeat)| / max |q| over a wingbeat; stores hist_q into prev."""
    diff = 0.0
    size = 0.0
    for i in range(hist_q.shape[0]):
        for m in range(hist_q.shape[1]):
            diff = max(diff, abs(hist_q[i, m] - prev[i, m]))
            size = max(size, abs(hist_q[i, m]))
            prev[i, m] = hist_q[i, m]
    return diff / size if size > 0 else 0.0


def _integrate(s, c, kernel, state, hist):
    """The coupled loop over wingbeats (module docstring). s: Structure, c: Control, kernel and
    state: the aerodynamic model's, hist: History (written). Returns (wingbeats run, status, step,
    mode): status 0 converged or count reached, 1 non-finite, 2 runaway deflection, 3 tolerance not
    reached, 4 aborted (``c.abort[0]`` set: checked at the start of every output step)."""
    # every field taken out of its tuple once: compiled code pays a reference count for each
    # array it takes out of a tuple, which at every RK4 stage would cost more than DBET itself
    modes, added_mass, inverse_mass, q_limit = s.modes, s.added_mass, s.inverse_mass, s.q_limit
    n_steps, n_sub, h, kin = c.n_steps, c.n_sub, c.h, c.kinematics
    hist_q, hist_dq, hist_Q, hist_loads, changes, final = hist.q, hist.dq, hist.Q, hist.loads, hist.changes, hist.final
    abort = c.abort
    nm = modes.shape[0]
    n_k = 2 * n_sub * n_steps
    q = c.q0.copy()
    dq = c.dq0.copy()
    G, load, tmp = np.zeros(nm), np.zeros(nm), np.zeros(nm)

    def acceleration(k, q, dq, out):
        """q̈ = (I + M_a)⁻¹ (Eq. 9 terms + G + stage load) at kinematics sample k into ``out``;
        the load G + stage load is left in ``load``."""
        for m in range(nm):
            load[m] = G[m]
        stage_load(kernel, state, q, dq, (kin[k, 0, 0], kin[k, 0, 1], kin[k, 0, 2]), load)
        eq9_acceleration(modes, kin, k, q, dq, tmp)
        for m in range(nm):
            tmp[m] += load[m]
        for m in range(nm):
            acc = 0.0
            for j in range(nm):
                acc += inverse_mass[m, j] * tmp[j]
            out[m] = acc

    k1v, k2v, k3v, k4v = np.empty(nm), np.empty(nm), np.empty(nm), np.empty(nm)
    tq, tv, k2q, k3q, k4q = np.empty(nm), np.empty(nm), np.empty(nm), np.empty(nm), np.empty(nm)
    loads = np.zeros(6)
    prev = c.previous.copy()
    step = c.start_step
    for wb in range(c.max_wingbeats):
        for i in range(n_steps):
            if abort[0] != 0:
                return wb, 4, i, 0
            k0 = 2 * n_sub * i
            for m in range(nm):
                G[m] = 0.0
            step_load(kernel, state, q, dq, (kin[k0, 0, 0], kin[k0, 0, 1], kin[k0, 0, 2]), step, G, loads)
            step += 1
            for m in range(nm):
                hist_q[i, m] = q[m]
                hist_dq[i, m] = dq[m]
            for k in range(6):
                hist_loads[i, k] = loads[k]
            for m in range(nm):
                if not np.isfinite(G[m]):
                    return wb, 1, i, m
            for sub in range(n_sub):
                ka = (k0 + 2 * sub) % n_k
                kb = (ka + 1) % n_k
                kc = (ka + 2) % n_k
                acceleration(ka, q, dq, k1v)
                if sub == 0:  # the generalised force the structure feels at t_i
                    for m in range(nm):
                        hist_Q[i, m] = load[m]
                        for j in range(nm):
                            hist_Q[i, m] -= added_mass[m, j] * k1v[j]
                for m in range(nm):
                    tq[m] = q[m] + 0.5 * h * dq[m]
                    tv[m] = dq[m] + 0.5 * h * k1v[m]
                    k2q[m] = tv[m]
                acceleration(kb, tq, tv, k2v)
                for m in range(nm):
                    tq[m] = q[m] + 0.5 * h * k2q[m]
                    tv[m] = dq[m] + 0.5 * h * k2v[m]
                    k3q[m] = tv[m]
                acceleration(kb, tq, tv, k3v)
                for m in range(nm):
                    tq[m] = q[m] + h * k3q[m]
                    tv[m] = dq[m] + h * k3v[m]
                    k4q[m] = tv[m]
                acceleration(kc, tq, tv, k4v)
                for m in range(nm):
                    q[m] += h / 6.0 * (dq[m] + 2.0 * k2q[m] + 2.0 * k3q[m] + k4q[m])
                    dq[m] += h / 6.0 * (k1v[m] + 2.0 * k2v[m] + 2.0 * k3v[m] + k4v[m])
            status, m = state_status(q, dq, q_limit)
            if status:
                return wb, status, i, m
        for m in range(nm):
            final[0, m] = q[m]
            final[1, m] = dq[m]
        changes[wb] = wingbeat_change(hist_q, prev)
        if wb + 1 >= c.min_wingbeats and changes[wb] < c.tolerance:
            return wb + 1, 0, 0, 0
    return c.max_wingbeats, 3, 0, 0


#: The loop, compiled once per aerodynamic model: cached on disk for the package's own models,
#: compiled in each process for others (rom.aero.AeroModel.cacheable). Without the GIL, so that a
#: signal's watcher thread can set its abort flag while it runs (rom.interrupts.call_stoppable).
integrate = njit(cache=True, nogil=True)(_integrate)
integrate_uncached = njit(nogil=True)(_integrate)


@dataclass(frozen=True, eq=False)
class WarmStart:
    """Where a flight ended, for another flight to start from (a sweep's neighbouring case;
    :func:`rom.sweep.continuation.combine` extrapolates several).

    q, dq (n_modes,) the modal state at the end of the last wingbeat, a whole number of wingbeats
    from t = 0, so at phase 0 of the kinematics; state: copies of the aerodynamic model's state
    arrays then (the wake of a lattice), by field name; step: the steps its hooks had seen; model:
    the model's name, n_steps: steps per wingbeat; orbit (n_steps, n_modes): q at the output steps
    of that last wingbeat (the periodic orbit the start stands for). A flight takes it only when
    model, steps, modes and every state array's shape match (:meth:`fits`); otherwise it starts
    from rest.
    """

    model: str
    n_steps: int
    q: np.ndarray
    dq: np.ndarray
    state: dict
    step: int
    orbit: np.ndarray

    def fits(self, model: str, n_steps: int, n_modes: int, state) -> bool:
        """True when this start can seed a flight of ``model`` with these steps, modes and state."""
        if self.model != model or self.n_steps != n_steps or self.q.shape != (n_modes,) \
                or self.orbit.shape != (n_steps, n_modes):
            return False
        fields = state._fields
        return set(fields) == set(self.state) and all(
            np.shape(getattr(state, f)) == np.shape(self.state[f]) for f in fields)


def _apply_start(start: WarmStart, state) -> None:
    for f in state._fields:
        target = getattr(state, f)
        if isinstance(target, np.ndarray):
            np.copyto(target, start.state[f])


def _final_state(name: str, n_steps: int, hist, state, step: int) -> WarmStart:
    arrays = {f: np.array(getattr(state, f), copy=True) for f in state._fields}
    return WarmStart(name, n_steps, hist.final[0].copy(), hist.final[1].copy(), arrays, step, hist.q.copy())


@dataclass(frozen=True, eq=False)
class LoopResult:
    """What :func:`run_loop` returns: the History arrays and (wingbeats run, status, step, mode);
    ``final``: where the flight ended (:class:`WarmStart`, None unless the model takes warm starts
    and the run ended normally); ``warm``: whether it started from a warm start."""

    history: tuple
    run: int
    status: int
    step: int
    mode: int
    seconds: float
    final: WarmStart | None = None
    warm: bool = False


#: The fewest wingbeats of a warm-started flight. Its first wingbeat's change is measured against
#: the orbit the start predicts (:attr:`WarmStart.orbit`), which plays the part of the wingbeat
#: before: the steady-state test is then that the wingbeat flown from the predicted state
#: reproduces the predicted orbit to the tolerance, the same test as between two flown wingbeats
#: (each later wingbeat against the one flown before it). A start from rest takes at least three
#: (FlightSettings.min_wingbeats), its first being measured against rest.
WARM_MIN_WINGBEATS = 1


def run_loop(setup: FlightSetup, prepared: Prepared, cache: bool = True, model: str = "",
             warm_start: bool = False, start: WarmStart | None = None) -> LoopResult:
    """Run the compiled loop for a prepared aerodynamic model (``cache``: the disk-cached variant).

    ``warm_start``: the model (named ``model``) can continue another flight's state; then ``start``,
    when it :meth:`~WarmStart.fits`, seeds q, q̇, the model's state and the step count (the run still
    goes to the same steady-state tolerance, its first wingbeat measured against the predicted orbit:
    :data:`WARM_MIN_WINGBEATS`), and
    the result carries its own final state. A start that does not fit is ignored (from rest), and so
    is any start of a run of a fixed number of wingbeats (``FlightSettings.wingbeats``: from rest)."""
    st, nm, n_steps = setup.structure, setup.structure.n_modes, setup.n_steps
    ma = np.ascontiguousarray(prepared.added_mass, dtype=float)
    if ma.shape != (nm, nm) or not np.all(np.isfinite(ma)):
        raise ValueError(f"the model's added mass must be a finite ({nm}, {nm}) matrix, got shape {ma.shape}")
    s = Structure(modal_table(st), ma, np.linalg.inv(np.eye(nm) + ma), setup.q_limit)
    kin = np.ascontiguousarray(np.stack([setup.kin_half.angular_velocity, setup.kin_half.angular_acceleration], axis=1))
    warm = bool(warm_start and start is not None and setup.tol > 0  # a fixed count of wingbeats is from rest
                and start.fits(model, n_steps, nm, prepared.state))
    q0, dq0, step0, min_wb, previous = np.zeros(nm), np.zeros(nm), 0, setup.min_wb, np.zeros((n_steps, nm))
    if warm:
        _apply_start(start, prepared.state)
        q0, dq0, step0 = np.array(start.q, dtype=float), np.array(start.dq, dtype=float), int(start.step)
        previous = np.ascontiguousarray(start.orbit, dtype=float)
        min_wb = min(min_wb, WARM_MIN_WINGBEATS)
    abort = np.zeros(1, dtype=np.int64)
    c = Control(n_steps, setup.n_sub, setup.h, kin, min_wb, setup.max_wb, setup.tol, q0, dq0, step0, previous, abort)
    hist = History(np.zeros((n_steps, nm)), np.zeros((n_steps, nm)), np.zeros((n_steps, nm)),
                   np.zeros((n_steps, 6)), np.zeros(setup.max_wb), np.zeros((2, nm)))
    t0 = time.perf_counter()
    loop = integrate if cache else integrate_uncached
    log.info("flight loop: up to %d wingbeats of %d steps (%s)", setup.max_wb, n_steps, model or "model")
    run, status, step, mode = call_stoppable(loop, (s, c, prepared.kernel, prepared.state, hist), abort)
    seconds = time.perf_counter() - t0
    final = _final_state(model, n_steps, hist, prepared.state, step0 + int(run) * n_steps) \
        if warm_start and status in (0, 3) else None
    return LoopResult(hist, int(run), int(status), int(step), int(mode), seconds, final, warm)
