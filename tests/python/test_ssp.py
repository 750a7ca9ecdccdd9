"""The SSP 1.0 system packages of `csifoc ssp` (src/master/ssp.rs, docs/exchange.md).

Every package of the shipped scenarios is checked against the SSP 1.0 schemas (the
normative XSDs as fmpy ships them), and the paper scenario's package is run where a
partner runs it: in OSP libcosim (``CosimExecution.from_ssp_file``: wiring, parameter
set and step from the package) against the same two FMUs wired by hand in libcosim, and
in fmpy (``fmpy.ssp.simulation.simulate_ssp`` with the package's parameter sets) against
the same FMUs stepped as fmpy's SSP master steps them (Jacobi, tests/python/cosim.py), and
in ecos (``EcosSimulation(ssp_path=...)``, each parameter set by name) against the same
FMUs connected by hand in ecos, and as an FMU container that Renault's FMU Manipulation
Toolbox builds from the package (``fmucontainer -container paper.ssp:1e-4``), run by fmpy.
"""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO_ROOT, fmu_dir
from cosim import _time_series, run_two_fmus_fmpy_jacobi, run_two_fmus_libcosim
from test_jacobi import _load_ecospy, ecos_rows, run_two_fmus_ecos

SCENARIOS = sorted(p.stem for p in (REPO_ROOT / "scenarios").glob("*.toml"))
PLANT_OUTPUTS = ("i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc", "theta_e", "speed", "torque", "i_d", "i_q")


def _schema_dir() -> Path:
    import fmpy.ssp

    return Path(fmpy.ssp.__file__).parent / "schema"


