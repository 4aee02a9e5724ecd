"""A fourth aerodynamic model in one file: linear viscous drag on the deforming wing.

A uniform viscous pressure p = -c Ẇ [Pa] on a plate of uniform areal density ρh gives, with
mass-normalised modes (∫ ρh φ_k φ_j dA = δ_kj), the generalised force

    Q_k = -c ∫ Ẇ φ_k dA = -(c / ρh) q̇_k,

i.e. extra modal damping 2 Δζ_k ω_k = c / ρh. ``tests/test_aero_models.py`` registers it with one
line and checks exactly that against a vacuum flight with the increased damping.
"""

from collections import namedtuple
from dataclasses import dataclass

import numpy as np
from numba import njit

from flapwing.rom.aero import AeroModel, Prepared, no_step_load

LinearDragKernel = namedtuple("LinearDragKernel", ["beta"])  # c / ρh [1/s]


@dataclass(frozen=True)
class LinearDrag:
    coefficient: float  #: c [Pa s/m]


@njit(cache=True)
def stage_load(kernel, state, q, dq, omega, out):
    for m in range(q.size):
        out[m] -= kernel.beta * dq[m]


def prepare(model, params: LinearDrag, setup) -> Prepared:
    areal = model.mass / model.mesh.areas.sum()  # uniform plate: ρh [kg/m²]
    nm = setup.structure.n_modes
    return Prepared(LinearDragKernel(params.coefficient / areal), LinearDragKernel(0.0), np.zeros((nm, nm)),
                    {"drag_coefficient": params.coefficient})


MODEL = AeroModel("linear_drag", LinearDrag, 100, LinearDragKernel, prepare, no_step_load, stage_load,
                  lambda config: LinearDrag(0.05), "linear viscous drag (a toy model)")
