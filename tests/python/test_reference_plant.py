"""Self-checks of the Python reference plant from physics alone (no FMU involved).

Each test pins one property that follows from the equations of docs/design.md §3:
analytic steady states, the stiction law, the diode clamp of the DC link, the energy
balance, and synchronous drag-up of the rotor by a rotating modulation vector.
"""

import math

import numpy as np
import pytest

from reference_plant import (
    DEFAULT_PARAMS,
    OUTPUT_NAMES,
    ReferencePlant,
    modulation_alpha_beta,
    wrap_angle,
)

P = DEFAULT_PARAMS
V_RECT = 1.35 * P["V_grid"]
KT = 1.5 * P["pole_pairs"] * P["psi_f"]  # N·m per A of i_q
R_LOOP = P["R_c"] + P["R_s"]


def m_vector(mag, phi, common_mode=0.0):
    """Phase modulation for a vector of magnitude ``mag`` at electrical angle ``phi``."""
    return {
        "m_a": mag * math.cos(phi) + common_mode,
        "m_b": mag * math.cos(phi - 2 * math.pi / 3) + common_mode,
        "m_c": mag * math.cos(phi + 2 * math.pi / 3) + common_mode,
    }


def constant(**inputs):
    return lambda t, out: inputs


# --------------------------------------------------------------------- steady state
@pytest.mark.parametrize("cable_model", [0, 1])
def test_locked_rotor_dc_steady_state_matches_analytic_solution(cable_model):
    """A fixed vector with |T_e| < T_break: rotor stays put, DC currents per Ohm's law.

    At DC with e = 0: i_s = m i_dc, v = (R_c + R_s) i_s, v_inv = 1.5|m|²(R_c+R_s) i_dc,
    i_dc = duty v_rect / (R_dc + 1.5|m|²(R_c+R_s)).  The vector is placed δ ahead of the
    d axis so that i_q gives T_e = 1.5 N·m < T_break.
    """
    mag, duty = 0.8, 0.1
    i_dc = duty * V_RECT / (P["R_dc"] + 1.5 * mag**2 * R_LOOP)
    i_s = mag * i_dc
    delta = math.asin(1.5 / KT / i_s)
    phi = P["theta0"] + delta
    plant = ReferencePlant(cable_model=cable_model)
    res = plant.simulate(constant(duty_dc=duty, load_torque=0.0, **m_vector(mag, phi)), 0.5, 1e-3)
    out = plant.outputs()

    assert np.all(res["speed"] == 0.0), "rotor must not move while |T_e| <= T_break"
    assert np.all(res["theta_e"] == pytest.approx(P["theta0"], abs=1e-15))
    assert out["i_dc"] == pytest.approx(i_dc, rel=1e-6)
    assert out["i_d"] == pytest.approx(i_s * math.cos(delta), rel=1e-6)
    assert out["i_q"] == pytest.approx(i_s * math.sin(delta), rel=1e-6)
    assert out["torque"] == pytest.approx(1.5, rel=1e-6)
    assert out["i_a"] == pytest.approx(i_s * math.cos(phi), abs=1e-6)
    assert out["i_b"] == pytest.approx(i_s * math.cos(phi - 2 * math.pi / 3), abs=1e-6)
    assert out["i_c"] == pytest.approx(i_s * math.cos(phi + 2 * math.pi / 3), abs=1e-6)
    assert out["v_a"] == pytest.approx(R_LOOP * i_s * math.cos(phi), abs=1e-4)
    assert out["v_b"] == pytest.approx(R_LOOP * i_s * math.cos(phi - 2 * math.pi / 3), abs=1e-4)
    assert out["v_dc"] == pytest.approx(1.5 * mag**2 * R_LOOP * i_dc, rel=1e-6)


