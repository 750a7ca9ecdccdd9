"""A Jacobi master gives the Gauss–Seidel trajectory bit for bit.

In both arrangements the plant applies, over ``[t_{k+1}, t_{k+2})``, the command the
controller computed from the measurements at ``t_k``; the controller computes the same
command in both and its parameter ``computation_delay`` only decides whether that command
is an output at sample k (``False``, for Jacobi masters, which hand it on one step
later themselves) or at sample k+1 (``True``, the default, for Gauss–Seidel masters).
So a Jacobi loop with ``computation_delay = False`` must give the plant exactly the
trajectory of the Gauss–Seidel loop with ``True`` — every plant output and every command
the plant receives identical, not close — while the controller's other outputs (angles,
mode, estimates) reach a Jacobi master one communication step later, as every output does
there.

Scenario "paper" (5 s) and its baseline (``transition = 1``), in a Jacobi loop written
here with fmpy, and the method in two third-party Jacobi masters: OSP libcosim (its
fixed-step algorithm; identical to rounding, see below) and ecos (ecospy; identical).
"""

import numpy as np
import pytest

import cosim

#: the controller outputs the plant receives (the same command at the same point)
COMMANDS = cosim.PLANT_INPUTS


@pytest.fixture(scope="module")
def runs(controller_fmu, plant_fmu):
    out = {}
    for name, extra in (("method", {}), ("baseline", {"transition": 1})):
        gs = cosim.run_two_fmus_fmpy(controller_fmu.path, plant_fmu.path, controller_params=extra)
        jacobi = cosim.run_two_fmus_fmpy_jacobi(controller_fmu.path, plant_fmu.path,
                                                controller_params={**extra, "computation_delay": False})
        out[name] = (gs, jacobi)
    return out


PLANT_COLUMNS = ("i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc", "theta_e", "speed", "torque", "i_d", "i_q",
                 "v_dc", "m_limited")


@pytest.mark.parametrize("name", ["method", "baseline"])
def test_a_jacobi_loop_with_the_delay_off_gives_the_plant_the_gauss_seidel_trajectory_bit_for_bit(runs, name):
    gs, jacobi = runs[name]
    assert np.array_equal(gs["time"], jacobi["time"])
    different = []
    for col in PLANT_COLUMNS + COMMANDS:
        a, b = np.asarray(gs[col]), np.asarray(jacobi[col])
        if not np.array_equal(a, b):
            k = int(np.flatnonzero(a != b)[0])
            different.append(f"{col} first at t = {gs['time'][k]:.4f} s: {a[k]!r} vs {b[k]!r}")
    assert not different, "; ".join(different)
    assert gs["mode"][-1] == 6, "the startup ends in sensorless"


@pytest.mark.parametrize("name", ["method", "baseline"])
def test_in_a_jacobi_loop_the_other_controller_outputs_arrive_one_step_later_and_are_the_same(runs, name):
    gs, jacobi = runs[name]
    others = [n for n in gs if n not in ("time", "wall_s") and n not in PLANT_COLUMNS and n not in COMMANDS]
    assert "theta_ctrl" in others and "mode" in others
    different = []
    for col in others:
        a, b = np.asarray(gs[col])[:-1], np.asarray(jacobi[col])[1:]
        if not np.array_equal(a, b):
            k = int(np.flatnonzero(a != b)[0])
            different.append(f"{col} first at t = {gs['time'][k]:.4f} s: {a[k]!r} vs {b[k]!r}")
    assert not different, "; ".join(different)


#: OSP libcosim keeps time in integer nanoseconds: its communication points are exact
#: decimal instants (t_3 = 0.0003) where the fmpy loop's are k·h (3·1e-4 =
#: 0.00030000000000000003), so the steps it hands on differ in their last bits, and the
#: two runs part from the 4th point on — by rounding only. Measured (15 Dec): 1.0e-12 rpm
#: in speed, 7.7e-13 A in i_a, 6.7e-12 rad in theta_e over the 5 s, the modes on the same
#: samples. Asserted: 1e-9 of each signal's range.
LIBCOSIM_TOL_OF_RANGE = 1e-9


