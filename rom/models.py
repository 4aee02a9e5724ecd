"""The registry of aerodynamic models: one line per model (see :mod:`rom.aero` for the interface).

Models of other packages register themselves through the entry-point group ``flapwing.models``:
an installed distribution whose metadata names ``mymodel = mypackage.aero:MODEL`` (an
:class:`~.aero.AeroModel`) makes ``--model mymodel`` available to ``flapwing fly``, the Python API
and sweeps, in every process (a sweep's pool workers find it the same way). A plugin that fails to
load, or whose name is taken, is skipped with a warning naming it.
"""

from __future__ import annotations

import logging

from . import blade_element, uvlm, uvlm3d, vacuum
from .aero import MODELS, AeroModel, model_for, register

ENTRY_POINTS = "flapwing.models"  #: the entry-point group of plugin models

log = logging.getLogger(__name__)

register(blade_element.MODEL)
register(uvlm.MODEL)
register(uvlm3d.MODEL)
register(vacuum.MODEL)


def _register_plugins() -> None:
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINTS):
        try:
            model = ep.load()
        except Exception as exc:  # a broken plugin must not break the package
            log.warning("aerodynamic model plugin %r (%s) not loaded: %s: %s", ep.name, ep.value,
                        type(exc).__name__, exc)
            continue
        if not isinstance(model, AeroModel):
            log.warning("aerodynamic model plugin %r (%s) is a %s, not a flapwing.rom.aero.AeroModel: skipped",
                        ep.name, ep.value, type(model).__name__)
        elif model.name in MODELS and MODELS[model.name] is not model:
            log.warning("aerodynamic model plugin %r (%s): the name %r is taken: skipped", ep.name, ep.value,
                        model.name)
        else:
            register(model)


_register_plugins()

__all__ = ["ENTRY_POINTS", "MODELS", "model_for", "register"]
