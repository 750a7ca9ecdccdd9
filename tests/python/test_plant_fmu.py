"""Tests of the plant FMU ``CsiPmsmPlant.fmu`` with third-party importers.

* fmpy: validation, a run of the default experiment, the modelDescription interface of
  docs/design.md §3 (names, causalities, units, parameter defaults).
* OSP libcosim (libcosimpy): the FMU loads, runs and its outputs are observed.
* Agreement with the independent Python reference plant (``reference_plant.py``) for
  open-loop inputs, for both cable models, within 1e-5 of each signal's range.
"""

import functools
import math
import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu  # not re-exported by fmpy 0.3.32

from reference_plant import DEFAULT_PARAMS, INPUT_NAMES, OUTPUT_NAMES, ReferencePlant, wrap_angle

# ----------------------------------------------------------------- interface spec
OUTPUT_UNITS = {
    "i_a": "A", "i_b": "A", "i_c": "A",
    "v_a": "V", "v_b": "V", "v_c": "V",
    "i_dc": "A", "theta_e": "rad", "speed": "rpm", "torque": "N.m",
    "i_d": "A", "i_q": "A", "v_dc": "V",
}

# SI dimension (kg, m, s, A, rad) of each quantity; alternatives allowed where a tool may
# or may not count the radian.
KG_M_S_A = ("kg", "m", "s", "A")
DIM = {
    "A": [(0, 0, 0, 1, 0)],
    "V": [(1, 2, -3, -1, 0)],
    "Ohm": [(1, 2, -3, -2, 0)],
    "H": [(1, 2, -2, -2, 0)],
    "F": [(-1, -2, 4, 2, 0)],
    "Wb": [(1, 2, -2, -1, 0)],
    "Hz": [(0, 0, -1, 0, 0)],
    "s": [(0, 0, 1, 0, 0)],
    "rad": [(0, 0, 0, 0, 1), (0, 0, 0, 0, 0)],
    "N.m": [(1, 2, -2, 0, 0)],
    "kg.m2": [(1, 2, 0, 0, 0)],
    "N.m.s/rad": [(1, 2, -1, 0, -1), (1, 2, -1, 0, 0)],
    "N.m.s2": [(1, 2, 0, 0, 0), (1, 2, 0, 0, -2)],
}

PARAM_DIM = {
    "R_s": "Ohm", "L_s": "H", "R_c": "Ohm", "L_c": "H", "C_c": "F", "pole_pairs": None,
    "V_grid": "V", "f_grid": "Hz", "L_dc": "H", "C_o": "F", "psi_f": "Wb",
    "J": "kg.m2", "B": "N.m.s/rad", "k_pump": "N.m.s2", "T_break": "N.m", "R_dc": "Ohm",
    "theta0": "rad", "cable_model": None, "h_max": "s",
}


def unit_of(var):
    if var.unit:
        return var.unit
    if var.declaredType is not None and getattr(var.declaredType, "unit", None):
        return var.declaredType.unit
    return None


def dims(base):
    if base is None:
        return (0, 0, 0, 0, 0)
    return (base.kg, base.m, base.s, base.A, base.rad)


@functools.lru_cache(maxsize=None)
def model_description(path):
    return read_model_description(path)


def variables_by_name(path):
    return {v.name: v for v in model_description(path).modelVariables}


# ------------------------------------------------------------------- fmpy basics
def test_fmu_passes_fmpy_validation(plant_fmu):
    problems = validate_fmu(plant_fmu.path)
    for p in problems:
        print("fmpy validate:", p)
    assert problems == []


def test_default_experiment_runs_5_s_with_finite_outputs_and_rotor_at_rest(plant_fmu):
    path = plant_fmu.path
    md = model_description(path)
    assert md.defaultExperiment is not None, "DefaultExperiment missing"
    res = simulate_fmu(path, stop_time=5.0, output=list(OUTPUT_NAMES))
    assert res["time"][-1] == pytest.approx(5.0)
    for name in OUTPUT_NAMES:
        assert np.all(np.isfinite(res[name])), name
    # all inputs at their start values (0): nothing drives the plant
    assert np.all(res["speed"] == 0.0)
    np.testing.assert_allclose(res["theta_e"], DEFAULT_PARAMS["theta0"], atol=1e-12)
    np.testing.assert_allclose(res["i_dc"], 0.0, atol=1e-12)