def test_libcosim_jacobi_with_the_delay_off_gives_the_gauss_seidel_trajectory_to_rounding(controller_fmu, plant_fmu,
                                                                                          runs):
    gs, _ = runs["method"]
    lc = cosim.run_two_fmus_libcosim(controller_fmu.path, plant_fmu.path)
    assert np.array_equal(gs["time"], lc["time"])
    bad = []
    # the plant's outputs at the same points; the commands libcosim records after its step,
    # the Gauss–Seidel loop one point later (at the start of the interval they apply to)
    pairs = [(c, np.asarray(gs[c], float), np.asarray(lc[c], float)) for c in PLANT_COLUMNS if c != "m_limited"]
    pairs += [(c, np.asarray(gs[c], float)[1:], np.asarray(lc[c], float)[:-1]) for c in COMMANDS]
    for col, a, b in pairs:
        span = max(float(np.ptp(a)), 1e-300)
        if col == "theta_e":
            d = np.abs(np.angle(np.exp(1j * (a - b))))
        else:
            d = np.abs(a - b)
        k = int(np.argmax(d))
        print(f"  {col:>8}: max |libcosim - fmpy Gauss-Seidel| {d[k]:.3e} ({d[k] / span:.2e} of range)")
        if d[k] > LIBCOSIM_TOL_OF_RANGE * span:
            bad.append(f"{col}: {d[k]:.3g} at t = {gs['time'][k]:.4f} s")
    assert np.array_equal(np.asarray(gs["mode"]), np.asarray(lc["mode"])), "the modes switch on the same samples"
    assert not bad, "; ".join(bad)


def _load_ecospy():
    """ecospy with Intel TBB loaded first: its native library needs libtbb.so.12, which the
    ``tbb`` wheel puts in the venv's lib folder, off the loader's search path (the
    ecospy wheel does not declare the dependency)."""
    import ctypes
    import glob
    import os
    import sys

    found = glob.glob(os.path.join(sys.prefix, "lib", "libtbb.so.12"))
    assert found, f"libtbb.so.12 not in {sys.prefix}/lib: install tools/requirements.txt (tbb)"
    ctypes.CDLL(found[0], mode=ctypes.RTLD_GLOBAL)
    import ecospy

    return ecospy


def run_two_fmus_ecos(controller_fmu, plant_fmu, stop=cosim.STOP, h=cosim.H, controller_params=None):
    """Both FMUs in ecos (ecospy), which always steps Jacobi, connected by name, the
    controller with ``controller_params`` (default ``computation_delay = False``). A row
    per communication point, read before the step: the plant's outputs there and the
    commands it holds for the step."""
    ecospy = _load_ecospy()
    params = {"computation_delay": False} if controller_params is None else controller_params
    with ecospy.EcosSimulationStructure() as ss:
        ss.add_model("controller", controller_fmu)
        ss.add_model("plant", plant_fmu)
        for n in cosim.CONTROLLER_INPUTS:
            ss.make_real_connection(f"plant::{n}", f"controller::{n}")
        for n in COMMANDS:
            ss.make_real_connection(f"controller::{n}", f"plant::{n}")
        ss.add_parameter_set("run", {f"controller::{k}": v for k, v in params.items()})
        with ecospy.EcosSimulation(structure=ss, step_size=h) as sim:
            return ecos_rows(sim, "run", stop, h)


def ecos_rows(sim, parameter_set, stop=cosim.STOP, h=cosim.H):
    """Initialize the ecos simulation ``sim`` with ``parameter_set`` and step it to
    ``stop``: :func:`run_two_fmus_ecos`'s rows."""
    cols = [c for c in PLANT_COLUMNS if c != "m_limited"] + list(COMMANDS)
    rows = np.empty((cosim._n_steps(stop, h), len(cols)))
    sim.init(parameter_set=parameter_set)
    ids = [f"plant::{c}" for c in cols]
    for k in range(len(rows)):
        rows[k] = [sim.get_real(i) for i in ids]
        sim.step()
    sim.terminate()
    return {c: rows[:, j] for j, c in enumerate(cols)}


def test_ecos_with_the_delay_off_gives_the_gauss_seidel_trajectory_bit_for_bit(controller_fmu, plant_fmu, runs):
    gs, _ = runs["method"]
    ec = run_two_fmus_ecos(controller_fmu.path, plant_fmu.path)
    different = []
    for col, b in ec.items():
        a = np.asarray(gs[col], float)
        if not np.array_equal(a, b):
            k = int(np.flatnonzero(a != b)[0])
            different.append(f"{col} first at t = {gs['time'][k]:.4f} s: {a[k]!r} vs {b[k]!r}")
    assert not different, "; ".join(different)
