"""Prescribed flapping kinematics: roll, pitch, yaw and the wing frame's angular velocity (Eq. 1).

Frames (paper Sec. II A, NOTES.md): inertial X-Y-Z; roll (flap) α about +X, then pitch β about
the once-rotated y axis, then yaw γ about the twice-rotated z axis. The rotation wing -> inertial
is R = Rx(α) Ry(β) Rz(γ); a vector with wing-frame components v has inertial components R v.

The angular velocity in the wing frame (Eq. 1) is

    Ω_x = α̇ cos β cos γ + β̇ sin γ
    Ω_y = β̇ cos γ - α̇ cos β sin γ
    Ω_z = γ̇ + α̇ sin β

and dΩ/dt is its exact time derivative (no finite differences). Each angle is a periodic
signal: :class:`Harmonic` (amplitude, frequency, phase, offset), :class:`Fourier` (a user's
Fourier series) or :class:`Sampled` (a periodic cubic spline through a sampled time series).
Angles in radians, times in seconds. Arrays: time axis first, components last, (n_t, 3).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, Union

import numpy as np

from .memo import per_arguments

#: The paper's Table I kinematics: 10 Hz, roll 60° and pitch 45° at 90° phase, no yaw (degrees, Hz).
TABLE_I = {
    "frequency_hz": 10.0,
    "roll_amplitude_deg": 60.0, "roll_phase_deg": 0.0, "roll_offset_deg": 0.0,
    "pitch_amplitude_deg": 45.0, "pitch_phase_deg": 90.0, "pitch_offset_deg": 0.0,
    "yaw_amplitude_deg": 0.0, "yaw_phase_deg": 0.0, "yaw_offset_deg": 0.0,
}


def _finite(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v!r}")
    return v


def _positive(name: str, value) -> float:
    v = _finite(name, value)
    if v <= 0:
        raise ValueError(f"{name} must be positive, got {v!r}")
    return v


class AngleSignal(Protocol):
    """A periodic angle: ``evaluate(t)`` gives angle [rad], rate [rad/s], acceleration [rad/s²]."""

    frequency: float

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class Harmonic:
    """θ(t) = offset + amplitude sin(2π f t + phase); amplitude, phase, offset [rad], f [Hz]."""

    amplitude: float
    frequency: float
    phase: float = 0.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", _finite("amplitude", self.amplitude))
        object.__setattr__(self, "frequency", _positive("frequency", self.frequency))
        object.__setattr__(self, "phase", _finite("phase", self.phase))
        object.__setattr__(self, "offset", _finite("offset", self.offset))

    def evaluate(self, t):
        w = 2.0 * np.pi * self.frequency
        arg = w * np.asarray(t, float) + self.phase
        s, c = np.sin(arg), np.cos(arg)
        return self.offset + self.amplitude * s, self.amplitude * w * c, -self.amplitude * w * w * s


@dataclass(frozen=True, eq=False)
class Fourier:
    """θ(t) = offset + Σ_n [cos_n cos(2π n f t) + sin_n sin(2π n f t)], n = 1..N [rad], f [Hz]."""

    frequency: float
    cos: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sin: np.ndarray = field(default_factory=lambda: np.zeros(0))
    offset: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "frequency", _positive("frequency", self.frequency))
        object.__setattr__(self, "offset", _finite("offset", self.offset))
        a = np.asarray(self.cos, float).reshape(-1)
        b = np.asarray(self.sin, float).reshape(-1)
        n = max(a.size, b.size)
        a, b = np.pad(a, (0, n - a.size)), np.pad(b, (0, n - b.size))
        if not (np.isfinite(a).all() and np.isfinite(b).all()):
            raise ValueError("Fourier coefficients must be finite")
        object.__setattr__(self, "cos", a)
        object.__setattr__(self, "sin", b)

    def evaluate(self, t):
        t = np.asarray(t, float)
        n = np.arange(1, self.cos.size + 1)
        w = 2.0 * np.pi * self.frequency * n  # (N,)
        arg = t[..., None] * w
        c, s = np.cos(arg), np.sin(arg)
        angle = self.offset + c @ self.cos + s @ self.sin
        rate = (-s * w) @ self.cos + (c * w) @ self.sin
        accel = (-c * w**2) @ self.cos + (-s * w**2) @ self.sin
        return angle, rate, accel


@dataclass(frozen=True, eq=False)
class Sampled:
    """A periodic cubic spline through samples θ(t_i) over one period [t_0, t_0 + T).

    ``times`` (n,) [s] strictly increasing, ``values`` (n,) [rad]; the period is ``period`` [s]
    (default: the sample spacing times n, i.e. the samples cover one period without repeating
    the first one). Rates and accelerations are the spline's exact derivatives.
    """

    times: np.ndarray
    values: np.ndarray
    period: float | None = None

    def __post_init__(self) -> None:
        from scipy.interpolate import CubicSpline

        t = np.asarray(self.times, float).reshape(-1)
        v = np.asarray(self.values, float).reshape(-1)
        if t.size != v.size or t.size < 4:
            raise ValueError(f"need >= 4 samples with matching times and values, got {t.size} and {v.size}")
        if not (np.isfinite(t).all() and np.isfinite(v).all()):
            raise ValueError("sampled times and values must be finite")
        if np.any(np.diff(t) <= 0):
            raise ValueError("sampled times must be strictly increasing")
        period = (t[-1] - t[0]) * t.size / (t.size - 1) if self.period is None else _positive("period", self.period)
        if period <= t[-1] - t[0]:
            raise ValueError(f"period {period!r} s must exceed the sampled time span {t[-1] - t[0]!r} s")
        object.__setattr__(self, "period", period)
        spline = CubicSpline(np.append(t, t[0] + period), np.append(v, v[0]), bc_type="periodic")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "values", v)
        object.__setattr__(self, "_spline", spline)

    @property
    def frequency(self) -> float:
        return 1.0 / self.period

    def evaluate(self, t):
        t0 = self.times[0]
        tt = t0 + np.mod(np.asarray(t, float) - t0, self.period)
        s = self._spline
        return s(tt), s(tt, 1), s(tt, 2)


Signal = Union[Harmonic, Fourier, Sampled]


def constant(value: float = 0.0, frequency: float = 1.0) -> Harmonic:
    """A constant angle [rad] (a harmonic of zero amplitude)."""
    return Harmonic(0.0, frequency, 0.0, value)


@dataclass(frozen=True)
class KinematicState:
    """Kinematics sampled at times t: each array is (n_t, 3), components (x, y, z) of the wing frame."""

    angles: np.ndarray  # (α, β, γ) [rad]
    angular_velocity: np.ndarray  # Ω [rad/s], Eq. 1
    angular_acceleration: np.ndarray  # dΩ/dt [rad/s²]


@dataclass(frozen=True)
class Kinematics:
    """Roll α, pitch β, yaw γ signals sharing one flapping frequency."""

    roll: Signal
    pitch: Signal
    yaw: Signal

    def __post_init__(self) -> None:
        freqs = {name: s.frequency for name, s in (("roll", self.roll), ("pitch", self.pitch), ("yaw", self.yaw))
                 if not _is_constant(s)}
        if freqs and not np.allclose(list(freqs.values()), next(iter(freqs.values())), rtol=1e-12, atol=0):
            raise ValueError(f"roll, pitch and yaw must share one flapping frequency, got {freqs} Hz")

    @property
    def frequency(self) -> float:
        """Flapping frequency f [Hz] (of the first non-constant signal)."""
        for s in (self.roll, self.pitch, self.yaw):
            if not _is_constant(s):
                return s.frequency
        return self.roll.frequency

    @property
    def period(self) -> float:
        """Wingbeat period T = 1/f [s]."""
        return 1.0 / self.frequency

    @classmethod
    def harmonic(cls, frequency: float = TABLE_I["frequency_hz"],
                 roll_amplitude: float = np.deg2rad(TABLE_I["roll_amplitude_deg"]),
                 pitch_amplitude: float = np.deg2rad(TABLE_I["pitch_amplitude_deg"]),
                 yaw_amplitude: float = np.deg2rad(TABLE_I["yaw_amplitude_deg"]),
                 roll_phase: float = np.deg2rad(TABLE_I["roll_phase_deg"]),
                 pitch_phase: float = np.deg2rad(TABLE_I["pitch_phase_deg"]),
                 yaw_phase: float = np.deg2rad(TABLE_I["yaw_phase_deg"]),
                 roll_offset: float = np.deg2rad(TABLE_I["roll_offset_deg"]),
                 pitch_offset: float = np.deg2rad(TABLE_I["pitch_offset_deg"]),
                 yaw_offset: float = np.deg2rad(TABLE_I["yaw_offset_deg"])) -> "Kinematics":
        """Harmonic roll, pitch, yaw; the defaults are the paper's Table I (radians, Hz)."""
        return cls(Harmonic(roll_amplitude, frequency, roll_phase, roll_offset),
                   Harmonic(pitch_amplitude, frequency, pitch_phase, pitch_offset),
                   Harmonic(yaw_amplitude, frequency, yaw_phase, yaw_offset))

    def evaluate(self, t) -> KinematicState:
        """Angles, Ω (Eq. 1) and dΩ/dt at times ``t`` (n_t,) [s]."""
        t = np.atleast_1d(np.asarray(t, float))
        (a, da, dda), (b, db, ddb), (g, dg, ddg) = (s.evaluate(t) for s in (self.roll, self.pitch, self.yaw))
        cb, sb, cg, sg = np.cos(b), np.sin(b), np.cos(g), np.sin(g)
        omega = np.stack([da * cb * cg + db * sg, db * cg - da * cb * sg, dg + da * sb], axis=-1)
        domega = np.stack([
            dda * cb * cg - da * db * sb * cg - da * dg * cb * sg + ddb * sg + db * dg * cg,
            ddb * cg - db * dg * sg - dda * cb * sg + da * db * sb * sg - da * dg * cb * cg,
            ddg + dda * sb + da * db * cb,
        ], axis=-1)
        return KinematicState(np.stack([a, b, g], axis=-1), omega, domega)

    def rotation(self, t) -> np.ndarray:
        """(n_t, 3, 3) rotation wing -> inertial, R = Rx(α) Ry(β) Rz(γ)."""
        ang = self.evaluate(t).angles
        return rotation_matrix(ang[:, 0], ang[:, 1], ang[:, 2])