def test_dc_link_with_zero_modulation_is_a_plain_rl_circuit():
    """m = 0 ⇒ v_inv = 0 and i_dc(t) = duty v_rect/R_dc (1 − exp(−t R_dc/L_dc))."""
    duty = 0.01
    plant = ReferencePlant()
    res = plant.simulate(constant(duty_dc=duty, m_a=0.0, m_b=0.0, m_c=0.0), 0.05, 1e-3)
    expected = duty * V_RECT / P["R_dc"] * (1 - np.exp(-res["time"] * P["R_dc"] / P["L_dc"]))
    np.testing.assert_allclose(res["i_dc"], expected, rtol=1e-7, atol=1e-9)
    assert np.all(res["v_dc"] == 0.0)
    assert np.all(res["i_a"] == 0.0)


# -------------------------------------------------------------------------- stiction
def test_rotor_holds_while_load_torque_is_within_breakaway_torque():
    plant = ReferencePlant()
    res = plant.simulate(constant(load_torque=0.999 * P["T_break"]), 0.3, 1e-3)
    assert np.all(res["speed"] == 0.0)
    assert np.all(res["theta_e"] == pytest.approx(P["theta0"], abs=1e-15))


def test_rotor_breaks_away_beyond_breakaway_torque_with_friction_opposing():
    """load 2.3 N·m > T_break, no current: for ω < 0,
    J dω/dt = k ω² − B ω − (load − T_break), a Riccati equation with closed-form solution
    ω(t) = (r1 − Q r2)/(1 − Q), Q = (r1/r2) exp((r1 − r2) k t/J), r1,2 its roots.

    ψ_f is made negligible: with the default 0.7 Wb the ramping back-EMF charges C_o
    through the cable and the resulting q current brakes by ≈ 1.6 e-3 N·m, which would
    spoil the closed form (the default case is checked for direction below)."""
    load = 2.3
    res0 = ReferencePlant().simulate(constant(load_torque=load), 0.1, 1e-3)
    assert np.all(res0["speed"][1:] < 0.0)
    plant = ReferencePlant(psi_f=1e-12)
    res = plant.simulate(constant(load_torque=load), 0.5, 1e-3)
    w = res["speed"] * 2 * math.pi / 60
    assert np.all(w[1:] < 0.0)
    k, B, J, c = P["k_pump"], P["B"], P["J"], load - P["T_break"]
    disc = math.sqrt(B * B + 4 * k * c)
    r1, r2 = (B + disc) / (2 * k), (B - disc) / (2 * k)
    q = (r1 / r2) * np.exp((r1 - r2) * k * res["time"] / J)
    expected = (r1 - q * r2) / (1 - q)
    np.testing.assert_allclose(w, expected, rtol=1e-7, atol=1e-12)
    assert np.all(np.diff(res["theta_e"][1:]) < 0.0)


def test_load_torque_counts_against_motor_torque_in_breakaway_condition():
    """T_e = 3 N·m alone would break away; with load 1 N·m (|T_e − load| = 2) it holds."""
    mag, duty = 0.8, 0.1
    i_dc = duty * V_RECT / (P["R_dc"] + 1.5 * mag**2 * R_LOOP)
    i_s = mag * i_dc
    delta = math.asin(3.0 / KT / i_s)
    # the current rises with T_e overshooting slightly; load 1.2 keeps |T_e − load| < 2.2
    inputs = dict(duty_dc=duty, load_torque=1.2, **m_vector(mag, P["theta0"] + delta))
    plant = ReferencePlant()
    res = plant.simulate(constant(**inputs), 0.3, 1e-4)
    assert res["torque"][-1] == pytest.approx(3.0, rel=1e-5)
    assert np.all(res["speed"] == 0.0)
    # now remove the load: |T_e − load| = 3 > T_break, the rotor breaks away forward
    inputs["load_torque"] = 0.0
    res = plant.simulate(constant(**inputs), 0.31, 1e-4)
    assert res["speed"][-1] > 0.0


