"""The controller FMU verified in closed loop (docs/design.md §4, §5).

* fmpy validation of ``CsiFocController.fmu``;
* scenario "paper" (both FMUs' defaults, h = 100 µs, 0 → 5 s) with the controller FMU
  in fmpy and the independent Python reference plant: the startup mode sequence at its
  nominal times, and the paper's figures (dn_t23 ≤ 11 rpm, di_osc ≤ 0.09 A,
  t_conv ≤ 0.7 s); the baseline (``transition = 1``) beside it has the larger dn_switch;
* the same scenario with both FMUs in fmpy (Gauss–Seidel, same rule) and in OSP libcosim
  (Jacobi, ``computation_delay = false``): same figures as the reference-plant run;
* a fault through FMI: a NaN measurement is refused with fmi2Error and latches fault 3
  (zero modulation, DC-link current ramped down); enable false → true is a fresh start.

The co-simulation rule and the drivers are in ``cosim.py``, the figures in ``metrics.py``.
Run with ``-s`` (or ``-rP``) to see the tables.
"""

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu  # not re-exported by fmpy 0.3.32

import cosim
from metrics import FIGURES, PAPER, figures_of, format_table, wrap

H = cosim.H
STOP = cosim.STOP
BASELINE = {"transition": 1}

# controller defaults of the timeline (docs/design.md §4), seconds from enable
T_ALIGN, T_COMPENSATE, T_TERMINAL2, T_TERMINAL3 = 0.5, 2.5, 3.0, 3.5
#: "within one or two samples of its nominal time"
SWITCH_TOL = 2 * H + 1e-9

MODE_NAMES = {0: "stopped", 1: "align", 2: "if", 3: "compensate", 4: "terminal2",
              5: "terminal3", 6: "sensorless", 7: "fault"}


# ------------------------------------------------------------------ helpers
def mode_segments(res):
    """[(mode, first time)] of each run of equal modes."""
    m = np.asarray(res["mode"])
    t = np.asarray(res["time"])
    starts = np.concatenate(([0], np.nonzero(np.diff(m))[0] + 1))
    return [(int(m[i]), float(t[i])) for i in starts]


def describe_segments(seg):
    return ", ".join(f"{MODE_NAMES.get(m, m)}@{t:.4f}" for m, t in seg)


def check_method_timeline(res, label):
    seg = mode_segments(res)
    print(f"{label}: modes {describe_segments(seg)}")
    assert np.all(res["fault"] == 0), f"{label}: fault {sorted(set(res['fault']))}"
    assert [m for m, _ in seg] == [1, 2, 3, 4, 5, 6], f"{label}: {describe_segments(seg)}"
    nominal = [0.0, T_ALIGN, T_COMPENSATE, T_TERMINAL2, T_TERMINAL3]
    for (m, t), t_nom in zip(seg[:5], nominal):
        assert abs(t - t_nom) <= SWITCH_TOL, f"{label}: {MODE_NAMES[m]} from {t}, nominal {t_nom}"
    t6 = seg[5][1]
    assert T_TERMINAL3 < t6 < STOP, f"{label}: sensorless from {t6}"
    return t6


def check_baseline_timeline(res, label):
    seg = mode_segments(res)
    print(f"{label}: modes {describe_segments(seg)}")
    assert np.all(res["fault"] == 0), f"{label}: fault {sorted(set(res['fault']))}"
    assert [m for m, _ in seg] == [1, 2, 6], f"{label}: {describe_segments(seg)}"
    for (m, t), t_nom in zip(seg, [0.0, T_ALIGN, T_TERMINAL2]):
        assert abs(t - t_nom) <= SWITCH_TOL, f"{label}: {MODE_NAMES[m]} from {t}, nominal {t_nom}"


