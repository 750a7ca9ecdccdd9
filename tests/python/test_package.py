"""The Python package ``csifoc`` (``python/``, PyO3): ``csifoc.simulate`` runs a scenario
through the Rust FMI master — the same code as ``csifoc run`` — and returns the trace as
numpy arrays, the startup metrics, the mode times and the wall time; the master's errors
arrive as ``csifoc.SimulationError`` with the master's text.

The test command installs the package into .venv (``maturin develop``) before pytest.
"""

import csv
import subprocess
from pathlib import Path

import numpy as np
import pytest

import csifoc
from conftest import REPO_ROOT, fmu_dir

PAPER = REPO_ROOT / "scenarios" / "paper.toml"


def cli_trace(tmp: Path) -> dict:
    exe = REPO_ROOT / "target" / "release" / "csifoc"
    assert exe.is_file(), f"{exe} missing: run `cargo build --release` first"
    r = subprocess.run([str(exe), "run", str(PAPER), "--out", str(tmp), "--fmu-dir", str(fmu_dir()), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with (tmp / "paper" / "trace.csv").open() as f:
        rows = list(csv.reader(f))
    head, data = rows[0], np.array([[float(x) for x in r] for r in rows[1:]])
    return {h: data[:, j] for j, h in enumerate(head)}


def test_simulate_gives_the_trace_of_the_cli_bit_for_bit(tmp_path):
    run = csifoc.simulate(PAPER, fmu_dir=fmu_dir())
    cli = cli_trace(tmp_path)
    assert run.name == "method"
    assert list(run.trace) == list(cli), "the same columns in the same order"
    different = [c for c in cli if not np.array_equal(run.trace[c], cli[c])]
    assert not different, f"columns that differ from trace.csv: {different}"
    # the paper's figures and the timeline of the method
    m = run.metrics
    assert m["dn_t23"] <= 11.0 and m["di_osc"] <= 0.09 and m["t_conv"] <= 0.7, m
    assert [mode for _, mode in run.mode_times] == [1, 2, 3, 4, 5, 6]
    assert run.mode_times[1][0] == pytest.approx(0.5) and run.wall_s > 0.0


def test_a_variant_and_a_start_value_override_run_like_the_cli_options():
    base = csifoc.simulate(PAPER, variant="baseline", fmu_dir=fmu_dir())
    assert base.name == "baseline" and [m for _, m in base.mode_times] == [1, 2, 6]
    hot = csifoc.simulate(PAPER, set={"plant.R_c": 15.3}, fmu_dir=fmu_dir())
    nominal = csifoc.simulate(PAPER, fmu_dir=fmu_dir())
    assert not np.array_equal(hot.trace["plant.i_dc"], nominal.trace["plant.i_dc"])
    # the standstill identification sees the hotter cable: R_s + R_c = 2.16 + 15.3 Ohm (the
    # rotor still creeps onto the align vector early in the fit's window: achieved +2.2e-4)
    r = hot.trace["controller.R_identified"][-1]
    assert abs(r / 17.46 - 1.0) < 5e-4, r


def test_the_masters_errors_arrive_as_exceptions_with_its_message(tmp_path):
    with pytest.raises(csifoc.SimulationError, match=r"did you mean `k_pump`"):
        csifoc.simulate(PAPER, set={"plant.k_pum": 0.02}, fmu_dir=fmu_dir())
    bad = tmp_path / "bad.toml"
    bad.write_text(PAPER.read_text().replace('set = "controller.speed_ref"', 'set = "controller.speed_rf"')
                   + '\n[[events]]\ntime = 1.0\nset = "controller.speed_rf"\nvalue = 300\n')
    with pytest.raises(csifoc.SimulationError, match=r"bad\.toml:\d+: .*speed_rf.*did you mean `speed_ref`"):
        csifoc.simulate(bad, fmu_dir=fmu_dir())
    with pytest.raises(csifoc.SimulationError, match=r"no run `nosuch`.*method, baseline"):
        csifoc.simulate(PAPER, variant="nosuch", fmu_dir=fmu_dir())
    # TOML text instead of a file, with a syntax error: the line is named
    text = PAPER.read_text().replace("stop_time = 5.0", "stop_time = = 5.0")
    with pytest.raises(csifoc.SimulationError, match=r"scenario text.*:\d+"):
        csifoc.simulate(text, fmu_dir=fmu_dir())
