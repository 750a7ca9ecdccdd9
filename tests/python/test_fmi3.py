"""The FMI 3.0 Co-Simulation FMUs (``target/fmu3/*.fmu``) in fmpy: schema and model
validation of both archives and of the golden ``modelDescription/fmi3/*.xml``, each FMU run
alone by ``fmpy.simulate_fmu``, and both as a closed loop through fmpy's FMI 3 low-level API
(``fmpy.fmi3.FMU3Slave``) whose plant trace must equal the FMI 2.0 pair's bit for bit (the
same Rust model code behind both ABIs).

The FMI 3.0 FMUs are build products like the 2.0 ones (``cargo run --release -- build``
writes both); a missing one fails the test that needs it.
"""

from __future__ import annotations

from ctypes import c_bool, c_double
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

import cosim
from conftest import REPO_ROOT, fmu_dir

IDS = ("CsiPmsmPlant", "CsiFocController")
H = cosim.H
#: closed-loop length of the bit-identity check (the paper scenario's first second:
#: standstill, align, I-f start)
STOP_LOOP = 1.0


def fmu3(model_id: str) -> str:
    path = fmu_dir().parent / "fmu3" / f"{model_id}.fmu"
    if not path.is_file():
        pytest.fail(f"FMU {path} not found: run `cargo run --release -- build` first", pytrace=False)
    return str(path)


@pytest.mark.parametrize("model_id", IDS)
def test_fmpy_validates_the_fmi3_archive(model_id):
    path = fmu3(model_id)
    assert validate_fmu(path) == [], "fmpy's validation (schema and model) found problems"
    md = read_model_description(path, validate=True)
    assert md.fmiVersion == "3.0"
    assert md.coSimulation.modelIdentifier == model_id
    assert md.modelExchange is None and md.scheduledExecution is None
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate  # fmpy's names
    assert md.guid.startswith("{") and len(md.guid) == 38, md.guid
    md2 = read_model_description(str(fmu_dir() / f"{model_id}.fmu"))
    assert md.guid != md2.guid, "the instantiation token is not the 2.0 GUID"
    table3 = [v for v in md.modelVariables if v.causality != "independent"]
    assert [v.name for v in table3] == [v.name for v in md2.modelVariables], "the same table"
    assert [v.valueReference for v in table3] == [v.valueReference for v in md2.modelVariables]
    types3 = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}
    assert [types3[v.type] for v in table3] == [v.type for v in md2.modelVariables]
    assert [v.name for v in md.modelVariables if v.causality == "independent"] == ["time"]
    assert [u.variable.name for u in md.outputs] == [u.variable.name for u in md2.outputs]


@pytest.mark.parametrize("model_id", IDS)
def test_the_golden_fmi3_description_is_valid_against_the_fmi3_schema(model_id):
    golden = REPO_ROOT / "modelDescription" / "fmi3" / f"{model_id}.xml"
    read_model_description(str(golden), validate=True)  # raises on any schema error
    with open(Path(fmu3(model_id)).resolve(), "rb") as f:
        import zipfile

        assert zipfile.ZipFile(f).read("modelDescription.xml") == golden.read_bytes()


def test_the_plant_runs_alone_in_simulate_fmu_with_constant_inputs():
    path = fmu3("CsiPmsmPlant")
    # a constant DC-link duty and constant modulation: the drive charges its DC link and
    # currents flow; nothing is NaN and the outputs move away from their start
    res = simulate_fmu(path, stop_time=0.05, step_size=H, output_interval=1e-3,
                       start_values={"duty_dc": 0.5, "m_a": 0.3, "m_b": -0.15, "m_c": -0.15},
                       output=["i_dc", "v_dc", "i_a", "speed"], fmi_type="CoSimulation")
    assert len(res) == 51
    for name in ("i_dc", "v_dc", "i_a", "speed"):
        assert np.all(np.isfinite(res[name])), name
    assert res["i_dc"][-1] > 1.0, res["i_dc"][-1]


