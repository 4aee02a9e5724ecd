"""The interface between an aerodynamic model and the coupled integrator (:mod:`rom.integrator`).

An aerodynamic model is one module that builds an :class:`AeroModel` and registers it
(:func:`register`, one line in :mod:`rom.models`). What it supplies:

* ``parameters``: its frozen options dataclass (e.g. :class:`rom.blade_element.DBETParameters`);
  ``fly(model, kinematics, parameters)`` picks the model by that type;
* ``prepare(model, params, setup) -> Prepared``: validation and the geometry it samples once
  (mode shapes at its load points), returning its compiled-kernel inputs as two named tuples, the
  constant ``kernel`` (geometry, coefficients) and the mutable ``state`` (wake, scratch arrays),
  and its modal added-mass matrix M_a (n_modes, n_modes), zero for a model without one;
* two compiled hooks, called by the integrator's loop:

  ``step_load(kernel, state, q, dq, omega, step, G, loads)``
      once per output step, at its start (time t_i, structure state q, q̇ (n_modes,), Ω (3,) [rad/s],
      ``step`` the count of steps taken since rest): add the generalised force G (n_modes,) held
      constant over the step (a lattice advanced once per step) and write ``loads`` (6,): the
      aerodynamic force [N] and its moment about O [N m] at t_i, wing frame;
  ``stage_load(kernel, state, q, dq, omega, out)``
      at every Runge-Kutta stage: add the generalised force Q_k (Eq. 12) at that stage to ``out``.

Optionally, ``load_distribution(prepared, setup, result) -> LoadDistribution | None`` (called by
:func:`rom.flight.fly` after the loop): the load distribution of the last wingbeat, point loads at
the model's load points and the part of the planform each point stands for (the animation's load
per element, :mod:`rom.animation`). DBET recomputes it from the last wingbeat's q, q̇; the strip
UVLM records it in its step hook; models without one (vacuum, the 3D UVLM for now) leave it None.

Optionally, ``memory_estimate(model, params, setup) -> MemoryEstimate | float | None``: the bytes
its flight allocates at most (:class:`rom.resolution.MemoryEstimate`, by part: lattice and
geometry, influence matrix and its factors, wake, mode shapes sampled at its points, load
histories, scratch, what :func:`rom.flight.fly` keeps of them), computed from the sizes in
``params`` and ``setup`` only, in floating point, before anything is allocated: :func:`rom.flight.fly`
adds it to the integrator's and refuses a flight above ``FlightSettings.max_memory_gb`` before
``prepare``. None (the field or its value): negligible. :func:`rom.resolution.sample_bytes` and
:func:`rom.resolution.section_bytes` give the cost of sampling the modes and the planform.

The integrator advances (I + M_a) q̈ = Eq. 9 + G + stage load (+ M_a q̈ terms the model folds
into G): DBET loads every stage with M_a = 0; the strip UVLM advances its lattice once per step
with an implicit added mass; vacuum loads nothing.

The hooks are dispatched at compile time on the type of ``kernel`` (a ``collections.namedtuple``
class unique to the model), so the integrator is compiled once per model, and cached on disk for
the models of this package (:attr:`AeroModel.cacheable`).

numba's cache checks only the source file of the cached function: after editing a model's hooks,
delete ``rom/__pycache__/*.nbi`` and ``*.nbc`` (and ``rom/uvlm3d/__pycache__/``'s; fresh installs are
unaffected).

**Writing hooks that are fast.** Compiled code pays an atomic reference count for every array it
takes out of a tuple (``kernel.x``, ``state.y``): take each field into a local once per call,
never inside a loop, and prefer few arrays with named axes over many (the first version of the
shared loop spent 30 % of DBET's time in ``NRT_incref``/``NRT_decref``). Inside ``prange`` loops,
write through those locals: numba's parfors drop writes made through a named tuple's attributes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from numba.extending import overload, register_jitable

AIR_DENSITY = 1.18  #: the paper's air density, Table II [kg m^-3]

_HOOKS: dict[type, tuple] = {}  # kernel namedtuple class -> (step_load, stage_load)
MODELS: dict[str, "AeroModel"] = {}


@dataclass(frozen=True, eq=False)
class Prepared:
    """A model's inputs to the compiled loop: ``kernel`` and ``state`` (named tuples of arrays and
    scalars), ``added_mass`` M_a (n_modes, n_modes) [-] (modal, mass-normalised), ``info``: what the
    flight summary reports about the model."""

    kernel: tuple
    state: tuple
    added_mass: np.ndarray
    info: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class LoadDistribution:
    """Point loads of the last wingbeat and the planform cells they stand for (SI units).

    points (n_p, 2) load points (x, y) [m], wing frame, undeformed; loads (n_t, n_p, 3) the force at
    each point [N], wing frame, at the flight's n_t output samples (their sum over points is the
    resultant ``force_wing``); cells (n_p, 4) the part of the planform each point stands for, rows
    (y_0, y_1, ξ_0, ξ_1): the strip y_0 <= y <= y_1 [m] and chord fractions ξ_0 <= ξ <= ξ_1 [-] of
    the local chord there, ξ = (x - x_le(y)) / c(y) (a blade strip: ξ in [0, 1]; a panel of N
    equal ones: [i / N, (i + 1) / N]).
    """

    points: np.ndarray
    loads: np.ndarray
    cells: np.ndarray

    def __post_init__(self) -> None:
        n_p = self.points.shape[0]
        if self.points.shape != (n_p, 2) or self.loads.ndim != 3 or self.loads.shape[1:] != (n_p, 3) \
                or self.cells.shape != (n_p, 4):
            raise ValueError(f"load distribution shapes: points {self.points.shape}, loads {self.loads.shape}, "
                             f"cells {self.cells.shape}; expected (n_p, 2), (n_t, n_p, 3), (n_p, 4)")


@dataclass(frozen=True, eq=False)
class AeroModel:
    """An aerodynamic model as the integrator sees it (see the module docstring).

    name : ``--model`` name; parameters : options dataclass (instances select the model in
    :func:`rom.flight.fly`); default_steps : steps per wingbeat when the user gives none (Table II);
    kernel_type : the namedtuple class of ``Prepared.kernel``; prepare, step_load, stage_load : as
    above; from_config : builds ``parameters`` from a :class:`rom.config.FlightConfig`;
    load_distribution : optional, ``(prepared, setup, result) -> LoadDistribution`` (module docstring);
    warm_start : True when a flight may start from another flight's final state (its ``state``
    arrays copied in, the step count continued: :class:`rom.integrator.WarmStart`): the model's
    state must be a function of the past motion only, and its hooks must treat a ``step`` count
    that does not start at 0 as a continuation; memory_estimate : optional, ``(model, params, setup) ->
    MemoryEstimate | float | None``, the bytes its flight allocates (module docstring).
    """

    name: str
    parameters: type
    default_steps: int
    kernel_type: type
    prepare: Callable
    step_load: Callable
    stage_load: Callable
    from_config: Callable
    description: str = ""
    cache: bool | None = None
    load_distribution: Callable | None = None
    warm_start: bool = False
    memory_estimate: Callable | None = None

    @property
    def cacheable(self) -> bool:
        """Whether the integrator compiled for this model may be cached on disk: by default only for
        models of this package. numba's cache index of a function holds the types of every
        compiled variant, so a kernel type from a module other processes cannot import (a script,
        a test) would make the index unreadable for all of them."""
        if self.cache is not None:
            return bool(self.cache)
        return self.kernel_type.__module__.split(".")[0] == "flapwing"


def register(model: AeroModel) -> AeroModel:
    """Make ``model`` available to :func:`rom.flight.fly`, the CLI's ``--model`` and sweeps."""
    if model.name in MODELS and MODELS[model.name] is not model:
        raise ValueError(f"an aerodynamic model named {model.name!r} is already registered")
    MODELS[model.name] = model
    _HOOKS[model.kernel_type] = (model.step_load, model.stage_load)
    return model


