"""Regression pins of flights: the paper's three wings with DBET and the strip UVLM, vacuum, variants.

Writes ``tests/data/flight_pins.npz``, which ``tests/test_pins.py`` compares every flight with to
1e-8 relative. Regenerate it only on purpose (a deliberate change of results), and say why in the
commit and CHANGELOG.md:

    python tests/pin_flights.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "data" / "flight_pins.npz"
FIELDS = ("time", "q", "dq", "ddq", "deflection_te_root", "deflection_te_tip", "force_wing", "force_inertial",
          "moment_inertial", "moment_aero", "moment_total", "power", "convergence")
WINGS = {"flexible": 7.3e7, "medium": 1.365e8, "stiff": 2.4e8}


def cases():
    """name -> (modulus [Pa], model name, aerodynamic keyword arguments, fly keyword arguments)."""
    out = {}
    for wing, E in WINGS.items():
        out[f"dbet_{wing}"] = (E, "dbet", {}, {})
        out[f"uvlm_{wing}"] = (E, "uvlm", {}, {})
    out["vacuum_flexible"] = (7.3e7, "vacuum", {}, {})
    out["dbet_chord_undeformed"] = (7.3e7, "dbet", {"theta": "chord", "angle_reference": "undeformed"},
                                    {"n_modes": 4, "damping": 0.02})
    out["uvlm_small_explicit"] = (1.365e8, "uvlm", {"n_blades": 6, "n_panels": 8, "n_wake": 40,
                                                    "implicit_added_mass": False}, {"wingbeats": 4})
    out["uvlm_small"] = (7.3e7, "uvlm", {"n_blades": 6, "n_panels": 8, "n_wake": 40}, {"wingbeats": 4})
    return out


def wing(E: float):
    from flapwing import meshes, modal

    return modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(E, 235.5, 0.17e-3), 4)


def flight(name: str, models: dict | None = None):
    """Fly pinned case ``name`` with the current code."""
    from flapwing.rom.blade_element import DBETParameters
    from flapwing.rom.flight import FlightSettings, fly
    from flapwing.rom.kinematics import Kinematics
    from flapwing.rom.uvlm2d import UVLMParameters

    E, model_name, aero_kw, kw = cases()[name]
    models = {} if models is None else models
    model = models.setdefault(E, wing(E))
    aero = {"dbet": DBETParameters, "uvlm": UVLMParameters, "vacuum": lambda: None}[model_name](**aero_kw)
    settings = FlightSettings(wingbeats=kw.pop("wingbeats", None))
    return fly(model, Kinematics.harmonic(), aero, settings=settings, **kw)


def main() -> dict:
    models: dict = {}
    arrays = {}
    for name in cases():
        r = flight(name, models)
        for f in FIELDS:
            arrays[f"{name}/{f}"] = getattr(r, f)
        arrays[f"{name}/wingbeats_run"] = np.array(r.wingbeats_run)
    np.savez_compressed(OUT, **arrays)
    return {"file": str(OUT), "cases": list(cases())}


if __name__ == "__main__":
    print(main())