def test_breakaway_happens_when_motor_torque_crosses_breakaway_torque():
    """With the q current rising, the rotor moves only once T_e exceeds T_break."""
    mag, duty = 0.8, 0.1
    plant = ReferencePlant()
    res = plant.simulate(
        constant(duty_dc=duty, load_torque=0.0, **m_vector(mag, P["theta0"] + math.pi / 2)),
        0.02, 1e-5)
    moving = np.nonzero(res["speed"] != 0.0)[0]
    assert moving.size, "rotor should break away"
    k = moving[0]
    assert np.all(np.abs(res["torque"][:k]) <= P["T_break"] + 1e-9)
    assert res["torque"][k] >= P["T_break"] - 1e-9
    assert res["torque"][k - 1] <= P["T_break"]


def test_rotor_sticks_at_zero_speed_after_coasting_down():
    """Driven backwards by a load, then released: it stops at 0 and does not reverse."""
    plant = ReferencePlant()
    res1 = plant.simulate(constant(load_torque=3.0), 0.3, 1e-3)
    assert res1["speed"][-1] < -1.0
    res2 = plant.simulate(constant(load_torque=0.0), 0.8, 1e-3)
    assert np.all(res2["speed"] <= 0.0)
    assert np.all(res2["speed"][-100:] == 0.0)
    assert np.all(np.diff(res2["theta_e"][-100:]) == 0.0)


def test_without_stiction_any_net_torque_moves_the_rotor():
    plant = ReferencePlant(T_break=0.0)
    res = plant.simulate(constant(load_torque=0.05), 0.1, 1e-3)
    assert res["speed"][-1] < 0.0


# ---------------------------------------------------------------------- DC-link diodes
@pytest.mark.parametrize("cable_model", [0, 1])
def test_dc_link_current_never_goes_negative_and_clamps_at_zero(cable_model):
    """duty 0.3, then −1 (drives i_dc to zero, where the diodes hold it), then 0.1."""
    def drive(t, out):
        duty = 0.3 if t < 0.05 else (-1.0 if t < 0.1 else 0.1)
        return dict(duty_dc=duty, **m_vector(0.8, P["theta0"] + 2 * math.pi * 20 * t))

    plant = ReferencePlant(cable_model=cable_model)
    res = plant.simulate(drive, 0.15, 1e-4)
    t, i_dc = res["time"], res["i_dc"]
    assert np.all(i_dc >= 0.0)
    assert i_dc[np.searchsorted(t, 0.05)] > 5.0
    clamped = (t > 0.07) & (t <= 0.1)
    assert np.all(i_dc[clamped] == 0.0), "i_dc must sit at exactly 0 while the drive is negative"
    assert i_dc[-1] > 1.0


# ---------------------------------------------------------------------- energy balance
@pytest.mark.parametrize("cable_model", [0, 1])
def test_energy_balance_source_equals_losses_plus_stored_energy(cable_model):
    """∫(p_source − p_loss) dt = ΔE_stored over a run with breakaway, clamp and load step."""
    h = 1e-5

    def drive(t, out):
        duty = 0.25 if t < 0.15 else (-0.5 if t < 0.2 else 0.15)
        phi = P["theta0"] + math.pi / 3 + 2 * math.pi * 10 * t * t
        return dict(duty_dc=duty, load_torque=3.0 if t >= 0.1 else 0.0, **m_vector(0.8, phi))

    plant = ReferencePlant(cable_model=cable_model)
    e0 = plant.stored_energy()
    n = 25_000
    net = np.empty(n)
    src_total = 0.0
    t = 0.0
    for k in range(n):
        u = drive(t, None)
        plant.inputs.update(u)  # power at the start of the step with the held inputs
        pb0 = plant.power_balance()
        plant.step(u, h)
        pb1 = plant.power_balance()
        net[k] = 0.5 * ((pb0["source"] - pb0["loss"]) + (pb1["source"] - pb1["loss"])) * h
        src_total += 0.5 * (abs(pb0["source"]) + abs(pb1["source"])) * h
        t = (k + 1) * h
    assert np.any(plant.outputs()["speed"] != 0.0)
    de = plant.stored_energy() - e0
    assert src_total > 10.0
    assert net.sum() == pytest.approx(de, abs=1e-5 * src_total)