def check_paper_figures(fig, label):
    assert fig["t_conv"] is not None, f"{label}: theta_ctrl never converged to within 2°"
    assert fig["dn_t23"] <= PAPER["dn_t23"], f"{label}: dn_t23 = {fig['dn_t23']:.3f} rpm > 11"
    assert fig["di_osc"] <= PAPER["di_osc"], f"{label}: di_osc = {fig['di_osc']:.4f} A > 0.09"
    assert fig["t_conv"] <= PAPER["t_conv"], f"{label}: t_conv = {fig['t_conv']:.4f} s > 0.7"


def deviations(a, b, names=("speed", "i_d", "i_q", "i_dc", "theta_e", "theta_ctrl", "theta_est",
                            "m_a", "duty_dc", "speed_est")):
    """max |a − b| per signal (angles wrapped), with the time of the maximum."""
    out = {}
    for n in names:
        d = np.asarray(a[n], float) - np.asarray(b[n], float)
        if n.startswith("theta"):
            d = wrap(d)
        k = int(np.argmax(np.abs(d)))
        out[n] = (float(abs(d[k])), float(a["time"][k]))
    return out


def print_deviations(title, dev):
    print(title)
    for n, (d, t) in dev.items():
        print(f"  {n:>11}: max |diff| {d:10.3e} at t = {t:.4f} s")


def compare_figures(fig, ref, tol, label):
    bad = []
    for name in FIGURES:
        a, b = fig[name], ref[name]
        if a is None or b is None:
            if a is not b:
                bad.append(f"{name}: {a} vs reference {b}")
            continue
        if abs(a - b) > tol[name]:
            bad.append(f"{name}: {a:.6g} vs reference {b:.6g} (|diff| {abs(a - b):.3g} > {tol[name]:g})")
    assert not bad, f"{label}: " + "; ".join(bad)


def print_walls(label, runs):
    print(label + ": " + ", ".join(f"{k} {v['wall_s']:.2f} s wall" for k, v in runs.items()))


# ----------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def reference_runs(controller_fmu):
    """Scenario "paper", controller FMU + reference plant: method and baseline."""
    runs = cosim.paper_runs(cosim.run_with_reference_plant, controller_fmu.path)
    print_walls("reference plant", runs)
    return runs


@pytest.fixture(scope="module")
def fmpy_runs(controller_fmu, plant_fmu):
    runs = cosim.paper_runs(cosim.run_two_fmus_fmpy, controller_fmu.path, plant_fmu.path)
    print_walls("fmpy, two FMUs", runs)
    return runs


@pytest.fixture(scope="module")
def libcosim_runs(controller_fmu, plant_fmu):
    runs = cosim.paper_runs(cosim.run_two_fmus_libcosim, controller_fmu.path, plant_fmu.path)
    print_walls("libcosim, two FMUs", runs)
    return runs


# ----------------------------------------------------------------- validation
def test_controller_fmu_passes_fmpy_validation(controller_fmu):
    problems = validate_fmu(controller_fmu.path)
    for p in problems:
        print("fmpy validate:", p)
    assert problems == []


# --------------------------------------------------------- reference plant
def test_paper_reference_plant_mode_sequence_at_nominal_times(reference_runs):
    t6 = check_method_timeline(reference_runs["method"], "method, reference plant")
    print(f"method reaches sensorless {t6 - T_TERMINAL3:.4f} s after terminal 3")
    check_baseline_timeline(reference_runs["baseline"], "baseline, reference plant")


def test_paper_reference_plant_reaches_the_papers_figures_and_beats_the_baseline(reference_runs):
    fig = {k: figures_of(r) for k, r in reference_runs.items()}
    print()
    print(format_table({f"reference plant {k}": v for k, v in fig.items()},
                       "scenario paper, controller FMU + Python reference plant"))
    check_paper_figures(fig["method"], "method, reference plant")
    assert fig["baseline"]["dn_switch"] > fig["method"]["dn_switch"], (
        f"baseline dn_switch {fig['baseline']['dn_switch']:.3f} rpm is not larger than the "
        f"method's {fig['method']['dn_switch']:.3f} rpm")
    # sanity of the run itself: the drive is at 300 rpm at the end, and the recorded
    # measurements are finite throughout
    for k, r in reference_runs.items():
        assert abs(r["speed"][-1] - 300.0) < 5.0, f"{k}: speed {r['speed'][-1]} rpm at the end"
        for name in cosim.CONTROLLER_INPUTS + cosim.PLANT_INPUTS:
            assert np.all(np.isfinite(r[name])), f"{k}: {name} not finite"


