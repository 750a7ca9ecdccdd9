"""rust-fmi's ``fmi-sim`` runs each csifoc FMU alone and agrees with fmpy within 1e-12.

Usage: ``python tools/importers/fmi_sim_check.py <fmi-sim binary> <FMU folder>`` (run by
``tools/test-importers.sh``, which installs fmi-sim first). Each FMU gets the same input
table in both importers, one row per communication point (so no importer has to
interpolate): the plant a rotating modulation with a rising frequency and a constant
duty, the controller the plant outputs of a closed-loop fmpy run. Both importers record
every output at every point; the script compares them column by column and exits 1 with
the worst differences when one exceeds 1e-12 of its column's range (or 1e-12 where the
range is below 1).
"""

from __future__ import annotations

import csv
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description, simulate_fmu

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "tests" / "python"))
import cosim  # noqa: E402  (the closed-loop drivers of the test suite)

H = 1e-4
STOP = 0.5  # s: align and the start of I-f for the controller
TOL = 1e-12


def plant_inputs(n: int) -> np.ndarray:
    t = np.arange(n) * H
    phi = 1.3 + 2.0 * np.pi * 5.0 * t * t
    rows = np.zeros(n, dtype=[("time", float), ("m_a", float), ("m_b", float), ("m_c", float), ("duty_dc", float)])
    rows["time"] = t
    rows["m_a"] = 0.8 * np.cos(phi)
    rows["m_b"] = 0.8 * np.cos(phi - 2.0 * np.pi / 3.0)
    rows["m_c"] = 0.8 * np.cos(phi + 2.0 * np.pi / 3.0)
    rows["duty_dc"] = 0.25
    return rows


def controller_inputs(plant: Path, controller: Path, n: int) -> np.ndarray:
    res = cosim.run_two_fmus_fmpy(str(controller), str(plant), stop=n * H)
    names = ["time"] + list(cosim.CONTROLLER_INPUTS)
    rows = np.zeros(n, dtype=[(c, float) for c in names])
    for c in names:
        rows[c] = np.asarray(res[c], float)[:n]
    return rows


def write_csv(path: Path, rows: np.ndarray) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(rows.dtype.names)
        for r in rows:
            w.writerow([repr(float(x)) for x in r])


def read_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        rd = csv.reader(f)
        head = [h.strip().strip('"') for h in next(rd)]
        data = np.array([[float(x) if x not in ("true", "false") else float(x == "true") for x in r] for r in rd])
    return {h: data[:, j] for j, h in enumerate(head)}


def compare(name: str, fmu: Path, inputs: np.ndarray, fmi_sim: str, tmp: Path) -> list[str]:
    md = read_model_description(str(fmu))
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    inp = tmp / f"{name}-inputs.csv"
    write_csv(inp, inputs)
    out = tmp / f"{name}-fmi-sim.csv"
    stop = len(inputs) * H
    cmd = [fmi_sim, "--model", str(fmu), "-i", str(inp), "-o", str(out), "co-simulation",
           "-s", "0", "-f", repr(stop), "--step", repr(H), "--output-interval", repr(H)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        return [f"{name}: fmi-sim failed ({r.returncode}): {r.stderr.strip()[-2000:]}"]
    a = read_csv(out)
    b = simulate_fmu(str(fmu), stop_time=stop, step_size=H, output_interval=H, input=inputs, output=outs,
                     fmi_type="CoSimulation")
    n = min(len(a["time"]), len(b["time"]))
    bad, worst = [], []
    if n < len(inputs):
        bad.append(f"{name}: fmi-sim wrote {len(a['time'])} rows, fmpy {len(b['time'])}, expected {len(inputs) + 1}")
    for c in outs:
        if c not in a:
            bad.append(f"{name}: fmi-sim's output lacks `{c}`")
            continue
        x, y = np.asarray(a[c][:n], float), np.asarray(b[c][:n], float)
        span = max(1.0, float(np.ptp(y)))
        d = np.abs(x - y)
        k = int(np.argmax(d))
        worst.append((d[k] / span, c, d[k], float(b["time"][k])))
        if d[k] > TOL * span:
            bad.append(f"{name} `{c}`: |fmi-sim - fmpy| = {d[k]:.3e} at t = {b['time'][k]:.4f} s "
                       f"(> {TOL:g} x {span:.4g})")
    for rel, c, d, t in sorted(worst, reverse=True)[:5]:
        print(f"  {name:>10} {c:>12}: max |fmi-sim - fmpy| {d:.3e} ({rel:.2e} of range) at t = {t:.4f} s")
    return bad


def main() -> int:
    fmi_sim, fmu_dir = sys.argv[1], Path(sys.argv[2])
    plant, controller = fmu_dir / "CsiPmsmPlant.fmu", fmu_dir / "CsiFocController.fmu"
    n = int(round(STOP / H))
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        bad = compare("plant", plant, plant_inputs(n), fmi_sim, tmp)
        bad += compare("controller", controller, controller_inputs(plant, controller, n), fmi_sim, tmp)
    if bad:
        print("fmi-sim disagrees with fmpy:\n  " + "\n  ".join(bad))
        return 1
    print(f"fmi-sim agrees with fmpy within {TOL:g} of range on both FMUs ({n} steps of {H} s each)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
