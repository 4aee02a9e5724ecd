"""Why the coupled 3D UVLM flights with the whole wake are rough: candidate coupling schemes, measured.

    python scripts/studies/uvlm3d_coupling_study.py            # markdown table on stdout (VALIDATION.md)
    python scripts/studies/uvlm3d_coupling_study.py --check    # only the replica check below

A Python replica of the compiled loop (:func:`rom.integrator._integrate` with the uvlm3d hooks:
the lattice advanced once per output step, G = Q + M_a q̈_lag held over the step's RK4 sub-steps,
(I + M_a) q̈ = Eq. 9 + G), which reproduces ``fly`` to round-off (``--check``: 6 x 5 panels, two
wingbeats), with three ways to treat the load within a step:

* ``hold``: as the loop (the flight's constant M_a, from the wingbeat's mean trailing-edge ring);
* ``fd``: M_a recomputed at every step as the finite-difference linearisation of ``lattice_step``
  itself in q̇ about the current state (wake, geometry, trailing-edge ring line; the quasi-steady
  Kutta-Joukowski part included), M_n = -dt/1.5 ∂Q_n/∂q̇_n, used both in (I + M_n) and in G;
* ``pc``: strong coupling, one correction: the load linear between the lattice at t_n and a trial
  lattice step at t_{n+1} from the predicted state (second order in the load; twice the lattice).

and, on the wake's side, cores growing with age (``wake_viscosity`` ν_w).

The free wake near a hovering wing is chaotic once the wing meets the wake of its previous
wingbeat, so one flight's sixth-wingbeat roughness is one draw: each case is flown ``seeds`` times,
the wake moved by 1e-9 m (random) after the first wingbeat, and the median over the flights and
wingbeats 4-6 of the largest step-to-step second difference of F_z per wingbeat is reported. The
stiff paper wing (2.4e8 Pa) on a 6 x 5 lattice, 72 steps, 6 wingbeats from rest; about 20 minutes.
"""

from __future__ import annotations

import logging
import sys

import numpy as np
from flapwing import meshes, modal
from flapwing.rom import uvlm3d
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.integrator import flight_setup
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.structure import eq9_acceleration, modal_table
from flapwing.rom.uvlm2d import backward_difference
from flapwing.rom.uvlm3d import UVLM3DParameters

WINGS = {"flexible": 7.3e7, "medium": 1.365e8, "stiff": 2.4e8, "rigid": 7.3e11}
KIN = Kinematics.harmonic()


def wing(E):
    return modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(E, 235.5, 0.17e-3), 2)


def _copy_state(st):
    return type(st)(*[np.array(a, copy=True) for a in st])


class Replica:
    """The coupled loop, one output step at a time (:meth:`advance`); ``ma_scale`` scales M_a."""

    def __init__(self, model, params: UVLM3DParameters, n_steps: int = 72, wingbeats: int = 6,
                 ma_scale: float = 1.0):
        self.setup = flight_setup(model, KIN, 2, None, FlightSettings(steps_per_wingbeat=n_steps, wingbeats=wingbeats),
                                  72)
        prep = uvlm3d.prepare(model, params, self.setup)
        self.kernel, self.state = prep.kernel, prep.state
        self.ma = prep.added_mass * ma_scale
        s = self.setup
        self.modes = modal_table(s.structure)
        self.kin = np.ascontiguousarray(np.stack([s.kin_half.angular_velocity, s.kin_half.angular_acceleration], axis=1))
        self.n_steps, self.n_sub, self.h, self.dt = n_steps, s.n_sub, s.h, s.dt
        self.nm = s.structure.n_modes
        self.q, self.dq = np.zeros(self.nm), np.zeros(self.nm)
        self.hist = np.zeros((2, self.nm))  # q̇ one and two steps ago
        self.step = 0

    def _omega(self, step):
        k0 = 2 * self.n_sub * (step % self.n_steps)
        return k0, (self.kin[k0, 0, 0], self.kin[k0, 0, 1], self.kin[k0, 0, 2])

    def _lattice(self, state, q, dq, hist, step, ma):
        """Advance ``state`` once: (G, loads) with G = Q + M_a q̈_lag."""
        _, om = self._omega(step)
        Q, loads = np.zeros(self.nm), np.zeros(6)
        uvlm3d.lattice_step(self.kernel, state, q, dq, om, step, Q, loads)
        lag = np.array([backward_difference(dq[m], hist[0, m], hist[1, m], step, self.dt) for m in range(self.nm)])
        return Q + ma @ lag, loads

    def _rk4(self, k0, load, inverse_mass):
        """The step's n_sub RK4 sub-steps from (q, q̇) with the load load(t) (t from the step's start)."""
        q, dq, h, n_k = self.q, self.dq, self.h, 2 * self.n_sub * self.n_steps
        tmp = np.zeros(self.nm)

        def acc(k, t, q, dq):
            eq9_acceleration(self.modes, self.kin, k, q, dq, tmp)
            return inverse_mass @ (tmp + load(t))

        for sub in range(self.n_sub):
            ka = (k0 + 2 * sub) % n_k
            kb, kc = (ka + 1) % n_k, (ka + 2) % n_k
            t0 = sub * h
            k1v = acc(ka, t0, q, dq)
            k2q = dq + 0.5 * h * k1v
            k2v = acc(kb, t0 + h / 2, q + 0.5 * h * dq, k2q)
            k3q = dq + 0.5 * h * k2v
            k3v = acc(kb, t0 + h / 2, q + 0.5 * h * k2q, k3q)
            k4q = dq + h * k3v
            k4v = acc(kc, t0 + h, q + h * k3q, k4q)
            q = q + h / 6 * (dq + 2 * k2q + 2 * k3q + k4q)
            dq = dq + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        return q, dq

    def _fd_added_mass(self):
        """-dt/c ∂Q/∂q̇ of lattice_step about the current state (c = 1.5, the backward difference's)."""
        _, om = self._omega(self.step)
        eps = 1e-6 * max(np.abs(self.dq).max(), 1e-3)
        cols = []
        for m in (None, *range(self.nm)):
            dq = self.dq.copy()
            if m is not None:
                dq[m] += eps
            Q = np.zeros(self.nm)
            uvlm3d.lattice_step(self.kernel, _copy_state(self.state), self.q, dq, om, self.step, Q, np.zeros(6))
            cols.append(Q)
        c = 1.0 if self.step < 2 else 1.5
        return -np.column_stack([(cols[1 + m] - cols[0]) / eps for m in range(self.nm)]) * self.dt / c

    def advance(self, scheme: str = "hold") -> np.ndarray:
        """One output step; returns the loads (6,) at its start."""
        k0, _ = self._omega(self.step)
        ma = self._fd_added_mass() if scheme == "fd" else self.ma
        inverse_mass = np.linalg.inv(np.eye(self.nm) + ma)
        G, loads = self._lattice(self.state, self.q, self.dq, self.hist, self.step, ma)
        q1, dq1 = self._rk4(k0, lambda t: G, inverse_mass)
        if scheme == "pc" and self.step >= 2:
            G1, _ = self._lattice(_copy_state(self.state), q1, dq1, np.array([self.dq, self.hist[0]]), self.step + 1, ma)
            slope = (G1 - G) / self.dt
            q1, dq1 = self._rk4(k0, lambda t: G + slope * t, inverse_mass)
        self.hist[1], self.hist[0] = self.hist[0], self.dq
        self.q, self.dq = q1, dq1
        self.step += 1
        return loads


