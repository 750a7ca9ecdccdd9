"""Independent Python reference of the CSI-fed PMSM drive plant (FMU ``CsiPmsmPlant``).

Written from the equations of ``DESIGN.md`` sections 2 and 3 (and the physics decisions
fixed for the plant FMU), *not* from the Rust implementation.  It serves as the arbiter
in the FMU agreement tests (``test_plant_fmu.py``) and is itself checked against
physics alone in ``test_reference_plant.py``.

Model (averaged CSI, all three-phase quantities in amplitude-invariant αβ):

* Inputs, held constant over each communication step (zero-order hold):
  ``m_a, m_b, m_c`` (modulation), ``duty_dc`` (clamped to [-1, 1]), ``load_torque``.
  The common mode of ``m_abc`` is removed, Clarke gives ``m_αβ``; if ``|m_αβ| > 1`` it is
  scaled to 1.
* DC link: ``L_dc di_dc/dt = duty_dc v_rect - v_inv - R_dc i_dc``, ``v_rect = 1.35 V_grid``,
  ``v_inv = 1.5 (m_α v_α + m_β v_β)``; ``i_dc >= 0`` (diodes): at ``i_dc = 0`` with a
  negative derivative it stays at 0.
* CSI: ``i_w = m_αβ i_dc``; filter ``C_o dv/dt = i_w - i_s``.
* ``cable_model = 0``: ``(L_c + L_s) di_s/dt = v - (R_c + R_s) i_s - e``; motor current i_s.
* ``cable_model = 1`` (one π section): ``(C_o + C_c/2) dv/dt = i_w - i_s``;
  ``L_c di_s/dt = v - R_c i_s - v_m``; ``(C_c/2) dv_m/dt = i_s - i_m``;
  ``L_s di_m/dt = v_m - R_s i_m - e``; motor current i_m.
* Motor: ``e_αβ = ω_e ψ_f (-sin θ_e, cos θ_e)``, ``ω_e = P ω_m``, ``dθ_e/dt = ω_e``,
  ``T_e = 1.5 P ψ_f i_q`` with the Park transform of the motor current.
* Mechanics: ``J dω_m/dt = T_e - T_load - B ω_m``,
  ``T_load = k_pump ω_m|ω_m| + T_break sign(ω_m) + load_torque``.  Stiction: at ``ω_m = 0``
  the rotor stays put while ``|T_e - load_torque| <= T_break``; otherwise it breaks away
  with ``T_break`` opposing ``T_e - load_torque``.  Stick/slip is a regime: while slipping
  the friction sign is that of the motion (held, not re-evaluated from ω); when ``ω_m``
  reaches zero (``T_break > 0``, terminal event) the rotor is set exactly at rest and stick
  or slip is decided again; while stuck, a terminal event on ``|T_e - load| = T_break``
  releases it.

The discontinuities are handled exactly with terminal ``solve_ivp`` events (``i_dc``
reaching 0, the clamped DC link's derivative becoming positive, ``ω_m`` reaching 0, the
breakaway condition crossing while stuck); integration restarts in the new regime.

Integration: ``scipy.integrate.solve_ivp`` with DOP853 (explicit 8th order; the plant is
oscillatory rather than stiff) at ``rtol = 1e-9`` and per-state absolute tolerances scaled
to the state's magnitude.  ``h_max`` and ``f_grid`` are accepted for interface parity with
the FMU but do not enter the averaged model (the reference uses adaptive steps; the
rectifier is ideal, ``v_rect = 1.35 V_grid``).
"""

from __future__ import annotations

import math
from typing import Callable, Dict, Mapping

import numpy as np
from scipy.integrate import solve_ivp

SQRT3 = math.sqrt(3.0)
TWO_PI = 2.0 * math.pi

#: Parameter defaults of DESIGN.md §3 (names as in the FMU).
DEFAULT_PARAMS: Dict[str, float] = {
    "R_s": 2.16,
    "L_s": 4.56e-3,
    "R_c": 11.76,
    "L_c": 9.7e-3,
    "C_c": 111e-9,
    "pole_pairs": 6,
    "V_grid": 480.0,
    "f_grid": 60.0,
    "L_dc": 10e-3,
    "C_o": 50e-6,
    "psi_f": 0.7,
    "J": 0.08,
    "B": 0.005,
    "k_pump": 0.011,
    "T_break": 2.2,
    "R_dc": 0.1,
    "theta0": 0.3,
    "cable_model": 0,
    "h_max": 1e-4,
}