def model_for(parameters) -> AeroModel:
    """The registered model whose ``parameters`` class ``parameters`` is an instance of."""
    for m in MODELS.values():
        if isinstance(parameters, m.parameters):
            return m
    names = ", ".join(m.parameters.__name__ for m in MODELS.values())
    raise TypeError(f"aero must be one of {names} (or None for vacuum), got {type(parameters).__name__}")


def step_load(kernel, state, q, dq, omega, step, G, loads):
    """Compiled dispatch to the registered model's step hook (only callable from compiled code)."""
    raise NotImplementedError("step_load is dispatched inside compiled code only")


def stage_load(kernel, state, q, dq, omega, out):
    """Compiled dispatch to the registered model's stage hook (only callable from compiled code)."""
    raise NotImplementedError("stage_load is dispatched inside compiled code only")


def _hooks(kernel):
    hooks = _HOOKS.get(getattr(kernel, "instance_class", None))
    if hooks is None:
        raise TypeError(f"no aerodynamic model is registered for kernel type {kernel}")
    return hooks


@overload(step_load)
def _step_load(kernel, state, q, dq, omega, step, G, loads):
    impl = _hooks(kernel)[0]

    def call(kernel, state, q, dq, omega, step, G, loads):
        impl(kernel, state, q, dq, omega, step, G, loads)
    return call


@overload(stage_load)
def _stage_load(kernel, state, q, dq, omega, out):
    impl = _hooks(kernel)[1]

    def call(kernel, state, q, dq, omega, out):
        impl(kernel, state, q, dq, omega, out)
    return call


# register_jitable, not cached dispatchers: other packages' models use them with their own kernel
# types, which must not enter a cache index of this package (AeroModel.cacheable)
@register_jitable
def no_step_load(kernel, state, q, dq, omega, step, G, loads):
    """A step hook for models without a per-step load: G unchanged, loads zero."""
    for k in range(loads.size):
        loads[k] = 0.0


@register_jitable
def no_stage_load(kernel, state, q, dq, omega, out):
    """A stage hook for models without a per-stage load."""
    pass