def test_the_controller_runs_alone_in_simulate_fmu_with_constant_measurements():
    path = fmu3("CsiFocController")
    res = simulate_fmu(path, stop_time=0.2, step_size=H, output_interval=1e-3,
                       start_values={"i_dc": 2.0}, fmi_type="CoSimulation",
                       output=["mode", "duty_dc", "m_a", "theta_ctrl"])
    assert len(res) == 201
    for name in ("duty_dc", "m_a", "theta_ctrl"):
        assert np.all(np.isfinite(res[name])), name
    assert np.all((res["duty_dc"] >= -1.0) & (res["duty_dc"] <= 1.0))
    assert np.any(res["duty_dc"] != res["duty_dc"][0]), "the DC-link loop acts on the measurement"


class Slave3:
    """One FMI 3.0 CS instance through fmpy's FMU3Slave, by name."""

    def __init__(self, path: str, name: str):
        self.md = read_model_description(path)
        self.dir = extract(path)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()

    def vrs(self, names):
        return [self.vars[n].valueReference for n in names]

    def outputs(self, ty):
        return [v.name for v in self.md.modelVariables if v.causality == "output" and v.type == ty]


def run_pair3(stop: float):
    """The Gauss–Seidel loop of ``cosim.run_two_fmus_fmpy`` on the FMI 3.0 FMUs: the plant's
    Float64 outputs at every communication point (as that driver records them)."""
    ctrl = Slave3(fmu3("CsiFocController"), "controller")
    plant = Slave3(fmu3("CsiPmsmPlant"), "plant")
    for s in (ctrl, plant):
        s.fmu.enterInitializationMode(startTime=0.0, stopTime=stop)
    for s in (ctrl, plant):
        s.fmu.exitInitializationMode()
    meas_p, meas_c = plant.vrs(cosim.CONTROLLER_INPUTS), ctrl.vrs(cosim.CONTROLLER_INPUTS)
    cmd_c, cmd_p = ctrl.vrs(cosim.PLANT_INPUTS), plant.vrs(cosim.PLANT_INPUTS)
    p_real = plant.outputs("Float64")
    p_out = plant.vrs(p_real)
    n = cosim._n_steps(stop, H)
    rows = np.empty((n, len(p_real)))
    ehn, term, early, last = c_bool(), c_bool(), c_bool(), c_double()
    for k in range(n):
        t = k * H
        ctrl.fmu.setFloat64(meas_c, plant.fmu.getFloat64(meas_p))
        ctrl.fmu.fmi3DoStep(ctrl.fmu.component, t, H, True, ehn, term, early, last)
        rows[k] = plant.fmu.getFloat64(p_out)
        plant.fmu.setFloat64(cmd_p, ctrl.fmu.getFloat64(cmd_c))
        plant.fmu.fmi3DoStep(plant.fmu.component, t, H, True, ehn, term, early, last)
        assert not (ehn.value or term.value or early.value)
        assert last.value == t + H
    for s in (ctrl, plant):
        s.fmu.terminate()
        s.fmu.freeInstance()
    return {name: rows[:, i] for i, name in enumerate(p_real)}


def test_the_fmi3_pair_gives_the_fmi2_pairs_plant_trace_bit_for_bit():
    r3 = run_pair3(STOP_LOOP)
    r2 = cosim.run_two_fmus_fmpy(str(fmu_dir() / "CsiFocController.fmu"), str(fmu_dir() / "CsiPmsmPlant.fmu"),
                                 stop=STOP_LOOP)
    n = cosim._n_steps(STOP_LOOP, H)
    assert len(r2["time"]) == n
    assert set(r3) <= set(r2)
    for name, trace in r3.items():
        assert np.array_equal(trace.view(np.uint64), np.asarray(r2[name], dtype=np.float64).view(np.uint64)), name
    # the loop did start the motor: the same trace is not a trivial one
    assert np.max(np.abs(r3["i_dc"])) > 1.0
