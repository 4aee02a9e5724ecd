"""Imported by the sweep's fork server (:data:`.pools.PRELOAD`) before it forks any worker: one
tiny DBET flight loads the compiled DBET loop and its kernels from numba's cache once, so every
worker starts with them instead of loading them on its first case (0.2-0.4 s each). Nothing with
parallel kernels runs here (the lattices): numba's thread pool must not start in a process that
forks. Any failure is ignored: the workers then load what they need themselves."""

from __future__ import annotations


def warm_up() -> bool:
    """Fly a 2 x 1 element rectangle for one coarse wingbeat with DBET; True if it ran."""
    try:
        from flapwing import modal
        from flapwing.rom.flight import FlightSettings, fly
        from flapwing.rom.kinematics import Kinematics

        model = modal.plate_modes(modal.structured_rectangle(0.05, 0.02, 1, 2),
                                  modal.PlateMaterial(7.3e7, 235.5, 0.17e-3), 2)
        fly(model, Kinematics.harmonic(), settings=FlightSettings(steps_per_wingbeat=24, wingbeats=1))
        return True
    except Exception:  # noqa: BLE001 - an optimisation only
        return False


WARMED = warm_up()