@per_arguments(maxsize=32)
def _period_samples(kinematics: Kinematics, n: int, step: float) -> KinematicState:
    state = kinematics.evaluate(np.arange(n) * step)
    for a in (state.angles, state.angular_velocity, state.angular_acceleration):
        a.setflags(write=False)
    return state


def period_samples(kinematics: Kinematics, n: int, step: float) -> KinematicState:
    """``kinematics.evaluate(arange(n) * step)``, read-only, and remembered for the last few
    (kinematics, n, step) asked: the flights of a sweep that share kinematics (every Fig. 12 case)
    evaluate them once per process. Kinematics of signals that cannot be hashed are evaluated
    each time."""
    return _period_samples(kinematics, int(n), float(step))


def period_rotation(kinematics: Kinematics, n: int, step: float) -> np.ndarray:
    """(n, 3, 3) R = Rx(α) Ry(β) Rz(γ) at the samples of :func:`period_samples` (the same angles),
    read-only and remembered alike."""
    return _period_rotation(kinematics, int(n), float(step))


@per_arguments(maxsize=32)
def _period_rotation(kinematics: Kinematics, n: int, step: float) -> np.ndarray:
    rot = rotation_matrix(*_period_samples(kinematics, n, step).angles.T)
    rot.setflags(write=False)
    return rot


