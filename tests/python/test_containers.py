"""The FMU pair in Renault's FMU Manipulation Toolbox: its checker and its FMU containers.

* ``fmutool -check`` reports each FMU compliant with FMI 2.0, with no error and no
  warning.
* An FMU container of the pair (the toolbox embeds both FMUs in one FMU that steps them
  itself), run by fmpy for the 5 s paper scenario, gives the plant exactly the
  trajectory of the Gauss–Seidel fmpy loop — every plant output and every command the
  plant receives bit for bit — both as a ``-sequential`` container (Gauss–Seidel,
  the controller's default ``computation_delay = true``) and as a default container,
  which steps Jacobi, with ``computation_delay = false`` (the controller's documentation).
"""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

import cosim

CONTROLLER, PLANT = "CsiFocController.fmu", "CsiPmsmPlant.fmu"
#: plant outputs the containers expose (the plant's trajectory)
PLANT_OUT = ("speed", "i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc", "theta_e", "torque", "i_d", "i_q")


def fmutool() -> str:
    exe = Path(sys.executable).with_name("fmutool")
    assert exe.is_file(), f"{exe} missing: install tools/requirements.txt (fmu-manipulation-toolbox)"
    return str(exe)


@pytest.mark.parametrize("name", ["controller_fmu", "plant_fmu"])
def test_the_toolbox_checker_finds_no_error_and_no_warning(name, request):
    path = request.getfixturevalue(name).path
    r = subprocess.run([fmutool(), "-input", path, "-check"], capture_output=True, text=True, timeout=120)
    text = r.stdout + r.stderr
    print(text)
    assert r.returncode == 0, text
    assert "compliant with FMI-2.0" in text and "No semantic error" in text, text
    bad = [line for line in text.splitlines() if line.split("|")[0].strip() in ("WARNING", "ERROR", "CRITICAL")]
    assert not bad, "\n".join(bad)


def make_container(tmp: Path, controller: str, plant: str, sequential: bool) -> Path:
    """A container FMU of the pair connected by name, with the plant's outputs and the
    commands exposed; Jacobi (not sequential) containers get computation_delay = false."""
    from fmu_manipulation_toolbox.container import FMUContainer

    shutil.copy(controller, tmp / CONTROLLER)
    shutil.copy(plant, tmp / PLANT)
    ident = "pair_sequential" if sequential else "pair_jacobi"
    c = FMUContainer(ident, tmp, fmi_version=2)
    c.get_fmu(CONTROLLER)
    c.get_fmu(PLANT)
    for n in cosim.CONTROLLER_INPUTS:
        c.add_link(PLANT, n, CONTROLLER, n)
    for n in cosim.PLANT_INPUTS:
        c.add_link(CONTROLLER, n, PLANT, n)
    c.add_input("load_torque", PLANT, "load_torque")  # the pump's extra load, 0 here
    for n in PLANT_OUT:
        c.add_output(PLANT, n, f"plant_{n}")
    for n in cosim.PLANT_INPUTS:
        c.add_output(CONTROLLER, n, f"cmd_{n}")
    if not sequential:
        c.add_start_value(CONTROLLER, "computation_delay", False)
    c.make_fmu(f"{ident}.fmu", step_size=cosim.H, sequential=sequential)
    out = tmp / f"{ident}.fmu"
    assert out.is_file(), f"the toolbox wrote no {out}"
    return out


@pytest.fixture(scope="module")
def gauss_seidel(controller_fmu, plant_fmu):
    return cosim.run_two_fmus_fmpy(controller_fmu.path, plant_fmu.path)


@pytest.mark.parametrize("sequential", [True, False], ids=["sequential", "jacobi"])
def test_a_container_of_the_pair_gives_the_gauss_seidel_trajectory_bit_for_bit(controller_fmu, plant_fmu,
                                                                               gauss_seidel, tmp_path, sequential):
    fmu = make_container(tmp_path, controller_fmu.path, plant_fmu.path, sequential)
    outs = [f"plant_{n}" for n in PLANT_OUT] + [f"cmd_{n}" for n in cosim.PLANT_INPUTS]
    r = simulate_fmu(str(fmu), start_time=0.0, stop_time=cosim.STOP, step_size=cosim.H,
                     output_interval=cosim.H, output=outs, fmi_type="CoSimulation")
    n = len(gauss_seidel["time"])
    assert len(r) == n + 1 and np.array_equal(r["time"][:n], gauss_seidel["time"])
    # a Jacobi container reports at each point the commands it handed on there; a
    # sequential one those of the point before (its outputs are read before it steps)
    lag = 1 if sequential else 0
    different = []
    for col in outs:
        name = col.split("_", 1)[1]
        a = np.asarray(gauss_seidel[name], float)
        b = np.asarray(r[col], float)
        a, b = (a, b[:n]) if col.startswith("plant_") else (a[: n - lag], b[lag:n])
        if not np.array_equal(a, b):
            k = int(np.flatnonzero(a != b)[0])
            different.append(f"{col} first at row {k}: {a[k]!r} vs {b[k]!r}")
    assert not different, "; ".join(different)
