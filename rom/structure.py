"""Modal structural dynamics of the flapping wing in its rotating frame (paper Sec. II B 1).

Modal equation of motion (Eq. 9), for each retained mode k:

    q̈_k + 2 ζ_k ω_k q̇_k + [ω_k² - (Ω_x² + Ω_y²)] q_k = dΩ/dt · b_k - Ω_z Ω · a_k + Q_k

(Euler forcing, centrifugal forcing, centrifugal softening; Q_k = ∫ dF_z φ_k, Eq. 12). It is the
exact Lagrange equation of R = x e_x + y e_y + W e_z with W = Σ φ_k q_k and mass-normalised
modes (re-derived from the d'Alembert forces in ``tests/test_structure.py``).

Angular momentum about O (Eq. 14, with Ω_z for the printed ω_z) and inertial moment (Eq. 15):

    H_0 = I_0 Ω + Σ_k [ -q_k (a_k·Ω) e_z - b_k q̇_k - Ω_z a_k q_k + (Ω - Ω_z e_z) q_k² ]
    M_0 = Ω × H_0 + dH_0/dt|_xyz,

dH_0/dt taken analytically from Ω, dΩ/dt, q, q̇, q̈. Total moment M_total = M_0 - M_aero and the
average power (Eq. 28) P̄ = (1/T) ∫ M_total · Ω dt.

Arrays: time first, then modes; vectors have components (x, y, z) last: Ω (n_t, 3),
q (n_t, n_modes). SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


PAPER_RETAINED_MODES = 2  #: modes the paper retains (Sec. III)
PAPER_DAMPING = 0.05  #: the paper's modal damping ratio ζ (Table I)


@dataclass(frozen=True, eq=False)
class ModalStructure:
    """The retained modes of a wing, as Eq. 9 and Eq. 14 need them (SI).

    Attributes
    ----------
    omega : (n,) natural frequencies [rad/s]. damping : (n,) ζ_k [-].
    a, b : (n, 3) Eq. 10-11 [kg^1/2 m]. inertia : (3, 3) I_0 about O [kg m²]. mass : [kg].
    """

    omega: np.ndarray
    damping: np.ndarray
    a: np.ndarray
    b: np.ndarray
    inertia: np.ndarray
    mass: float

    def __post_init__(self) -> None:
        omega = np.asarray(self.omega, float).reshape(-1)
        n = omega.size
        damping = np.broadcast_to(np.asarray(self.damping, float), (n,)).copy()
        if n == 0:
            raise ValueError("at least one mode must be retained")
        if not np.all(np.isfinite(omega)) or np.any(omega <= 0):
            raise ValueError(f"natural frequencies must be positive, got {omega.tolist()} rad/s")
        if not np.all(np.isfinite(damping)) or np.any(damping < 0):
            raise ValueError(f"damping ratios must be >= 0, got {damping.tolist()}")
        for name, arr, shape in (("a", self.a, (n, 3)), ("b", self.b, (n, 3)), ("inertia", self.inertia, (3, 3))):
            arr = np.asarray(arr, float)
            if arr.shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "omega", omega)
        object.__setattr__(self, "damping", damping)

    @property
    def n_modes(self) -> int:
        return self.omega.size

    @classmethod
    def from_model(cls, model, n_modes: int | None = PAPER_RETAINED_MODES, damping=PAPER_DAMPING) -> "ModalStructure":
        """The first ``n_modes`` modes of a :class:`modal.ModalModel` (all if None), ζ = ``damping``;
        ``damping=None``: the model's measured ratios (``model.damping_ratios``, :mod:`modal.measured`)
        where it has them, else :data:`PAPER_DAMPING`."""
        n = model.n_modes if n_modes is None else int(n_modes)
        if not 1 <= n <= model.n_modes:
            raise ValueError(f"n_modes must be in [1, {model.n_modes}] (modes in the model file), got {n_modes!r}")
        if damping is None:
            measured = getattr(model, "damping_ratios", None)
            damping = PAPER_DAMPING if measured is None else np.asarray(measured, float)[:n]
        return cls(model.omega[:n], np.broadcast_to(np.asarray(damping, float), (n,)).copy(),
                   model.a[:n], model.b[:n], model.inertia, model.mass)

    def softened_stiffness(self, omega_wing: np.ndarray) -> np.ndarray:
        """(n_t, n) ω_k² - (Ω_x² + Ω_y²): negative where centrifugal softening destabilises mode k."""
        return self.omega**2 - (omega_wing[:, 0] ** 2 + omega_wing[:, 1] ** 2)[:, None]


def modal_table(s: ModalStructure) -> np.ndarray:
    """The compiled view of the retained modes, one row per mode: (n, 8) columns ω_k [rad/s], ζ_k,
    a_k (3) and b_k (3) [kg^1/2 m]. One array, not a tuple of four: compiled code pays a reference
    count for every array it takes out of a tuple, and Eq. 9 is evaluated at every RK4 stage."""
    return np.ascontiguousarray(np.column_stack([s.omega, s.damping, s.a, s.b]), dtype=float)


@njit(cache=True)
def eq9_acceleration(modes, kinematics, k, q, dq, out):
    """Eq. 9 without Q_k at one instant: q̈ into ``out`` (n,), the one implementation of Eq. 9.

    modes : (n, 8) :func:`modal_table`; kinematics : (n_k, 2, 3) Ω and dΩ/dt [rad/s, rad/s²] at
    the sample times, k the sample; q, dq (n,).
    q̈_k = dΩ/dt · b_k - Ω_z Ω · a_k - 2 ζ_k ω_k q̇_k - [ω_k² - (Ω_x² + Ω_y²)] q_k.
    """
    w0, w1, w2 = kinematics[k, 0, 0], kinematics[k, 0, 1], kinematics[k, 0, 2]
    d0, d1, d2 = kinematics[k, 1, 0], kinematics[k, 1, 1], kinematics[k, 1, 2]
    soft = w0 * w0 + w1 * w1
    for m in range(q.size):
        omega_n, zeta = modes[m, 0], modes[m, 1]
        forcing = d0 * modes[m, 5] + d1 * modes[m, 6] + d2 * modes[m, 7] \
            - w2 * (w0 * modes[m, 2] + w1 * modes[m, 3] + w2 * modes[m, 4])
        out[m] = forcing - 2.0 * zeta * omega_n * dq[m] - (omega_n * omega_n - soft) * q[m]


@njit(cache=True)
def _eq9_history(modes, kinematics, q, dq):
    out = np.empty(q.shape)
    for i in range(q.shape[0]):
        eq9_acceleration(modes, kinematics, i, q[i], dq[i], out[i])
    return out


def modal_acceleration(s: ModalStructure, omega_wing, domega_wing, q, dq, generalized_force=0.0) -> np.ndarray:
    """q̈ (n_t, n) from Eq. 9 (:func:`eq9_acceleration`) for Ω, dΩ/dt (n_t, 3), q, q̇ (n_t, n) and Q_k
    (broadcast to (n_t, n))."""
    c = lambda v: np.ascontiguousarray(v, dtype=float)  # noqa: E731
    kin = c(np.stack([omega_wing, domega_wing], axis=1))  # (n_t, 2, 3)
    return _eq9_history(modal_table(s), kin, c(q), c(dq)) + generalized_force


def angular_momentum(s: ModalStructure, omega_wing, q, dq) -> np.ndarray:
    """H_0 (n_t, 3) about O in wing-frame components, Eq. 14 [kg m² s⁻¹]."""
    ez = np.array([0.0, 0.0, 1.0])
    a_dot_omega = omega_wing @ s.a.T  # (n_t, n)
    omega_z = omega_wing[:, 2:3]
    q2 = np.sum(q * q, axis=1, keepdims=True)
    return (omega_wing @ s.inertia.T
            - np.sum(q * a_dot_omega, axis=1, keepdims=True) * ez
            - dq @ s.b
            - omega_z * (q @ s.a)
            + (omega_wing - omega_z * ez) * q2)


def inertial_moment(s: ModalStructure, omega_wing, domega_wing, q, dq, ddq) -> np.ndarray:
    """M_0 = Ω × H_0 + dH_0/dt (n_t, 3) [N m], Eq. 15, dH_0/dt analytic (H_0 as
    :func:`angular_momentum`); Ω, dΩ/dt (n_t, 3), q, q̇, q̈ (n_t, n)."""
    c = lambda v: np.ascontiguousarray(v, dtype=float)  # noqa: E731
    W = c(omega_wing)
    out = np.empty((W.shape[0], 3))
    _inertial_moment((W, c(domega_wing)), (c(q), c(dq), c(ddq)), c(s.a), c(s.b), c(s.inertia), out)
    return out


@njit(cache=True)
def _inertial_moment(omega, state, a, b, inertia, out):
    """:func:`inertial_moment` sample by sample into ``out`` (n_t, 3), omega = (Ω, dΩ/dt),
    state = (q, q̇, q̈): with A = Σ q_k a_k, H_0 = I Ω - (q·aΩ) e_z - Σ q̇_k b_k - Ω_z A
    + (Ω - Ω_z e_z) |q|² and its time derivative."""
    W, dW = omega
    q, dq, ddq = state
    nm = q.shape[1]
    A, dA, B, dB = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    h, dh = np.empty(3), np.empty(3)
    for t in range(W.shape[0]):
        w0, w1, w2 = W[t, 0], W[t, 1], W[t, 2]
        d0, d1, d2 = dW[t, 0], dW[t, 1], dW[t, 2]
        q2 = 0.0
        dq2 = 0.0
        qaw = 0.0  # Σ q_k (a_k · Ω)
        dqaw = 0.0  # Σ q̇_k (a_k · Ω) + q_k (a_k · dΩ/dt)
        for i in range(3):
            A[i] = 0.0
            dA[i] = 0.0
            B[i] = 0.0
            dB[i] = 0.0
        for k in range(nm):
            qk, dqk, ddqk = q[t, k], dq[t, k], ddq[t, k]
            aw = a[k, 0] * w0 + a[k, 1] * w1 + a[k, 2] * w2
            adw = a[k, 0] * d0 + a[k, 1] * d1 + a[k, 2] * d2
            q2 += qk * qk
            dq2 += 2.0 * qk * dqk
            qaw += qk * aw
            dqaw += dqk * aw + qk * adw
            for i in range(3):
                A[i] += qk * a[k, i]
                dA[i] += dqk * a[k, i]
                B[i] += dqk * b[k, i]
                dB[i] += ddqk * b[k, i]
        for i in range(3):
            h[i] = inertia[i, 0] * w0 + inertia[i, 1] * w1 + inertia[i, 2] * w2 - B[i] - w2 * A[i]
            dh[i] = inertia[i, 0] * d0 + inertia[i, 1] * d1 + inertia[i, 2] * d2 - dB[i] - d2 * A[i] - w2 * dA[i]
        h[0] += w0 * q2
        h[1] += w1 * q2
        h[2] -= qaw
        dh[0] += d0 * q2 + w0 * dq2
        dh[1] += d1 * q2 + w1 * dq2
        dh[2] -= dqaw
        out[t, 0] = w1 * h[2] - w2 * h[1] + dh[0]
        out[t, 1] = w2 * h[0] - w0 * h[2] + dh[1]
        out[t, 2] = w0 * h[1] - w1 * h[0] + dh[2]


def period_mean(values: np.ndarray) -> np.ndarray:
    """Mean over one period of samples taken at t_i = t_0 + i T / n, i = 0..n-1 (axis 0).

    For periodic data this rectangle rule is the trapezoidal rule, spectrally accurate.
    """
    return np.mean(values, axis=0)


def mean_power(total_moment: np.ndarray, omega_wing: np.ndarray) -> float:
    """Eq. 28: P̄ = (1/T) ∫ M_total · Ω dt [W] from one period of uniform samples (n_t, 3)."""
    return float(period_mean(np.einsum("ti,ti->t", total_moment, omega_wing)))
