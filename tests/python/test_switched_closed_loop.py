"""The startup on the switched plant in closed loop, verified against the reference plant.

* Scenario "paper" with the switched CSI and the 6-pulse rectifier (``inverter_model = 1``,
  ``rectifier_model = 1``): the controller FMU with the plant FMU in fmpy against the
  controller FMU with the independent Python reference plant in the same mode (same
  Gauss–Seidel rule): the mode switches on the same samples, the figures and the traces
  agree.
* The same with measurement noise of 0.5 % of the ADC full scales (0.25 A on every
  current, 5 V on every voltage) added by the harness to what the controller sees from
  the reference plant, and the controller with its defaults, as in
  ``scenarios/switched.toml`` (its calibration measures the noise and turns its
  measurement estimator on, the PLL and speed filter narrowing once sensorless): the
  method reaches the paper's figures, di_osc included,
  and the aimed dn_t23 and angle error (the FMU's own sensor model runs in the Rust
  tests and the master).

The drivers are in ``cosim.py``, the figures in ``metrics.py``.
"""

import numpy as np
import pytest

import cosim
from metrics import figures_of, format_table, wrap

H = cosim.H
SWITCHED = {"inverter_model": 1, "rectifier_model": 1}
#: the harness noise: 0.5 % of i_fs = 50 A and of v_fs = 1000 V
NOISE = {"currents": 0.25, "voltages": 5.0, "i_dc": 0.25, "seed": 7}
#: the controller for noisy sensors, as in scenarios/switched.toml: its defaults (the
#: calibration at the start of align measures the noise and chooses the estimator)
NOISY_SENSORS: dict = {}
#: trace agreement over the whole run, of each signal's range. Measured (22 Dec 2026, the
#: controller's defaults): within 8.8e-7 (i_q at 1.26 s); the bound is about 3× that. Until the plant FMU kept its step ends on the switching periods' boundaries as
#: its elapsed time drifted (docs/performance.md), from 2.15 s on each period latched the
#: modulation of the step before its own, and the traces parted by up to 7.5e-2 of range
#: (duty_dc during the P&O search); only [0, 2 s) was asserted then.
TRACE_TOL_OF_RANGE = 3e-6
COMPARED = ("speed", "i_d", "i_q", "i_dc", "theta_e", "theta_ctrl", "m_a", "duty_dc")


def mode_switches(res):
    """(mode, first sample index) of each mode segment."""
    m = np.asarray(res["mode"]).astype(int)
    idx = np.flatnonzero(np.diff(m)) + 1
    return [(int(m[0]), 0)] + [(int(m[i]), int(i)) for i in idx]


@pytest.fixture(scope="module")
def switched_runs(controller_fmu, plant_fmu):
    fmu = cosim.run_two_fmus_fmpy(controller_fmu.path, plant_fmu.path, plant_params=SWITCHED)
    ref = cosim.run_with_reference_plant(controller_fmu.path, plant_params=SWITCHED)
    print(f"\nswitched plant: fmpy 2 FMUs {fmu['wall_s']:.1f} s wall, reference plant {ref['wall_s']:.1f} s")
    return fmu, ref


def test_switched_plant_fmu_in_closed_loop_agrees_with_the_reference_plant(switched_runs):
    fmu, ref = switched_runs
    rows = {"reference plant, switched": figures_of(ref), "plant FMU, switched": figures_of(fmu)}
    print(format_table(rows, "scenario paper on the switched CSI + rectifier ripple"))
    assert mode_switches(fmu) == mode_switches(ref), f"{mode_switches(fmu)} vs {mode_switches(ref)}"
    assert mode_switches(fmu)[-1][0] == 6, "the startup must end in sensorless"
    bad = []
    for name in COMPARED:
        d = np.asarray(fmu[name], float) - np.asarray(ref[name], float)
        rng = 2 * np.pi if name.startswith("theta") else float(np.ptp(ref[name]))
        if name.startswith("theta"):
            d = wrap(d)
        k = int(np.argmax(np.abs(d)))
        print(f"  {name:>10}: max |diff| {abs(d[k]):.3e} at t = {fmu['time'][k]:.4f} s ({abs(d[k]) / rng:.2e} of range)")
        if abs(d[k]) > TRACE_TOL_OF_RANGE * rng:
            bad.append(f"{name}: {abs(d[k]):.3g} at {fmu['time'][k]:.4f} s > {TRACE_TOL_OF_RANGE:g} x range {rng:.4g}")
    assert not bad, "; ".join(bad)
    f, r = rows["plant FMU, switched"], rows["reference plant, switched"]
    for name, tol in (("dn_t23", 0.1), ("dn_switch", 0.1), ("di_osc", 0.01), ("angle_err", 0.01),
                      ("t_conv", 2 * H + 1e-9)):
        assert abs(f[name] - r[name]) <= tol, f"{name}: {f[name]:.4g} (FMU) vs {r[name]:.4g} (reference)"


def test_on_the_noisy_switched_reference_plant_the_method_reaches_the_paper(controller_fmu):
    res = cosim.run_with_reference_plant(controller_fmu.path, plant_params=SWITCHED, noise=NOISE,
                                         controller_params=NOISY_SENSORS)
    fig = figures_of(res)
    print(format_table({"reference plant, switched + noise": fig}, "scenario paper, 0.5 % sensor noise"))
    assert mode_switches(res)[-1][0] == 6, mode_switches(res)
    assert np.all(np.asarray(res["fault"]) == 0)
    # the paper: dn_t23 <= 11 rpm, di_osc <= 0.09 A, t_conv <= 0.7 s; and the aimed
    # dn_t23 <= 2 rpm and angle_err <= 0.5 deg (docs/demanding-plant.md)
    assert fig["dn_t23"] <= 2.0, fig
    assert fig["di_osc"] <= 0.09, fig
    assert fig["t_conv"] is not None and fig["t_conv"] <= 0.7, fig
    assert fig["angle_err"] <= 0.5, fig