# --------------------------------------------------------------- modelDescription
def test_inputs_of_design_are_declared_as_real_inputs_starting_at_zero(plant_fmu):
    var = variables_by_name(plant_fmu.path)
    for name in INPUT_NAMES:
        assert name in var, f"input {name} missing"
        v = var[name]
        assert v.causality == "input", name
        assert v.type == "Real", name
        assert v.start is not None and float(v.start) == 0.0, name
    assert unit_of(var["load_torque"]) == "N.m"
    for name in ("m_a", "m_b", "m_c", "duty_dc"):
        assert unit_of(var[name]) in (None, "1", ""), name


def test_outputs_of_design_are_declared_with_their_units(plant_fmu):
    path = plant_fmu.path
    md = model_description(path)
    var = variables_by_name(path)
    for name, unit in OUTPUT_UNITS.items():
        assert name in var, f"output {name} missing"
        v = var[name]
        assert v.causality == "output", name
        assert v.type == "Real", name
        assert unit_of(v) == unit, f"{name}: unit {unit_of(v)!r}, want {unit!r}"
    declared_outputs = {o.variable.name for o in md.outputs}
    assert set(OUTPUT_UNITS) <= declared_outputs


def test_parameters_of_design_table_have_its_defaults_and_si_units(plant_fmu):
    var = variables_by_name(plant_fmu.path)
    for name, default in DEFAULT_PARAMS.items():
        assert name in var, f"parameter {name} missing"
        v = var[name]
        assert v.causality == "parameter", name
        assert v.variability in ("fixed", "tunable"), name
        assert v.start is not None, name
        assert float(v.start) == pytest.approx(default, rel=1e-12), name
        dim = PARAM_DIM[name]
        if dim is None:
            assert unit_of(v) in (None, "1", ""), f"{name} should be dimensionless"
        else:
            assert unit_of(v) is not None, f"{name} has no unit"
    assert var["pole_pairs"].type in ("Integer", "Real")
    assert var["cable_model"].type in ("Integer", "Enumeration", "Real")


def test_every_unit_used_is_defined_with_the_right_si_dimension(plant_fmu):
    path = plant_fmu.path
    md = model_description(path)
    units = {u.name: u for u in md.unitDefinitions}
    var = variables_by_name(path)
    used = {}
    for name, unit in OUTPUT_UNITS.items():
        used[name] = (unit, unit)
    used["load_torque"] = ("N.m", "N.m")
    for name, dim in PARAM_DIM.items():
        if dim is not None:
            used[name] = (unit_of(var[name]), dim)
    for name, (unit, dim) in used.items():
        assert unit in units, f"unit {unit!r} of {name} not in UnitDefinitions"
        base = units[unit].baseUnit
        if unit == "rpm":
            d = dims(base)
            assert d in [(0, 0, -1, 0, 1), (0, 0, -1, 0, 0)], f"rpm base unit {d}"
            want = 2 * math.pi / 60 if d[4] == 1 else 1 / 60
            assert base.factor == pytest.approx(want, rel=1e-12), "rpm factor"
            continue
        assert dims(base) in DIM[dim], f"{name}: unit {unit!r} has dimension {dims(base)}"
        if base is not None:
            assert base.factor == pytest.approx(1.0) and base.offset == 0.0, unit