def rotation_matrix(alpha: np.ndarray, beta: np.ndarray, gamma: np.ndarray) -> np.ndarray:
    """(n, 3, 3) Rx(α) Ry(β) Rz(γ) for angle arrays (n,) [rad]."""
    ca, sa, cb, sb, cg, sg = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta), np.cos(gamma), np.sin(gamma)
    one, zero = np.ones_like(ca), np.zeros_like(ca)
    rx = np.stack([one, zero, zero, zero, ca, -sa, zero, sa, ca], -1).reshape(-1, 3, 3)
    ry = np.stack([cb, zero, sb, zero, one, zero, -sb, zero, cb], -1).reshape(-1, 3, 3)
    rz = np.stack([cg, -sg, zero, sg, cg, zero, zero, zero, one], -1).reshape(-1, 3, 3)
    return rx @ ry @ rz


def _is_constant(s) -> bool:
    if isinstance(s, Harmonic):
        return s.amplitude == 0.0
    if isinstance(s, Fourier):
        return not (np.any(s.cos) or np.any(s.sin))
    return False


def _brief(value, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _json_number(where: str, value) -> float:
    """A finite number from a JSON-style value (not a bool, not a string), else ValueError naming ``where``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{where} must be a number, got {_brief(value)}")
    try:
        v = float(value)
    except OverflowError:
        raise ValueError(f"{where} is too large, got {_brief(value)}") from None
    if not np.isfinite(v):
        raise ValueError(f"{where} must be finite, got {_brief(value)}")
    return v


def _json_numbers(where: str, value) -> np.ndarray:
    """A list of finite numbers (1-D) from a JSON-style value."""
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"{where} must be a list of numbers, got {_brief(value)}")
    return np.array([_json_number(f"{where}[{i}]", v) for i, v in enumerate(value)], dtype=float)


def _json_object(where: str, value, allowed: set[str], required: set[str] = frozenset()) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{where} must be a JSON object, got {_brief(value)}")
    unknown = sorted(str(k) for k in set(value) - allowed)
    if unknown:
        raise ValueError(f"{where}: unknown keys {_brief(unknown)}; expected {sorted(allowed)}")
    missing = sorted(required - set(value))
    if missing:
        raise ValueError(f"{where}: missing {missing}")
    return value


def signal_from_dict(spec: dict, frequency: float, name: str = "angle") -> Signal:
    """One angle from a JSON-style dict, angles in degrees (the file format of ``--kinematics``):

    ``{"amplitude_deg": 60, "phase_deg": 0, "offset_deg": 0}`` (harmonic at the file's frequency),
    ``{"fourier": {"cos_deg": [...], "sin_deg": [...], "offset_deg": 0}}`` (n = 1, 2, ...), or
    ``{"samples": {"t": [...] (s, one period, without repeating the first), "deg": [...]}}``.

    Raises ValueError (one line, naming ``name`` and the key) for anything else.
    """
    harmonic = {"amplitude_deg", "phase_deg", "offset_deg"}
    if not isinstance(spec, dict):
        raise ValueError(f"{name} must be given as a JSON object, got {_brief(spec)}")
    if "fourier" in spec or "samples" in spec:
        kind = "fourier" if "fourier" in spec else "samples"
        if len(spec) != 1:
            raise ValueError(f"{name}: {kind!r} comes alone, got the keys {_brief(sorted(map(str, spec)))}")
        where = f"{name}.{kind}"
        if kind == "fourier":
            f = _json_object(where, spec["fourier"], {"cos_deg", "sin_deg", "offset_deg"})
            cos, sin = (_json_numbers(f"{where}.{k}", f.get(k, [])) for k in ("cos_deg", "sin_deg"))
            offset = _json_number(f"{where}.offset_deg", f.get("offset_deg", 0.0))
            return Fourier(frequency, np.deg2rad(cos), np.deg2rad(sin), np.deg2rad(offset))
        s = _json_object(where, spec["samples"], {"t", "deg"}, {"t", "deg"})
        t, deg = _json_numbers(f"{where}.t", s["t"]), _json_numbers(f"{where}.deg", s["deg"])
        try:
            return Sampled(t, np.deg2rad(deg), 1.0 / frequency)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
    _json_object(name, spec, harmonic)
    a, phase, offset = (_json_number(f"{name}.{k}", spec.get(k, 0.0)) for k in ("amplitude_deg", "phase_deg",
                                                                                  "offset_deg"))
    return Harmonic(np.deg2rad(a), frequency, np.deg2rad(phase), np.deg2rad(offset))


def kinematics_from_dict(spec: dict) -> Kinematics:
    """``{"frequency_hz": 10, "roll": {...}, "pitch": {...}, "yaw": {...}}`` (see :func:`signal_from_dict`);
    a missing angle is zero. Raises ValueError, one line naming the key, for anything else."""
    if not isinstance(spec, dict) or "frequency_hz" not in spec:
        raise ValueError("kinematics must be a JSON object with 'frequency_hz' and 'roll', 'pitch', 'yaw'")
    unknown = set(spec) - {"frequency_hz", "roll", "pitch", "yaw"}
    if unknown:
        raise ValueError(f"unknown kinematics keys {_brief(sorted(map(str, unknown)))}; expected 'frequency_hz', "
                         "'roll', 'pitch', 'yaw'")
    f = _json_number("frequency_hz", spec["frequency_hz"])
    if f <= 0:
        raise ValueError(f"frequency_hz must be positive, got {f!r}")
    signals = [signal_from_dict(spec.get(name, {}), f, name) for name in ("roll", "pitch", "yaw")]
    try:
        return Kinematics(*signals)
    except ValueError as exc:
        raise ValueError(f"kinematics: {exc}") from None


def read_kinematics(path) -> Kinematics:
    """The kinematics of a JSON file (``--kinematics FILE``, :func:`kinematics_from_dict`); every error is a
    one-line ValueError naming the file."""
    import json
    from pathlib import Path

    try:
        spec = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"cannot read kinematics file {str(path)!r}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"cannot read kinematics file {str(path)!r}: invalid JSON ({exc})") from None
    except RecursionError:
        raise ValueError(f"cannot read kinematics file {str(path)!r}: JSON nested too deeply") from None
    try:
        return kinematics_from_dict(spec)
    except ValueError as exc:
        raise ValueError(f"kinematics file {str(path)!r}: {exc}") from None
