"""Regression pins of flights: the paper's three wings with DBET and the strip UVLM, vacuum, variants,
and two short flights of the flexible wing with the 3D lattice (uvlm3d).

Writes ``tests/data/flight_pins.npz``, which ``tests/test_pins.py`` compares every flight with to
1e-8 relative, and the uvlm3d flights bit for bit on the CPU that wrote them (:data:`HOST_KEY`).
Regenerate it only on purpose (a deliberate change of results), and say why in the commit and
CHANGELOG.md; name the cases to regenerate only those (the other entries are copied unchanged):

    python tests/pin_flights.py [CASE ...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "data" / "flight_pins.npz"
#: the entry holding the CPU (LLVM's host name and features) that wrote the uvlm3d pins: numba's
#: fastmath kernels vectorise their sums by the host's vector width, so other CPUs round differently
HOST_KEY = "uvlm3d_host_cpu"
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
    # the 3D lattice: the whole wake in hover, and a free stream (climbing obliquely) with a truncated wake
    out["uvlm3d_flexible"] = (7.3e7, "uvlm3d", {"chordwise_panels": 8, "spanwise_panels": 4},
                              {"wingbeats": 2, "steps_per_wingbeat": 64})
    out["uvlm3d_flexible_freestream"] = (7.3e7, "uvlm3d", {"chordwise_panels": 12, "spanwise_panels": 6,
                                                           "wake_length": 24, "freestream_speed": 1.0,
                                                           "freestream_direction": (0.3, 1.0, 0.0)},
                                         {"wingbeats": 2, "steps_per_wingbeat": 48})
    return out


def host_cpu() -> str:
    """The CPU numba compiles for: LLVM's host name and feature string."""
    import llvmlite.binding as llvm

    return f"{llvm.get_host_cpu_name()} {llvm.get_host_cpu_features().flatten()}"


def wing(E: float):
    from flapwing import meshes, modal

    return modal.plate_modes(modal.read_mesh(meshes.path()), modal.PlateMaterial(E, 235.5, 0.17e-3), 4)


def flight(name: str, models: dict | None = None):
    """Fly pinned case ``name`` with the current code."""
    from flapwing.rom.blade_element import DBETParameters
    from flapwing.rom.flight import FlightSettings, fly
    from flapwing.rom.kinematics import Kinematics
    from flapwing.rom.uvlm2d import UVLMParameters
    from flapwing.rom.uvlm3d import UVLM3DParameters

    E, model_name, aero_kw, kw = cases()[name]
    models = {} if models is None else models
    model = models.setdefault(E, wing(E))
    aero = {"dbet": DBETParameters, "uvlm": UVLMParameters, "uvlm3d": UVLM3DParameters,
            "vacuum": lambda: None}[model_name](**aero_kw)
    settings = FlightSettings(wingbeats=kw.pop("wingbeats", None), steps_per_wingbeat=kw.pop("steps_per_wingbeat", None))
    return fly(model, Kinematics.harmonic(), aero, settings=settings, **kw)


def main(names=None) -> dict:
    """Fly the cases ``names`` (None: all) and write their entries; every other entry of the existing
    file is kept as it is."""
    names = list(cases()) if not names else list(names)
    unknown = [n for n in names if n not in cases()]
    if unknown:
        raise ValueError(f"unknown pin case(s) {', '.join(unknown)}; the cases are {', '.join(cases())}")
    arrays = {}
    if OUT.exists():
        with np.load(OUT) as old:
            arrays = {k: old[k] for k in old.files}
    models: dict = {}
    for name in names:
        r = flight(name, models)
        for f in FIELDS:
            arrays[f"{name}/{f}"] = getattr(r, f)
        arrays[f"{name}/wingbeats_run"] = np.array(r.wingbeats_run)
    if any(cases()[n][1] == "uvlm3d" for n in names):
        arrays[HOST_KEY] = np.array(host_cpu())
    np.savez_compressed(OUT, **arrays)
    return {"file": str(OUT), "cases": names}


if __name__ == "__main__":
    print(main(sys.argv[1:]))