# ----------------------------------------------------------------------- libcosim
def test_libcosim_loads_fmu_runs_1_s_and_observes_finite_outputs(plant_fmu):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    path = plant_fmu.path
    ex = CosimExecution.from_step_size(step_size=int(1e6))  # 1 ms, in ns
    slave = CosimLocalSlave(fmu_path=path, instance_name="plant")
    idx = ex.add_local_slave(local_slave=slave)
    assert idx >= 0
    observer = CosimObserver.create_last_value()
    assert ex.add_observer(observer=observer)

    vr = {v.name.decode(): v.reference for v in ex.slave_variables(idx)}
    for name in INPUT_NAMES + OUTPUT_NAMES:
        assert name in vr, f"libcosim does not see {name}"
    # a fixed vector 60° ahead of the rotor and a DC-link duty: the rotor breaks away,
    # swings toward the vector and parks next to it (stiction holds it within T_break)
    phi = DEFAULT_PARAMS["theta0"] + math.pi / 3
    start = {
        "m_a": 0.8 * math.cos(phi),
        "m_b": 0.8 * math.cos(phi - 2 * math.pi / 3),
        "m_c": 0.8 * math.cos(phi + 2 * math.pi / 3),
        "duty_dc": 0.1,
    }
    for name, value in start.items():
        assert ex.real_initial_value(slave_index=idx, variable_reference=vr[name], value=value)
    assert ex.simulate_until(target_time=int(1e9))
    status = ex.status()
    assert status.current_time == pytest.approx(1e9, abs=1)
    values = observer.last_real_values(slave_index=idx,
                                       variable_references=[vr[n] for n in OUTPUT_NAMES])
    out = dict(zip(OUTPUT_NAMES, values))
    print("libcosim outputs at 1 s:", out)
    assert all(math.isfinite(x) for x in values)
    assert out["i_dc"] > 1.0
    assert abs(wrap_angle(out["theta_e"] - DEFAULT_PARAMS["theta0"])) > 0.5, "rotor never moved"
    assert abs(wrap_angle(out["theta_e"] - phi)) < 0.1, "rotor should park at the vector"
    assert out["speed"] == 0.0 and abs(out["torque"]) <= DEFAULT_PARAMS["T_break"]
    # same constant inputs on the reference: same parked state
    ref = ReferencePlant()
    ref.simulate(lambda t, o: start, 1.0, 1e-3)
    expected = ref.outputs()
    for name in ("theta_e", "i_dc", "i_d", "i_q", "v_dc"):
        assert out[name] == pytest.approx(expected[name], rel=1e-3, abs=1e-3), name


# ------------------------------------------------------ agreement with the reference
COMM_STEP = 1e-3
T_END = 2.0
# of each signal's range over the run: the FMU's exponential RK4 (default h_max = 1e-4 s; at
# these 1 ms steps 10 internal steps of 1e-4 s for either cable (π: its own bound 1.07e-4 s),
# whose fastest mode bounds them; the network exact, events located to machine precision)
# against DOP853 at rtol 1e-9 with exact events. Measured on this profile: ≤ 7.2e-6 of range
# for the series cable (i_dc in the over-modulated stretch), ≤ 6.9e-6 for π.
TOLERANCE = 1e-5
COMPARED = ("speed", "i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc", "theta_e",
            "torque", "i_d", "i_q", "v_dc")


def open_loop_inputs(t):
    """Open-loop test profile (held over each communication step).

    * modulation: |m| = 0.8 rotating vector starting 60° ahead of the parked rotor,
      electrical frequency rising 0 → 20 Hz over 2 s (200 rpm), with a 50 Hz common
      mode of 0.1 (must be removed) and an over-modulated stretch |m| = 1.15 in
      [1.6, 1.7) s (must be limited to 1);
    * duty_dc: 0.1 (≈ 4.5 A) to 0.4 s, ramp to 0.25 (≈ 11 A) by 0.8 s, a 10 ms pulse of
      −0.3 at 1.75 s that drives i_dc to the diode clamp at 0, then 0.25 again;
    * load_torque: step 0 → 5 N·m at 1.0 s.
    The rotor breaks away at once (T_e up to ≈ 20 N·m against T_break = 2.2 N·m), swings
    back through standstill (re-stick, second breakaway) and then follows the vector.
    """
    phi = DEFAULT_PARAMS["theta0"] + math.pi / 3 + 2 * math.pi * 5.0 * t * t
    mag = 1.15 if 1.6 <= t < 1.7 else 0.8
    cm = 0.1 * math.sin(2 * math.pi * 50 * t)
    if t < 0.4:
        duty = 0.1
    elif t < 0.8:
        duty = 0.1 + 0.15 * (t - 0.4) / 0.4
    elif 1.75 <= t < 1.76:
        duty = -0.3
    else:
        duty = 0.25
    return {
        "m_a": mag * math.cos(phi) + cm,
        "m_b": mag * math.cos(phi - 2 * math.pi / 3) + cm,
        "m_c": mag * math.cos(phi + 2 * math.pi / 3) + cm,
        "duty_dc": duty,
        "load_torque": 5.0 if t >= 1.0 else 0.0,
    }


