"""Independent Python reference of the CSI-fed PMSM drive plant (FMU ``CsiPmsmPlant``).

Written from the equations of ``docs/design.md`` sections 2 and 3 (and the physics decisions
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

Switched CSI and rectifier ripple (issue 10; both off by default, giving the model above
exactly):

* ``inverter_model = 1``: space-vector modulation of the limited ``m_αβ`` with switching
  period ``T_sw``.  Active vectors ``I_k`` (upper switch of leg x, lower of leg y) have
  magnitude 2/√3 at ``k·60° − 30°``; sector ``k`` holds the angle of ``m_αβ`` in
  ``[k·60° − 30°, k·60° + 30°)``; dwell fractions ``d1 = |m| sin(60° − θ_s)`` (I_k),
  ``d2 = |m| sin θ_s`` (I_{k+1}), ``d0 = 1 − d1 − d2`` (zero vector).  Periods start at
  ``n·T_sw`` and are latched from the inputs held there; each is the symmetric sequence
  Z(d0/4) I_k(d1/2) I_{k+1}(d2/2) Z(d0/2) I_{k+1}(d2/2) I_k(d1/2) Z(d0/4).  Within a segment
  the averaged equations hold with ``m_αβ`` replaced by the switching vector ``s``
  (``i_w = s i_dc``, ``v_inv = 1.5 s·v``); the segment boundaries are exact breakpoints.
  Output ``v_dc`` = ``v_inv`` of the segment that starts at the output instant.
* ``rectifier_model = 1``: ``v_rect(t) = √2 V_grid cos(mod(2π f_grid t + π/6, π/3) − π/6)``
  (six-pulse diode envelope, mean 3√2/π V_grid ≈ 1.35 V_grid); its kinks at
  ``t = (2j − 1)/(12 f_grid)`` are integration breakpoints too.

Switched mode is integrated by default with an exponential integrator (``integrator =
"etd"``): the electrical network of each segment is linear with constant coefficients,
``x' = A_s x + N(t, x, θ_e, ω_m)``, where ``N`` holds only the slow terms (back-EMF,
``duty·v_rect(t)``, mechanics).  ``A_s`` (one per switching vector and DC-link regime) is
diagonalised once; each segment is integrated by Cox–Matthews ETDRK4 (the linear part
exact, including the 12 kHz cable resonance of the π section) in sub-steps of at most
``h_etd`` (default 10 µs) that divide it exactly; events (diodes, stiction) are located by
re-stepping from the start of the sub-step (Brent), the regime switched as above.
``integrator = "dop853"`` integrates every segment with ``solve_ivp`` instead (about
twice as slow; used to validate the exponential integrator).  Measured on the open-loop
profile of ``test_plant_fmu.py`` (switched, ripple rectifier): ETDRK4 against DOP853 at
rtol 1e-11 over 20–30 ms ≤ 4e-12 of range (series cable), ≤ 5.5e-9 (π section); over
the whole 2 s, h_etd = 10 µs against 5 µs ≤ 7.4e-9 of range (π section).
"""

from __future__ import annotations

import math
from typing import Callable, Dict, Mapping

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

SQRT3 = math.sqrt(3.0)
TWO_PI = 2.0 * math.pi

#: Parameter defaults of docs/design.md §3 (names as in the FMU).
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

#: Parameters of the switched CSI and the rectifier ripple (issue 10).  Kept apart from
#: ``DEFAULT_PARAMS`` (the docs/design.md §3 table checked against the FMU's interface); the
#: constructor accepts both.  The defaults give the averaged model above exactly.
SWITCHING_DEFAULTS: Dict[str, float] = {
    "inverter_model": 0,   # 0 averaged CSI, 1 switched (space-vector modulation)
    "T_sw": 1e-4,          # switching period [s]
    "rectifier_model": 0,  # 0 constant 1.35 V_grid, 1 six-pulse ripple
}

#: FMU input names and their start values.
INPUT_NAMES = ("m_a", "m_b", "m_c", "duty_dc", "load_torque")

#: FMU output names, in docs/design.md §3 order.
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


# ------------------------------------------------------- space-vector modulation
#: key of the zero (bypass) vector in the segment sequences
ZERO = 6

#: Leg pairs (upper x, lower y) of the active vectors I_0..I_5.
ACTIVE_LEGS = (("a", "b"), ("a", "c"), ("b", "c"), ("b", "a"), ("c", "a"), ("c", "b"))


