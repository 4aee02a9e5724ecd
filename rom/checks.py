"""Checks of option values, shared by the run configuration (:mod:`rom.config`) and sweeps
(:mod:`rom.sweep`): a value from a TOML or JSON file, the command line or Python code."""

from __future__ import annotations

import math

import numpy as np


def is_number(v) -> bool:
    """A finite real number (Python or numpy), not a bool."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and math.isfinite(v)


def is_integer(v) -> bool:
    """An integer (Python or numpy), not a bool."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def is_positive(v) -> bool:
    """A finite real number > 0, not a bool."""
    return is_number(v) and v > 0
