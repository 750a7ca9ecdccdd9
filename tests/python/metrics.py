"""The startup figures of docs/design.md §5, written from the text of the design.

All from the plant's true quantities and the controller's ``theta_ctrl``, sampled at
the rows of a closed-loop run (``time`` increasing; a row pairs the controller's sample
at ``t`` with the plant at ``t``):

* ``dn_t12``    max |n − n_ref| over [t_terminal2, t_terminal3)  — [3.0, 3.5) s
* ``dn_t23``    max |n − n_ref| over [t_terminal3, stop]         — [3.5, 5.0] s
* ``dn_switch`` max |n − n_ref| over [t_terminal2, stop]         — [3.0, 5.0] s
* ``di_osc``    larger of the peak-to-peak of true i_q and of true i_d over
                [stop − window, stop] — [4.5, 5.0] s
* ``t_conv``    time after t_terminal3 until |wrap(theta_ctrl − theta_e)| stays below
                ``conv_tol`` (2°) to the end: the first sample of the final run of
                samples below the tolerance, minus t_terminal3 (0 if it never exceeds
                it after t_terminal3; None if the last sample is not below it)
* ``angle_err`` mean |wrap(theta_ctrl − theta_e)| over [stop − window, stop], degrees

Speeds in rpm, currents in A, times in s. Windows are closed at both ends except
``dn_t12``'s, with a tolerance of 1e-9 s on the bounds so that ``k*h`` rows exactly on a
bound are in.
"""

from __future__ import annotations

import math
from typing import Dict, Mapping, Optional

import numpy as np

TWO_PI = 2.0 * math.pi
EPS_T = 1e-9

#: what the paper reached (docs/design.md §1/§5): the figures must be at least as good
PAPER = {"dn_t23": 11.0, "di_osc": 0.09, "t_conv": 0.7}
#: what docs/design.md §5 aims for
AIM = {"dn_t23": 5.0, "di_osc": 0.05, "t_conv": 0.5, "angle_err": 1.0}

FIGURES = ("dn_t12", "dn_t23", "dn_switch", "di_osc", "t_conv", "angle_err")


def wrap(x):
    """Wrap an angle (scalar or array) to [−π, π)."""
    if np.isscalar(x):
        return (float(x) + math.pi) % TWO_PI - math.pi
    return (np.asarray(x, dtype=float) + math.pi) % TWO_PI - math.pi


def _window(t, lo, hi, hi_open=False):
    t = np.asarray(t, dtype=float)
    m = t >= lo - EPS_T
    m &= (t < hi - EPS_T) if hi_open else (t <= hi + EPS_T)
    return m


def _max_abs_dev(t, n, n_ref, lo, hi, hi_open=False) -> float:
    m = _window(t, lo, hi, hi_open)
    if not m.any():
        return math.nan
    return float(np.max(np.abs(np.asarray(n, dtype=float)[m] - n_ref)))


def angle_error_deg(theta_ctrl, theta_e):
    """|wrap(theta_ctrl − theta_e)| in degrees (array)."""
    return np.degrees(np.abs(wrap(np.asarray(theta_ctrl, float) - np.asarray(theta_e, float))))


def convergence_time(t, err_deg, t_from: float, tol_deg: float = 2.0) -> Optional[float]:
    """Time after ``t_from`` from which ``err_deg`` stays below ``tol_deg`` to the end."""
    t = np.asarray(t, dtype=float)
    e = np.asarray(err_deg, dtype=float)
    m = t >= t_from - EPS_T
    if not m.any():
        return None
    tt, ee = t[m], e[m]
    above = ~(ee < tol_deg)  # NaN counts as not converged
    if above[-1]:
        return None
    if not above.any():
        return max(0.0, float(tt[0] - t_from))
    last_bad = int(np.nonzero(above)[0][-1])
    return float(tt[last_bad + 1] - t_from)


def startup_metrics(t, speed, i_d, i_q, theta_ctrl, theta_e, *, n_ref: float = 300.0,
                    t_terminal2: float = 3.0, t_terminal3: float = 3.5, stop: float = 5.0,
                    window: float = 0.5, conv_tol_deg: float = 2.0) -> Dict[str, Optional[float]]:
    """The six figures of docs/design.md §5 (module docstring) as a dict."""
    t = np.asarray(t, dtype=float)
    speed = np.asarray(speed, dtype=float)
    err = angle_error_deg(theta_ctrl, theta_e)
    w = _window(t, stop - window, stop)
    if w.any():
        di_osc = float(max(np.ptp(np.asarray(i_q, float)[w]), np.ptp(np.asarray(i_d, float)[w])))
        angle_err = float(np.mean(err[w]))
    else:
        di_osc = angle_err = math.nan
    return {
        "dn_t12": _max_abs_dev(t, speed, n_ref, t_terminal2, t_terminal3, hi_open=True),
        "dn_t23": _max_abs_dev(t, speed, n_ref, t_terminal3, stop),
        "dn_switch": _max_abs_dev(t, speed, n_ref, t_terminal2, stop),
        "di_osc": di_osc,
        "t_conv": convergence_time(t, err, t_terminal3, conv_tol_deg),
        "angle_err": angle_err,
    }


def figures_of(res: Mapping[str, np.ndarray], **kw) -> Dict[str, Optional[float]]:
    """:func:`startup_metrics` of a driver result (``cosim`` dict of arrays)."""
    return startup_metrics(res["time"], res["speed"], res["i_d"], res["i_q"],
                           res["theta_ctrl"], res["theta_e"], **kw)


def _fmt(x) -> str:
    if x is None:
        return "never"
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    return f"{x:.4g}"


def format_table(rows: Mapping[str, Mapping[str, Optional[float]]], title: str = "") -> str:
    """Rows = {run name: figures}; the paper's figures as the last row."""
    units = {"dn_t12": "rpm", "dn_t23": "rpm", "dn_switch": "rpm", "di_osc": "A",
             "t_conv": "s", "angle_err": "deg"}
    head = f"{'run':<28}" + "".join(f"{f + ' [' + units[f] + ']':>17}" for f in FIGURES)
    lines = [title] if title else []
    lines.append(head)
    for name, fig in rows.items():
        lines.append(f"{name:<28}" + "".join(f"{_fmt(fig.get(f)):>17}" for f in FIGURES))
    lines.append(f"{'paper':<28}" + "".join(f"{_fmt(PAPER.get(f, math.nan)) if f in PAPER else '-':>17}"
                                               for f in FIGURES))
    return "\n".join(lines)