def set_parameter(fmu, var, value):
    """Set one variable by its declared type (fmpy's low-level API)."""
    if var.type == "Real":
        fmu.setReal([var.valueReference], [float(value)])
    elif var.type == "Boolean":
        fmu.setBoolean([var.valueReference], [bool(value)])
    else:  # Integer, Enumeration
        fmu.setInteger([var.valueReference], [int(value)])


def run_fmu(path, params, input_fn, t_end, h):
    """Drive the FMU open loop with fmpy's low-level API, the parameters ``params`` (name →
    value) set before initialization (ZOH inputs, outputs at each communication point)."""
    md = model_description(path)
    var = variables_by_name(path)
    unzipdir = extract(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
    try:
        fmu.instantiate()
        for name, value in params.items():
            set_parameter(fmu, var[name], value)
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        in_vr = [var[n].valueReference for n in INPUT_NAMES]
        out_vr = [var[n].valueReference for n in OUTPUT_NAMES]
        n = int(round(t_end / h))
        rows = [fmu.getReal(out_vr)]
        for k in range(n):
            t = k * h
            u = input_fn(t)
            fmu.setReal(in_vr, [u[name] for name in INPUT_NAMES])
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            rows.append(fmu.getReal(out_vr))
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    arr = np.array(rows)
    res = {"time": np.arange(n + 1) * h}
    for i, name in enumerate(OUTPUT_NAMES):
        res[name] = arr[:, i]
    return res


def run_reference(cable_model, input_fn, t_end, h):
    return ReferencePlant(cable_model=cable_model).simulate(lambda t, out: input_fn(t), t_end, h)


def signal_error(fmu, ref, name):
    """|FMU − reference| of one signal at every sample (angles wrapped)."""
    if name == "theta_e":
        return np.abs(wrap_angle(fmu[name] - ref[name]))
    return np.abs(fmu[name] - ref[name])


def agreement_row(fmu, ref, name, err, rng):
    """The largest error of one signal, against its range, where and what it was."""
    k = int(np.argmax(err))
    return {"max_err": float(err[k]), "range": rng,
            "rel": float(err[k]) / rng if rng > 0 else math.inf,
            "t": float(ref["time"][k]), "fmu": float(fmu[name][k]),
            "ref": float(ref[name][k])}


def agreement_table(fmu, ref):
    return {name: agreement_row(fmu, ref, name, signal_error(fmu, ref, name), float(np.ptp(ref[name])))
            for name in COMPARED}


def format_rows(title, rows, t_digits):
    """The agreement table under ``title``, times with ``t_digits`` decimals."""
    lines = [title,
             f"{'signal':>8} {'max |err|':>12} {'range':>10} {'err/range':>10} "
             f"{'at t [s]':>9} {'FMU':>12} {'reference':>12}"]
    for name, r in rows.items():
        lines.append(f"{name:>8} {r['max_err']:12.4e} {r['range']:10.4g} {r['rel']:10.2e} "
                     f"{r['t']:9.{t_digits}f} {r['fmu']:12.6g} {r['ref']:12.6g}")
    return "\n".join(lines)


def format_table(cable_model, rows):
    return format_rows(f"cable_model={cable_model}: FMU vs reference, {T_END:g} s at {COMM_STEP * 1e3:g} ms steps",
                       rows, 3)


@pytest.mark.parametrize("cable_model", [0, 1])
def test_fmu_agrees_with_reference_plant_for_open_loop_inputs(plant_fmu, cable_model):
    path = plant_fmu.path
    fmu = run_fmu(path, {"cable_model": cable_model}, open_loop_inputs, T_END, COMM_STEP)
    ref = run_reference(cable_model, open_loop_inputs, T_END, COMM_STEP)

    # the profile does what it is meant to (checked on the reference)
    t = ref["time"]
    assert np.any(ref["speed"][t < 0.05] != 0.0), "rotor should break away at once"
    assert ref["speed"][-1] > 150.0
    assert ref["i_dc"].max() > 9.0 and np.any(ref["i_dc"][(t > 1.75) & (t < 1.77)] == 0.0)

    rows = agreement_table(fmu, ref)
    print()
    print(format_table(cable_model, rows))
    for name in OUTPUT_NAMES:
        assert np.all(np.isfinite(fmu[name])), name
    bad = {n: r for n, r in rows.items() if not r["rel"] <= TOLERANCE}
    assert not bad, f"signals outside {TOLERANCE:g} of range:\n" + format_table(cable_model, bad)