# --------------------------------------------------------- two FMUs: fmpy
# Tolerances of the agreement fmpy (plant FMU) vs reference plant, same Gauss–Seidel
# rule. The plant FMU integrates with its exponential RK4 (default h_max = 1e-4 s: one
# internal step per 100 µs communication step), the reference with DOP853 at rtol 1e-9
# and exact events (stiction breakaway, i_dc clamp); the controller is the same binary.
# The accuracy contract: every recorded signal within 1e-5 of its range over the run, mode
# switches on the same samples. Measured on the paper scenario (15 Dec): ≤ 6.4e-5 rpm in
# speed (2e-7 of its range), ≤ 4.1e-5 A in i_q, ≤ 7e-6 rad in theta_est, ≤ 3.3e-4 rpm in
# speed_est (its first 0.6 s of I-f); a P&O decision flipped by the plant's error would
# change the trajectory by far more. The figures agree to ≤ 1e-4 rpm, t_conv to the
# sample; di_osc (~1e-8 A) and angle_err (~0.005°) are at their numerical floor, so
# they are compared in absolute terms, well below the figures' own scale (11 rpm,
# 0.09 A, 2°).
FMPY_FIGURE_TOL = {"dn_t12": 0.01, "dn_t23": 0.01, "dn_switch": 0.01, "di_osc": 1e-6,
                   "t_conv": 2 * H + 1e-9, "angle_err": 0.002}
TRACE_TOL_OF_RANGE = 1e-5


def test_paper_two_fmus_in_fmpy_agree_with_the_reference_plant(fmpy_runs, reference_runs):
    rows = {}
    for k in ("method", "baseline"):
        rows[f"reference plant {k}"] = figures_of(reference_runs[k])
        rows[f"fmpy 2 FMUs {k}"] = figures_of(fmpy_runs[k])
    print()
    print(format_table(rows, "scenario paper: both FMUs in fmpy vs controller FMU + reference plant"))
    check_method_timeline(fmpy_runs["method"], "method, fmpy")
    check_baseline_timeline(fmpy_runs["baseline"], "baseline, fmpy")
    check_paper_figures(rows["fmpy 2 FMUs method"], "method, fmpy")
    for k in ("method", "baseline"):
        dev = deviations(fmpy_runs[k], reference_runs[k])
        print_deviations(f"{k}: fmpy 2 FMUs vs reference plant", dev)
        compare_figures(rows[f"fmpy 2 FMUs {k}"], rows[f"reference plant {k}"], FMPY_FIGURE_TOL,
                        f"{k}, fmpy vs reference")
        ref = reference_runs[k]
        ranges = {n: (2 * np.pi if n.startswith("theta") else float(np.ptp(ref[n]))) for n in dev}
        bad = [f"{n}: {dev[n][0]:.3g} at {dev[n][1]:.4f} s > {TRACE_TOL_OF_RANGE:g} x range {ranges[n]:.4g}"
               for n in dev if dev[n][0] > TRACE_TOL_OF_RANGE * ranges[n]]
        assert not bad, f"{k}, fmpy vs reference traces: " + "; ".join(bad)
        s_f, s_r = mode_segments(fmpy_runs[k]), mode_segments(reference_runs[k])
        assert [m for m, _ in s_f] == [m for m, _ in s_r]
        for (m, a), (_, b) in zip(s_f, s_r):
            assert abs(a - b) <= SWITCH_TOL, f"{k}: {MODE_NAMES[m]} from {a} (fmpy), {b} (reference)"
    assert rows["fmpy 2 FMUs baseline"]["dn_switch"] > rows["fmpy 2 FMUs method"]["dn_switch"]


