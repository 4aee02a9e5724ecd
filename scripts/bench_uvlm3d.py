"""Speed of the 3D ring-vortex UVLM (rom/uvlm3d.py): the rigid paper wing, 20 chordwise x 10 spanwise
panels, free wake, 72 steps per wingbeat, 3 wingbeats from rest (PteraSoftware's resolution, issue 9).

    python scripts/bench_uvlm3d.py [--wake-lengths 36,72,none] [--repeat 2]

Prints seconds per wingbeat of the compiled loop, mean lift and the Biot-Savart interaction count
(targets x segments summed over the steps; about 60 flops and 3 square roots + 1 division each).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from flapwing import modal
from flapwing.rom.flight import FlightSettings, fly
from flapwing.rom.kinematics import Kinematics
from flapwing.rom.uvlm3d import UVLM3DParameters


def interactions(nc: int, ns: int, n_steps: int, wake_length: int | None) -> float:
    total = 0.0
    for k in range(n_steps):
        nw = k if wake_length is None else min(k, wake_length)
        wseg = (nw + 1) * ns + nw * (ns + 1) if nw else 0
        bseg = (nc + 1) * ns + nc * (ns + 1)
        loads = nc * ns + nc * (ns + 1)
        total += nc * ns * (wseg + bseg) + (loads + (nw + 1) * (ns + 1)) * (wseg + bseg)
    return total


def main(wake_lengths=(36, 72, None), nc: int = 20, ns: int = 10, repeat: int = 2) -> dict:
    mesh = modal.structured_rectangle(0.05, 0.02, 3, 6)
    rigid = modal.plate_modes(mesh, modal.PlateMaterial(7.3e9, 235.5, 0.17e-3), 2)
    out = {}
    for wl in wake_lengths:
        p = UVLM3DParameters(chordwise_panels=nc, spanwise_panels=ns, wake_length=wl)
        best = np.inf
        for _ in range(repeat):
            t0 = time.perf_counter()
            r = fly(rigid, Kinematics.harmonic(), p, settings=FlightSettings(steps_per_wingbeat=72, wingbeats=3))
            best = min(best, r.seconds)
            wall = time.perf_counter() - t0
        pairs = interactions(nc, ns, 216, wl)
        out[str(wl)] = {"seconds_per_wingbeat": best / 3, "wall_s": wall, "mean_lift_n": r.summary()["mean_lift_n"],
                        "interactions": pairs, "gflop": pairs * 60 / 1e9}
        print(wl, out[str(wl)])
    return out


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--wake-lengths", default="36,72,none")
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    main(tuple(None if w == "none" else int(w) for w in a.wake_lengths.split(",")), repeat=a.repeat)
