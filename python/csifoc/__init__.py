"""Run csifoc scenarios from Python through the Rust FMI master.

``simulate(scenario, set=None, variant=None)`` runs a scenario — a path to a TOML file or
its text — exactly as ``cargo run --release -- run`` does (the same scenario checks, the
same master, the same figures) and returns one run as a :class:`Run`: the trace as numpy
arrays by column name (``instance.variable``, and ``time``), the startup metrics, the
times the controller's mode changed, and the wall time. A scenario the master refuses
(syntax, an unknown variable, a value out of range, an FMU that refuses a call) raises
:class:`SimulationError` with the master's message.

A scenario may also be given by the name of a shipped one (``simulate("paper")``;
:func:`scenarios` lists them). The FMUs are those of :func:`fmu_dir`: the ones a wheel
carries (``csifoc/fmus/``), else ``$CSIFOC_FMU_DIR``, else the checkout's ``target/fmu``.

Monte Carlo studies of a scenario's ``[study]`` table run on Dask with
``python -m csifoc.study SCENARIO`` or :func:`csifoc.study.run_study` (docs/studies.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike, fspath
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import _native
from ._native import SimulationError
from ._native import simulate as _simulate

__all__ = ["Run", "SimulationError", "fmu_dir", "fmu_path", "scenarios", "simulate"]

#: the FMUs a wheel carries (absent in a checkout, where they are built into target/fmu)
_PACKAGED_FMUS = Path(__file__).resolve().parent / "fmus"


def _default_fmu_dir() -> Path:
    if any(_PACKAGED_FMUS.glob("*.fmu")):
        return _PACKAGED_FMUS
    return Path(_native.default_fmu_dir())


def fmu_dir() -> Path:
    """The folder the FMUs are taken from by default: the ones this package carries (a
    wheel), else ``$CSIFOC_FMU_DIR``, else the checkout's ``target/fmu``."""
    return _default_fmu_dir()


def fmu_path(model_identifier: str) -> str:
    """The path of an FMU of :func:`fmu_dir` by its model identifier
    (``"CsiFocController"``, ``"CsiPmsmPlant"``); raises ``FileNotFoundError`` naming the
    folder when it is not there."""
    p = fmu_dir() / f"{model_identifier}.fmu"
    if not p.is_file():
        have = sorted(f.stem for f in p.parent.glob("*.fmu"))
        raise FileNotFoundError(f"{p}: no FMU {model_identifier!r} there (it has: {', '.join(have) or 'none'})")
    return str(p)


def scenarios() -> dict[str, str]:
    """The shipped scenarios (compiled into the package): name -> description."""
    return dict(_native.scenarios())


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
             fmu_dir: str | PathLike | None = None, *, step: float | None = None, stop_time: float | None = None,
             algorithm: str | None = None) -> Run:
    """Run ``scenario`` (a path, or TOML text) with the start values ``set``
    (``{"plant.R_c": 15.3}``, as ``csifoc run --set``) and return the run ``variant``
    (default: the scenario itself, "method").

    ``scenario`` may also be an SSP 1.0 package, ``"SYSTEM.ssp"`` (its default SSD and
    every parameter variant of it, a variant's run named after its ``.ssd``) or
    ``"SYSTEM.ssp#Variant.ssd"``, run with the FMUs it carries (``fmu_dir`` is not used);
    ``step`` and ``stop_time`` [s] give what the package does not, ``algorithm`` is
    ``"gauss-seidel"`` (default, in the components' order) or ``"jacobi"``."""
    text = fspath(scenario) if isinstance(scenario, PathLike) else scenario
    overrides = [f"{k}={_value(v)}" for k, v in (set or {}).items()]
    runs = _simulate(text, overrides, fspath(fmu_dir) if fmu_dir is not None else str(_default_fmu_dir()),
                     step, stop_time, algorithm)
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
