"""The Rust co-simulation master agrees with an fmpy master running the same rule.

``csifoc run scenarios/paper.toml --out <tmp>`` writes ``<tmp>/paper/trace.csv`` (the
method) and ``trace-baseline.csv`` (``controller.transition = 1``): columns ``time``,
``controller.<output>``…, ``plant.<output>``…, every 10th communication point (1 ms),
values with full round-trip precision. ``cosim.run_two_fmus_fmpy`` runs the same FMUs
with the same Gauss–Seidel rule (docs/design.md §4); both are deterministic, so every common
column must agree at the Rust trace's rows to |a − b| ≤ 1e-9·max(1, |a|) (in practice
they are bit-identical).

The FMUs compared are the ones the CLI used: it rebuilds ``<target>/fmu/`` itself when
the sources are newer, so they are copied right after it finished (and the CLI is run
again once if someone else rebuilt them meanwhile).
"""

import csv
import hashlib
import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import cosim
from metrics import FIGURES, figures_of
from conftest import REPO_ROOT

H = 1e-4
EVERY = 10          # scenario paper: output_interval 1e-3 / step 1e-4
REL = 1e-9


def target_dir() -> Path:
    env = os.environ.get("CARGO_TARGET_DIR")
    return Path(env) if env else REPO_ROOT / "target"


