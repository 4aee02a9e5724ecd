"""Per-process memos of what the flights of one wing share (a sweep's scaled wings share the mesh)."""

from __future__ import annotations

import functools
import weakref
from typing import Callable

_BY_MESH: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def per_mesh(mesh, key, compute: Callable):
    """``compute(mesh)`` once per mesh and ``key`` in this process, then the remembered value (the
    caller must not modify it: hand out read-only arrays or copies). Forgotten with the mesh."""
    held = _BY_MESH.setdefault(mesh, {})
    if key not in held:
        held[key] = compute(mesh)
    return held[key]


def per_arguments(maxsize: int):
    """A decorator: ``functools.lru_cache(maxsize)`` for arguments that can be hashed, and a plain
    call (nothing remembered) for those that cannot (kinematics of a signal type without a hash).
    The caller must not modify what it returns."""
    def decorate(compute: Callable) -> Callable:
        cached = functools.lru_cache(maxsize=maxsize)(compute)

        @functools.wraps(compute)
        def call(*args):
            try:
                return cached(*args)
            except TypeError:  # an argument without a hash
                return compute(*args)

        call.cache_clear = cached.cache_clear
        return call
    return decorate