def _clarke(a: float, b: float, c: float):
    return (2.0 * a - b - c) / 3.0, (b - c) / SQRT3


def _active_vector_from_legs(k: int):
    up, low = ACTIVE_LEGS[k]
    ph = {"a": 0.0, "b": 0.0, "c": 0.0}
    ph[up] = 1.0
    ph[low] = -1.0
    return _clarke(ph["a"], ph["b"], ph["c"])


#: αβ of the switching vectors per unit i_dc: keys 0..5 the active vectors, ZERO the zero.
SWITCH_VECTORS = tuple(_active_vector_from_legs(k) for k in range(6)) + ((0.0, 0.0),)


def svm_dwell(m_al: float, m_be: float):
    """Sector and dwell fractions of the (limited) reference ``m_αβ``.

    Returns ``(k, theta_s, d1, d2, d0)``: sector k (0..5), angle θ_s ∈ [0, π/3) within it,
    fractions of I_k, I_{k+1 mod 6} and of the zero vector.  ``m = 0`` gives
    ``(0, 0, 0, 0, 1)``.
    """
    mag = math.hypot(m_al, m_be)
    if mag == 0.0:
        return 0, 0.0, 0.0, 0.0, 1.0
    sixth = math.pi / 3.0
    phi = (math.atan2(m_be, m_al) + math.pi / 6.0) % TWO_PI  # φ + 30° in [0, 2π)
    k = int(phi // sixth)
    if k > 5:  # float edge at 2π
        k = 5
    theta_s = phi - k * sixth
    if theta_s < 0.0:
        theta_s = 0.0
    d1 = mag * math.sin(sixth - theta_s)
    d2 = mag * math.sin(theta_s)
    d0 = 1.0 - d1 - d2
    if d0 < 0.0:
        d0 = 0.0
    return k, theta_s, d1, d2, d0


def svm_sequence(m_al: float, m_be: float):
    """The 7-segment symmetric sequence of one period: list of ``(fraction, key)``."""
    k, _, d1, d2, d0 = svm_dwell(m_al, m_be)
    k2 = (k + 1) % 6
    return [(0.25 * d0, ZERO), (0.5 * d1, k), (0.5 * d2, k2), (0.5 * d0, ZERO),
            (0.5 * d2, k2), (0.5 * d1, k), (0.25 * d0, ZERO)]


# --------------------------------------------------------------------- rectifier
def rectifier_voltage(t, V_grid: float, f_grid: float, t_start: float = 0.0):
    """Six-pulse diode-rectifier output (envelope of the line-to-line voltages)."""
    arg = TWO_PI * f_grid * (np.asarray(t, dtype=float) - t_start) + math.pi / 6.0
    v = math.sqrt(2.0) * V_grid * np.cos(np.mod(arg, math.pi / 3.0) - math.pi / 6.0)
    return float(v) if np.ndim(v) == 0 else v


def rectifier_kinks(t_a: float, t_b: float, f_grid: float, t_start: float = 0.0):
    """Kinks of the rectifier voltage strictly inside (t_a, t_b): t = (2j − 1)/(12 f)."""
    if f_grid <= 0.0:
        return []
    q = 12.0 * f_grid
    u = (t_a - t_start) * q
    j = math.floor(u) + 1
    if j % 2 == 0:
        j += 1
    out = []
    while True:
        tk = t_start + j / q
        if tk >= t_b:
            break
        if tk > t_a:
            out.append(tk)
        j += 2
    return out


def _rectifier_branch(t_mid: float, f_grid: float, t_start: float = 0.0) -> int:
    """Index j of the rectifier branch (between kinks) containing t_mid."""
    return int(math.floor(((t_mid - t_start) * 12.0 * f_grid + 1.0) / 2.0))


# -------------------------------------------------------- exponential integrator
def _phi_functions(z: np.ndarray):
    """e^z, φ1, φ2, φ3 of a complex vector.

    Closed forms for |z| >= 0.2 (cancellation costs at most ~eps/|z|³ ≈ 1e-14), a
    10-term Taylor series of φ3 below (truncation < 0.2^10/13! ≈ 2e-17) and the stable
    upward recurrence φ2 = zφ3 + 1/2, φ1 = zφ2 + 1, e^z = zφ1 + 1 from it."""
    small = np.abs(z) < 0.2
    if small.all():
        p = _INV_FACT[12] * z + _INV_FACT[11]
        for j in range(10, 2, -1):  # φ3 = Σ z^i/(i+3)!
            p = p * z + _INV_FACT[j]
        p2 = p * z + 0.5
        p1 = p2 * z + 1.0
        return p1 * z + 1.0, p1, p2, p
    zb = np.where(small, 1.0, z)
    e = np.exp(zb)
    p1 = (e - 1.0) / zb
    p2 = (p1 - 1.0) / zb
    p3 = (p2 - 0.5) / zb
    if small.any():
        zs = z[small]
        p = _INV_FACT[12] * zs + _INV_FACT[11]
        for j in range(10, 2, -1):
            p = p * zs + _INV_FACT[j]
        q2 = p * zs + 0.5
        q1 = q2 * zs + 1.0
        p3[small] = p
        p2[small] = q2
        p1[small] = q1
        e[small] = q1 * zs + 1.0
    return e, p1, p2, p3


_INV_FACT = [1.0 / math.factorial(j) for j in range(25)]


class _EtdSystem:
    """Diagonalised linear network of one switching vector and DC-link regime."""

    def __init__(self, A: np.ndarray, i_m: int):
        lam, V = np.linalg.eig(A)
        Vinv = np.linalg.inv(V)
        err = np.abs((V * lam) @ Vinv - A).max()
        if not err <= 1e-9 * max(1.0, np.abs(A).max()):
            raise RuntimeError(f"ill-conditioned network eigendecomposition ({err:g})")
        self.lam = lam
        self.V = V
        self.Vinv = Vinv
        self.V_idc = V[0].copy()
        self.V_v = V[1:3].copy()
        self.V_m = V[i_m:i_m + 2].copy()
        # forcing columns: DC-link drive (row 0) and back-EMF (motor inductor rows)
        self.G = Vinv[:, [0, i_m, i_m + 1]].copy()
        self._cache: Dict[float, tuple] = {}

    def coefficients(self, h: float):
        c = self._cache.get(h)
        if c is None:
            if len(self._cache) > 64:
                self._cache.clear()
            z = self.lam * h
            n = z.size
            Ez, p1z, p2z, p3z = _phi_functions(np.concatenate((z, 0.5 * z)))
            E, p1, p2, p3 = Ez[:n], p1z[:n], p2z[:n], p3z[:n]
            E2, q1 = Ez[n:], p1z[n:]
            c = (E, E2, 0.5 * h * q1, h * (p1 - 3.0 * p2 + 4.0 * p3),
                 2.0 * h * (p2 - 2.0 * p3), h * (4.0 * p3 - p2))
            self._cache[h] = c
        return c


class ReferencePlant:
    """Reference model of the CSI-fed PMSM drive, stepped like a co-simulation slave.

    ``ReferencePlant(**params)`` takes the FMU parameter names of docs/design.md §3 and of
    ``SWITCHING_DEFAULTS`` (unknown names raise ``TypeError``).  ``step(inputs, h)``
    integrates over ``[t, t+h]`` with the inputs held (missing inputs keep their previous
    value; start values are 0); ``outputs()`` returns the FMU outputs at the current time.

    Non-FMU options: ``rtol`` (DOP853), ``integrator`` (``"etd"`` or ``"dop853"``, switched
    mode only) and ``h_etd`` (largest ETDRK4 sub-step in switched mode).

    State layout (θ_e is kept unwrapped internally):

    * cable_model 0: ``[i_dc, v_α, v_β, i_sα, i_sβ, θ_e, ω_m]``
    * cable_model 1: ``[i_dc, v_α, v_β, i_sα, i_sβ, v_mα, v_mβ, i_mα, i_mβ, θ_e, ω_m]``
    """

    RTOL = 1e-9
    H_ETD = 1e-5

    def __init__(self, rtol: float = RTOL, integrator: str = "etd", h_etd: float = H_ETD,
                 **params):
        unknown = set(params) - set(DEFAULT_PARAMS) - set(SWITCHING_DEFAULTS)
        if unknown:
            raise TypeError(f"unknown plant parameter(s): {sorted(unknown)}")
        p = dict(DEFAULT_PARAMS)
        p.update(SWITCHING_DEFAULTS)
        p.update(params)
        self.params = p
        self.cable_model = int(p["cable_model"])
        if self.cable_model not in (0, 1):
            raise ValueError("cable_model must be 0 or 1")
        self.inverter_model = int(p["inverter_model"])
        if self.inverter_model not in (0, 1):
            raise ValueError("inverter_model must be 0 or 1")
        self.rectifier_model = int(p["rectifier_model"])
        if self.rectifier_model not in (0, 1):
            raise ValueError("rectifier_model must be 0 or 1")
        if self.inverter_model == 1 and not float(p["T_sw"]) > 0.0:
            raise ValueError("T_sw must be positive")
        if integrator not in ("etd", "dop853"):
            raise ValueError("integrator must be 'etd' or 'dop853'")
        self.integrator = integrator
        self.h_etd = float(h_etd)
        self.rtol = rtol
        self.t = 0.0
        self.t_start = 0.0
        n = 7 if self.cable_model == 0 else 11
        self.n = n
        self.n_el = n - 2
        self.i_th = n - 2
        self.i_w = n - 1
        self.i_m = 3 if self.cable_model == 0 else 7  # motor current (α index)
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
        # vector in force in the DC-link/CSI equations: m_αβ (averaged) or s (switched)
        self._s_al = 0.0
        self._s_be = 0.0
        # rectifier branch in force (rectifier_model 1), None: constant 1.35 V_grid
        self._vr_branch = None
        # switched mode: latched period (index, absolute segment list)
        self._period_n = None
        self._period_segments = []
        self._etd_systems: Dict[tuple, _EtdSystem] = {}
        # regimes
        self.idc_on = False      # DC link conducting (i_dc > 0 or rising)
        self.mech = 0            # 0 stuck, +1/-1 moving in that direction
        self._first_step = None  # last accepted internal step, reused as first_step
        self.n_segments = 0      # regime/switching segments integrated (diagnostics)
        self.n_events = 0        # regime changes by events (diagnostics)
        self.n_etd_steps = 0     # ETDRK4 sub-steps (diagnostics)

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

    def v_rect(self, t: float) -> float:
        """Rectifier output voltage at time t."""
        p = self.params
        if self.rectifier_model == 0:
            return 1.35 * p["V_grid"]
        return rectifier_voltage(t, p["V_grid"], p["f_grid"], self.t_start)

    def _vrect_fn(self):
        """v_rect(t) on the rectifier branch in force (None: constant)."""
        j = self._vr_branch
        if j is None:
            return None
        p = self.params
        amp = math.sqrt(2.0) * p["V_grid"]
        wg = TWO_PI * p["f_grid"]
        ph = j * math.pi / 3.0
        t0 = self.t_start

        def vr(t):
            return amp * math.cos(wg * (t - t0) - ph)
        return vr

    def _set_rect_branch(self, t_a: float, t_b: float):
        if self.rectifier_model == 1:
            self._vr_branch = _rectifier_branch(0.5 * (t_a + t_b), self.params["f_grid"],
                                                self.t_start)
        else:
            self._vr_branch = None

    def _dc_drive(self, y, duty, t=None):
        """duty·v_rect − v_inv: L_dc di_dc/dt at i_dc = 0."""
        v_rect = self.v_rect(self.t if t is None else t)
        return duty * v_rect - 1.5 * (self._s_al * y[1] + self._s_be * y[2])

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
        m_al, m_be = self._s_al, self._s_be
        v_rect = 1.35 * p["V_grid"]
        L_dc, R_dc = p["L_dc"], p["R_dc"]
        P = p["pole_pairs"]
        psi = p["psi_f"]
        Kt = 1.5 * P * psi
        J, Bv, kp = p["J"], p["B"], p["k_pump"]
        Tb = p["T_break"] if p["T_break"] > 0 else 0.0
        Tfric = Tb * mech
        Vd = duty * v_rect
        vr = self._vrect_fn()
        sin, cos = math.sin, math.cos

        def common(t, idc, va, vb, ima, imb, th, w):
            """DC link, back-EMF and mechanics, shared by both cable models.

            Returns (di_dc/dt, i_dc as used, e_alpha, e_beta, dtheta_e/dt, dw_m/dt);
            (ima, imb) is the motor current."""
            if idc_on:
                vd = Vd if vr is None else duty * vr(t)
                didc = (vd - 1.5 * (m_al * va + m_be * vb) - R_dc * idc) / L_dc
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
                didc, idc, ea, eb, we, dw = common(t, idc, va, vb, isa, isb, th, w)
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
                didc, idc, ea, eb, we, dw = common(t, idc, va, vb, ima, imb, th, w)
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
            s_al, s_be = self._s_al, self._s_be
            vr = self._vrect_fn()
            if vr is None:
                def ev_idc_release(t, y):
                    return self._dc_drive(y, duty) - eps_v
            else:
                def ev_idc_release(t, y):
                    return duty * vr(t) - 1.5 * (s_al * y[1] + s_be * y[2]) - eps_v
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

    def _apply_event(self, kind, y, load):
        """Switch regime after a terminal event (y is modified in place)."""
        self.n_events += 1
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

    # ------------------------------------------------------- DOP853 integration
    def _integrate_dop853(self, t, t_end, y, duty, load):
        """Integrate [t, t_end] with the vector in force and the rectifier branch set,
        restarting at every regime event.  Returns the state at t_end."""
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
            self._apply_event(kinds[k], y, load)
            if t_end - t <= 1e-15 * max(1.0, abs(t_end)):
                t = t_end
        return y

    # ------------------------------------------------------- ETDRK4 integration
    def _network_matrix(self, s_al, s_be, idc_on):
        """A_s of x' = A_s x + N: the linear electrical network with vector s."""
        p = self.params
        n = self.n_el
        A = np.zeros((n, n))
        L_dc = p["L_dc"]
        if idc_on:
            A[0, 0] = -p["R_dc"] / L_dc
            A[0, 1] = -1.5 * s_al / L_dc
            A[0, 2] = -1.5 * s_be / L_dc
        if self.cable_model == 0:
            C = p["C_o"]
            L = p["L_c"] + p["L_s"]
            R = p["R_c"] + p["R_s"]
            if idc_on:
                A[1, 0] = s_al / C
                A[2, 0] = s_be / C
            A[1, 3] = A[2, 4] = -1.0 / C
            A[3, 1] = A[4, 2] = 1.0 / L
            A[3, 3] = A[4, 4] = -R / L
        else:
            C1 = p["C_o"] + 0.5 * p["C_c"]
            C2 = 0.5 * p["C_c"]
            L_c, R_c, L_s, R_s = p["L_c"], p["R_c"], p["L_s"], p["R_s"]
            if idc_on:
                A[1, 0] = s_al / C1
                A[2, 0] = s_be / C1
            A[1, 3] = A[2, 4] = -1.0 / C1
            A[3, 1] = A[4, 2] = 1.0 / L_c
            A[3, 3] = A[4, 4] = -R_c / L_c
            A[3, 5] = A[4, 6] = -1.0 / L_c
            A[5, 3] = A[6, 4] = 1.0 / C2
            A[5, 7] = A[6, 8] = -1.0 / C2
            A[7, 5] = A[8, 6] = 1.0 / L_s
            A[7, 7] = A[8, 8] = -R_s / L_s
        return A

    def _etd_system(self, key, idc_on):
        sysd = self._etd_systems.get((key, idc_on))
        if sysd is None:
            s_al, s_be = SWITCH_VECTORS[key]
            sysd = _EtdSystem(self._network_matrix(s_al, s_be, idc_on), self.i_m)
            self._etd_systems[(key, idc_on)] = sysd
        return sysd

    def _etd_forcing(self, duty, load, idc_on, mech):
        """N(t, w, θ, ω) → (N_w, dθ/dt, dω/dt) in the eigen-coordinates of a system."""
        p = self.params
        P = p["pole_pairs"]
        psi = p["psi_f"]
        Kt = 1.5 * P * psi
        J, Bv, kp = p["J"], p["B"], p["k_pump"]
        Tb = p["T_break"] if p["T_break"] > 0 else 0.0
        Tfric = Tb * mech
        L_dc = p["L_dc"]
        L_m = (p["L_c"] + p["L_s"]) if self.cable_model == 0 else p["L_s"]
        vr = self._vrect_fn()
        Vd = duty * 1.35 * p["V_grid"] / L_dc
        sin, cos = math.sin, math.cos

        def forcing(t, th, w, ima, imb):
            if idc_on:
                fdc = Vd if vr is None else duty * vr(t) / L_dc
            else:
                fdc = 0.0
            if mech:
                s, c = sin(th), cos(th)
                we = P * w
                k = we * psi / L_m
                Te = Kt * (-ima * s + imb * c)
                dw = (Te - kp * w * abs(w) - Tfric - load - Bv * w) / J
                return fdc, k * s, -k * c, we, dw
            return fdc, 0.0, 0.0, 0.0, 0.0
        return forcing

    def _etd_step(self, sysd, forcing, w, th, om, t, h):
        """One Cox–Matthews ETDRK4 step of length h from (w, θ, ω) at t."""
        E, E2, Q, f1, f2, f3 = sysd.coefficients(h)
        G = sysd.G
        Vm = sysd.V_m
        hh = 0.5 * h

        ima, imb = (Vm @ w).real.tolist()
        a0, a1, a2, dth_u, dw_u = forcing(t, th, om, ima, imb)
        Nu = G @ np.array([a0, a1, a2])
        Ew = E2 * w
        a = Ew + Q * Nu
        th_a, om_a = th + hh * dth_u, om + hh * dw_u

        ima, imb = (Vm @ a).real.tolist()
        b0, b1, b2, dth_a, dw_a = forcing(t + hh, th_a, om_a, ima, imb)
        Na = G @ np.array([b0, b1, b2])
        b = Ew + Q * Na
        th_b, om_b = th + hh * dth_a, om + hh * dw_a

        ima, imb = (Vm @ b).real.tolist()
        c0, c1, c2, dth_b, dw_b = forcing(t + hh, th_b, om_b, ima, imb)
        Nb = G @ np.array([c0, c1, c2])
        c = E2 * a + Q * (2.0 * Nb - Nu)
        th_c, om_c = th + h * dth_b, om + h * dw_b

        ima, imb = (Vm @ c).real.tolist()
        d0, d1, d2, dth_c, dw_c = forcing(t + h, th_c, om_c, ima, imb)
        Nc = G @ np.array([d0, d1, d2])
        w1 = E * w + f1 * Nu + f2 * (Na + Nb) + f3 * Nc
        th1 = th + h * (dth_u + 2.0 * (dth_a + dth_b) + dth_c) / 6.0
        om1 = om + h * (dw_u + 2.0 * (dw_a + dw_b) + dw_c) / 6.0
        return w1, th1, om1

    def _etd_event_functions(self, sysd, duty, load):
        """Event functions g(w, θ, ω, t) of the current regime: (g, direction, kind)."""
        evs = []
        tb = self.params["T_break"]
        if self.idc_on:
            V0 = sysd.V_idc
            evs.append((lambda w, th, om, t: float((V0 @ w).real), -1, "idc_zero"))
        else:
            eps_v = 1e-9 * (1.35 * self.params["V_grid"])
            Vv = sysd.V_v
            s_al, s_be = self._s_al, self._s_be

            def g_rel(w, th, om, t):
                va, vb = (Vv @ w).real.tolist()
                return duty * self._vrect_now(t) - 1.5 * (s_al * va + s_be * vb) - eps_v
            evs.append((g_rel, 1, "idc_release"))
        if tb > 0:
            mech = self.mech
            if mech:
                evs.append((lambda w, th, om, t: mech * om, -1, "stop"))
            else:
                eps_t = 1e-12 * tb
                Vm = sysd.V_m
                Kt = 1.5 * self.params["pole_pairs"] * self.params["psi_f"]

                def g_brk(w, th, om, t):
                    ima, imb = (Vm @ w).real.tolist()
                    te = Kt * (-ima * math.sin(th) + imb * math.cos(th))
                    return abs(te - load) - tb - eps_t
                evs.append((g_brk, 1, "breakaway"))
        return evs

    def _vrect_now(self, t):
        vr = self._vrect_fn()
        return 1.35 * self.params["V_grid"] if vr is None else vr(t)

    def _integrate_etd(self, t, t_end, y, duty, load, key):
        """Integrate [t, t_end] with switching vector ``key`` (ETDRK4, exact network)."""
        y = y.copy()
        guard = 0
        n_el = self.n_el
        while t < t_end:
            guard += 1
            if guard > 10000:
                raise RuntimeError(f"regime chattering at t={t}")
            self.n_segments += 1
            sysd = self._etd_system(key, self.idc_on)
            forcing = self._etd_forcing(duty, load, self.idc_on, self.mech)
            evs = self._etd_event_functions(sysd, duty, load)
            w = sysd.Vinv @ y[:n_el]
            th, om = float(y[self.i_th]), float(y[self.i_w])
            span = t_end - t
            nsub = max(1, int(math.ceil(span / self.h_etd * (1.0 - 1e-12))))
            h = span / nsub
            g0 = [g(w, th, om, t) for g, _, _ in evs]
            event = None
            for j in range(nsub):
                ta = t + j * h if j else t
                w1, th1, om1 = self._etd_step(sysd, forcing, w, th, om, ta, h)
                self.n_etd_steps += 1
                tb_ = t + (j + 1) * h if j + 1 < nsub else t_end
                g1 = [g(w1, th1, om1, tb_) for g, _, _ in evs]
                hit = None
                for i, (g, direction, kind) in enumerate(evs):
                    if direction > 0 and g0[i] < 0.0 <= g1[i]:
                        hit = i
                    elif direction < 0 and g0[i] > 0.0 >= g1[i]:
                        hit = i
                    if hit is not None:
                        break
                if hit is not None:
                    g = evs[hit][0]

                    def gh(hx, g=g, w=w, th=th, om=om, ta=ta):
                        wx, thx, omx = self._etd_step(sysd, forcing, w, th, om, ta, hx)
                        return g(wx, thx, omx, ta + hx)
                    hev = brentq(gh, 0.0, tb_ - ta, xtol=1e-18, rtol=1e-15, maxiter=200)
                    # earliest of possibly several events in this sub-step
                    for i2, (g2, d2, _) in enumerate(evs):
                        if i2 == hit:
                            continue
                        wx, thx, omx = self._etd_step(sysd, forcing, w, th, om, ta, hev)
                        v2 = g2(wx, thx, omx, ta + hev)
                        if (d2 > 0 and g0[i2] < 0.0 <= v2) or (d2 < 0 and g0[i2] > 0.0 >= v2):
                            hit = i2
                            g2h = g2

                            def gh2(hx, w=w, th=th, om=om, ta=ta):
                                wx, thx, omx = self._etd_step(sysd, forcing, w, th, om,
                                                              ta, hx)
                                return g2h(wx, thx, omx, ta + hx)
                            hev = brentq(gh2, 0.0, hev, xtol=1e-18, rtol=1e-15, maxiter=200)
                    wx, thx, omx = self._etd_step(sysd, forcing, w, th, om, ta, hev)
                    event = (ta + hev, wx, thx, omx, evs[hit][2])
                    break
                w, th, om = w1, th1, om1
                g0 = g1
            if event is None:
                y[:n_el] = (sysd.V @ w).real
                y[self.i_th] = th
                y[self.i_w] = om
                if not self.idc_on:
                    y[0] = 0.0
                t = t_end
                break
            t, wx, thx, omx, kind = event
            y[:n_el] = (sysd.V @ wx).real
            y[self.i_th] = thx
            y[self.i_w] = omx
            if not self.idc_on:
                y[0] = 0.0
            self._apply_event(kind, y, load)
            if t_end - t <= 1e-15 * max(1.0, abs(t_end)):
                t = t_end
        return y

    # ----------------------------------------------------------- switched CSI
    def _latch_period(self, n):
        """Latch the dwell times of period n from the inputs held now."""
        T = float(self.params["T_sw"])
        t_n = self.t_start + n * T
        t_next = self.t_start + (n + 1) * T
        segs = []
        acc = 0.0
        for frac, key in svm_sequence(self.m_al, self.m_be):
            a = t_n + acc * T
            acc += frac
            segs.append([a, None, key])
        for i in range(len(segs) - 1):
            segs[i][1] = segs[i + 1][0]
        segs[-1][1] = t_next
        self._period_n = n
        self._period_segments = [tuple(sg) for sg in segs if sg[1] > sg[0]]

    def _period_index(self, t):
        T = float(self.params["T_sw"])
        x = (t - self.t_start) / T
        r = round(x)
        if abs(x - r) <= 1e-9:
            return int(r)
        return int(math.floor(x))

    def _segments_from(self, t):
        """Segments ``(start, end, key)`` of the period containing t, from the one in
        force at t (the one starting at t) on.  A period starting at t is latched from
        the inputs held now (without disturbing the stepping state)."""
        n = self._period_index(t)
        if n != self._period_n:
            saved = (self._period_n, self._period_segments)
            self._latch_period(n)
            segs = self._period_segments
            self._period_n, self._period_segments = saved
        else:
            segs = self._period_segments
        for i, sg in enumerate(segs):
            if sg[0] <= t < sg[1]:
                return segs[i:]
        return segs[-1:]

    def _segment_at(self, t):
        """(start, end, key) of the switching segment in force at t (starting at t)."""
        return self._segments_from(t)[0]

    def _step_switched(self, t0, t_end, y, duty, load):
        tol = 1e-13 * max(1.0, abs(t_end))
        t = t0
        guard = 0
        while t < t_end - tol:
            guard += 1
            if guard > 10_000_000:
                raise RuntimeError("switched stepping does not progress")
            n = self._period_index(t)
            if n != self._period_n:
                self._latch_period(n)
            seg = None
            for sg in self._period_segments:
                if sg[1] > t + tol:
                    seg = sg
                    break
            if seg is None:  # at the very end of the period: next one
                self._latch_period(n + 1)
                continue
            a = max(t, seg[0])
            b = min(seg[1], t_end)
            if b - a <= tol:
                t = b if b > t else seg[1]
                continue
            key = seg[2]
            self._s_al, self._s_be = SWITCH_VECTORS[key]
            # the DC-link diodes see the new v_inv at once
            if not self.idc_on or y[0] <= 0.0:
                y[0] = 0.0
                self._set_rect_branch(a, b)
                self.idc_on = self._dc_drive(y, duty, a) > 0.0
            bounds = [a] + (rectifier_kinks(a, b, self.params["f_grid"], self.t_start)
                            if self.rectifier_model == 1 else []) + [b]
            for ta, tb_ in zip(bounds[:-1], bounds[1:]):
                self._set_rect_branch(ta, tb_)
                if self.integrator == "etd":
                    y = self._integrate_etd(ta, tb_, y, duty, load, key)
                else:
                    y = self._integrate_dop853(ta, tb_, y, duty, load)
            t = b
        return y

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

        if self.inverter_model == 0:
            self._s_al, self._s_be = self.m_al, self.m_be
        else:
            sg = self._segment_at(t0)
            self._s_al, self._s_be = SWITCH_VECTORS[sg[2]]
        self._set_rect_branch(t0, t0)

        # regime at the start of the step (inputs may just have changed)
        if y[0] <= 0.0:
            y[0] = 0.0
            self.idc_on = self._dc_drive(y, duty, t0) > 0.0
        else:
            self.idc_on = True
        if tb <= 0:
            self.mech = 1  # no stiction: always free (sign(ω)·0 = 0)
        elif self.mech == 0:
            y[self.i_w] = 0.0
            self.mech = self._decide_mech(y, load)

        if self.inverter_model == 1:
            y = self._step_switched(t0, t_end, y, duty, load)
        elif self.rectifier_model == 0:
            y = self._integrate_dop853(t0, t_end, y, duty, load)
        else:
            bounds = [t0] + rectifier_kinks(t0, t_end, self.params["f_grid"],
                                            self.t_start) + [t_end]
            for ta, tb_ in zip(bounds[:-1], bounds[1:]):
                self._set_rect_branch(ta, tb_)
                y = self._integrate_dop853(ta, tb_, y, duty, load)
        if not self.idc_on:
            y[0] = 0.0
        if self.mech == 0:
            y[self.i_w] = 0.0
        self.y = y
        self.t = t_end

    def _v_dc_now(self, y, min_duration: float = 0.0):
        """v_inv at the current time: averaged m_αβ, or the switching segment starting now
        (``min_duration > 0``: the first one from now lasting at least that long)."""
        if self.inverter_model == 0:
            return 1.5 * (self.m_al * y[1] + self.m_be * y[2])
        segs = self._segments_from(self.t)
        key = segs[0][2]
        for a, b, k in segs:
            if b - max(a, self.t) >= min_duration:
                key = k
                break
        s_al, s_be = SWITCH_VECTORS[key]
        return 1.5 * (s_al * y[1] + s_be * y[2])

    def v_dc_ignoring_short_segments(self, min_duration: float) -> float:
        """The ``v_dc`` output as if segments shorter than ``min_duration`` at the output
        instant did not exist.  The switched ``v_dc`` sample is discontinuous where the
        segment starting at the output instant vanishes (d0 → 0 at |m| = 1, θ_s = 30°):
        a zero-vector segment of, say, 1e-13 s decides it.  Comparisons use this to
        accept either reading there."""
        return float(self._v_dc_now(self.y, min_duration))

    def outputs(self) -> Dict[str, float]:
        """FMU outputs at the current time (names of docs/design.md §3)."""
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
            "v_dc": float(self._v_dc_now(y)),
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
        src = duty * self.v_rect(self.t) * y[0]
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
