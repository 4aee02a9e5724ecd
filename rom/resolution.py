"""Time resolution: the fewest output steps per wingbeat the physics allows, the memory a run
needs, and a half-resolution check of a finished flight.

**Minimum steps.** At a periodic steady state every output is periodic in the wingbeat, so what
the output steps must resolve is the harmonic content of the forcing: the wing frame's angular
velocity Ω(t) (Eq. 1), which drives Eq. 9 and every aerodynamic load. Let H be the highest
harmonic of Ω holding more than 1 % of its largest harmonic amplitude (Table I kinematics: H = 4;
a pure roll: 1). A run needs at least ``SAMPLES_PER_HARMONIC`` = 6 output steps per period of that
harmonic and never fewer than ``MIN_STEPS`` = 24 (the loads are nonlinear in the velocity, |U| U,
whose harmonics decay slowly even for a single-harmonic stroke): n >= max(24, 6 H) (Table I: 24). Measured on the paper's wing (DBET, against 800 steps): with 24
steps mean lift and power are within 0.01 % and the peak tip deflection within 0.4 %; with 16 the
peak is 3 % low, with 8 11 % low, and with 4 the mean lift is 23 % off. The structure's
own time scale needs no output steps: the integrator sub-steps RK4 so that ω_max h <= 0.3.

**Memory.** :func:`memory_estimate` counts the arrays a flight's integrator allocates (kinematics
samples at every half RK4 sub-step, histories); each aerodynamic model counts its own
(:attr:`rom.aero.AeroModel.memory_estimate`, a :class:`MemoryEstimate`: lattice, influence matrix,
wake, mode shapes sampled at its points, load histories), and :func:`rom.flight.fly` refuses a
flight whose sum exceeds ``FlightSettings.max_memory_gb`` (default 4 GiB) before the model
allocates anything (:func:`check_total_memory`). Every estimate is computed from sizes only, in
floating point, so that any size (10⁶ x 10⁶ panels) is refused without overflow or allocation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .memo import per_arguments

SAMPLES_PER_HARMONIC = 6  #: output steps per period of the highest significant harmonic of Ω
MIN_STEPS = 24  #: the fewest output steps per wingbeat for any kinematics
HARMONIC_THRESHOLD = 0.01  #: a harmonic of Ω counts when its amplitude exceeds this fraction of the largest
_FFT_SAMPLES = 512  #: samples per period for the harmonic analysis of Ω
GIB = 2.0**30  #: bytes per GiB
#: Peak bytes per point of sampling a modal model's shapes at points it has not seen
#: (:meth:`modal.ModalModel.evaluate`), by element: scikit-fem's basis at the points, the nearest
#: triangles' barycentric tests and the sparse sampling matrices (measured with tracemalloc on the
#: shipped wing, independent of the number of points and of the mesh size: 8.9 and 1.2 kB, of which
#: 2.0 and 0.7 kB stay in the model's cache of sampling matrices).
SAMPLE_BYTES_PER_POINT = {"argyris": 9000.0, "morley": 1200.0}


def highest_harmonic(kinematics) -> int:
    """H: the highest harmonic of Ω(t) (Eq. 1) with more than 1 % of its largest harmonic amplitude."""
    from .kinematics import period_samples

    om = period_samples(kinematics, _FFT_SAMPLES, kinematics.period / _FFT_SAMPLES).angular_velocity  # (n, 3)
    amp = np.abs(np.fft.rfft(om, axis=0))[1:].max(axis=1)  # harmonics 1 .. n/2
    if not np.any(amp > 0):
        return 1  # no rotation at all
    return int(np.nonzero(amp > HARMONIC_THRESHOLD * amp.max())[0].max()) + 1


@per_arguments(maxsize=16)
def minimum_steps(kinematics) -> int:
    """The fewest output steps per wingbeat for these kinematics: max(24, 6 H) (remembered for the
    last few kinematics, as :func:`rom.kinematics.period_samples`: every case of a sweep asks)."""
    return max(MIN_STEPS, SAMPLES_PER_HARMONIC * highest_harmonic(kinematics))


def check_steps(n_steps: int, kinematics) -> None:
    """Refuse fewer output steps per wingbeat than :func:`minimum_steps`."""
    n_min = minimum_steps(kinematics)
    if n_steps < n_min:
        h = highest_harmonic(kinematics)
        raise ValueError(f"steps_per_wingbeat = {n_steps} is below the minimum {n_min} for these kinematics (the "
                         f"wing's angular velocity has harmonics up to {h} x the flapping frequency, each needing "
                         f"{SAMPLES_PER_HARMONIC} output steps per period, and never fewer than {MIN_STEPS}): "
                         f"use --steps-per-wingbeat {n_min} or more")


def memory_estimate(n_steps: int, n_sub: int, n_modes: int) -> float:
    """Bytes a flight's integrator allocates (model state excluded): Ω, dΩ/dt and the angles at
    every half sub-step (2 n_sub n_steps samples x 3 arrays x 3 components, about 4 times that
    while evaluating them), and the histories (n_steps x (3 n_modes + 6 + the result's 30 columns))."""
    samples = 2.0 * n_sub * n_steps
    return 8.0 * (samples * 9 * 4 + n_steps * (3 * n_modes + 36))


def check_memory(n_steps: int, n_sub: int, n_modes: int, limit_gb: float) -> None:
    """Refuse a run whose :func:`memory_estimate` exceeds ``limit_gb`` GiB, before allocating it."""
    need = memory_estimate(n_steps, n_sub, n_modes)
    if need > limit_gb * 2.0**30:
        raise ValueError(f"this run would need about {need / 2.0**30:.3g} GiB ({n_steps} output steps per wingbeat x "
                         f"{n_sub} RK4 sub-steps each), above the limit of {limit_gb:g} GiB (--max-memory-gb): "
                         "check the flapping frequency and --steps-per-wingbeat")


@dataclass(frozen=True)
class MemoryEstimate:
    """Bytes a part of a flight allocates, computed from sizes before anything large is allocated.

    what : whose memory, for the refusal message (e.g. ``"uvlm3d lattice 200 x 200 panels"``);
    parts : (name, bytes) pairs [B], each at its largest (e.g. ``("influence matrix", 1.3e10)``);
    advice : what needs less memory (e.g. ``"use fewer panels, a shorter --wake-length"``).
    """

    what: str
    parts: tuple
    advice: str = ""

    @property
    def total(self) -> float:
        """The sum of the parts [B]."""
        return float(sum(b for _, b in self.parts))


def _size(nbytes: float) -> str:
    return f"{nbytes / GIB:.3g} GiB" if nbytes >= 0.1 * GIB else f"{nbytes / 2.0**20:.3g} MiB"


def check_total_memory(estimates, limit_gb: float, advice: str = "use fewer --steps-per-wingbeat") -> float:
    """Refuse (ValueError, one line) a flight whose estimates' sum exceeds ``limit_gb`` GiB; returns the
    sum [B]. ``estimates``: :class:`MemoryEstimate` s, the model's first: the message names each one's
    largest parts and the first one's advice (``advice`` when it has none)."""
    estimates = [e for e in estimates if e is not None]
    need = float(sum(e.total for e in estimates))
    if need <= limit_gb * GIB:
        return need
    groups = []
    for e in estimates:  # each one with more than 1 % of the sum, by its largest parts
        if e.total < 0.01 * need:
            continue
        parts = sorted((p for p in e.parts if p[1] >= 0.01 * need), key=lambda p: -p[1])[:4]
        if len(e.parts) == 1 or not parts:
            groups.append(f"{e.what} {_size(e.total)}")
        else:
            groups.append(f"{e.what}: " + ", ".join(f"{name} {_size(b)}" for name, b in parts))
    hint = next((e.advice for e in estimates if e.advice), advice)
    raise ValueError(f"this flight would need about {need / GIB:.3g} GiB ({'; '.join(groups)}), above the limit of "
                     f"{limit_gb:g} GiB (--max-memory-gb); {hint}, or raise --max-memory-gb")


def sample_bytes(model, n_points: float) -> float:
    """Peak bytes of sampling ``model``'s mode shapes at ``n_points`` new points: the element's share
    (:data:`SAMPLE_BYTES_PER_POINT`) and the values, ∂/∂x and ∂/∂y of every mode of the model."""
    per = SAMPLE_BYTES_PER_POINT.get(getattr(model, "element", None), max(SAMPLE_BYTES_PER_POINT.values()))
    return float(n_points) * (per + 24.0 * float(np.size(model.omega)))


def section_bytes(model, n_stations: float) -> float:
    """Peak bytes of ``model.mesh.chord_sections`` at ``n_stations`` stations: about six (n_stations,
    n_boundary_edges) temporaries."""
    return 48.0 * float(n_stations) * float(model.mesh.boundary_edges().shape[0])


def substeps(omega_max: float, dt: float, max_phase: float) -> int:
    """RK4 sub-steps per output step so that ω_max h <= max_phase (any size: checked before use)."""
    return max(1, math.ceil(omega_max * dt / max_phase))
