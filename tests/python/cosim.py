"""Closed-loop co-simulation drivers of the two csifoc FMUs (docs/design.md §4).

Every driver implements the same rule: communication step ``h`` (default 1e-4 s = the
controller's ``Ts``) from 0 to ``stop``; at each communication point ``t = k*h``

1. read the plant outputs ``i_a i_b i_c v_a v_b v_c i_dc``, set them on the controller;
2. ``controller.doStep(t, h)``;
3. read the controller outputs ``m_a m_b m_c duty_dc``, set them on the plant;
4. ``plant.doStep(t, h)``.

A recorded row for ``t`` is read between 2 and 3: the plant's outputs at ``t`` beside the
controller's outputs of its sample at ``t`` (so ``theta_ctrl`` pairs with ``theta_e``).
There is no row at ``t = stop``. This is what the Rust master (``src/master/cosim.rs``)
does, so ``run_two_fmus_fmpy`` and ``csifoc run`` must agree to rounding (they agree
bit for bit when both are deterministic).

Drivers (each returns ``{"time": ..., <output name>: ...}`` numpy arrays, one entry per
output of either FMU; names are unique across the two FMUs):

* :func:`run_with_reference_plant` — controller FMU in fmpy + the Python
  :class:`reference_plant.ReferencePlant` (independent of the plant FMU);
* :func:`run_two_fmus_fmpy` — both FMUs through fmpy's low-level API (``FMU2Slave``);
* :func:`run_two_fmus_fmpy_jacobi` — the same, stepped as a Jacobi master steps
  (every output read, every input set, then every FMU stepped);
* :func:`run_two_fmus_libcosim` — both FMUs in OSP libcosim (libcosimpy). libcosim's
  fixed-step algorithm is Jacobi: every slave steps, then values are transferred, so the
  plant sees the controller's outputs one step later than in the Gauss–Seidel order. The
  controller's parameter ``computation_delay`` is set false there (controller
  documentation, "Connecting it") so the total loop delay stays one control cycle.

FMUs are extracted once per session (per path and modification time) and the
directories removed at exit. Calls go through fmpy's wrapped ``fmi2*`` functions with
preallocated ctypes arrays (the status is checked by fmpy: anything worse than
fmi2Warning raises ``fmpy.fmi1.FMICallException``).
"""

from __future__ import annotations

import atexit
import math
import os
import shutil
import time as _time
from pathlib import Path
from typing import Callable, Dict, Mapping, Optional, Sequence

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Boolean, fmi2Integer, fmi2Real, fmi2True, fmi2ValueReference

from reference_plant import ReferencePlant

H = 1e-4
STOP = 5.0

#: plant outputs that feed the controller (identical names on both sides)
CONTROLLER_INPUTS = ("i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc")
#: controller outputs that feed the plant (identical names on both sides)
PLANT_INPUTS = ("m_a", "m_b", "m_c", "duty_dc")

# ------------------------------------------------------------------ FMU loading
_extracted: Dict[tuple, tuple] = {}


def _cleanup():
    for _, unzipdir in _extracted.values():
        shutil.rmtree(unzipdir, ignore_errors=True)
    _extracted.clear()


atexit.register(_cleanup)


def load(path) -> tuple:
    """``(model_description, unzip_dir)`` of an FMU, extracted once per session.

    The cache key includes the file's modification time and size, so an FMU rebuilt
    while the session runs is extracted again.
    """
    p = os.path.realpath(str(path))
    st = os.stat(p)
    key = (p, st.st_mtime_ns, st.st_size)
    if key not in _extracted:
        md = read_model_description(p)
        _extracted[key] = (md, extract(p))
    return _extracted[key]


def _carray(ctype, n, values=()):
    return (ctype * n)(*values)


