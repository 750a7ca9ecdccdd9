"""Run csifoc scenarios from Python through the Rust FMI master.

``simulate(scenario, set=None, variant=None)`` runs a scenario — a path to a TOML file or
its text — exactly as ``cargo run --release -- run`` does (the same scenario checks, the
same master, the same figures) and returns one run as a :class:`Run`: the trace as numpy
arrays by column name (``instance.variable``, and ``time``), the startup metrics, the
times the controller's mode changed, and the wall time. A scenario the master refuses
(syntax, an unknown variable, a value out of range, an FMU that refuses a call) raises
:class:`SimulationError` with the master's message.

Monte Carlo studies of a scenario's ``[study]`` table run on Dask with
``python -m csifoc.study SCENARIO`` or :func:`csifoc.study.run_study` (docs/studies.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike, fspath
from typing import Any, Mapping

import numpy as np

from ._native import SimulationError
from ._native import simulate as _simulate

__all__ = ["Run", "SimulationError", "simulate"]


@dataclass
class Run:
    """One run of a scenario."""

    #: the run's name: "method" (the scenario itself) or a variant's name
    name: str
    #: every output of every instance at the scenario's output interval (trace.csv)
    trace: dict[str, np.ndarray]
    #: the startup figures (dn_t12, dn_t23, dn_switch, di_osc, t_conv, angle_err_deg), or
    #: None when the scenario asks for none
    metrics: dict[str, Any] | None
    #: (time [s], mode) at every change of the controller's mode, at full rate
    mode_times: list[tuple[float, int]]
    #: wall time of the co-simulation [s]
    wall_s: float


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v)


def simulate(scenario: str | PathLike, set: Mapping[str, Any] | None = None, variant: str | None = None,
             fmu_dir: str | PathLike | None = None) -> Run:
    """Run ``scenario`` (a path, or TOML text) with the start values ``set``
    (``{"plant.R_c": 15.3}``, as ``csifoc run --set``) and return the run ``variant``
    (default: the scenario itself, "method")."""
    text = fspath(scenario) if isinstance(scenario, PathLike) else scenario
    overrides = [f"{k}={_value(v)}" for k, v in (set or {}).items()]
    runs = _simulate(text, overrides, None if fmu_dir is None else fspath(fmu_dir))
    want = variant or "method"
    for r in runs:
        if r["name"] == want:
            trace = {k: np.asarray(v, dtype=float) for k, v in r["columns"].items()}
            full = r["every_step"]
            modes = []
            for name, col in full.items():
                if name.endswith(".mode"):
                    t, m = np.asarray(full["time"]), np.asarray(col)
                    idx = np.flatnonzero(np.diff(m)) + 1
                    modes = [(float(t[0]), int(m[0]))] + [(float(t[i]), int(m[i])) for i in idx] if len(m) else []
                    break
            return Run(r["name"], trace, r["metrics"], modes, r["wall_s"])
    names = ", ".join(r["name"] for r in runs)
    raise SimulationError(f"the scenario has no run `{want}`; its runs are: {names}")