#: FMU input names and their start values.
INPUT_NAMES = ("m_a", "m_b", "m_c", "duty_dc", "load_torque")

#: FMU output names, in DESIGN.md §3 order.
OUTPUT_NAMES = (
    "i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc", "theta_e", "speed",
    "torque", "i_d", "i_q", "v_dc",
)


def wrap_angle(x):
    """Wrap an angle (scalar or array) to [-π, π)."""
    if np.isscalar(x):
        return (float(x) + math.pi) % TWO_PI - math.pi
    return (np.asarray(x, dtype=float) + math.pi) % TWO_PI - math.pi


def modulation_alpha_beta(m_a: float, m_b: float, m_c: float):
    """Common mode removed, amplitude-invariant Clarke, limited to |m_αβ| <= 1.

    Returns ``(m_alpha, m_beta, limited)``.
    """
    cm = (m_a + m_b + m_c) / 3.0
    a, b, c = m_a - cm, m_b - cm, m_c - cm
    m_al = (2.0 * a - b - c) / 3.0
    m_be = (b - c) / SQRT3
    mag = math.hypot(m_al, m_be)
    if mag > 1.0:
        return m_al / mag, m_be / mag, True
    return m_al, m_be, False


def inverse_clarke(x_al: float, x_be: float):
    """αβ → abc (zero sequence 0)."""
    return (x_al,
            -0.5 * x_al + 0.5 * SQRT3 * x_be,
            -0.5 * x_al - 0.5 * SQRT3 * x_be)