# ------------------------------------------------------------------- drag-up (I-f)
def test_open_loop_rotating_vector_drags_rotor_up_to_100_rpm():
    """|m| = 0.8, f ramps 0 → 10 Hz electrical over 1 s, duty 0.2 ⇒ 10/6 Hz = 100 rpm."""
    def drive(t, out):
        phase = 2 * math.pi * (5 * t * t if t < 1 else 5 + 10 * (t - 1))
        return dict(duty_dc=0.2, **m_vector(0.8, P["theta0"] + phase))

    res = ReferencePlant().simulate(drive, 2.0, 2e-4)
    t, n = res["time"], res["speed"]
    late = t >= 1.5
    assert n[late].mean() == pytest.approx(100.0, abs=0.5)
    assert np.max(np.abs(n[late] - 100.0)) < 3.0
    # synchronous: the rotor followed the ramp the whole way
    mid = (t > 0.3) & (t < 1.0)
    assert np.all(np.abs(n[mid] - 100.0 * t[mid]) < 15.0)
    assert np.all(np.isfinite(np.column_stack([res[k] for k in OUTPUT_NAMES])))


# ------------------------------------------------------------------ input handling
def test_common_mode_of_modulation_has_no_effect():
    base = dict(duty_dc=0.15, **m_vector(0.7, 1.0))
    shifted = dict(duty_dc=0.15, **m_vector(0.7, 1.0, common_mode=0.4))
    a = ReferencePlant().simulate(constant(**base), 0.02, 1e-3)
    b = ReferencePlant().simulate(constant(**shifted), 0.02, 1e-3)
    for name in OUTPUT_NAMES:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-12, atol=1e-12)


def test_overmodulation_is_scaled_to_unit_magnitude():
    m_al, m_be, limited = modulation_alpha_beta(**m_vector(1.5, 0.4))
    assert limited
    assert math.hypot(m_al, m_be) == pytest.approx(1.0, rel=1e-14)
    assert math.atan2(m_be, m_al) == pytest.approx(0.4, rel=1e-12)
    a = ReferencePlant().simulate(constant(duty_dc=0.15, **m_vector(1.5, 0.4)), 0.02, 1e-3)
    b = ReferencePlant().simulate(constant(duty_dc=0.15, **m_vector(1.0, 0.4)), 0.02, 1e-3)
    for name in OUTPUT_NAMES:
        np.testing.assert_allclose(a[name], b[name], rtol=1e-12, atol=1e-12)


def test_duty_is_clamped_to_plus_minus_one():
    a = ReferencePlant().simulate(constant(duty_dc=3.0, **m_vector(0.8, 0.3)), 0.005, 1e-3)
    b = ReferencePlant().simulate(constant(duty_dc=1.0, **m_vector(0.8, 0.3)), 0.005, 1e-3)
    np.testing.assert_allclose(a["i_dc"], b["i_dc"], rtol=1e-12, atol=0)