# ------------------------------------------------------- two FMUs: libcosim
# libcosim's fixed-step algorithm is Jacobi: the plant over [t, t+h) gets the controller
# output of the sample at t − h. With computation_delay = false that is the same one-cycle
# loop delay as Gauss–Seidel with the delay on, and the controller computes the same
# command in both (controller module doc): test_jacobi.py holds libcosim to the fmpy
# Gauss–Seidel pair within 1e-9 of range (rounding of libcosim's time steps). Here it is
# compared with the reference plant, a different implementation of the plant (Python,
# tests/python/reference_plant.py). Measured on 22 Dec 2026: the traces within 2.3e-5 rpm
# (method) and 6.8e-5 rpm (baseline, at its direct switch) in speed, 2.1e-6 / 3.9e-5 A in
# i_d/i_q, 6e-7 rad in theta_e and 1.1e-6 rad in theta_ctrl (from 1 ms on); the figures
# within 1e-4 rpm, 1.2e-10 A in di_osc, 3.6e-5 deg in angle_err, t_conv on the same
# sample. The tolerances are about 3× that. It must reach the paper's figures itself.
LIBCOSIM_FIGURE_TOL = {"dn_t12": 1e-3, "dn_t23": 1e-3, "dn_switch": 1e-3, "di_osc": 1e-9,
                       "t_conv": 1e-3, "angle_err": 1e-4}
LIBCOSIM_TRACE_TOL = {"speed": 2e-4, "i_d": 1e-5, "i_q": 1.2e-4, "theta_e": 2e-6,
                      "theta_ctrl": 3e-6}


def test_paper_two_fmus_in_libcosim_agree_with_the_reference_plant(libcosim_runs, reference_runs):
    rows = {}
    for k in ("method", "baseline"):
        rows[f"reference plant {k}"] = figures_of(reference_runs[k])
        rows[f"libcosim 2 FMUs {k}"] = figures_of(libcosim_runs[k])
    print()
    print(format_table(rows, "scenario paper: both FMUs in libcosim (Jacobi, computation_delay "
                             "= false) vs controller FMU + reference plant"))
    check_method_timeline(libcosim_runs["method"], "method, libcosim")
    check_baseline_timeline(libcosim_runs["baseline"], "baseline, libcosim")
    check_paper_figures(rows["libcosim 2 FMUs method"], "method, libcosim")
    assert rows["libcosim 2 FMUs baseline"]["dn_switch"] > rows["libcosim 2 FMUs method"]["dn_switch"]
    for k in ("method", "baseline"):
        dev = deviations(libcosim_runs[k], reference_runs[k])
        print_deviations(f"{k}: libcosim 2 FMUs vs reference plant", dev)
        compare_figures(rows[f"libcosim 2 FMUs {k}"], rows[f"reference plant {k}"],
                        LIBCOSIM_FIGURE_TOL, f"{k}, libcosim vs reference")
        # from 1 ms on: the first samples differ by construction (see above)
        late = libcosim_runs[k]["time"] >= 1e-3
        dev_late = deviations({n: v[late] for n, v in libcosim_runs[k].items() if n != "wall_s"},
                              {n: v[late] for n, v in reference_runs[k].items() if n != "wall_s"})
        bad = [f"{n}: {dev_late[n][0]:.3g} at {dev_late[n][1]:.4f} s > {tol:g}"
               for n, tol in LIBCOSIM_TRACE_TOL.items() if dev_late[n][0] > tol]
        assert not bad, f"{k}, libcosim vs reference traces: " + "; ".join(bad)


# ------------------------------------------------------------ fault via FMI
T_FAULT = 1.2     # s, in I-f (≈ 140 rpm, i_dc ≈ 8 A)
T_DISABLE = 1.6
T_ENABLE = 1.7
T_END_FAULT = 2.3  # past T_ENABLE + t_align: the fresh start reaches I-f again