def cli() -> Path:
    exe = target_dir() / "release" / "csifoc"
    if not exe.is_file():
        pytest.fail(f"{exe} not found: run `cargo build --release` first", pytrace=False)
    return exe


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def read_trace(path: Path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    names = rows[0]
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return names, data


@pytest.fixture(scope="module")
def rust_run(tmp_path_factory):
    """Run the CLI; returns (out dir, dir with copies of the FMUs it used, wall time)."""
    exe = cli()
    fmu_dir = target_dir() / "fmu"
    names = ("CsiFocController.fmu", "CsiPmsmPlant.fmu")
    for attempt in range(2):
        before = {n: digest(fmu_dir / n) if (fmu_dir / n).is_file() else None for n in names}
        out = tmp_path_factory.mktemp(f"rust_run{attempt}")
        t0 = time.perf_counter()
        p = subprocess.run([str(exe), "run", str(REPO_ROOT / "scenarios" / "paper.toml"),
                            "--out", str(out)], cwd=REPO_ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if p.returncode != 0:
            pytest.fail(f"`csifoc run` failed ({p.returncode}):\n{p.stderr[-3000:]}", pytrace=False)
        print(p.stdout)
        t_end = time.time()
        copies = tmp_path_factory.mktemp(f"fmus{attempt}")
        for n in names:
            shutil.copy2(fmu_dir / n, copies / n)
        after = {n: digest(copies / n) for n in names}
        rebuilt_by_cli = "building the FMUs" in p.stderr
        # the archives are the ones the CLI ran if they did not change, or changed only
        # by the CLI's own rebuild (before its runs), and were not rewritten after it ended
        same = after == before or rebuilt_by_cli
        not_after = all(os.stat(copies / n).st_mtime <= t_end for n in names)
        if same and not_after:
            if rebuilt_by_cli:
                print("csifoc run rebuilt the FMUs first (sources newer than target/fmu)")
            return out / "paper", copies, wall
    pytest.fail("the FMUs in target/fmu were rebuilt while `csifoc run` ran, twice; retry",
                pytrace=False)


def compare(rust_csv: Path, res, label: str):
    names, data = read_trace(rust_csv)
    assert names[0] == "time", names[:3]
    t = data[:, 0]
    k = np.rint(t / H).astype(np.int64)
    assert np.all(np.abs(t - k * H) <= 1e-12), "Rust rows are not at k*h"
    assert np.all(k % EVERY == 0) and k[0] == 0, "Rust rows are not every 10th step from 0"
    assert k[-1] == 50_000 - EVERY, f"last Rust row at t = {t[-1]} (none expected at 5.0)"
    # fmpy rows: every EVERY-th communication point, row j at k = j*EVERY
    t_py = res["time"]
    j = k // EVERY
    assert j.max() < t_py.size
    np.testing.assert_array_equal(t_py[j], t, err_msg="row times differ")

    worst = {}
    missing = []
    for c, name in enumerate(names[1:], start=1):
        inst, _, var = name.partition(".")
        if var not in res:
            missing.append(name)
            continue
        a = data[:, c]
        b = np.asarray(res[var], dtype=float)[j]
        dev = np.abs(a - b)
        both_nan = np.isnan(a) & np.isnan(b)
        dev[both_nan] = 0.0
        dev[np.isnan(dev)] = np.inf
        bound = REL * np.maximum(1.0, np.abs(a))
        i = int(np.argmax(dev / bound))
        worst[name] = (float(dev[i]), float(dev[i] / bound[i]), float(t[i]), float(a[i]), float(b[i]))
    print(f"\n{label}: Rust master trace vs fmpy, {len(t)} rows, {len(worst)} columns")
    print(f"{'column':>26} {'max |diff|':>11} {'/bound':>9} {'at t [s]':>9} {'Rust':>22} {'fmpy':>22}")
    for name, (d, r, tt, a, b) in worst.items():
        if d == 0.0:
            print(f"{name:>26} {d:11.3e} {r:9.2e} {'(identical at every row)':>55}")
        else:
            print(f"{name:>26} {d:11.3e} {r:9.2e} {tt:9.4f} {a!r:>22} {b!r:>22}")
    if missing:
        print("columns not produced by the fmpy driver:", missing)
    assert not missing, f"{label}: columns without an fmpy counterpart: {missing}"
    bad = {n: w for n, w in worst.items() if not w[1] <= 1.0}
    assert not bad, f"{label}: columns beyond 1e-9 relative: " + "; ".join(
        f"{n}: {w[0]:.3e} at t = {w[2]} (Rust {w[3]!r}, fmpy {w[4]!r})" for n, w in bad.items())
    return max(w[0] for w in worst.values())


@pytest.mark.parametrize("variant", ["method", "baseline"])
def test_rust_master_trace_agrees_with_fmpy_to_1e_9(rust_run, variant):
    out, fmus, wall = rust_run
    csv_name = "trace.csv" if variant == "method" else f"trace-{variant}.csv"
    rust_csv = out / csv_name
    assert rust_csv.is_file(), f"{rust_csv} not written"
    cparams = {} if variant == "method" else {"transition": 1}
    res = cosim.run_two_fmus_fmpy(str(fmus / "CsiFocController.fmu"), str(fmus / "CsiPmsmPlant.fmu"),
                                  controller_params=cparams, record_every=EVERY)
    metrics_json = json.loads((out / "metrics.json").read_text())
    rust_wall = {r["name"]: r["wall_time_s"] for r in metrics_json["runs"]}
    print(f"wall: csifoc run (both variants, with figures) {wall:.2f} s; Rust master "
          f"{variant} {rust_wall.get(variant, float('nan')):.3f} s; fmpy {res['wall_s']:.3f} s")
    largest = compare(rust_csv, res, variant)
    print(f"{variant}: largest absolute deviation {largest:.3e}")


@pytest.mark.parametrize("variant", ["method", "baseline"])
def test_rust_figures_equal_metrics_py_on_the_same_run(rust_run, variant):
    """Cross-check of the two implementations of docs/design.md §5 (src/study/metrics.rs and
    metrics.py, written independently from the text): the Rust figures in metrics.json
    (full-rate trace) equal metrics.py's on the full-rate fmpy run of the same FMUs."""
    out, fmus, _ = rust_run
    runs = {r["name"]: r for r in json.loads((out / "metrics.json").read_text())["runs"]}
    rust = dict(runs[variant]["metrics"])
    if "angle_err_deg" in rust:
        rust["angle_err"] = rust.pop("angle_err_deg")
    cparams = {} if variant == "method" else {"transition": 1}
    res = cosim.run_two_fmus_fmpy(str(fmus / "CsiFocController.fmu"), str(fmus / "CsiPmsmPlant.fmu"),
                                  controller_params=cparams)
    py = figures_of(res)
    print(f"\n{variant}: {'figure':>10} {'Rust (metrics.json)':>22} {'metrics.py':>22}")
    for f in FIGURES:
        print(f"{variant}: {f:>10} {rust.get(f)!r:>22} {py[f]!r:>22}")
    bad = []
    for f in FIGURES:
        a, b = rust.get(f, "missing"), py[f]
        if a is None or b is None or a == "missing":
            if a is not b:
                bad.append(f"{f}: Rust {a}, metrics.py {b}")
        elif abs(a - b) > 1e-9 * max(1.0, abs(a)):
            bad.append(f"{f}: Rust {a!r}, metrics.py {b!r}")
    assert not bad, f"{variant}: " + "; ".join(bad)
