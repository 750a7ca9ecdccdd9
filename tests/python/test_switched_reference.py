"""Switched CSI and six-pulse rectifier ripple (issue 10): self-tests of the reference plant
and the agreement of the plant FMU with it.

* Space-vector modulation: the active vectors, sectors and dwell fractions; the average
  of the switching vector over one period is the reference ``m_αβ``.
* Rectifier ripple: peak, mean 3√2/π·V_grid ≈ 1.35 V_grid, ripple at 6 f_grid, kinks.
* The switched plant behaves on average like the averaged plant; periods are latched at
  ``n·T_sw`` independently of the communication grid; ``v_dc`` is the ``v_inv`` of the
  segment starting at the output instant.
* The fast exponential integrator (ETDRK4, exact network) against ``solve_ivp`` DOP853
  per segment, over 20 ms stretches with breakaway, DC-link clamp and release.
* The plant FMU with ``inverter_model = 1``, ``rectifier_model = 1`` against the reference
  for the open-loop profile of ``test_plant_fmu.py`` at a communication step equal to
  ``T_sw = 1e-4`` for 2 s, within ``FMU_TOLERANCE`` of each signal's range.  ``v_dc`` (the ``v_inv``
  of the segment starting at the output instant) is 0 at nearly every instant, and
  discontinuous where the leading zero segment vanishes (|m| = 1 near θ_s = 30°): there
  a zero segment of ~1e-13 s decides it, and the reading that skips segments shorter
  than 1e-6 T_sw is accepted too.
"""

import math

import numpy as np
import pytest

from reference_plant import (
    DEFAULT_PARAMS,
    INPUT_NAMES,
    OUTPUT_NAMES,
    SWITCH_VECTORS,
    SWITCHING_DEFAULTS,
    ZERO,
    ReferencePlant,
    modulation_alpha_beta,
    rectifier_kinks,
    rectifier_voltage,
    svm_dwell,
    svm_sequence,
    wrap_angle,
)
from test_plant_fmu import (
    COMPARED,
    agreement_row,
    agreement_table,
    format_rows,
    open_loop_inputs,
    run_fmu,
    signal_error,
    variables_by_name,
)

P = DEFAULT_PARAMS
T_SW = 1e-4
SQRT3 = math.sqrt(3.0)
DEG = math.pi / 180.0
SWITCHED = dict(inverter_model=1, rectifier_model=1, T_sw=T_SW)


def m_vector(mag, phi, common_mode=0.0):
    return {
        "m_a": mag * math.cos(phi) + common_mode,
        "m_b": mag * math.cos(phi - 2 * math.pi / 3) + common_mode,
        "m_c": mag * math.cos(phi + 2 * math.pi / 3) + common_mode,
    }


def period_average(m_al, m_be):
    avg = np.zeros(2)
    for frac, key in svm_sequence(m_al, m_be):
        avg += frac * np.array(SWITCH_VECTORS[key])
    return avg


def rel_errors(a, b, names=OUTPUT_NAMES):
    """max |a − b| / range(b) per signal (absolute error where the range is 0)."""
    out = {}
    for n in names:
        d = signal_error(a, b, n)
        rg = float(np.ptp(b[n]))
        out[n] = float(d.max()) / rg if rg > 0 else float(d.max())
    return out


# ------------------------------------------------------------ space-vector modulation
def test_active_vectors_have_magnitude_2_over_sqrt3_at_k_times_60_minus_30_degrees():
    legs = [("a", "b"), ("a", "c"), ("b", "c"), ("b", "a"), ("c", "a"), ("c", "b")]
    for k, (up, low) in enumerate(legs):
        s_al, s_be = SWITCH_VECTORS[k]
        assert math.hypot(s_al, s_be) == pytest.approx(2 / SQRT3, rel=1e-15)
        assert math.atan2(s_be, s_al) == pytest.approx(wrap_angle((k * 60 - 30) * DEG), abs=1e-15)
        # phase currents of the vector: +1 in the upper leg, −1 in the lower one
        i = dict(zip("abc", (s_al, -0.5 * s_al + 0.5 * SQRT3 * s_be,
                             -0.5 * s_al - 0.5 * SQRT3 * s_be)))
        assert i[up] == pytest.approx(1.0, abs=1e-15)
        assert i[low] == pytest.approx(-1.0, abs=1e-15)
    assert SWITCH_VECTORS[ZERO] == (0.0, 0.0)