@pytest.fixture(scope="module")
def packages(tmp_path_factory):
    out = tmp_path_factory.mktemp("ssp")
    exe = REPO_ROOT / "target" / "release" / "csifoc"
    assert exe.is_file(), f"{exe} missing: run `cargo build --release` first"
    r = subprocess.run([str(exe), "ssp", "--out", str(out), "--fmu-dir", str(fmu_dir())],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return out


def test_every_shipped_scenario_has_a_package_and_the_same_bytes_twice(packages, tmp_path):
    assert sorted(p.stem for p in packages.glob("*.ssp")) == SCENARIOS
    exe = REPO_ROOT / "target" / "release" / "csifoc"
    r = subprocess.run([str(exe), "ssp", "paper", "--out", str(tmp_path), "--fmu-dir", str(fmu_dir())],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "paper.ssp").read_bytes() == (packages / "paper.ssp").read_bytes()


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_the_package_is_valid_against_the_ssp_1_0_schemas(packages, scenario):
    import xmlschema

    ssd_schema = xmlschema.XMLSchema(str(_schema_dir() / "SystemStructureDescription.xsd"))
    ssv_schema = xmlschema.XMLSchema(str(_schema_dir() / "SystemStructureParameterValues.xsd"))
    with zipfile.ZipFile(packages / f"{scenario}.ssp") as z:
        names = z.namelist()
        ssd_schema.validate(z.read("SystemStructure.ssd"))
        ssvs = [n for n in names if n.endswith(".ssv")]
        assert ssvs, names
        for n in ssvs:
            ssv_schema.validate(z.read(n))
        # every FMU and parameter set the description names is in the archive
        ssd = z.read("SystemStructure.ssd").decode()
        for ref in ("resources/CsiFocController.fmu", "resources/CsiPmsmPlant.fmu", "resources/method/plant.ssv"):
            assert f'"{ref}"' in ssd and ref in names, ref
        # exact prefixes and version (what libcosim and ecos match literally)
        assert '<ssd:SystemStructureDescription version="1.0"' in ssd
        assert "<osp:FixedStepAlgorithm baseStepSize=" in ssd


def _libcosim_from_ssp(path: Path, n: int):
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(ssp_path=str(path))
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    observer = CosimObserver.create_time_series(buffer_size=n + 10)
    assert ex.add_observer(observer=observer)
    observed = {}
    for inst in ("controller", "plant"):
        for v in ex.slave_variables(idx[inst]):
            if CosimVariableCausality(v.causality) != CosimVariableCausality.OUTPUT:
                continue
            ty = CosimVariableType(v.type)
            if ty not in (CosimVariableType.REAL, CosimVariableType.INTEGER):
                continue
            assert observer.start_time_series(idx[inst], v.reference, ty)
            observed[(inst, v.name.decode())] = (v.reference, ty)
    step_ns = 100_000
    assert ex.simulate_until(target_time=n * step_ns)
    res = {}
    for (inst, name), (vr, ty) in observed.items():
        _, steps, values = _time_series(observer, idx[inst], vr, ty, n + 1)
        assert np.array_equal(steps, np.arange(n + 1)), (inst, name)
        res[name] = values[:n] if inst == "plant" else values[1:n + 1]
    return res


def test_the_paper_package_runs_in_libcosim_as_the_fmus_wired_by_hand(packages, controller_fmu, plant_fmu):
    # libcosim takes the wiring, the first parameter set (method) and the 100 us step from
    # the package; the reference is the same FMUs connected by hand in libcosim, with the
    # controller's default computation_delay (the package sets no controller value)
    n = 50_000
    got = _libcosim_from_ssp(packages / "paper.ssp", n)
    ref = run_two_fmus_libcosim(controller_fmu.path, plant_fmu.path, computation_delay=True)
    for name in PLANT_OUTPUTS + ("mode", "theta_ctrl"):
        assert np.array_equal(got[name], ref[name][:n]), f"{name}: max deviation {np.max(np.abs(got[name] - ref[name][:n]))}"
    assert got["mode"][-1] == 6 and abs(got["speed"][-1] - 300.0) < 1.0


def test_the_paper_package_runs_in_fmpy_with_each_parameter_set(packages, controller_fmu, plant_fmu):
    # fmpy's simulate_ssp steps every component with the inputs of the step before (Jacobi)
    # and reads a parameter set only when given one; 3.2 s of the paper scenario (past
    # terminal 2, where the baseline departs from the method), the main
    # set and the baseline set, each against the same FMUs in fmpy's Jacobi stepping
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssv

    stop, h = 3.2, 1e-4
    path = packages / "paper.ssp"
    runs = {}
    with zipfile.ZipFile(path) as z:
        for set_name, cparams in (("method", {}), ("baseline", {"transition": 1})):
            ssv = Path(packages / f"{set_name}.ssv")
            ssv.write_bytes(z.read(f"resources/{set_name}.ssv"))
            res = simulate_ssp(str(path), stop_time=stop, step_size=h, parameter_set=read_ssv(str(ssv)))
            ref = run_two_fmus_fmpy_jacobi(controller_fmu.path, plant_fmu.path, controller_params=cparams, stop=stop)
            n = min(len(res), len(ref["time"]))
            assert n >= int(round(stop / h)) - 1, (len(res), len(ref["time"]))
            for name in ("speed", "i_a", "i_dc", "theta_e"):
                # fmpy records the connectors after the step: row k is the state at t_k + h
                got = np.asarray(res[f"plant.{name}"][: n - 1], dtype=float)
                want = np.asarray(ref[name][1:n], dtype=float)
                assert np.array_equal(got, want), f"{set_name}, {name}: max deviation {np.max(np.abs(got - want))}"
            runs[set_name] = res
    # the baseline set changes the run (the controller's transition = 1)
    assert not np.array_equal(runs["method"]["controller.theta_ctrl"], runs["baseline"]["controller.theta_ctrl"])


def test_the_paper_package_runs_in_ecos_with_each_parameter_set_by_name(packages, controller_fmu, plant_fmu):
    # ecos reads the components, connections and the parameter sets by their names; 3.2 s
    # of the paper scenario with the main set and the baseline set, each against the same
    # FMUs connected by hand in ecos with the same controller values
    ecospy = _load_ecospy()
    stop, h = 3.2, 1e-4
    runs = {}
    for set_name, cparams in (("method", {}), ("baseline", {"transition": 1})):
        with ecospy.EcosSimulation(ssp_path=str(packages / "paper.ssp"), step_size=h) as sim:
            got = ecos_rows(sim, set_name, stop, h)
        ref = run_two_fmus_ecos(controller_fmu.path, plant_fmu.path, stop=stop, h=h, controller_params=cparams)
        for name, want in ref.items():
            assert np.array_equal(got[name], want), f"{set_name}, {name}: max deviation {np.max(np.abs(got[name] - want))}"
        runs[set_name] = got
    assert not np.array_equal(runs["method"]["m_a"], runs["baseline"]["m_a"]), "the baseline set changes the run"


def test_the_fmu_manipulation_toolbox_builds_a_container_from_the_paper_package(packages, controller_fmu, plant_fmu,
                                                                               tmp_path):
    # the toolbox reads the components and connections (not the parameter sets) and
    # builds one FMU that steps both (Jacobi); the connected signals are its locals. 3.2 s
    # in fmpy against the same FMUs in fmpy's Jacobi stepping
    from fmpy import simulate_fmu

    shutil.copy(packages / "paper.ssp", tmp_path / "paper.ssp")
    exe = Path(sys.executable).with_name("fmucontainer")
    r = subprocess.run([str(exe), "-container", "paper.ssp:1e-4", "-fmu-directory", "."], cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and (tmp_path / "paper.fmu").is_file(), r.stdout + r.stderr
    stop, h = 3.2, 1e-4
    signals = {"csipmsmplant.i_a": "i_a", "csipmsmplant.i_dc": "i_dc", "csipmsmplant.v_b": "v_b"}
    got = simulate_fmu(str(tmp_path / "paper.fmu"), start_time=0.0, stop_time=stop, step_size=h, output_interval=h,
                       output=list(signals), fmi_type="CoSimulation")
    ref = run_two_fmus_fmpy_jacobi(controller_fmu.path, plant_fmu.path, stop=stop)
    n = len(ref["time"])
    assert len(got) == n + 1
    for col, name in signals.items():
        want, have = np.asarray(ref[name], float), np.asarray(got[col][:n], float)
        assert np.array_equal(have, want), f"{col}: max deviation {np.max(np.abs(have - want))}"


@pytest.fixture(scope="module")
def paper_run_and_jacobi_packages(tmp_path_factory):
    """`csifoc run paper` (the Gauss–Seidel master, the controller's default
    computation_delay = true) and two packages of the paper scenario for Jacobi masters:
    one whose variant `jacobi` sets computation_delay = false, one with it in the
    scenario's own values (the default set, for libcosim, which applies only that)."""
    out = tmp_path_factory.mktemp("jacobi")
    paper = (REPO_ROOT / "scenarios" / "paper.toml").read_text()
    variant = paper.replace('name = "paper"', 'name = "paper-jacobi-variant"', 1) + \
        '\n[variants.jacobi]\n"controller.computation_delay" = false\n'
    default = paper.replace('name = "paper"', 'name = "paper-jacobi-default"', 1) + \
        '\n[parameters.controller]\ncomputation_delay = false\n'
    (out / "variant.toml").write_text(variant)
    (out / "default.toml").write_text(default)
    exe = REPO_ROOT / "target" / "release" / "csifoc"
    for cmd in (["ssp", str(out / "variant.toml"), str(out / "default.toml"), "--out", str(out)],
                ["run", "paper", "--out", str(out), "--quiet"]):
        r = subprocess.run([str(exe), *cmd, "--fmu-dir", str(fmu_dir())], capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
    import csv

    with (out / "paper" / "trace.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    trace = {name: np.array([float(r[f"plant.{name}"]) for r in rows]) for name in PLANT_OUTPUTS}
    return out, trace


def test_a_package_for_jacobi_masters_gives_the_trajectory_of_csifoc_run_in_ecos_and_libcosim(
        paper_run_and_jacobi_packages):
    # with computation_delay = false from the package's parameter set, the plant outputs
    # of ecos (the set `jacobi` by name) equal those of `csifoc run paper` bit for bit at
    # every row of its trace (1 ms), and those of libcosim (the default set) to rounding
    # (libcosim keeps time in integer nanoseconds)
    out, trace = paper_run_and_jacobi_packages
    ecospy = _load_ecospy()
    with ecospy.EcosSimulation(ssp_path=str(out / "paper-jacobi-variant.ssp"), step_size=1e-4) as sim:
        ec = ecos_rows(sim, "jacobi", 5.0, 1e-4)
    lc = _libcosim_from_ssp(out / "paper-jacobi-default.ssp", 50_000)
    n = len(trace["speed"])
    assert n == 5000
    worst = {}
    for name, want in trace.items():
        got = np.asarray(ec[name])[::10][:n]
        assert np.array_equal(got, want), f"ecos {name}: max deviation {np.max(np.abs(got - want))}"
        dev = np.max(np.abs(np.asarray(lc[name])[::10][:n] - want)) / np.ptp(want)
        worst[name] = dev
    # 5.5e-12 of range here (theta_e, 25 Dec 2026); the issue asks for 1e-9
    assert max(worst.values()) <= 2e-11, f"libcosim, deviation of range (achieved 5.5e-12): {worst}"