def test_nan_measurement_is_refused_latches_fault_3_and_enable_cycle_restarts(controller_fmu, plant_fmu):
    k_fault, k_off, k_on = (int(round(x / H)) for x in (T_FAULT, T_DISABLE, T_ENABLE))
    seen = {}

    def hook(k, t, ctrl, plant):
        if k == k_fault:
            with pytest.raises(FMICallException) as exc:
                ctrl.set("i_a", math.nan)
            seen["exception"] = exc.value
            seen["i_a_after"] = ctrl.get("i_a")
            seen["i_a_plant"] = plant.get("i_a")
        elif k == k_off:
            ctrl.set("enable", False)
        elif k == k_on:
            ctrl.set("enable", True)

    r = cosim.run_two_fmus_fmpy(controller_fmu.path, plant_fmu.path, stop=T_END_FAULT, hook=hook)
    t = r["time"]
    e = seen["exception"]
    print(f"fmi2SetReal(i_a = NaN) at t = {T_FAULT}: {e}")
    assert e.function == "fmi2SetReal" and e.status == 3, "expected fmi2Error from fmi2SetReal"
    assert seen["i_a_after"] == seen["i_a_plant"], "the refused call must change nothing"

    before = t < T_FAULT - 1e-9
    assert np.all(r["fault"][before] == 0) and r["mode"][k_fault - 1] == 2, "I-f before the fault"
    i_dc0 = r["i_dc"][k_fault]
    duty0 = r["duty_dc"][k_fault - 1]
    assert i_dc0 > 3.0, f"i_dc {i_dc0} A at the fault: nothing to ramp down"

    # latched from the fault's sample (the next sample after the refused set) until the
    # enable cycle, although every later measurement is valid again
    latched = (t >= T_FAULT - 1e-9) & (t < T_ENABLE - 1e-9)
    assert np.all(r["mode"][latched] == 7), f"modes {sorted(set(r['mode'][latched]))} while latched"
    assert np.all(r["fault"][latched] == 3), f"fault codes {sorted(set(r['fault'][latched]))}"
    # safe outputs: zero modulation, DC-link current driven down
    for name in ("m_a", "m_b", "m_c"):
        assert np.all(r[name][latched] == 0.0), f"{name} not zero in fault"
    assert np.all(r["duty_dc"][latched] < duty0), "duty not reduced in fault"
    i_dc = r["i_dc"][latched]
    assert np.all(np.diff(i_dc) <= 1e-9), "i_dc must not rise in fault"
    # ramped down at i_dc_ramp_down (100 A/s default): below i_dc_off (0.05 A) after
    # i_dc0/100 s plus a margin of 50 ms
    t_low = T_FAULT + i_dc0 / 100.0 + 0.05
    low = latched & (t >= t_low)
    assert low.any() and np.all(r["i_dc"][low] < 0.05), (
        f"i_dc {r['i_dc'][low].max() if low.any() else None} A after {t_low:.3f} s")
    k_low = int(np.argmax(latched & (r["i_dc"] < 0.05)))
    print(f"fault: i_dc {i_dc0:.3f} A at {T_FAULT} s, below 0.05 A from {t[k_low]:.4f} s; "
          f"modes after enable false: {describe_segments(mode_segments({'mode': r['mode'][k_off:k_on], 'time': t[k_off:k_on]}))}")

    # enable false then true: fresh start, times counted from the rising edge
    after = t >= T_ENABLE - 1e-9
    seg = mode_segments({"mode": r["mode"][after], "time": t[after]})
    print(f"after enable true at {T_ENABLE} s: {describe_segments(seg)}")
    assert np.all(r["fault"][after] == 0), "fault not cleared by the enable cycle"
    assert [m for m, _ in seg] == [1, 2], describe_segments(seg)
    assert abs(seg[0][1] - T_ENABLE) <= SWITCH_TOL
    # I-f after t_align, later by the park checks' wait: the rotor is still coasting
    # from the fault when the fresh start aligns (achieved 0.0252 s, the first step's)
    held = seg[1][1] - (T_ENABLE + T_ALIGN)
    assert -SWITCH_TOL <= held <= 0.035, f"I-f {held:.4f} s after t_align"
    assert r["i_dc"][-1] > 3.0, "the fresh start must drive current again"