@pytest.mark.parametrize("mag", [0.05, 0.5, 0.8, 1.0])
@pytest.mark.parametrize("angle_deg", [-29.0, 0.0, 17.0, 44.0, 90.0, 151.0, 200.0, 269.9, 301.0, 329.0])
def test_dwell_fractions_average_to_the_reference_vector(mag, angle_deg):
    m_al, m_be = mag * math.cos(angle_deg * DEG), mag * math.sin(angle_deg * DEG)
    k, theta_s, d1, d2, d0 = svm_dwell(m_al, m_be)
    assert k == int(((angle_deg + 30.0) % 360.0) // 60.0)
    assert theta_s == pytest.approx((angle_deg + 30.0) % 360.0 % 60.0 * DEG, abs=1e-12)
    assert d1 == pytest.approx(mag * math.sin(60 * DEG - theta_s), abs=1e-15)
    assert d2 == pytest.approx(mag * math.sin(theta_s), abs=1e-15)
    assert min(d0, d1, d2) >= 0.0 and d0 + d1 + d2 == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(period_average(m_al, m_be), [m_al, m_be], atol=1e-15)
    seq = svm_sequence(m_al, m_be)
    assert [key for _, key in seq] == [ZERO, k, (k + 1) % 6, ZERO, (k + 1) % 6, k, ZERO]
    fr = [f for f, _ in seq]
    assert fr == pytest.approx([d0 / 4, d1 / 2, d2 / 2, d0 / 2, d2 / 2, d1 / 2, d0 / 4], abs=1e-16)
    assert sum(fr) == pytest.approx(1.0, abs=1e-15)


def test_sector_boundaries_are_half_open_and_zero_reference_is_the_zero_vector():
    eps = 1e-9
    for k in range(6):
        lo = (k * 60 - 30) * DEG
        # on the lower boundary (1e-13 above it, clear of the rounding of cos/sin):
        # sector k, θ_s = 0, only I_k used
        kk, th, d1, d2, _ = svm_dwell(0.7 * math.cos(lo + 1e-13), 0.7 * math.sin(lo + 1e-13))
        assert kk == k and th == pytest.approx(0.0, abs=1e-12)
        assert d1 == pytest.approx(0.7 * SQRT3 / 2, rel=1e-12)
        assert d2 == pytest.approx(0.0, abs=1e-11)
        # just below it: the previous sector at θ_s → 60°, only I_k (as its I_{k+1}) used
        kk, th, d1, d2, _ = svm_dwell(0.7 * math.cos(lo - eps), 0.7 * math.sin(lo - eps))
        assert kk == (k - 1) % 6 and th == pytest.approx(60 * DEG, abs=1e-8)
        assert d1 == pytest.approx(0.0, abs=1e-8)
        assert d2 == pytest.approx(0.7 * SQRT3 / 2, rel=1e-8)
    # the angle is taken in [−30°, 330°): 330° − ε is sector 5, 330° (= −30°) sector 0
    assert svm_dwell(math.cos(-30 * DEG - eps), math.sin(-30 * DEG - eps))[0] == 5
    assert svm_dwell(math.cos(-30 * DEG), math.sin(-30 * DEG))[0] == 0
    # m = 0: the zero vector for the whole period
    assert svm_dwell(0.0, 0.0)[2:] == (0.0, 0.0, 1.0)
    seq = svm_sequence(0.0, 0.0)
    assert sum(f for f, key in seq if key == ZERO) == 1.0
    assert all(f == 0.0 for f, key in seq if key != ZERO)
    # |m| = 1 at the middle of a sector (sector 1: [30°, 90°)): no zero vector left
    k, th, d1, d2, d0 = svm_dwell(math.cos(60 * DEG), math.sin(60 * DEG))
    assert k == 1 and d0 == pytest.approx(0.0, abs=1e-15)
    assert d1 == pytest.approx(0.5) and d2 == pytest.approx(0.5)


def test_limited_reference_is_modulated_on_the_unit_circle():
    m_al, m_be, limited = modulation_alpha_beta(**m_vector(1.15, 0.4, common_mode=0.1))
    assert limited
    np.testing.assert_allclose(period_average(m_al, m_be), [math.cos(0.4), math.sin(0.4)],
                               atol=1e-14)


# ----------------------------------------------------------------------- rectifier
def test_rectifier_voltage_peak_mean_minimum_ripple_frequency_and_kinks():
    V, f = P["V_grid"], P["f_grid"]
    assert rectifier_voltage(0.0, V, f) == pytest.approx(math.sqrt(2) * V, rel=1e-15)
    n = 60_000
    t = (np.arange(n) + 0.5) / n * (10 / f)  # 10 grid periods, midpoint rule
    v = rectifier_voltage(t, V, f)
    assert v.mean() == pytest.approx(3 * math.sqrt(2) / math.pi * V, rel=1e-6)
    assert v.mean() == pytest.approx(1.35 * V, rel=1e-3)
    v_min = math.sqrt(2) * V * math.cos(math.pi / 6)
    assert v.min() >= v_min * (1 - 1e-15) and v.min() == pytest.approx(v_min, rel=1e-3)
    assert v.max() <= math.sqrt(2) * V * (1 + 1e-15)
    spec = np.abs(np.fft.rfft(v - v.mean()))
    freq = np.fft.rfftfreq(n, d=t[1] - t[0])
    assert freq[np.argmax(spec)] == pytest.approx(6 * f, rel=1e-9)
    # the envelope of the six line-to-line voltages
    w = 2 * math.pi * f * t
    ll = [math.sqrt(2) * V * np.cos(w - j * math.pi / 3) for j in range(6)]
    np.testing.assert_allclose(v, np.max(ll, axis=0), rtol=1e-12)
    kinks = rectifier_kinks(0.0, 1 / f, f)
    np.testing.assert_allclose(kinks, [(2 * j - 1) / (12 * f) for j in range(1, 7)], rtol=1e-15)
    np.testing.assert_allclose(rectifier_voltage(np.array(kinks), V, f), v_min, rtol=1e-12)
    assert rectifier_kinks(1 / (12 * f), 3 / (12 * f), f) == []  # strictly inside only


def test_defaults_are_the_averaged_model_with_constant_rectifier():
    assert SWITCHING_DEFAULTS == {"inverter_model": 0, "T_sw": 1e-4, "rectifier_model": 0}
    u = dict(duty_dc=0.2, load_torque=0.5, **m_vector(0.8, 1.0))
    a = ReferencePlant().simulate(lambda t, o: u, 0.02, 1e-3)
    b = ReferencePlant(inverter_model=0, rectifier_model=0, T_sw=3e-4).simulate(
        lambda t, o: u, 0.02, 1e-3)
    for name in OUTPUT_NAMES:
        np.testing.assert_array_equal(a[name], b[name])
    with pytest.raises(ValueError):
        ReferencePlant(inverter_model=2)


def test_rectifier_ripple_dc_link_current_follows_the_ripple_in_averaged_mode():
    """m = 0: L_dc di/dt = duty v_rect(t) − R_dc i; compare with a fine quadrature of the
    exact solution i(t) = ∫ exp(−(t−τ)R/L) duty v_rect(τ)/L dτ."""
    duty = 0.01
    res = ReferencePlant(rectifier_model=1).simulate(lambda t, o: {"duty_dc": duty}, 0.02, 1e-3)
    L, R = P["L_dc"], P["R_dc"]
    tau = np.linspace(0.0, 0.02, 400_001)
    vr = rectifier_voltage(tau, P["V_grid"], P["f_grid"])
    for tk, ik in zip(res["time"][1:], res["i_dc"][1:]):
        sel = tau <= tk + 1e-15
        g = np.exp(-(tk - tau[sel]) * R / L) * duty * vr[sel] / L
        expected = np.trapezoid(g, tau[sel])
        assert ik == pytest.approx(expected, rel=1e-7)
    const = ReferencePlant().simulate(lambda t, o: {"duty_dc": duty}, 0.02, 1e-3)
    assert res["i_dc"][-1] == pytest.approx(const["i_dc"][-1] * (3 * math.sqrt(2) / math.pi)
                                            / 1.35, rel=2e-3)


# ------------------------------------------------------------- switched plant, physics
def test_inverter_output_current_is_the_switching_vector_times_i_dc_in_each_segment():
    """From rest with i_dc = 10 A: during the first (zero) segment nothing flows into the
    filter and i_dc decays through R_dc only; at the start of the first active segment
    C_o dv/dt = I_k i_dc (the motor current is still ≈ 0)."""
    plant = ReferencePlant(inverter_model=1, T_sw=T_SW, h_etd=1e-6)
    plant.y[0] = 10.0  # i_dc = 10 A, everything else at rest
    u = dict(duty_dc=0.0, **m_vector(0.9, 0.7))
    m_al, m_be, _ = modulation_alpha_beta(u["m_a"], u["m_b"], u["m_c"])
    k, _, d1, d2, d0 = svm_dwell(m_al, m_be)
    # first Z segment: nothing flows into the filter, i_dc decays by R_dc only
    plant.step(u, 0.25 * d0 * T_SW)
    assert abs(plant.y[1]) < 1e-12 and abs(plant.y[2]) < 1e-12
    assert plant.y[0] == pytest.approx(10.0 * math.exp(-0.25 * d0 * T_SW * P["R_dc"] / P["L_dc"]),
                                       rel=1e-12)
    # first active segment: dv/dt = I_k i_dc / C_o at its start
    h = 1e-9
    v0 = plant.y[1:3].copy()
    plant.step(u, h)
    dv = (plant.y[1:3] - v0) / h * P["C_o"] / plant.y[0]
    np.testing.assert_allclose(dv, SWITCH_VECTORS[k], rtol=1e-6)


def test_v_dc_output_is_v_inv_of_the_segment_starting_at_the_output_instant():
    # |m| = 0.8: every period starts with the zero vector, v_dc = 0 at communication points
    res = ReferencePlant(**SWITCHED).simulate(
        lambda t, o: dict(duty_dc=0.2, **m_vector(0.8, 1.0 + 50 * t)), 0.01, T_SW)
    assert np.all(res["v_dc"] == 0.0)
    assert np.ptp(res["v_a"]) > 1.0
    # over-modulated (limited to |m| = 1) in the middle of sector 1: d0 = 0 up to rounding,
    # the zero segments are shorter than the resolution of t, the period starts with I_1
    plant = ReferencePlant(**SWITCHED)
    u = dict(duty_dc=0.2, **m_vector(1.2, 60 * DEG))
    plant.step(u, 5 * T_SW)
    m_al, m_be, limited = modulation_alpha_beta(u["m_a"], u["m_b"], u["m_c"])
    k, _, _, _, d0 = svm_dwell(m_al, m_be)
    assert limited and k == 1 and d0 < 1e-15
    assert not plant.t + 0.25 * d0 * T_SW > plant.t
    s = SWITCH_VECTORS[1]
    y = plant.y
    v_dc = plant.outputs()["v_dc"]
    assert v_dc == pytest.approx(1.5 * (s[0] * y[1] + s[1] * y[2]), rel=1e-15)
    assert abs(v_dc) > 1.0


def test_periods_are_latched_on_the_switching_grid_whatever_the_communication_step():
    """Constant inputs: stepping by 1 ms, by T_sw or by 0.37 T_sw (periods spanning
    communication points) gives the same trajectory."""
    u = dict(duty_dc=0.2, load_torque=0.0, **m_vector(0.8, P["theta0"] + math.pi / 3))
    t_end = 4e-3
    ref = ReferencePlant(**SWITCHED)
    ref.simulate(lambda t, o: u, t_end, 1e-3)
    for h in (T_SW, 0.37 * T_SW):
        plant = ReferencePlant(**SWITCHED)
        n = int(round(t_end / h))
        plant.simulate(lambda t, o: u, n * h, h)
        if t_end - plant.t > 1e-15:
            plant.step(u, t_end - plant.t)
        assert plant.t == pytest.approx(t_end, abs=1e-15)
        np.testing.assert_allclose(plant.y, ref.y, rtol=1e-9, atol=1e-8)


@pytest.mark.parametrize("rectifier_model", [0, 1])
@pytest.mark.parametrize("cable_model", [0, 1])
def test_switched_plant_behaves_on_average_like_the_averaged_plant(cable_model, rectifier_model):
    """Open-loop profile for 0.4 s (breakaway, swing through standstill, drag-up): the
    switched CSI tracks the averaged plant (same rectifier model) closely.  The signals are
    sampled at the period starts, i.e. the centres of the symmetric zero-vector segments,
    where the switching ripple of the currents and voltages passes through its mean
    (regular sampling); measured ≤ 5.1e-4 of range (torque, i_q, π cable)."""
    t_end = 0.4
    sw = ReferencePlant(cable_model=cable_model, inverter_model=1, T_sw=T_SW,
                        rectifier_model=rectifier_model).simulate(
        lambda t, o: open_loop_inputs(t), t_end, T_SW)
    av = ReferencePlant(cable_model=cable_model, rectifier_model=rectifier_model).simulate(
        lambda t, o: open_loop_inputs(t), t_end, T_SW)
    names = [n for n in COMPARED if n != "v_dc"]
    err = rel_errors(sw, av, names)
    print({k: f"{v:.2e}" for k, v in err.items()})
    for name in names:
        assert err[name] < 1e-3, name
    assert np.all(sw["v_dc"] == 0.0)  # each period starts with the zero vector at |m| = 0.8
    assert np.ptp(sw["speed"]) > 50.0 and np.any(sw["speed"] < 0.0)


# ----------------------------------------------- fast integrator against DOP853
@pytest.mark.parametrize("cable_model", [0, 1])
@pytest.mark.parametrize("t_offset", [0.0, 1.74])
def test_fast_integrator_agrees_with_dop853_per_segment(cable_model, t_offset):
    """20 ms of the open-loop profile (t_offset 0: breakaway from rest), or 30 ms of it
    from 1.74 s (started from rest: the duty pulse clamps i_dc at 0, which is released
    10 ms later), switched CSI with rectifier ripple:
    ETDRK4 (default sub-steps) against solve_ivp DOP853 per segment at rtol 1e-11.
    Measured: ≤ 4e-12 of range for the series cable, ≤ 5.5e-9 for the π section."""
    def drive(t, out):
        return open_loop_inputs(t + t_offset)

    t_end = 0.02 if t_offset == 0.0 else 0.03
    fast = ReferencePlant(cable_model=cable_model, **SWITCHED)
    slow = ReferencePlant(cable_model=cable_model, integrator="dop853", rtol=1e-11, **SWITCHED)
    a = fast.simulate(drive, t_end, T_SW)
    b = slow.simulate(drive, t_end, T_SW)
    err = rel_errors(a, b)
    print({k: f"{v:.1e}" for k, v in err.items()}, fast.n_events, slow.n_events)
    assert fast.n_events == slow.n_events and fast.n_events >= 1
    if t_offset:
        assert np.any(b["i_dc"] == 0.0) and b["i_dc"][-1] > 0.5
    for name, e in err.items():
        assert e < 3e-8, (name, e)


# ------------------------------------------------ agreement with the plant FMU
#: agreement of each signal with the reference, of its range, per cable model. Measured
#: (22 Dec 2026): 6.8e-7 with the series cable (i_dc); 2.6e-4 with the π cable (torque,
#: i_q: classic RK4 at ω h ≈ 2.2 damps the cable's 12 kHz L_c–C_c mode, which the
#: reference resolves; docs/performance.md). The bounds are about 3× that.
FMU_TOLERANCE = {0: 2e-6, 1: 8e-4}
FMU_T_END = 2.0
SWITCH_PARAMS = ("inverter_model", "T_sw", "rectifier_model")


#: v_dc at an output instant whose leading switching segment is shorter than this is
#: ill-conditioned (see ``ReferencePlant.v_dc_ignoring_short_segments``): either reading
#: is accepted there.  1e-6 T_sw = 0.1 ns, far below anything the other outputs resolve.
SHORT_SEGMENT = 1e-6 * T_SW


def run_reference_switched(params, input_fn, t_end, h):
    """``ReferencePlant.simulate`` plus, per communication point, the alternative v_dc
    reading that skips a vanishing leading segment (``v_dc_alt``)."""
    plant = ReferencePlant(**params)
    n = int(round(t_end / h))
    rows = [plant.outputs()]
    alt = [plant.v_dc_ignoring_short_segments(SHORT_SEGMENT)]
    for k in range(n):
        plant.step(input_fn(k * h), h)
        plant.t = (k + 1) * h
        rows.append(plant.outputs())
        alt.append(plant.v_dc_ignoring_short_segments(SHORT_SEGMENT))
    res = {"time": np.arange(n + 1) * h}
    for name in OUTPUT_NAMES:
        res[name] = np.array([r[name] for r in rows])
    res["v_dc_alt"] = np.array(alt)
    return res


def switched_agreement_table(fmu, ref):
    """As ``test_plant_fmu.agreement_table``, except for v_dc: it is compared with the
    nearer of its two readings where the leading segment vanishes (``v_dc_alt``
    differs), and as nearly every period starts with the zero vector its range over the
    run is (nearly) 0: its scale is the range of both readings, or, if that is 0 too,
    the range of v_a (v_inv = 1.5 s·v with |s| = 2/√3)."""
    rows = agreement_table(fmu, ref)
    err, rng = signal_error(fmu, ref, "v_dc"), float(np.ptp(ref["v_dc"]))
    if "v_dc_alt" in ref:
        err = np.minimum(err, np.abs(fmu["v_dc"] - ref["v_dc_alt"]))
        rng = float(np.ptp(np.concatenate((ref["v_dc"], ref["v_dc_alt"]))))
    if rng == 0.0:
        rng = float(np.ptp(ref["v_a"]))
    rows["v_dc"] = agreement_row(fmu, ref, "v_dc", err, rng)
    return rows


def format_switched_table(cable_model, rows):
    return format_rows(f"cable_model={cable_model}, inverter_model=1, rectifier_model=1: FMU vs "
                       f"reference, {FMU_T_END:g} s at {T_SW * 1e6:g} us steps (= T_sw)", rows, 4)


@pytest.mark.parametrize("cable_model", [0, 1])
def test_switched_fmu_agrees_with_reference_plant_for_open_loop_inputs(plant_fmu, cable_model):
    path = plant_fmu.path
    var = variables_by_name(path)
    missing = [n for n in SWITCH_PARAMS if n not in var]
    if missing:
        pytest.fail(f"plant FMU {path} lacks the parameter(s) {missing} of issue 10 "
                    f"(switched CSI / rectifier ripple): rebuild it with them "
                    f"(or point CSIFOC_FMU_DIR at an FMU that has them)", pytrace=False)
    not_params = [n for n in SWITCH_PARAMS if var[n].causality != "parameter"]
    assert not not_params, f"{not_params} should be parameters"

    params = {"cable_model": cable_model, **SWITCHED}
    fmu = run_fmu(path, params, open_loop_inputs, FMU_T_END, T_SW)
    ref = run_reference_switched(params, open_loop_inputs, FMU_T_END, T_SW)
    n_short = int(np.count_nonzero(ref["v_dc_alt"] != ref["v_dc"]))

    # the profile does what it is meant to (checked on the reference)
    t = ref["time"]
    assert np.any(ref["speed"][t < 0.05] != 0.0), "rotor should break away at once"
    assert ref["speed"][-1] > 150.0
    assert ref["i_dc"].max() > 9.0 and np.any(ref["i_dc"][(t > 1.75) & (t < 1.77)] == 0.0)

    rows = switched_agreement_table(fmu, ref)
    print()
    print(format_switched_table(cable_model, rows))
    print(f"v_dc: {n_short} output instant(s) with a leading segment < {SHORT_SEGMENT:g} s "
          f"(either reading accepted)")
    for name in OUTPUT_NAMES:
        assert np.all(np.isfinite(fmu[name])), name
    tol = FMU_TOLERANCE[cable_model]
    bad = {n: r for n, r in rows.items() if not r["rel"] <= tol}
    assert not bad, (f"signals outside {tol:g} of range:\n"
                     + format_switched_table(cable_model, bad))
