"""Isotropic Kirchhoff plate material, with optional thickness and density fields.

All values SI. A field (thickness or density varying over the wing) is given per mesh node
(:class:`NodalField`, interpolated linearly inside each triangle) or per triangle
(:class:`ElementField`, constant inside each triangle).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Union

import numpy as np

#: The paper's flexible wing (Table I; E = 7.3e7 Pa gives f1 = 40 Hz): E [Pa], nu [-], rho [kg m^-3], h [m].
PAPER_WING = {"modulus": 7.3e7, "poisson": 0.3, "density": 235.5, "thickness": 0.17e-3}


def _is_bool(value) -> bool:
    return isinstance(value, (bool, np.bool_))


def _brief(value, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _real_number(name: str, value, what: str) -> float:
    """``value`` as a float if it is a real number (a 0-d numeric array too), else TypeError. Booleans
    are not numbers here (``True`` is not 1 Pa), nor are strings."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        value = value.item()
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be {what}, got {_brief(value)} ({type(value).__name__})")
    try:
        return float(value)
    except OverflowError:
        raise ValueError(f"{name} must be finite, got {_brief(value)}") from None


def _positive_finite_array(name: str, values) -> np.ndarray:
    if isinstance(values, np.ndarray) and values.dtype.kind in "iuf":
        arr = values.astype(float).reshape(-1)
    elif isinstance(values, np.ndarray) and values.dtype != object:
        raise TypeError(f"{name} field values must be real numbers, got an array of {values.dtype}")
    else:
        raw = np.asarray(values, dtype=object).reshape(-1)
        for i, v in enumerate(raw):
            if _is_bool(v) or not isinstance(v, numbers.Real):
                raise TypeError(f"{name} field values must be real numbers (not booleans or strings); entry {i} "
                                f"is {_brief(v)} ({type(v).__name__})")
        try:
            arr = np.array(raw, dtype=float)
        except OverflowError:
            raise ValueError(f"{name} field values must be finite; one is too large for a float") from None
    if arr.size == 0:
        raise ValueError(f"{name} field is empty; expected one positive value per node or element")
    bad = ~np.isfinite(arr) | (arr <= 0.0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"{name} must be positive and finite everywhere; entry {i} is {float(arr[i])!r} "
            f"({int(bad.sum())} bad entries)"
        )
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class NodalField:
    """A scalar field given at the mesh nodes, (n_nodes,), linear inside each triangle."""

    values: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _positive_finite_array("nodal", self.values))


@dataclass(frozen=True, eq=False)
class ElementField:
    """A scalar field given per triangle, (n_triangles,), constant inside each triangle."""

    values: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _positive_finite_array("element", self.values))


Field = Union[float, NodalField, ElementField]


def _check_scalar_or_field(name: str, value) -> Field:
    if isinstance(value, (NodalField, ElementField)):
        return value
    v = _real_number(name, value, "a positive number or a NodalField/ElementField")
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be positive and finite, got {v!r}")
    return v


@dataclass(frozen=True)
class PlateMaterial:
    """Isotropic Kirchhoff plate.

    Attributes
    ----------
    youngs_modulus : float
        E [Pa], > 0.
    density : float | NodalField | ElementField
        rho [kg m^-3], > 0.
    thickness : float | NodalField | ElementField
        h [m], > 0.
    poisson_ratio : float
        nu [-], in (-1, 0.5). Default 0.3 (the value that reproduces the paper's frequencies).
    """

    youngs_modulus: float
    density: Field
    thickness: Field
    poisson_ratio: float = 0.3

    def __post_init__(self) -> None:
        E = _check_scalar_or_field("youngs_modulus", self.youngs_modulus)
        if not isinstance(E, float):
            raise TypeError("youngs_modulus must be a single number [Pa]")
        object.__setattr__(self, "youngs_modulus", E)
        object.__setattr__(self, "density", _check_scalar_or_field("density", self.density))
        object.__setattr__(self, "thickness", _check_scalar_or_field("thickness", self.thickness))
        nu = _real_number("poisson_ratio", self.poisson_ratio, "a number")
        if not (-1.0 < nu < 0.5):
            raise ValueError(f"poisson_ratio must be in (-1, 0.5), got {nu!r}")
        object.__setattr__(self, "poisson_ratio", nu)

    @property
    def is_uniform(self) -> bool:
        """True when thickness and density are single numbers."""
        return isinstance(self.thickness, float) and isinstance(self.density, float)

    def to_dict(self) -> dict:
        """JSON-friendly description (fields reported by kind and range)."""

        def describe(v: Field):
            if isinstance(v, float):
                return v
            kind = "nodal" if isinstance(v, NodalField) else "element"
            return {"field": kind, "min": float(v.values.min()), "max": float(v.values.max())}

        return {
            "youngs_modulus_pa": self.youngs_modulus,
            "poisson_ratio": self.poisson_ratio,
            "density_kg_m3": describe(self.density),
            "thickness_m": describe(self.thickness),
        }
