#!/usr/bin/env python3
"""The Monte Carlo study benchmark (``cargo run --release -- bench --study``).

Usage: ``.venv/bin/python tools/bench_study.py [--scenario FILE ...] [--runs N] [--workers N]
[--per-run K]``; the scenarios default to ``scenarios/monte-carlo.toml`` (1000 runs, the
averaged plant) and ``scenarios/monte-carlo-demanding.toml`` (10,000 runs on the switched,
noisy plant: about a quarter of an hour on two cores).

For each scenario:

1. The study as a user runs it: ``python -m csifoc.study SCENARIO`` (a LocalCluster of
   one worker per core), timed as a whole process, with its results in
   ``target/study/<name>/`` (pass rate, worst runs) and the wall time of its runs from
   ``summary.json``.
2. The cost of one run on one core, in this process: the first ``K`` draws of the same
   study through the Rust master (``csifoc._native.study_case``, what a worker runs) and,
   for a scenario that sets no fixed parameters of its own (``monte-carlo.toml``),
   through fmpy (``tests/python/cosim.py``'s ``run_two_fmus_fmpy``: the same two FMUs,
   the same drawn plant parameters, Gauss–Seidel, the trace at 1 ms), interleaved so that
   both see the same machine; wall time and the CPU time of this thread
   (``time.thread_time()``: the FMUs run on it), median and spread over the draws.

The machine is shared and noisy: compare figures of one run of this script, not across
runs. Prints a report on stdout; the study's progress bar goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))
SCENARIOS = [ROOT / "scenarios" / "monte-carlo.toml", ROOT / "scenarios" / "monte-carlo-demanding.toml"]


def spread(values: list[float]) -> str:
    return f"{statistics.median(values):.4f} s ({min(values):.4f}-{max(values):.4f})"


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="tools/bench_study.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenario", action="append", default=None,
                   help="a study scenario (repeatable; default: monte-carlo.toml and monte-carlo-demanding.toml)")
    p.add_argument("--runs", type=int, default=None, help="runs of each study (default: the study's own)")
    p.add_argument("--workers", type=int, default=None, help="local workers (default: one per core)")
    p.add_argument("--per-run", type=int, default=5, help="draws timed one by one through each master (default 5)")
    p.add_argument("--fmu-dir", default=str(ROOT / "target" / "fmu"))
    args = p.parse_args(argv[1:])

    scenarios = [Path(s).resolve() for s in args.scenario] if args.scenario else SCENARIOS
    for scenario in scenarios:
        if bench(scenario, args) != 0:
            return 1
        print()
    return 0


def bench(scenario: Path, args: argparse.Namespace) -> int:
    import tomllib

    import csifoc._native as native
    from cosim import run_two_fmus_fmpy

    SCENARIO = scenario
    spec = tomllib.loads(scenario.read_text())
    with_fmpy = not spec.get("parameters")
    cores = os.cpu_count() or 1
    workers = args.workers or cores
    out = ROOT / "target" / "study" / spec["name"]

    # 1. the study, as the command
    cmd = [sys.executable, "-m", "csifoc.study", str(SCENARIO), "--fmu-dir", args.fmu_dir, "--out", str(out)]
    if args.runs:
        cmd += ["--runs", str(args.runs)]
    if args.workers:
        cmd += ["--workers", str(args.workers)]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, stdout=subprocess.PIPE, text=True)
    command_wall = time.perf_counter() - t0
    if r.returncode != 0:
        print(r.stdout)
        print(f"the study failed (exit {r.returncode})", file=sys.stderr)
        return 1
    summary = json.loads((out / "summary.json").read_text())
    ex = summary["execution"]

    # 2. one run on one core, the Rust master against fmpy, interleaved
    plan = native.study_plan(str(SCENARIO), args.fmu_dir, args.per_run)
    rust_wall, rust_cpu, fmpy_wall, fmpy_cpu = [], [], [], []
    ctrl, plant = plan["fmus"]["controller"], plan["fmus"]["plant"]
    for i, values in enumerate(plan["draws"]):
        w0, c0 = time.perf_counter(), time.thread_time()
        native.study_case(plan["text"], plan["origin"], i, values, plan["fmus"])
        rust_wall.append(time.perf_counter() - w0)
        rust_cpu.append(time.thread_time() - c0)
        if not with_fmpy:
            continue
        params = {k.split(".", 1)[1]: v for k, v in zip(plan["keys"], values) if k.startswith("plant.")}
        w0, c0 = time.perf_counter(), time.thread_time()
        run_two_fmus_fmpy(ctrl, plant, plant_params=params, stop=5.0, record_every=10)
        fmpy_wall.append(time.perf_counter() - w0)
        fmpy_cpu.append(time.thread_time() - c0)

    runs = summary["runs"]
    lo, hi = summary["pass_rate_wilson95"]
    rust_med = statistics.median(rust_cpu)
    print(f"csifoc bench --study — {SCENARIO.relative_to(ROOT) if SCENARIO.is_relative_to(ROOT) else SCENARIO}, "
          f"{runs} runs, {cores} cores")
    print()
    print(f"study command (python -m csifoc.study, LocalCluster of {workers} workers):")
    print(f"  whole command            {command_wall:8.1f} s wall (start-up, plan, cluster, runs, results)")
    print(f"  the runs                 {ex['wall_s']:8.1f} s wall: {ex['runs_per_s']:.1f} runs/s, "
          f"{ex['runs_per_s'] / cores:.1f} runs/s per core")
    print(f"  one co-simulation        {ex['run_wall_mean_s']:8.4f} s mean wall in its worker")
    print(f"  pass rate                {100 * summary['pass_rate']:8.1f} % ({summary['passed']} of {runs}; "
          f"Wilson 95 % {100 * lo:.1f} to {100 * hi:.1f} %)")
    for w in summary["worst"]:
        print(f"  worst {w['rank']}: run {w['run']:<5} {summary['rank_by']} = {w['rank_value']}, "
              f"{'passed' if w['pass'] else 'failed: ' + w['why']}")
    print()
    print(f"one run on one core, median (min-max) of {len(rust_cpu)} draws, interleaved:")
    print(f"  {'':24} {'wall':>28} {'thread CPU':>28}")
    print(f"  {'Rust master':24} {spread(rust_wall):>28} {spread(rust_cpu):>28}")
    if with_fmpy:
        fmpy_med = statistics.median(fmpy_cpu)
        print(f"  {'fmpy':24} {spread(fmpy_wall):>28} {spread(fmpy_cpu):>28}")
        print(f"  fmpy / Rust master       {fmpy_med / rust_med:8.1f} x (thread CPU)")
        print(f"  {runs} runs through fmpy on {cores} cores: about {runs * fmpy_med / cores / 60:.1f} min of CPU "
              f"per core, against {runs * rust_med / cores / 60:.2f} min through the Rust master")
    else:
        print(f"  ({SCENARIO.name} sets parameters of its own: the fmpy comparison is monte-carlo.toml's)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
