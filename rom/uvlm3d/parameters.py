"""Options of the 3D ring-vortex lattice (:class:`UVLM3DParameters`) and its constants."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..aero import AIR_DENSITY
from ..checks import is_integer, is_number, is_positive

#: The default core radius of the bound segments (and of the wake's newest line, which lies on the
#: trailing-edge ring line) as a fraction of the mean chord (:attr:`UVLM3DParameters.bound_core`):
#: only to keep points on a segment finite; it changes the nearest bound influence (half a panel away
#: with 20 chordwise panels) by 3e-7.
BOUND_CORE = 1e-3
#: The trailing-edge ring line lies this fraction of the step's travel of the trailing edge relative
#: to the air behind the trailing edge (K&P Sec. 13.12: 0.2-0.3; rom.uvlm2d's shed_fraction)
SHED_FRACTION = 0.25
#: Lamb-Oseen core: r_c² = 4 λ ν t for the radius of the largest swirl (λ = 1.25643; Ramasamy & Leishman)
LAMB_OSEEN = 1.25643
#: Vortex-core laws (:mod:`.biot_savart`); the compiled kernels take their index in this tuple
CORE_LAWS = ("vatistas", "algebraic")
#: The core of the wake's newest line: the bound segments' (index 0) or the wake's
NEWEST_LINE_CORES = ("bound", "wake")
#: The cores of the segments in the wake's convection velocities: the wake's for every segment
#: (index 0) or each segment's own
CONVECTION_CORES = ("wake", "own")
#: How a wake segment's age is counted for its core's growth: by its line (index 0) or by its ring
CORE_AGES = ("line", "ring")
CoreLaw = Literal["vatistas", "algebraic"]


@dataclass(frozen=True)
class UVLM3DParameters:
    """Options of the 3D ring-vortex UVLM. SI units, angles [rad].

    chordwise_panels, spanwise_panels : lattice size; wake_length : wake rings kept per spanwise
    column, newest first (None: all); freestream_speed [m/s] and freestream_direction (3,) the air's
    velocity direction in the inertial frame (normalised); air_density [kg m^-3]; free_wake : False
    convects the wake with V_∞ only (a prescribed wake, for steady validation);
    implicit_added_mass : as rom.uvlm.

    Vortex cores (:mod:`.biot_savart`; the defaults are the validated model, VALIDATION.md):

    core_radius : the wake's core r_c0 as a fraction of the mean chord (default 0.2, the package
        docstring says why), also every segment's core in the wake's convection velocities
        (``convection_core``); core_law : the wake segments' law, ``"vatistas"`` (n = 2,
        1/sqrt(h⁴ + r_c⁴)) or ``"algebraic"`` (1/(h² + r_c²), PteraSoftware 5.1's);
    bound_core : the bound segments' core as a fraction of the mean chord (default
        :data:`BOUND_CORE`; PteraSoftware 5.1: 0.03); bound_core_law : their law;
    newest_line_core : ``"bound"`` (default): the wake's newest line, on the trailing-edge ring line,
        takes the bound core and law, so that in a steady wake it cancels the bound trailing-edge
        segments; ``"wake"``: the wake's core and law, grown as a line of its age (PteraSoftware's
        newest ring);
    convection_core : ``"wake"`` (default): the velocities that convect the wake take the wake's core
        r_c0 and law for the bound segments and the newest line too (a wake corner passing within a
        bound core of a bound segment would be kicked by millimetres in a step); ``"own"``: every
        segment's own core and law (PteraSoftware's);
    wake_viscosity ν_w [m² s⁻¹] and squire_coefficient a [-]: the wake's cores grow with age as
        Lamb-Oseen vortices', r_c² = r_c0² + 4 λ (ν_w + a |Γ|) t_age (λ = :data:`LAMB_OSEEN`, |Γ| the
        strength of the segment's ring, the mean of the two rings beside a chordwise segment; both 0,
        the default: a fixed core; PteraSoftware 5.1: ν_w = 1.506e-5, a = 1e-4, Squire's eddy
        viscosity). In hover the whole wake with a fixed core is chaotic from the third wingbeat;
        ν_w = 6e-5 (4 times the air's kinematic viscosity) cuts the roughness of the paper's coupled
        wings' loads by an order of magnitude, without making their flights periodic (VALIDATION.md);
    core_age : how a wake segment's age is counted, in steps: ``"line"`` (default): spanwise line k
        (line 0 the newest, on the trailing-edge ring line) is k steps old, the chordwise segments of
        ring k (between lines k and k + 1) k + 1/2; ``"ring"``: every segment has the age of its
        ring, k + 1 steps for ring k, spanwise line k that of ring k (the oldest line: the oldest
        ring's), as PteraSoftware's rings. Spanwise line k takes ring k's |Γ| in both.
    """

    chordwise_panels: int = 8
    spanwise_panels: int = 10
    core_radius: float = 0.2
    wake_length: int | None = None
    freestream_speed: float = 0.0
    freestream_direction: tuple = (0.0, 1.0, 0.0)
    air_density: float = AIR_DENSITY
    free_wake: bool = True
    implicit_added_mass: bool = True
    wake_viscosity: float = 0.0
    core_law: CoreLaw = "vatistas"
    bound_core: float = BOUND_CORE
    bound_core_law: CoreLaw = "vatistas"
    newest_line_core: Literal["bound", "wake"] = "bound"
    convection_core: Literal["wake", "own"] = "wake"
    squire_coefficient: float = 0.0
    core_age: Literal["line", "ring"] = "line"

    def __post_init__(self) -> None:
        for name in ("chordwise_panels", "spanwise_panels"):
            v = getattr(self, name)
            if not is_integer(v) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")
        if self.wake_length is not None and not (is_integer(self.wake_length) and self.wake_length >= 1):
            raise ValueError(f"wake_length must be a positive integer or None (all), got {self.wake_length!r}")
        for name in ("core_radius", "bound_core"):
            v = getattr(self, name)
            if not is_positive(v):
                raise ValueError(f"{name} must be a positive fraction of the mean chord, got {v!r}")
        if not (is_number(self.freestream_speed) and self.freestream_speed >= 0):
            raise ValueError(f"freestream_speed must be finite and >= 0, got {self.freestream_speed!r}")
        d = np.asarray(self.freestream_direction, float)
        if d.shape != (3,) or not np.isfinite(d).all() or np.linalg.norm(d) == 0:
            raise ValueError(f"freestream_direction must be a non-zero 3-vector, got {self.freestream_direction!r}")
        if not (is_number(self.air_density) and self.air_density >= 0):
            raise ValueError(f"air_density must be finite and >= 0, got {self.air_density!r}")
        if not (is_number(self.wake_viscosity) and self.wake_viscosity >= 0):
            raise ValueError(f"wake_viscosity must be finite and >= 0 [m^2/s], got {self.wake_viscosity!r}")
        if not (is_number(self.squire_coefficient) and self.squire_coefficient >= 0):
            raise ValueError(f"squire_coefficient must be finite and >= 0, got {self.squire_coefficient!r}")
        for name, options in (("core_law", CORE_LAWS), ("bound_core_law", CORE_LAWS),
                              ("newest_line_core", NEWEST_LINE_CORES), ("convection_core", CONVECTION_CORES),
                              ("core_age", CORE_AGES)):
            v = getattr(self, name)
            if not (isinstance(v, str) and v in options):
                raise ValueError(f"{name} must be one of {', '.join(map(repr, options))}, got {v!r}")

    @property
    def newest_line_law(self) -> str:
        """The core law of the wake's newest line: the bound segments' unless it takes the wake's core."""
        return self.bound_core_law if self.newest_line_core == "bound" else self.core_law

    @property
    def freestream(self) -> np.ndarray:
        """V_∞ (3,) [m/s], the air's velocity in the inertial frame."""
        d = np.asarray(self.freestream_direction, float)
        return self.freestream_speed * d / np.linalg.norm(d)


def freestream_direction(azimuth: float, elevation: float) -> tuple:
    """Unit vector of the air's velocity in the inertial frame from two angles [rad]: ``azimuth``
    in the inertial Y-Z plane (the stroke plane of Table I) from +Y towards +Z, ``elevation``
    towards +X (lift is -F_X, so elevation > 0 is air coming from above: climb)."""
    ce = np.cos(elevation)
    return (float(np.sin(elevation)), float(ce * np.cos(azimuth)), float(ce * np.sin(azimuth)))
