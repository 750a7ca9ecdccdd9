"""Unit tests of ``metrics.py`` (docs/design.md §5 figures) on synthetic signals with known
answers, sampled like a closed-loop run: rows at t = k*h, h = 1e-4 s, 0 <= t < 5 s."""

import math

import numpy as np
import pytest

from metrics import angle_error_deg, convergence_time, format_table, startup_metrics, wrap

H = 1e-4
T = np.arange(50_000) * H  # no row at 5.0, as in the drivers


def quiet(**over):
    """A run that sits exactly at the reference: every figure 0."""
    sig = {
        "speed": np.full_like(T, 300.0),
        "i_d": np.zeros_like(T),
        "i_q": np.full_like(T, 1.8),
        "theta_ctrl": wrap(0.3 + 2 * math.pi * 30.0 * T),
        "theta_e": wrap(0.3 + 2 * math.pi * 30.0 * T),
    }
    sig.update(over)
    return sig


def figures(sig, **kw):
    return startup_metrics(T, sig["speed"], sig["i_d"], sig["i_q"], sig["theta_ctrl"],
                           sig["theta_e"], **kw)


def test_wrap_is_to_minus_pi_pi():
    assert wrap(math.pi) == pytest.approx(-math.pi)
    assert wrap(-math.pi) == pytest.approx(-math.pi)
    assert wrap(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    x = wrap(np.array([0.0, 2 * math.pi + 0.1, -2 * math.pi - 0.1, 7.0]))
    np.testing.assert_allclose(x, [0.0, 0.1, -0.1, 7.0 - 2 * math.pi], atol=1e-12)
    assert np.all((x >= -math.pi) & (x < math.pi))


def test_quiet_run_gives_zero_figures():
    f = figures(quiet())
    for name in ("dn_t12", "dn_t23", "dn_switch", "di_osc", "angle_err"):
        assert f[name] == pytest.approx(0.0, abs=1e-9), name
    assert f["t_conv"] == 0.0


def test_speed_windows_split_at_terminal_times():
    n = np.full_like(T, 300.0)
    n[T < 2.9] = 100.0                       # I-f ramp: outside every window
    n[(T >= 3.2) & (T < 3.21)] += 7.0        # T1→T2 bump: dn_t12 only
    n[(T >= 3.4999) & (T < 3.5)] -= 9.0      # last row before 3.5: still [3.0, 3.5)
    n[(T >= 3.5) & (T < 3.5001)] += 4.0      # first row of [3.5, 5.0]
    n[(T >= 4.2) & (T < 4.3)] -= 3.0
    n[-1] = 305.0                            # last row (4.9999) is in [3.5, 5.0]
    f = figures(quiet(speed=n))
    assert f["dn_t12"] == pytest.approx(9.0)
    assert f["dn_t23"] == pytest.approx(5.0)
    assert f["dn_switch"] == pytest.approx(9.0)
    # the switch window starts at t_terminal2: a deviation just before it is out
    n2 = np.full_like(T, 300.0)
    n2[(T >= 2.9990) & (T < 3.0)] = 250.0
    n2[(T >= 3.0) & (T < 3.0001)] = 311.0
    assert figures(quiet(speed=n2))["dn_switch"] == pytest.approx(11.0)


def test_speed_reference_and_timeline_are_parameters():
    n = np.full_like(T, 600.0)
    n[(T >= 2.0) & (T < 2.1)] = 620.0
    f = figures(quiet(speed=n), n_ref=600.0, t_terminal2=2.0, t_terminal3=2.5)
    assert f["dn_t12"] == pytest.approx(20.0)
    assert f["dn_t23"] == pytest.approx(0.0)


def test_current_oscillation_is_larger_peak_to_peak_of_iq_and_id_over_last_half_second():
    i_q = 1.8 + 0.03 * np.sin(2 * math.pi * 60 * T)          # 0.06 A p-p
    i_d = -0.5 + 0.04 * np.sin(2 * math.pi * 13 * T)          # 0.08 A p-p
    i_q[T < 4.5] += 5.0 * np.sin(T[T < 4.5])                   # large, but outside the window
    f = figures(quiet(i_q=i_q, i_d=i_d))
    assert f["di_osc"] == pytest.approx(0.08, rel=1e-3)
    f = figures(quiet(i_q=i_q, i_d=np.full_like(T, -0.5)))
    assert f["di_osc"] == pytest.approx(0.06, rel=1e-3)


def test_angle_error_uses_wrapped_difference_in_degrees():
    th_e = wrap(0.3 + 2 * math.pi * 30.0 * T)
    off = np.where(T >= 4.5, math.radians(1.5), math.radians(40.0))
    th_c = wrap(th_e + off)
    f = figures(quiet(theta_e=th_e, theta_ctrl=th_c))
    assert f["angle_err"] == pytest.approx(1.5, rel=1e-9)
    # an error of −2π + 0.01 rad is 0.01 rad
    e = angle_error_deg(np.array([math.pi - 0.005]), np.array([-math.pi + 0.005]))
    assert e[0] == pytest.approx(math.degrees(0.01), rel=1e-6)
    # symmetric in sign
    f2 = figures(quiet(theta_e=th_e, theta_ctrl=wrap(th_e - off)))
    assert f2["angle_err"] == pytest.approx(1.5, rel=1e-9)


def test_convergence_time_is_from_terminal3_until_error_stays_below_2_degrees():
    th_e = wrap(0.3 + 2 * math.pi * 30.0 * T)
    # error decays from 60° at 3.5 s with τ = 0.1 s, wraps through ±180° before 3.5 s
    err = np.where(T < 3.5, math.radians(200.0), math.radians(60.0) * np.exp(-(T - 3.5) / 0.1))
    th_c = wrap(th_e + err)
    f = figures(quiet(theta_e=th_e, theta_ctrl=th_c))
    expected = 0.1 * math.log(30.0)          # 60° → 2°: 0.3401 s
    assert f["t_conv"] == pytest.approx(expected, abs=2 * H)
    # a late excursion above 2° restarts the clock: converged only after it
    err2 = err.copy()
    err2[(T >= 4.2) & (T < 4.25)] = math.radians(2.5)
    f2 = figures(quiet(theta_e=th_e, theta_ctrl=wrap(th_e + err2)))
    assert f2["t_conv"] == pytest.approx(0.75, abs=2 * H)
    # negative errors count by magnitude
    f3 = figures(quiet(theta_e=th_e, theta_ctrl=wrap(th_e - err)))
    assert f3["t_conv"] == pytest.approx(expected, abs=2 * H)


def test_convergence_time_none_when_not_below_at_the_end_and_zero_when_always_below():
    th_e = wrap(0.3 + 2 * math.pi * 30.0 * T)
    bad = wrap(th_e + math.radians(2.0))     # exactly 2°: not below
    assert figures(quiet(theta_e=th_e, theta_ctrl=bad))["t_conv"] is None
    tail = np.where(T >= 4.9, math.radians(3.0), 0.0)
    assert figures(quiet(theta_e=th_e, theta_ctrl=wrap(th_e + tail)))["t_conv"] is None
    assert convergence_time(T, np.full_like(T, 0.5), 3.5) == 0.0
    nan = np.full_like(T, 0.5)
    nan[-1] = np.nan
    assert convergence_time(T, nan, 3.5) is None


def test_convergence_time_exact_on_a_coarse_grid():
    t = np.arange(0.0, 5.0, 0.1)
    e = np.where(t < 3.95, 10.0, 1.0)        # last bad sample at 3.9, first good 4.0
    assert convergence_time(t, e, 3.5) == pytest.approx(0.5)


def test_format_table_lists_runs_and_the_paper():
    text = format_table({"method": {"dn_t12": 1.0, "dn_t23": 2.0, "dn_switch": 2.0,
                                    "di_osc": 0.01, "t_conv": None, "angle_err": 0.2}})
    assert "method" in text and "paper" in text and "never" in text