class ReferencePlant:
    """Reference model of the CSI-fed PMSM drive, stepped like a co-simulation slave.

    ``ReferencePlant(**params)`` takes the FMU parameter names of DESIGN.md §3 (unknown
    names raise ``TypeError``).  ``step(inputs, h)`` integrates over ``[t, t+h]`` with the
    inputs held (missing inputs keep their previous value; start values are 0);
    ``outputs()`` returns the FMU outputs at the current time.

    State layout (θ_e is kept unwrapped internally):

    * cable_model 0: ``[i_dc, v_α, v_β, i_sα, i_sβ, θ_e, ω_m]``
    * cable_model 1: ``[i_dc, v_α, v_β, i_sα, i_sβ, v_mα, v_mβ, i_mα, i_mβ, θ_e, ω_m]``
    """

    RTOL = 1e-9

    def __init__(self, rtol: float = RTOL, **params):
        unknown = set(params) - set(DEFAULT_PARAMS)
        if unknown:
            raise TypeError(f"unknown plant parameter(s): {sorted(unknown)}")
        p = dict(DEFAULT_PARAMS)
        p.update(params)
        self.params = p
        self.cable_model = int(p["cable_model"])
        if self.cable_model not in (0, 1):
            raise ValueError("cable_model must be 0 or 1")
        self.rtol = rtol
        self.t = 0.0
        n = 7 if self.cable_model == 0 else 11
        self.n = n
        self.i_th = n - 2
        self.i_w = n - 1
        self.y = np.zeros(n)
        self.y[self.i_th] = float(p["theta0"])
        # scales for the absolute tolerances: currents ~10 A, voltages ~500 V
        if self.cable_model == 0:
            scale = [10.0, 500.0, 500.0, 10.0, 10.0, 1.0, 10.0]
        else:
            scale = [10.0, 500.0, 500.0, 10.0, 10.0, 500.0, 500.0, 10.0, 10.0, 1.0, 10.0]
        self.atol = np.array(scale) * rtol
        self.inputs = {name: 0.0 for name in INPUT_NAMES}
        self.m_al = 0.0
        self.m_be = 0.0
        self.m_limited = False
        # regimes
        self.idc_on = False      # DC link conducting (i_dc > 0 or rising)
        self.mech = 0            # 0 stuck, +1/-1 moving in that direction
        self._first_step = None  # last accepted internal step, reused as first_step
        self.n_segments = 0      # regime segments integrated (diagnostics)
        self.n_events = 0        # regime changes by events (diagnostics)

    # ------------------------------------------------------------------ helpers
    def _motor_current(self, y):
        if self.cable_model == 0:
            return y[3], y[4]
        return y[7], y[8]

    def _torque(self, y):
        p = self.params
        i_al, i_be = self._motor_current(y)
        th = y[self.i_th]
        i_q = -i_al * math.sin(th) + i_be * math.cos(th)
        return 1.5 * p["pole_pairs"] * p["psi_f"] * i_q

    def _dc_drive(self, y, duty):
        """duty·v_rect − v_inv: L_dc di_dc/dt at i_dc = 0."""
        v_rect = 1.35 * self.params["V_grid"]
        return duty * v_rect - 1.5 * (self.m_al * y[1] + self.m_be * y[2])

    def _decide_mech(self, y, load):
        """Regime of the rotor at ω_m == 0: 0 (stuck) or the breakaway direction."""
        net = self._torque(y) - load
        tb = self.params["T_break"]
        if abs(net) > tb:
            return 1 if net > 0 else -1
        return 0

    # ---------------------------------------------------------------- dynamics
    def _make_rhs(self, duty, load, idc_on, mech):
        p = self.params
        m_al, m_be = self.m_al, self.m_be
        v_rect = 1.35 * p["V_grid"]
        L_dc, R_dc = p["L_dc"], p["R_dc"]
        P = p["pole_pairs"]
        psi = p["psi_f"]
        Kt = 1.5 * P * psi
        J, Bv, kp = p["J"], p["B"], p["k_pump"]
        Tb = p["T_break"] if p["T_break"] > 0 else 0.0
        Tfric = Tb * mech
        Vd = duty * v_rect
        sin, cos = math.sin, math.cos

        def common(idc, va, vb, ima, imb, th, w):
            """DC link, back-EMF and mechanics, shared by both cable models.

            Returns (di_dc/dt, i_dc as used, e_alpha, e_beta, dtheta_e/dt, dw_m/dt);
            (ima, imb) is the motor current."""
            if idc_on:
                didc = (Vd - 1.5 * (m_al * va + m_be * vb) - R_dc * idc) / L_dc
            else:
                didc = 0.0
                idc = 0.0
            s, c = sin(th), cos(th)
            we = P * w
            ea = -we * psi * s
            eb = we * psi * c
            if mech:
                Te = Kt * (-ima * s + imb * c)
                dw = (Te - kp * w * abs(w) - Tfric - load - Bv * w) / J
            else:
                dw = 0.0
                we = 0.0
            return didc, idc, ea, eb, we, dw

        if self.cable_model == 0:
            C_o = p["C_o"]
            Lt = p["L_c"] + p["L_s"]
            Rt = p["R_c"] + p["R_s"]

            def rhs(t, y):
                idc, va, vb, isa, isb, th, w = y.tolist()
                didc, idc, ea, eb, we, dw = common(idc, va, vb, isa, isb, th, w)
                return np.array([
                    didc,
                    (m_al * idc - isa) / C_o,
                    (m_be * idc - isb) / C_o,
                    (va - Rt * isa - ea) / Lt,
                    (vb - Rt * isb - eb) / Lt,
                    we,
                    dw,
                ])
        else:
            C1 = p["C_o"] + 0.5 * p["C_c"]
            C2 = 0.5 * p["C_c"]
            L_c, R_c, L_s, R_s = p["L_c"], p["R_c"], p["L_s"], p["R_s"]

            def rhs(t, y):
                idc, va, vb, isa, isb, vma, vmb, ima, imb, th, w = y.tolist()
                didc, idc, ea, eb, we, dw = common(idc, va, vb, ima, imb, th, w)
                return np.array([
                    didc,
                    (m_al * idc - isa) / C1,
                    (m_be * idc - isb) / C1,
                    (va - R_c * isa - vma) / L_c,
                    (vb - R_c * isb - vmb) / L_c,
                    (isa - ima) / C2,
                    (isb - imb) / C2,
                    (vma - R_s * ima - ea) / L_s,
                    (vmb - R_s * imb - eb) / L_s,
                    we,
                    dw,
                ])
        return rhs

    def _make_events(self, duty, load, idc_on, mech):
        """Terminal events of the current regime, as (function, kind) pairs."""
        events = []
        kinds = []
        i_w = self.i_w
        if idc_on:
            def ev_idc_zero(t, y):
                return y[0]
            ev_idc_zero.terminal = True
            ev_idc_zero.direction = -1
            events.append(ev_idc_zero)
            kinds.append("idc_zero")
        else:
            # small positive threshold: a drive that is identically zero (e.g. duty 0,
            # m 0) must not count as a crossing (solve_ivp sees 0 → 0 as "up")
            eps_v = 1e-9 * (1.35 * self.params["V_grid"])

            def ev_idc_release(t, y):
                return self._dc_drive(y, duty) - eps_v
            ev_idc_release.terminal = True
            ev_idc_release.direction = 1
            events.append(ev_idc_release)
            kinds.append("idc_release")
        tb = self.params["T_break"]
        if tb > 0:
            if mech:
                def ev_stop(t, y):
                    return mech * y[i_w]
                ev_stop.terminal = True
                ev_stop.direction = -1
                events.append(ev_stop)
                kinds.append("stop")
            else:
                eps_t = 1e-12 * tb  # same reason: |T_e − load| ≡ T_break is no crossing

                def ev_break(t, y):
                    return abs(self._torque(y) - load) - tb - eps_t
                ev_break.terminal = True
                ev_break.direction = 1
                events.append(ev_break)
                kinds.append("breakaway")
        return events, kinds

    # ------------------------------------------------------------- public API
    def step(self, inputs: Mapping[str, float] | None = None, h: float = 1e-4):
        """Advance the plant over [t, t+h] with the given inputs held (ZOH)."""
        if inputs:
            for k, v in inputs.items():
                if k not in self.inputs:
                    raise KeyError(f"unknown plant input {k!r}")
                self.inputs[k] = float(v)
        if not h > 0:
            raise ValueError("step size must be positive")
        u = self.inputs
        self.m_al, self.m_be, self.m_limited = modulation_alpha_beta(u["m_a"], u["m_b"], u["m_c"])
        duty = min(1.0, max(-1.0, u["duty_dc"]))
        load = u["load_torque"]
        tb = self.params["T_break"]

        y = self.y.copy()
        t0 = self.t
        t_end = t0 + h

        # regime at the start of the step (inputs may just have changed)
        if y[0] <= 0.0:
            y[0] = 0.0
            self.idc_on = self._dc_drive(y, duty) > 0.0
        else:
            self.idc_on = True
        if tb <= 0:
            self.mech = 1  # no stiction: always free (sign(ω)·0 = 0)
        elif self.mech == 0:
            y[self.i_w] = 0.0
            self.mech = self._decide_mech(y, load)

        t = t0
        guard = 0
        while t < t_end:
            guard += 1
            if guard > 10000:
                raise RuntimeError(f"regime chattering at t={t}")
            rhs = self._make_rhs(duty, load, self.idc_on, self.mech)
            events, kinds = self._make_events(duty, load, self.idc_on, self.mech)
            first = self._first_step
            if first is not None:
                first = min(first, t_end - t)
            sol = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=self.rtol,
                            atol=self.atol, events=events, first_step=first)
            self.n_segments += 1
            if sol.status < 0:
                raise RuntimeError(f"integration failed at t={t}: {sol.message}")
            # warm start of the next call: the last untruncated step, or the whole span
            # if one step covered it (error control still applies to this first step)
            if sol.t.size >= 3:
                self._first_step = float(sol.t[-2] - sol.t[-3])
            elif sol.status == 0 and sol.t.size == 2:
                self._first_step = max(self._first_step or 0.0, float(t_end - t))
            if sol.status == 0:
                y = sol.y[:, -1].copy()
                t = t_end
                break
            # a terminal event: find which, switch regime, restart
            k = next(i for i, te in enumerate(sol.t_events) if te.size)
            t = float(sol.t_events[k][0])
            y = sol.y_events[k][0].copy()
            self.n_events += 1
            kind = kinds[k]
            if kind == "idc_zero":
                y[0] = 0.0
                self.idc_on = False
            elif kind == "idc_release":
                y[0] = 0.0
                self.idc_on = True
            elif kind == "stop":
                y[self.i_w] = 0.0
                self.mech = self._decide_mech(y, load)
            elif kind == "breakaway":
                y[self.i_w] = 0.0
                net = self._torque(y) - load
                self.mech = 1 if net > 0 else -1
            if t_end - t <= 1e-15 * max(1.0, abs(t_end)):
                t = t_end
        if not self.idc_on:
            y[0] = 0.0
        if self.mech == 0:
            y[self.i_w] = 0.0
        self.y = y
        self.t = t_end

    def outputs(self) -> Dict[str, float]:
        """FMU outputs at the current time (names of DESIGN.md §3)."""
        p = self.params
        y = self.y
        isa, isb = y[3], y[4]
        va, vb = y[1], y[2]
        ima, imb = self._motor_current(y)
        th = y[self.i_th]
        s, c = math.sin(th), math.cos(th)
        i_d = ima * c + imb * s
        i_q = -ima * s + imb * c
        i_a, i_b, i_c = inverse_clarke(isa, isb)
        v_a, v_b, v_c = inverse_clarke(va, vb)
        return {
            "i_a": i_a, "i_b": i_b, "i_c": i_c,
            "v_a": v_a, "v_b": v_b, "v_c": v_c,
            "i_dc": float(y[0]),
            "theta_e": float(wrap_angle(float(th))),
            "speed": float(y[self.i_w]) * 60.0 / TWO_PI,
            "torque": 1.5 * p["pole_pairs"] * p["psi_f"] * i_q,
            "i_d": i_d, "i_q": i_q,
            "v_dc": 1.5 * (self.m_al * va + self.m_be * vb),
        }

    # ------------------------------------------------------ energy bookkeeping
    def stored_energy(self) -> float:
        """Energy stored in inductors, capacitors and the rotor [J] (αβ ⇒ factor 1.5)."""
        p = self.params
        y = self.y
        e = 0.5 * p["L_dc"] * y[0] ** 2 + 0.5 * p["J"] * y[self.i_w] ** 2
        if self.cable_model == 0:
            e += 1.5 * 0.5 * p["C_o"] * (y[1] ** 2 + y[2] ** 2)
            e += 1.5 * 0.5 * (p["L_c"] + p["L_s"]) * (y[3] ** 2 + y[4] ** 2)
        else:
            e += 1.5 * 0.5 * (p["C_o"] + 0.5 * p["C_c"]) * (y[1] ** 2 + y[2] ** 2)
            e += 1.5 * 0.5 * p["L_c"] * (y[3] ** 2 + y[4] ** 2)
            e += 1.5 * 0.5 * 0.5 * p["C_c"] * (y[5] ** 2 + y[6] ** 2)
            e += 1.5 * 0.5 * p["L_s"] * (y[7] ** 2 + y[8] ** 2)
        return float(e)

    def power_balance(self) -> Dict[str, float]:
        """Instantaneous power terms [W] at the current state and held inputs.

        ``source`` = power from the H-bridge; ``loss`` = all dissipation (resistors,
        viscous, stiction friction, pump) plus the power into the external load torque.
        dE/dt = source − loss.
        """
        p = self.params
        y = self.y
        duty = min(1.0, max(-1.0, self.inputs["duty_dc"]))
        w = y[self.i_w]
        src = duty * 1.35 * p["V_grid"] * y[0]
        loss = p["R_dc"] * y[0] ** 2
        if self.cable_model == 0:
            loss += 1.5 * (p["R_c"] + p["R_s"]) * (y[3] ** 2 + y[4] ** 2)
        else:
            loss += 1.5 * p["R_c"] * (y[3] ** 2 + y[4] ** 2)
            loss += 1.5 * p["R_s"] * (y[7] ** 2 + y[8] ** 2)
        tb = max(p["T_break"], 0.0)
        loss += p["B"] * w * w + p["k_pump"] * abs(w) ** 3 + tb * abs(w)
        loss += self.inputs["load_torque"] * w
        return {"source": float(src), "loss": float(loss)}

    # --------------------------------------------------------------- helpers
    def simulate(self, input_fn: Callable[[float, Dict[str, float]], Mapping[str, float]],
                 t_end: float, h: float) -> Dict[str, np.ndarray]:
        """Run from the current time to ``t_end`` in communication steps of ``h``.

        ``input_fn(t, outputs)`` is called at each communication point with the outputs
        at ``t`` and returns the inputs to hold over ``[t, t+h]`` (so closed loops work).
        Returns ``{"time": ..., <output>: ...}`` arrays sampled at every communication
        point, including the start.
        """
        n = int(round((t_end - self.t) / h))
        t_start = self.t
        rows = []
        times = []
        out = self.outputs()
        rows.append(out)
        times.append(self.t)
        for k in range(n):
            u = input_fn(self.t, out)
            self.step(u, h)
            self.t = t_start + (k + 1) * h  # avoid drift from repeated addition
            out = self.outputs()
            rows.append(out)
            times.append(self.t)
        res = {"time": np.array(times)}
        for name in OUTPUT_NAMES:
            res[name] = np.array([r[name] for r in rows])
        return res


def simulate(input_fn, t_end: float, h: float, **params) -> Dict[str, np.ndarray]:
    """Convenience: ``ReferencePlant(**params).simulate(input_fn, t_end, h)``."""
    return ReferencePlant(**params).simulate(input_fn, t_end, h)