class Slave:
    """One FMI 2.0 CS instance through fmpy's low-level API.

    ``vars`` maps a name to the fmpy ScalarVariable; ``set``/``get`` go by name and type;
    ``reader``/``writer`` make preallocated transfers for the hot loop.
    """

    def __init__(self, path, instance_name: str, params: Mapping[str, object] | None = None,
                 logging_on: bool = False):
        md, unzipdir = load(path)
        self.md = md
        self.name = instance_name
        self.vars = {v.name: v for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self.fmu.instantiate(loggingOn=logging_on)
        self.c = self.fmu.component
        self._alive = True
        for name, value in (params or {}).items():
            self.set(name, value)

    # --- by name -----------------------------------------------------------
    def var(self, name):
        try:
            return self.vars[name]
        except KeyError:
            raise KeyError(f"{self.name}: no variable {name!r}") from None

    def set(self, name: str, value) -> None:
        v = self.var(name)
        vr = [v.valueReference]
        if v.type == "Real":
            self.fmu.setReal(vr, [float(value)])
        elif v.type in ("Integer", "Enumeration"):
            self.fmu.setInteger(vr, [int(value)])
        elif v.type == "Boolean":
            self.fmu.setBoolean(vr, [bool(value)])
        else:
            raise TypeError(f"{self.name}.{name}: type {v.type} not supported")

    def get(self, name: str):
        v = self.var(name)
        vr = [v.valueReference]
        if v.type == "Real":
            return self.fmu.getReal(vr)[0]
        if v.type in ("Integer", "Enumeration"):
            return self.fmu.getInteger(vr)[0]
        if v.type == "Boolean":
            return bool(self.fmu.getBoolean(vr)[0])
        raise TypeError(f"{self.name}.{name}: type {v.type} not supported")

    def outputs(self, types=("Real", "Integer", "Boolean")) -> list:
        return [v.name for v in self.md.modelVariables
                if v.causality == "output" and v.type in types]

    # --- lifecycle ---------------------------------------------------------
    def initialize(self, start: float = 0.0, stop: float | None = None) -> None:
        self.fmu.setupExperiment(startTime=start, stopTime=stop)
        self.fmu.enterInitializationMode()

    def exit_initialization(self) -> None:
        self.fmu.exitInitializationMode()

    def do_step(self, t: float, h: float) -> None:
        self.fmu.fmi2DoStep(self.c, t, h, fmi2True)

    def close(self) -> None:
        if self._alive:
            self._alive = False
            try:
                self.fmu.terminate()
            except Exception:  # an instance in error state may refuse fmi2Terminate
                pass
            self.fmu.freeInstance()

    # --- preallocated transfers -----------------------------------------------
    def real_reader(self, names: Sequence[str], buf=None):
        """``(read(), buf)``: read() fills ``buf`` (a ctypes double array) with the values."""
        n = len(names)
        vr = _carray(fmi2ValueReference, n, [self.var(x).valueReference for x in names])
        buf = buf if buf is not None else _carray(fmi2Real, n)
        f, c = self.fmu.fmi2GetReal, self.c
        return (lambda: f(c, vr, n, buf)), buf

    def real_writer(self, names: Sequence[str], buf):
        n = len(names)
        vr = _carray(fmi2ValueReference, n, [self.var(x).valueReference for x in names])
        f, c = self.fmu.fmi2SetReal, self.c
        return lambda: f(c, vr, n, buf)

    def int_reader(self, names: Sequence[str]):
        n = len(names)
        vr = _carray(fmi2ValueReference, n, [self.var(x).valueReference for x in names])
        buf = _carray(fmi2Integer, n)
        f, c = self.fmu.fmi2GetInteger, self.c
        return (lambda: f(c, vr, n, buf)), buf

    def bool_reader(self, names: Sequence[str]):
        n = len(names)
        vr = _carray(fmi2ValueReference, n, [self.var(x).valueReference for x in names])
        buf = _carray(fmi2Boolean, n)
        f, c = self.fmu.fmi2GetBoolean, self.c
        return (lambda: f(c, vr, n, buf)), buf


class Recorder:
    """Rows of named columns into one preallocated float array."""

    def __init__(self, names: Sequence[str], n_rows: int):
        self.names = list(names)
        self.data = np.empty((n_rows, len(self.names)))
        self.n = 0

    def result(self) -> Dict[str, np.ndarray]:
        d = self.data[: self.n]
        return {name: d[:, j].copy() for j, name in enumerate(self.names)}


def _n_steps(stop: float, h: float) -> int:
    n = int(round(stop / h))
    if not math.isclose(n * h, stop, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"stop {stop} is not a multiple of the step {h}")
    return n


def _finish(res: Dict[str, np.ndarray], int_names=(), bool_names=()) -> Dict[str, np.ndarray]:
    for n in int_names:
        res[n] = res[n].astype(np.int64)
    for n in bool_names:
        res[n] = res[n].astype(bool)
    return res


# ------------------------------------------------------------ fmpy + fmpy driver
def _open_pair(controller_fmu, plant_fmu, controller_params, plant_params, stop):
    """Both FMUs instantiated, initialized for [0, stop] and out of initialization mode."""
    ctrl = Slave(controller_fmu, "controller", controller_params)
    plant = Slave(plant_fmu, "plant", plant_params)
    try:
        for s in (ctrl, plant):
            s.initialize(0.0, stop)
        for s in (ctrl, plant):
            s.exit_initialization()
    except BaseException:
        ctrl.close()
        plant.close()
        raise
    return ctrl, plant


def _pair_transfers(ctrl, plant):
    """The output names of both FMUs and the readers/writers of the two drivers below:
    transfers share their buffers (get into buf, set from the same buf)."""
    c_real = ctrl.outputs(("Real",))
    c_int = ctrl.outputs(("Integer",))
    p_real = plant.outputs(("Real",))
    p_bool = plant.outputs(("Boolean",))
    get_meas, meas = plant.real_reader(CONTROLLER_INPUTS)
    set_meas = ctrl.real_writer(CONTROLLER_INPUTS, meas)
    get_cmd, cmd = ctrl.real_reader(PLANT_INPUTS)
    set_cmd = plant.real_writer(PLANT_INPUTS, cmd)
    get_cr, cr = ctrl.real_reader(c_real)
    get_ci, ci = ctrl.int_reader(c_int)
    get_pr, pr = plant.real_reader(p_real)
    get_pb, pb = plant.bool_reader(p_bool) if p_bool else (None, None)
    return (c_real, c_int, p_real, p_bool, get_meas, set_meas, get_cmd, set_cmd,
            get_cr, cr, get_ci, ci, get_pr, pr, get_pb, pb)


def _pair_recorder(rec, c_real, c_int, p_real, get_cr, cr, get_ci, ci, get_pr, pr, get_pb, pb):
    """``record(t)``: read every output of both FMUs into the next row of ``rec`` (time,
    controller Reals, Integers, plant Reals, Booleans: the column order of both drivers)."""
    row = np.empty(len(rec.names))
    a, b, c2 = 1 + len(c_real), 1 + len(c_real) + len(c_int), 1 + len(c_real) + len(c_int) + len(p_real)
    cr_v, ci_v, pr_v = (np.ctypeslib.as_array(x) for x in (cr, ci, pr))
    pb_v = np.ctypeslib.as_array(pb) if pb is not None else None

    def record(t):
        get_cr()
        get_ci()
        get_pr()
        row[0] = t
        row[1:a] = cr_v
        row[a:b] = ci_v
        row[b:c2] = pr_v
        if pb_v is not None:
            get_pb()
            row[c2:] = pb_v
        rec.data[rec.n] = row
        rec.n += 1

    return record


def run_two_fmus_fmpy(controller_fmu, plant_fmu, plant_params: Mapping | None = None,
                      controller_params: Mapping | None = None, stop: float = STOP,
                      record_every: int = 1, h: float = H,
                      hook: Optional[Callable[[int, float, Slave, Slave], None]] = None,
                      ) -> Dict[str, np.ndarray]:
    """Both FMUs in fmpy, Gauss–Seidel controller first (module docstring).

    ``record_every``: keep the rows with ``k % record_every == 0`` (the Rust master's
    trace.csv keeps every 10th). ``hook(k, t, controller, plant)``, when given, is called
    at each communication point after the controller's inputs were set and before its
    step (to change inputs mid-run); it sees the :class:`Slave` objects.
    ``res["wall_s"]`` is the wall time of the stepping loop (a float).
    """
    ctrl, plant = _open_pair(controller_fmu, plant_fmu, controller_params, plant_params, stop)
    try:
        (c_real, c_int, p_real, p_bool, get_meas, set_meas, get_cmd, set_cmd,
         get_cr, cr, get_ci, ci, get_pr, pr, get_pb, pb) = _pair_transfers(ctrl, plant)

        n = _n_steps(stop, h)
        every = max(1, int(record_every))
        names = ["time"] + c_real + c_int + p_real + p_bool
        rec = Recorder(names, (n + every - 1) // every)
        record = _pair_recorder(rec, c_real, c_int, p_real, get_cr, cr, get_ci, ci, get_pr, pr, get_pb, pb)
        c_step, p_step = ctrl.fmu.fmi2DoStep, plant.fmu.fmi2DoStep
        cc, pc = ctrl.c, plant.c

        t0 = _time.perf_counter()
        for k in range(n):
            t = k * h
            get_meas()
            set_meas()
            if hook is not None:
                hook(k, t, ctrl, plant)
            c_step(cc, t, h, fmi2True)
            if k % every == 0:
                record(t)
            get_cmd()
            set_cmd()
            p_step(pc, t, h, fmi2True)
        wall = _time.perf_counter() - t0
    finally:
        ctrl.close()
        plant.close()
    res = _finish(rec.result(), c_int, p_bool)
    res["wall_s"] = wall
    return res


def run_two_fmus_fmpy_jacobi(controller_fmu, plant_fmu, plant_params: Mapping | None = None,
                             controller_params: Mapping | None = None, stop: float = STOP,
                             h: float = H) -> Dict[str, np.ndarray]:
    """Both FMUs in fmpy, stepped as a Jacobi master does (libcosim's fixed-step
    algorithm, ecos, an FMU container without ``-sequential``): at each communication
    point ``t`` every output is read first, then every input set from them, then both
    FMUs step over ``[t, t+h)`` — so the plant gets the controller output of the point
    before. Give the controller ``computation_delay = False`` (its documentation).

    A row for ``t`` is read at the point, before the exchange: the plant outputs at ``t``
    and the controller outputs as they are handed on there (its sample of ``t - h``).
    """
    ctrl, plant = _open_pair(controller_fmu, plant_fmu, controller_params, plant_params, stop)
    try:
        (c_real, c_int, p_real, p_bool, get_meas, set_meas, get_cmd, set_cmd,
         get_cr, cr, get_ci, ci, get_pr, pr, get_pb, pb) = _pair_transfers(ctrl, plant)

        n = _n_steps(stop, h)
        names = ["time"] + c_real + c_int + p_real + p_bool
        rec = Recorder(names, n)
        record = _pair_recorder(rec, c_real, c_int, p_real, get_cr, cr, get_ci, ci, get_pr, pr, get_pb, pb)
        c_step, p_step = ctrl.fmu.fmi2DoStep, plant.fmu.fmi2DoStep
        cc, pc = ctrl.c, plant.c
        t0 = _time.perf_counter()
        for k in range(n):
            t = k * h
            # every output first (from the step that ended at t) ...
            get_meas()
            get_cmd()
            record(t)
            # ... then every input, then every FMU steps
            set_meas()
            set_cmd()
            c_step(cc, t, h, fmi2True)
            p_step(pc, t, h, fmi2True)
        wall = _time.perf_counter() - t0
    finally:
        ctrl.close()
        plant.close()
    res = _finish(rec.result(), c_int, p_bool)
    res["wall_s"] = wall
    return res


# -------------------------------------------------------- fmpy + reference plant
_NOISE_GROUPS = {"currents": ("i_a", "i_b", "i_c"), "voltages": ("v_a", "v_b", "v_c")}


def _noise_sigmas(noise: Mapping | None):
    if not noise:
        return None, None
    sig = np.zeros(len(CONTROLLER_INPUTS))
    seed = noise.get("seed", 0)
    for key, s in noise.items():
        if key == "seed":
            continue
        for name in _NOISE_GROUPS.get(key, (key,)):
            if name not in CONTROLLER_INPUTS:
                raise KeyError(f"noise: {name!r} is not a controller measurement")
            sig[CONTROLLER_INPUTS.index(name)] = float(s)
    return sig, np.random.default_rng(seed)


def run_with_reference_plant(controller_fmu, plant_params: Mapping | None = None,
                             controller_params: Mapping | None = None, stop: float = STOP,
                             noise: Mapping | None = None, h: float = H, record_every: int = 1,
                             hook: Optional[Callable[[int, float, Slave, ReferencePlant], None]] = None,
                             ) -> Dict[str, np.ndarray]:
    """Controller FMU (fmpy) in closed loop with :class:`ReferencePlant` (same rule).

    ``noise``: optional Gaussian measurement noise added to what the controller sees
    (the plant outputs recorded stay true): ``{"currents": σ_A, "voltages": σ_V,
    "i_dc": σ_A, <any measurement name>: σ, "seed": int}``.
    """
    ctrl = Slave(controller_fmu, "controller", controller_params)
    plant = ReferencePlant(**dict(plant_params or {}))
    sig, rng = _noise_sigmas(noise)
    try:
        ctrl.initialize(0.0, stop)
        ctrl.exit_initialization()
        c_real = ctrl.outputs(("Real",))
        c_int = ctrl.outputs(("Integer",))
        p_names = list(plant.outputs().keys()) + ["m_limited"]
        meas = _carray(fmi2Real, len(CONTROLLER_INPUTS))
        meas_v = np.ctypeslib.as_array(meas)
        set_meas = ctrl.real_writer(CONTROLLER_INPUTS, meas)
        get_cmd, cmd = ctrl.real_reader(PLANT_INPUTS)
        get_cr, cr = ctrl.real_reader(c_real)
        get_ci, ci = ctrl.int_reader(c_int)
        cr_v = np.ctypeslib.as_array(cr)
        ci_v = np.ctypeslib.as_array(ci)
        c_step, cc = ctrl.fmu.fmi2DoStep, ctrl.c

        n = _n_steps(stop, h)
        every = max(1, int(record_every))
        names = ["time"] + c_real + c_int + p_names
        rec = Recorder(names, (n + every - 1) // every)
        a, b = 1 + len(c_real), 1 + len(c_real) + len(c_int)
        row = np.empty(len(names))
        t0 = _time.perf_counter()
        for k in range(n):
            t = k * h
            out = plant.outputs()
            for j, name in enumerate(CONTROLLER_INPUTS):
                meas[j] = out[name]
            if sig is not None:
                meas_v += sig * rng.standard_normal(len(sig))
            set_meas()
            if hook is not None:
                hook(k, t, ctrl, plant)
            c_step(cc, t, h, fmi2True)
            if k % every == 0:
                get_cr()
                get_ci()
                row[0] = t
                row[1:a] = cr_v
                row[a:b] = ci_v
                row[b:-1] = [out[x] for x in p_names[:-1]]
                row[-1] = float(plant.m_limited)
                rec.data[rec.n] = row
                rec.n += 1
            get_cmd()
            plant.step(dict(zip(PLANT_INPUTS, cmd)), h)
            plant.t = (k + 1) * h
        wall = _time.perf_counter() - t0
    finally:
        ctrl.close()
    res = _finish(rec.result(), c_int, ["m_limited"])
    res["wall_s"] = wall
    return res


# ------------------------------------------------------------------ libcosim driver
def run_two_fmus_libcosim(controller_fmu, plant_fmu, plant_params: Mapping | None = None,
                          controller_params: Mapping | None = None, stop: float = STOP,
                          h: float = H, computation_delay: bool = False,
                          ) -> Dict[str, np.ndarray]:
    """Both FMUs in OSP libcosim (fixed-step = Jacobi), connected by variable name.

    ``computation_delay`` is the controller parameter set unless ``controller_params``
    names it (False: the Jacobi transfer provides the one-cycle delay).

    Alignment of the returned rows: libcosim observes every slave after each step, at
    the step's end time. The plant's outputs observed at ``t`` are its state at ``t``; the
    controller's outputs observed at ``t + h`` are those of its sample at ``t`` (it
    stepped over [t, t+h) with the measurements of ``t``). Row ``t`` pairs the two, as in
    the Gauss–Seidel drivers; rows cover ``t = 0 .. stop - h``.
    """
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimSlave import CosimLocalSlave

    # libcosim instantiates with loggingOn and prints every FMU message at trace level
    log_output_level(CosimLogLevel.WARNING)
    cparams = {"computation_delay": computation_delay}
    cparams.update(controller_params or {})
    n = _n_steps(stop, h)
    step_ns = int(round(h * 1e9))
    if abs(step_ns * 1e-9 - h) > 1e-15:
        raise ValueError("the step must be a whole number of nanoseconds")

    ex = CosimExecution.from_step_size(step_size=step_ns)
    idx = {}
    for inst, path in (("controller", controller_fmu), ("plant", plant_fmu)):
        i = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(path), instance_name=inst))
        if i < 0:
            raise RuntimeError(f"libcosim could not add {path}")
        idx[inst] = i
    vars_ = {inst: {v.name.decode(): v for v in ex.slave_variables(i)} for inst, i in idx.items()}

    def initial(inst, name, value):
        v = vars_[inst][name]
        ty = CosimVariableType(v.type)
        if ty == CosimVariableType.REAL:
            ok = ex.real_initial_value(idx[inst], v.reference, float(value))
        elif ty == CosimVariableType.INTEGER:
            ok = ex.integer_initial_value(idx[inst], v.reference, int(value))
        elif ty == CosimVariableType.BOOLEAN:
            ok = ex.boolean_initial_value(idx[inst], v.reference, bool(value))
        else:
            raise TypeError(name)
        if not ok:
            raise RuntimeError(f"libcosim refused the initial value {inst}.{name} = {value}")

    for name, value in cparams.items():
        initial("controller", name, value)
    for name, value in (plant_params or {}).items():
        initial("plant", name, value)

    # connect every output to the identically named input of the other instance
    connections = []
    for src, dst in (("plant", "controller"), ("controller", "plant")):
        for name, v in vars_[src].items():
            if CosimVariableCausality(v.causality) != CosimVariableCausality.OUTPUT:
                continue
            w = vars_[dst].get(name)
            if w is None or CosimVariableCausality(w.causality) != CosimVariableCausality.INPUT:
                continue
            if CosimVariableType(v.type) != CosimVariableType.REAL:
                raise TypeError(f"connection {name}: only Real connections expected")
            rc = ex.connect_real_variables(idx[src], v.reference, idx[dst], w.reference)
            if rc not in (0, True):
                raise RuntimeError(f"libcosim could not connect {src}.{name} -> {dst}.{name}")
            connections.append(f"{src}.{name} -> {dst}.{name}")
    expected = {f"plant.{x} -> controller.{x}" for x in CONTROLLER_INPUTS} | \
               {f"controller.{x} -> plant.{x}" for x in PLANT_INPUTS}
    if set(connections) != expected:
        raise RuntimeError(f"unexpected connections: {sorted(connections)}")

    observer = CosimObserver.create_time_series(buffer_size=n + 10)
    if not ex.add_observer(observer=observer):
        raise RuntimeError("libcosim: add_observer failed")
    observed = {}
    for inst in ("controller", "plant"):
        for name, v in vars_[inst].items():
            if CosimVariableCausality(v.causality) != CosimVariableCausality.OUTPUT:
                continue
            ty = CosimVariableType(v.type)
            if ty not in (CosimVariableType.REAL, CosimVariableType.INTEGER):
                continue  # the time-series observer has no Boolean samples
            if not observer.start_time_series(idx[inst], v.reference, ty):
                raise RuntimeError(f"libcosim: cannot observe {inst}.{name}")
            observed[(inst, name)] = (v.reference, ty)

    t0 = _time.perf_counter()
    if not ex.simulate_until(target_time=n * step_ns):
        raise RuntimeError("libcosim: simulate_until failed")
    wall = _time.perf_counter() - t0
    status = ex.status()
    if status.current_time != n * step_ns:
        raise RuntimeError(f"libcosim stopped at {status.current_time} ns, not {n * step_ns}")

    res = {"time": np.arange(n) * h}
    for (inst, name), (vr, ty) in observed.items():
        times, steps, values = _time_series(observer, idx[inst], vr, ty, n + 1)
        if not np.array_equal(steps, np.arange(n + 1)) or not np.array_equal(times, steps * step_ns):
            raise RuntimeError(f"libcosim: {inst}.{name} samples are not the steps 0..{n} at s*h "
                               f"(got {steps.size} samples, steps {steps[:3]}..{steps[-3:]})")
        # values[s] = output observed after s steps, at time s*h
        col = values[:n] if inst == "plant" else values[1:n + 1]
        res[name] = col.astype(np.int64) if ty == CosimVariableType.INTEGER else col
    res["wall_s"] = wall
    return res


def _time_series(observer, slave_index: int, vr: int, ty, count: int):
    """``(times_ns, steps, values)`` of a time-series observer, all samples from step 0.

    Calls libcosimc directly: libcosimpy 0.0.6's ``time_series_*_samples`` trims its
    result by the number of zero step numbers, so the sample of step 0 (the initial
    values) makes it drop the last sample.
    """
    from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32
    from libcosimpy._internal import libcosimc, wrap_function
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimObserver import CosimObserver

    c_type = c_double if ty == CosimVariableType.REAL else c_int
    funcname = ("cosim_observer_slave_get_real_samples" if ty == CosimVariableType.REAL
                else "cosim_observer_slave_get_integer_samples")
    values = (c_type * count)()
    steps = (c_int64 * count)()
    times = (c_int64 * count)()
    f = wrap_function(lib=libcosimc(), funcname=funcname,
                      argtypes=[POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t,
                                c_type * count, c_int64 * count, c_int64 * count],
                      restype=c_int64)
    got = f(observer.ptr(), slave_index, vr, 0, count, values, steps, times)
    if got < 0:
        raise RuntimeError(f"libcosim: no samples of variable {vr} of slave {slave_index}")
    return (np.array(times[:got], dtype=np.int64), np.array(steps[:got], dtype=np.int64),
            np.array(values[:got]))


# --------------------------------------------------------------- convenience
def paper_runs(driver: Callable, *args, **kwargs) -> Dict[str, Dict[str, np.ndarray]]:
    """``{"method": ..., "baseline": ...}``: the scenario "paper" and its baseline
    (controller parameter ``transition = 1``) with one driver."""
    cparams = dict(kwargs.pop("controller_params", {}) or {})
    out = {"method": driver(*args, controller_params=cparams, **kwargs)}
    base = dict(cparams)
    base["transition"] = 1
    out["baseline"] = driver(*args, controller_params=base, **kwargs)
    return out


def fmu_path(fmu_dir, name: str) -> str:
    return str(Path(fmu_dir) / f"{name}.fmu")