def check(nc: int = 6, ns: int = 5, wingbeats: int = 2) -> float:
    """Largest |F_z(replica) - F_z(fly)| over the last wingbeat, relative to the peak."""
    m = wing(WINGS["stiff"])
    p = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns)
    rep = Replica(m, p, wingbeats=wingbeats)
    fz = np.array([rep.advance()[2] for _ in range(72 * wingbeats)])[-72:]
    ref = fly(m, KIN, p, settings=FlightSettings(steps_per_wingbeat=72, wingbeats=wingbeats)).force_wing[:, 2]
    return float(np.abs(fz - ref).max() / np.abs(ref).max())


def roughness(name: str = "stiff", scheme: str = "hold", ma_scale: float = 1.0, n_steps: int = 72, seeds: int = 4,
              nc: int = 6, ns: int = 5, wingbeats: int = 6, wake_viscosity: float = 0.0) -> dict:
    """The largest step-to-step second difference of F_z [mN] per wingbeat (seeds, wingbeats) and
    the median over wingbeats 4.. of all flights."""
    m = wing(WINGS[name])
    out = []
    for seed in range(seeds):
        rep = Replica(m, UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, wake_viscosity=wake_viscosity),
                      n_steps, wingbeats, ma_scale)
        fz = []
        for k in range(n_steps * wingbeats):
            if k == n_steps:
                rep.state.wake[:] += 1e-9 * np.random.default_rng(seed).standard_normal(rep.state.wake.shape)
            fz.append(1e3 * rep.advance(scheme)[2])
        fz = np.array(fz).reshape(wingbeats, n_steps)
        out.append(np.abs(fz[:, 2:] - 2 * fz[:, 1:-1] + fz[:, :-2]).max(axis=1))
    out = np.array(out)
    return {"wing": name, "scheme": scheme, "ma_scale": ma_scale, "steps": n_steps, "wake_viscosity": wake_viscosity,
            "per_wingbeat": out.tolist(), "median": float(np.median(out[:, 3:]))}


#: (wing, scheme, M_a scale, steps, ν_w [m²/s]: the wake cores' growth, rom.uvlm3d.UVLM3DParameters)
CASES = [("stiff", "hold", 1.0, 72, 0.0), ("rigid", "hold", 1.0, 72, 0.0), ("stiff", "hold", 1.2, 72, 0.0),
         ("stiff", "fd", 1.0, 72, 0.0), ("stiff", "pc", 1.0, 72, 0.0), ("stiff", "hold", 1.0, 144, 0.0),
         ("stiff", "hold", 1.0, 72, 1.5e-5), ("stiff", "hold", 1.0, 72, 6e-5)]


def main() -> list[dict]:
    logging.getLogger("flapwing.rom.uvlm3d").setLevel(logging.ERROR)
    return [roughness(w, scheme, ma, n, wake_viscosity=nu) for w, scheme, ma, n, nu in CASES]


def table(rows: list[dict]) -> str:
    out = [("| wing | scheme | M_a scale | steps | ν_w [m²/s] | max 2nd difference of F_z per wingbeat 4, 5, 6, "
            "each flight [mN] | median [mN] |"), "|---|---|---|---|---|---|---|"]
    for r in rows:
        flights = "; ".join(", ".join(f"{v:.2f}" for v in f[3:]) for f in r["per_wingbeat"])
        out.append(f"| {r['wing']} | {r['scheme']} | {r['ma_scale']:g} | {r['steps']} | {r['wake_viscosity']:g} | "
                   f"{flights} | {r['median']:.2f} |")
    return "\n".join(out)


if __name__ == "__main__":
    logging.getLogger("flapwing.rom.uvlm3d").setLevel(logging.ERROR)
    print(f"replica against fly, 6 x 5, 2 wingbeats: {check():.2e} of the peak F_z")
    if "--check" not in sys.argv:
        print(table(main()))
