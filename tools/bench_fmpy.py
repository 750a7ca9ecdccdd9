#!/usr/bin/env python3
"""Wall and CPU time of scenario "paper" (method only) with both FMUs in fmpy.

Usage: ``.venv/bin/python tools/bench_fmpy.py FMU_DIR``. Runs
``cosim.run_two_fmus_fmpy`` (tests/python/cosim.py: Gauss–Seidel, controller first,
h = 100 µs, 0 → 5 s, every 10th communication point recorded (1 ms), as the Rust
master records trace.csv) on
``FMU_DIR/CsiFocController.fmu`` and ``FMU_DIR/CsiPmsmPlant.fmu`` and prints
``wall_s=<seconds>`` and ``cpu_s=<seconds>`` (CPU time of the calling thread,
``time.thread_time()``: the FMUs run on it) as the only lines on stdout (``csifoc bench``
parses them).
The time covers instantiation, initialization and the 50,000 steps, not the one-off
extraction of the archives. Anything the FMUs or fmpy print goes to stderr.
"""

import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "python"))


def main(argv):
    if len(argv) != 2:
        print(f"usage: {argv[0]} FMU_DIR", file=sys.stderr)
        return 2
    fmu_dir = Path(argv[1])
    ctrl = fmu_dir / "CsiFocController.fmu"
    plant = fmu_dir / "CsiPmsmPlant.fmu"
    for p in (ctrl, plant):
        if not p.is_file():
            print(f"{p} not found: run `cargo run --release -- build` first", file=sys.stderr)
            return 1
    # keep stdout clean: FMU log messages (fmpy prints them) and anything else to stderr
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    real_stdout = sys.stdout
    sys.stdout = sys.stderr
    try:
        import cosim

        cosim.load(ctrl)
        cosim.load(plant)
        c0 = time.thread_time()
        t0 = time.perf_counter()
        res = cosim.run_two_fmus_fmpy(str(ctrl), str(plant), record_every=10)
        wall = time.perf_counter() - t0
        cpu = time.thread_time() - c0
        if res["fault"].any():
            print(f"warning: the run faulted (codes {sorted(set(res['fault']))})", file=sys.stderr)
    finally:
        sys.stdout.flush()
        sys.stdout = real_stdout
        os.dup2(saved, 1)
        os.close(saved)
    print(f"wall_s={wall:.6f}")
    print(f"cpu_s={cpu:.6f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
