"""The registry of aerodynamic models: one line per model (see :mod:`rom.aero` for the interface)."""

from __future__ import annotations

from . import blade_element, uvlm, uvlm3d, vacuum
from .aero import MODELS, model_for, register

register(blade_element.MODEL)
register(uvlm.MODEL)
register(uvlm3d.MODEL)
register(vacuum.MODEL)

__all__ = ["MODELS", "model_for", "register"]
