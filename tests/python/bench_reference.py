"""Throughput of the reference plant driven step by step from a closed loop.

Runs 50,000 communication steps of 100 µs (5 s) with a simple closed-loop driver:
an I-f startup (rotating modulation vector, frequency ramp to 30 Hz electrical, i.e.
300 rpm) and a PI on ``duty_dc`` regulating the measured ``i_dc`` to 9 A, load-torque
step at 3 s.  Usage::

    .venv/bin/python tests/python/bench_reference.py [cable_model] [n_steps]
"""

import math
import sys
import time

from reference_plant import ReferencePlant


def run(cable_model=0, n_steps=50_000, h=1e-4):
    plant = ReferencePlant(cable_model=cable_model)
    state = {"phi": plant.params["theta0"] + math.pi / 2, "integ": 0.0}
    f_final = 30.0  # Hz electrical (300 rpm)

    def controller(t, out):
        f = min(f_final, f_final * t / 2.0)
        state["phi"] += 2 * math.pi * f * h
        err = 9.0 - out["i_dc"]
        state["integ"] += 2.0 * err * h
        duty = max(-1.0, min(1.0, 0.02 * err + state["integ"]))
        if duty in (-1.0, 1.0):
            state["integ"] -= 2.0 * err * h  # anti-windup
        phi = state["phi"]
        mag = 0.8
        return {
            "m_a": mag * math.cos(phi),
            "m_b": mag * math.cos(phi - 2 * math.pi / 3),
            "m_c": mag * math.cos(phi + 2 * math.pi / 3),
            "duty_dc": duty,
            "load_torque": 3.0 if t >= 3.0 else 0.0,
        }

    t0 = time.perf_counter()
    res = plant.simulate(controller, n_steps * h, h)
    wall = time.perf_counter() - t0
    return wall, res, plant


if __name__ == "__main__":
    cm = int(sys.argv[1]) if len(sys.argv) > 1 else 0
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 50_000
    wall, res, plant = run(cm, n)
    print(f"cable_model={cm}: {n} steps of 100 us in {wall:.1f} s wall "
          f"({1e3 * wall / n:.3f} ms/step); final speed {res['speed'][-1]:.1f} rpm, "
          f"i_dc {res['i_dc'][-1]:.2f} A; segments {plant.n_segments}, events {plant.n_events}")
