"""Two-dimensional unsteady vortex lattice method for a thin, deforming plate (paper Sec. II B 3).

Katz & Plotkin's lumped-vortex plate (Low-Speed Aerodynamics, 2nd ed., Sec. 13.8), in a frame
fixed to the plate's section (coordinates (x, z) [m], x from the leading edge towards the
trailing edge, z normal). The frame moves through still air: the velocity of the frame's point r
relative to the air is V_f(r) = V0 + w (r_z, -r_x) (a translation V0 [m/s] and a rotation rate
w [rad/s] about +y). The plate's nodes may also move relative to the frame (deformation).

Each step:

1. panels between consecutive nodes; bound vortex at the panel's quarter point, control point at
   its three-quarter point, tangent τ, normal n = (-τ_z, τ_x);
2. a new wake vortex is shed at TE + ``shed_fraction`` · dt · (relative air velocity at the TE);
3. non-penetration at every control point (relative normal velocity of the air zero, including
   the plate's deformation velocity) and Kelvin's theorem Σ Γ_bound + Γ_shed = Σ Γ_bound(previous)
   (Eq. 26) give the (N_p + 1) × (N_p + 1) system for the bound and shed strengths;
4. pressure jump from the unsteady Bernoulli equation (Eq. 27),
   ΔP_i = ρ [ (u_rel · τ_i) Γ_i / ds_i + d/dt (Σ_{j<i} Γ_j + Γ_i / 2) ],
   u_rel the air's velocity relative to the panel from the kinematics and the wake (Katz & Plotkin
   13.37). **Departure from Eq. 27 / K&P 13.37**, which sum Γ_j up to j = i: the potential jump
   averaged over panel i counts half of the panel's own vortex (its vorticity is spread over the
   panel); the printed sum over-counts the added-mass lift by ρ (ds/2) dΓ/dt, +3 % at k = 1
   against Theodorsen with 20 panels, +0.25 % with the half (VALIDATION.md). d/dt by second-order
   backward differences (first order on the first step); the panel
   force per unit span is ΔP_i ds_i n_i at the panel's vortex point (lift positive for Γ > 0);
5. every wake vortex moves with the local induced velocity (in the moving frame, minus V_f), and
   only the newest ``n_wake`` are kept.

Biot-Savart (Eq. 23) with the cut-off of Eq. 24 (inside r_co the induced speed falls linearly to
zero). **Where the cut-off applies** (the paper does not say): to the velocities that convect the
wake (wake on wake and bound vortices on wake), where point vortices meet and the roll-up is
singular. Velocities induced *on the plate* (control and vortex points) use plain Biot-Savart.
Applying 0.25 c there too damps the near wake, which always lies within 0.25 c of the trailing
edge, except its newest vortex, whose strength shrinks with dt: the results then drift without
converging as dt is refined (VALIDATION.md shows it), so we do not.

The lumped-vortex discretisation converges when panels and time step are refined together
(U dt / ds about constant, Katz & Plotkin's rule of wake spacing close to panel length); with the
panels fixed and dt -> 0 it drifts by about 1 % per halving (VALIDATION.md).

Signs: Γ > 0 induces downwash (-z) behind it (Eq. 23) and gives a force along +n.
:func:`simulate_plate` is the standalone entry point for a rigid flat plate in plunge and pitch.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit

from .aero import AIR_DENSITY

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class UVLMParameters:
    """Table II defaults: 20 blades, 20 panels per blade, 100 wake vortices, cut-off 0.25 c."""

    n_panels: int = 20
    n_wake: int = 100
    cutoff: float = 0.25  #: r_co as a fraction of the (local) chord
    n_blades: int = 20
    air_density: float = AIR_DENSITY
    shed_fraction: float = 0.25  #: where the new wake vortex sits, in units of the TE's travel per step
    implicit_added_mass: bool = True  #: quasi-3D coupling: implicit added mass (False: plain staggering)

    def __post_init__(self) -> None:
        for name in ("n_panels", "n_wake", "n_blades"):
            v = getattr(self, name)
            if isinstance(v, bool) or int(v) != v or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if not (np.isfinite(self.cutoff) and self.cutoff > 0):
            raise ValueError(f"cutoff must be a positive fraction of the chord, got {self.cutoff!r}")
        if not (np.isfinite(self.air_density) and self.air_density >= 0):
            raise ValueError(f"air_density must be finite and >= 0, got {self.air_density!r}")
        if not (0.0 < self.shed_fraction <= 1.0):
            raise ValueError(f"shed_fraction must be in (0, 1], got {self.shed_fraction!r}")


@njit(cache=True, error_model="numpy")
def _induced_sums(targets, vortices, rco2, out):
    """out = (su, sw) (n_t,): the velocity (u, w) induced at the points targets = (tx, tz, n_t),
    (tx, tz)[:n_t], by the vortices = (vx, vz, gam, n), v[:n] (Eq. 23-24), overwritten. The loop
    over the points is the inner one, so that it vectorises without reordering any point's sum
    (sources in order); r² >= rco2 > 0."""
    tx, tz, n_t = targets
    vx, vz, gam, n = vortices
    su, sw = out
    for i in range(n_t):
        su[i] = 0.0
        sw[i] = 0.0
    for k in range(n):
        x, z, g = vx[k], vz[k], gam[k]
        for i in range(n_t):
            dx = tx[i] - x
            dz = tz[i] - z
            r2 = dx * dx + dz * dz
            r2 = r2 if r2 > rco2 else rco2
            f = g / (TWO_PI * r2)
            su[i] += f * dz
            sw[i] -= f * dx


@njit(cache=True, error_model="numpy", fastmath=True)
def _self_induced_sums(x, z, gam, n, rco2, su, sw):
    """su, sw (n,) = the velocity (u, w) induced at each of the vortices (x, z, gam)[:n] by all the
    others (Eq. 23-24; a vortex induces nothing at its own centre), overwritten. Each pair's
    kernel 1 / (2 pi r²) is computed once and used for both (half the divisions of
    :func:`_induced_sums`); fastmath lets the inner sums vectorise (round-off order only)."""
    for i in range(n):
        su[i] = 0.0
        sw[i] = 0.0
    for k in range(n):
        xk, zk, gk = x[k], z[k], gam[k]
        uk = 0.0
        wk = 0.0
        for i in range(k):
            dx = x[i] - xk
            dz = z[i] - zk
            r2 = dx * dx + dz * dz
            r2 = r2 if r2 > rco2 else rco2
            f = 1.0 / (TWO_PI * r2)
            su[i] += gk * f * dz
            sw[i] -= gk * f * dx
            uk -= gam[i] * f * dz
            wk += gam[i] * f * dx
        su[k] += uk
        sw[k] += wk


@njit(cache=True)
def _point_vortex(px, pz, vx, vz, rco2):
    """Velocity (u, w) at (px, pz) of a unit vortex at (vx, vz)."""
    dx = px - vx
    dz = pz - vz
    r2 = dx * dx + dz * dz
    r2 = r2 if r2 > rco2 else rco2
    f = 1.0 / (TWO_PI * r2)
    return f * dz, -f * dx


#: Constant inputs of one blade's step: dt [s], rho [kg m^-3], rco the wake cut-off radius [m],
#: shed_fraction [-] (UVLMParameters).
PlateParams = namedtuple("PlateParams", ["dt", "rho", "rco", "shed_fraction"])


@njit(cache=True)
def backward_difference(x, x1, x2, step, dt):
    """dx/dt from x now, one (x1) and two (x2) steps ago: second-order backward differences, first
    order on the second step and x / dt on the first (x = 0 before the start). The one rule for the
    unsteady pressure's dΓ/dt and the implicit added mass's lagged acceleration (rom.uvlm)."""
    if step == 0:
        return x / dt
    if step == 1:
        return (x - x1) / dt
    return (1.5 * x - 2.0 * x1 + 0.5 * x2) / dt


@njit(cache=True)
def plate_step(panel, frame, par, wake, n_wake, gammas, step, out):
    """Advance one blade's 2D UVLM by one step.

    panel = (nodes, vdef) : (N_p + 1, 2) node positions and deformation velocities in the frame [m, m/s].
    frame = (v0x, v0z, w) : frame velocity V_f(r) = V0 + w (r_z, -r_x) relative to the air.
    par : PlateParams. wake : (n_wake_max, 3) wake vortices (x, z, Γ), oldest first; n_wake: how
    many are in use. gammas = (gamma, gamma_prev, gamma_prev2) : (N_p,) bound strengths now
    (output), one and two steps ago. step : number of steps already taken (0 on the first).
    out = (force, points) : (N_p, 2) outputs, the panel force per unit span [N/m] and its point
    (the vortex point). Returns (new wake count, shed strength).
    """
    nodes, vdef = panel
    v0x, v0z, w = frame
    dt, rho, rco, shed_fraction = par.dt, par.rho, par.rco, par.shed_fraction
    gamma, gamma_prev, gamma_prev2 = gammas
    force, points = out
    n_wake_max = wake.shape[0]
    npan = nodes.shape[0] - 1
    rco2 = rco * rco
    px = np.empty(npan)
    pz = np.empty(npan)
    cx = np.empty(npan)
    cz = np.empty(npan)
    tx = np.empty(npan)
    tz = np.empty(npan)
    ds = np.empty(npan)
    cvx = np.empty(npan)
    cvz = np.empty(npan)
    pvx = np.empty(npan)
    pvz = np.empty(npan)
    for i in range(npan):
        ax, az = nodes[i, 0], nodes[i, 1]
        bx, bz = nodes[i + 1, 0], nodes[i + 1, 1]
        lx, lz = bx - ax, bz - az
        length = np.sqrt(lx * lx + lz * lz)
        ds[i] = length
        tx[i] = lx / length
        tz[i] = lz / length
        px[i] = ax + 0.25 * lx
        pz[i] = az + 0.25 * lz
        cx[i] = ax + 0.75 * lx
        cz[i] = az + 0.75 * lz
        # deformation velocity at the vortex and control points (linear along the panel)
        pvx[i] = 0.75 * vdef[i, 0] + 0.25 * vdef[i + 1, 0]
        pvz[i] = 0.75 * vdef[i, 1] + 0.25 * vdef[i + 1, 1]
        cvx[i] = 0.25 * vdef[i, 0] + 0.75 * vdef[i + 1, 0]
        cvz[i] = 0.25 * vdef[i, 1] + 0.75 * vdef[i + 1, 1]
    te_x, te_z = nodes[npan, 0], nodes[npan, 1]
    tiny2 = (1e-9 * (te_x - nodes[0, 0])) ** 2  # plain Biot-Savart on the plate, guarded against r = 0
    rel_x = -(v0x + w * te_z) - vdef[npan, 0]
    rel_z = -(v0z - w * te_x) - vdef[npan, 1]
    sx = te_x + shed_fraction * dt * rel_x
    sz = te_z + shed_fraction * dt * rel_z
    wx = wake[:, 0]
    wz = wake[:, 1]
    wg = wake[:, 2]

    # linear system: N_p non-penetration rows + Kelvin
    a = np.zeros((npan + 1, npan + 1))
    rhs = np.zeros(npan + 1)
    vel = np.zeros(2)
    su = np.empty(max(npan, n_wake + 1))
    sw = np.empty(max(npan, n_wake + 1))
    _induced_sums((cx, cz, npan), (wx, wz, wg, n_wake), tiny2, (su, sw))
    for i in range(npan):
        nx, nz = -tz[i], tx[i]
        for j in range(npan):
            u, ww = _point_vortex(cx[i], cz[i], px[j], pz[j], 0.0)
            a[i, j] = u * nx + ww * nz
        u, ww = _point_vortex(cx[i], cz[i], sx, sz, 0.0)
        a[i, npan] = u * nx + ww * nz
        vel[0] = -(v0x + w * cz[i]) - cvx[i] + su[i]
        vel[1] = -(v0z - w * cx[i]) - cvz[i] + sw[i]
        rhs[i] = -(vel[0] * nx + vel[1] * nz)
    total_prev = 0.0
    for j in range(npan):
        a[npan, j] = 1.0
        total_prev += gamma_prev[j]
    a[npan, npan] = 1.0
    rhs[npan] = total_prev
    sol = np.linalg.solve(a, rhs)
    shed = sol[npan]

    # pressure (Eq. 27) and panel forces
    cum = 0.0
    cum1 = 0.0
    cum2 = 0.0
    _induced_sums((px, pz, npan), (wx, wz, wg, n_wake), tiny2, (su, sw))
    for i in range(npan):
        gamma[i] = sol[i]
        # potential jump averaged over panel i: upstream vortices plus half of its own (Γ_i spread
        # over the panel), not Katz & Plotkin's Σ_{j<=i}, which over-counts the added mass (VALIDATION.md)
        mid = cum + 0.5 * sol[i]
        mid1 = cum1 + 0.5 * gamma_prev[i]
        mid2 = cum2 + 0.5 * gamma_prev2[i]
        cum += sol[i]
        cum1 += gamma_prev[i]
        cum2 += gamma_prev2[i]
        dcum = backward_difference(mid, mid1, mid2, step, dt)
        vel[0] = -(v0x + w * pz[i]) - pvx[i] + su[i]
        vel[1] = -(v0z - w * px[i]) - pvz[i] + sw[i]
        u, ww = _point_vortex(px[i], pz[i], sx, sz, 0.0)
        vel[0] += shed * u
        vel[1] += shed * ww
        dp = rho * ((vel[0] * tx[i] + vel[1] * tz[i]) * sol[i] / ds[i] + dcum)
        force[i, 0] = -dp * ds[i] * tz[i]
        force[i, 1] = dp * ds[i] * tx[i]
        points[i, 0] = px[i]
        points[i, 1] = pz[i]

    # convect the wake and the shed vortex: dr/dt = v_induced - V_f(r)
    n_all = n_wake + 1
    xs = np.empty(n_all)
    zs = np.empty(n_all)
    gs = np.empty(n_all)
    for k in range(n_wake):
        xs[k] = wx[k]
        zs[k] = wz[k]
        gs[k] = wg[k]
    xs[n_wake] = sx
    zs[n_wake] = sz
    gs[n_wake] = shed
    newx = np.empty(n_all)
    newz = np.empty(n_all)
    bu = np.empty(n_all)
    bw = np.empty(n_all)
    _self_induced_sums(xs, zs, gs, n_all, rco2, su, sw)
    _induced_sums((xs, zs, n_all), (px, pz, sol, npan), rco2, (bu, bw))
    for k in range(n_all):
        newx[k] = xs[k] + dt * ((-(v0x + w * zs[k]) + su[k]) + bu[k])
        newz[k] = zs[k] + dt * ((-(v0z - w * xs[k]) + sw[k]) + bw[k])
    drop = n_all - n_wake_max if n_all > n_wake_max else 0
    m = n_all - drop
    for k in range(m):
        wake[k, 0] = newx[k + drop]
        wake[k, 1] = newz[k + drop]
        wake[k, 2] = gs[k + drop]
    return m, shed


@dataclass(frozen=True, eq=False)
class PlateHistory:
    """Standalone 2D results, per unit span: time (n_t,) [s]; lift, normal_force (n_t,) [N/m];
    bound_circulation, wake_circulation (n_t,) [m²/s] (wake: every vortex ever shed, kept or
    dropped); gamma (n_t, N_p) [m²/s]; wake (n_w, 3) final wake (x, z, Γ) in the plate frame."""

    time: np.ndarray
    lift: np.ndarray
    normal_force: np.ndarray
    bound_circulation: np.ndarray
    wake_circulation: np.ndarray
    gamma: np.ndarray
    wake: np.ndarray


def simulate_plate(chord: float, dt: float, n_steps: int, speed: float, direction: float = 0.0,
                   plunge=None, pitch=None, pivot: float = 0.25, params: UVLMParameters = UVLMParameters(),
                   cutoff: float | None = None) -> PlateHistory:
    """A rigid flat plate of ``chord`` [m] in a free stream, with prescribed plunge and pitch.

    Parameters
    ----------
    chord : [m]. dt : time step [s]. n_steps : number of steps (t_k = k dt, k = 0..n_steps-1).
    speed : free-stream speed U [m/s]; direction : its angle [rad] from the ground X axis, which is
        the plate's chord line at zero pitch (the air flows from the leading edge towards the trailing edge).
    plunge : callable t -> (h, dh/dt) [m, m/s], h the upward (+Z) displacement of the pivot; None: 0.
    pitch : callable t -> (θ, dθ/dt) [rad, rad/s], nose-up positive about the pivot; None: 0.
    pivot : pivot position along the chord as a fraction of the chord from the leading edge.
    params : panels, wake length, air density; ``cutoff`` [fraction of chord] overrides params.cutoff.

    Returns a :class:`PlateHistory`; lift is the force component normal to the free stream
    (positive to the left of the free-stream direction, i.e. up for direction 0).
    """
    if not (np.isfinite(chord) and chord > 0):
        raise ValueError(f"chord must be positive, got {chord!r}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be positive, got {dt!r}")
    if int(n_steps) != n_steps or n_steps < 1:
        raise ValueError(f"n_steps must be a positive integer, got {n_steps!r}")
    if not (np.isfinite(speed) and speed >= 0):
        raise ValueError(f"speed must be finite and >= 0, got {speed!r}")
    if speed * dt > chord:
        raise ValueError(f"the time step is too large: the free stream moves {speed * dt / chord:.3g} chords per "
                         "step, so a wake vortex would cross the plate in one step; use dt < chord / speed")
    cut = params.cutoff if cutoff is None else cutoff
    if not (np.isfinite(cut) and cut > 0 and (cut * chord) ** 2 > 0):  # the override skips UVLMParameters' check
        raise ValueError(f"cutoff must be a positive fraction of the chord, got {cut!r}")
    rco = cut * chord
    npan = params.n_panels
    t = np.arange(int(n_steps)) * dt
    zero = lambda tt: (np.zeros_like(tt), np.zeros_like(tt))  # noqa: E731
    h, dh = (plunge or zero)(t)
    th, dth = (pitch or zero)(t)
    h, dh, th, dth = (np.broadcast_to(np.asarray(v, float), t.shape) for v in (h, dh, th, dth))
    d = np.array([np.cos(direction), np.sin(direction)])
    # body axes in the ground frame (nose-up pitch turns the trailing edge down)
    ex = np.stack([np.cos(th), -np.sin(th)], axis=1)
    ez = np.stack([np.sin(th), np.cos(th)], axis=1)
    rel = np.stack([np.zeros_like(dh), dh], axis=1) - speed * d  # pivot velocity relative to the air
    v0x = np.einsum("ti,ti->t", rel, ex)
    v0z = np.einsum("ti,ti->t", rel, ez) + dth * pivot * chord
    nodes = np.column_stack([np.linspace(0.0, chord, npan + 1), np.zeros(npan + 1)])
    vdef = np.zeros_like(nodes)
    wake = np.zeros((params.n_wake, 3))
    n_wake = 0
    g, g1, g2 = np.zeros(npan), np.zeros(npan), np.zeros(npan)
    force, points = np.zeros((npan, 2)), np.zeros((npan, 2))
    par = PlateParams(float(dt), float(params.air_density), float(rco), float(params.shed_fraction))
    out_gamma = np.zeros((len(t), npan))
    lift, normal, wake_total = np.zeros(len(t)), np.zeros(len(t)), np.zeros(len(t))
    shed_total = 0.0
    for k in range(len(t)):
        n_wake, shed = plate_step((nodes, vdef), (v0x[k], v0z[k], dth[k]), par, wake, n_wake, (g, g1, g2), k,
                                  (force, points))
        shed_total += shed
        f = force.sum(axis=0)
        fg = f[0] * ex[k] + f[1] * ez[k]
        lift[k] = fg @ np.array([-d[1], d[0]])
        normal[k] = f[1]
        out_gamma[k] = g
        wake_total[k] = shed_total
        g2, g1 = g1, g.copy()
    return PlateHistory(t, lift, normal, out_gamma.sum(axis=1), wake_total, out_gamma, wake[:n_wake].copy())