def test_outputs_are_consistent_transforms_of_the_state():
    def drive(t, out):
        return dict(duty_dc=0.2, load_torque=1.0, **m_vector(0.8, 1.2 + 2 * math.pi * 15 * t))

    res = ReferencePlant().simulate(drive, 0.3, 1e-3)
    np.testing.assert_allclose(res["i_a"] + res["i_b"] + res["i_c"], 0.0, atol=1e-9)
    np.testing.assert_allclose(res["v_a"] + res["v_b"] + res["v_c"], 0.0, atol=1e-7)
    assert np.all((res["theta_e"] >= -math.pi) & (res["theta_e"] < math.pi))
    i_al = res["i_a"]
    i_be = (res["i_b"] - res["i_c"]) / math.sqrt(3)
    th = res["theta_e"]
    np.testing.assert_allclose(res["i_d"], i_al * np.cos(th) + i_be * np.sin(th), atol=1e-9)
    np.testing.assert_allclose(res["i_q"], -i_al * np.sin(th) + i_be * np.cos(th), atol=1e-9)
    np.testing.assert_allclose(res["torque"], KT * res["i_q"], rtol=1e-12, atol=1e-12)
    assert np.any(res["speed"] != 0.0)


def test_wrap_angle_range_is_half_open():
    assert wrap_angle(math.pi) == -math.pi
    assert wrap_angle(-math.pi) == -math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    arr = wrap_angle(np.linspace(-20, 20, 1001))
    assert np.all((arr >= -math.pi) & (arr < math.pi))


def test_unknown_parameter_is_rejected():
    with pytest.raises(TypeError):
        ReferencePlant(Rs=1.0)


def test_cable_pi_section_motor_current_lags_series_current_at_high_frequency():
    """cable_model 1: the motor-end C_c/2 makes i_m differ from i_s transiently."""
    plant = ReferencePlant(cable_model=1)
    plant.step(dict(duty_dc=0.3, **m_vector(0.8, 0.3)), 2e-3)
    y = plant.y
    assert not np.allclose(y[3:5], y[7:9], rtol=0, atol=1e-9)
    assert np.allclose(y[3:5], y[7:9], rtol=0.05)


# ------------------------------------------------------- stick/slip regime (exact)
def test_spinning_rotor_without_drive_stops_at_the_analytic_time_and_stays_exactly_at_rest():
    """ω(0) = 5 rad/s, no drive, negligible ψ_f: J dω/dt = −(k ω² + B ω + T_break) stops at
    t = 2J/√D [atan((2kω₀ + B)/√D) − atan(B/√D)], D = 4 k T_break − B²; then ω is exactly 0
    and θ_e constant for the rest of the run (terminal event on ω = 0, regime stuck)."""
    plant = ReferencePlant(psi_f=1e-9)
    plant.y[plant.i_w] = 5.0
    plant.mech = 1
    k, B, J, tb = P["k_pump"], P["B"], P["J"], P["T_break"]
    d = math.sqrt(4 * k * tb - B * B)
    t_stop = 2 * J / d * (math.atan((2 * k * 5.0 + B) / d) - math.atan(B / d))
    res = plant.simulate(constant(), 0.5, 1e-4)
    t, n = res["time"], res["speed"]
    assert np.all(n >= 0.0)
    k_stop = int(np.argmax(n == 0.0))
    assert t[k_stop - 1] < t_stop <= t[k_stop] + 1e-12
    assert np.all(n[k_stop:] == 0.0)
    assert np.all(res["theta_e"][k_stop:] == res["theta_e"][k_stop])


@pytest.mark.parametrize("cable_model", [0, 1])
def test_breakaway_only_beyond_t_break_and_in_the_direction_of_the_net_torque(cable_model):
    """No current (T_e = 0): load_torque just below T_break holds the rotor exactly; just
    above it breaks away backward (the net torque T_e − load is negative)."""
    for factor, moves in ((1 - 1e-6, False), (1 + 1e-6, True)):
        plant = ReferencePlant(cable_model=cable_model)
        res = plant.simulate(constant(load_torque=factor * P["T_break"]), 0.2, 1e-3)
        if moves:
            assert np.all(res["speed"][1:] < 0.0)
            assert res["theta_e"][-1] < P["theta0"]
        else:
            assert np.all(res["speed"] == 0.0)
            assert np.all(res["theta_e"] == res["theta_e"][0])
            assert res["theta_e"][0] == pytest.approx(P["theta0"], abs=1e-15)
