"""The SSP 1.0 system packages of `csifoc ssp` (src/master/ssp/write.rs) and their
reading by `csifoc run SYSTEM.ssp` (src/master/ssp/read.rs), docs/exchange.md.

Every package of the shipped scenarios is checked against the SSP 1.0 schemas (the
normative XSDs as fmpy ships them), and the paper scenario's package is run where a
partner runs it: in OSP libcosim (``CosimExecution.from_ssp_file``: wiring, parameter
set and step from the package) against the same two FMUs wired by hand in libcosim, and
in fmpy (``fmpy.ssp.simulation.simulate_ssp`` with the package's parameter sets) against
the same FMUs stepped as fmpy's SSP master steps them (Jacobi, tests/python/cosim.py), and
in ecos (``EcosSimulation(ssp_path=...)``, each parameter set by name) against the same
FMUs connected by hand in ecos, and as an FMU container that Renault's FMU Manipulation
Toolbox builds from the package (``fmucontainer -container paper.ssp:1e-4``), run by fmpy.
A variant of the scenario is a variant SSD of its own (``baseline.ssd``), run by libcosim
from the unpacked package and by ecos as the package's default SSD.

`csifoc run` runs our packages as their scenario files, and libcosim's own demo package
(tests/data/libcosim-demo, two 20-sim FMUs nobody here wrote) as libcosim runs it.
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
        ssds = [n for n in names if n.endswith(".ssd")]
        assert "SystemStructure.ssd" in ssds and all("/" not in n for n in ssds), ssds
        for n in ssds:
            ssd_schema.validate(z.read(n))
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


def _libcosim_outputs(path: Path, n: int, types=("REAL", "INTEGER")):
    """Every output (of the given types) of every component of the package at ``path``
    (an ``.ssp`` or the ``.ssd`` of an unpacked one) over ``n`` steps of its own step in
    OSP libcosim: ``(component, name)`` -> the n + 1 samples from step 0."""
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(ssp_path=str(path))
    observer = CosimObserver.create_time_series(buffer_size=n + 10)
    assert ex.add_observer(observer=observer)
    observed = {}
    for s in ex.slave_infos():
        for v in ex.slave_variables(s.index):
            ty = CosimVariableType(v.type)
            if CosimVariableCausality(v.causality) == CosimVariableCausality.OUTPUT and ty.name in types:
                assert observer.start_time_series(s.index, v.reference, ty)
                observed[(s.name.decode(), v.name.decode())] = (s.index, v.reference, ty)
    step_ns = 100_000
    assert ex.simulate_until(target_time=n * step_ns)
    res = {}
    for key, (i, vr, ty) in observed.items():
        _, steps, values = _time_series(observer, i, vr, ty, n + 1)
        assert np.array_equal(steps, np.arange(n + 1)), key
        res[key] = np.asarray(values)
    return res


def _libcosim_from_ssp(path: Path, n: int):
    """The paper package's outputs in libcosim, as run_two_fmus_libcosim rows them: the
    plant's at the step's start, the controller's after its step."""
    return {name: (values[:n] if inst == "plant" else values[1:n + 1])
            for (inst, name), values in _libcosim_outputs(path, n).items()}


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


def test_a_variant_ssd_of_the_paper_package_runs_in_libcosim_as_the_variant(packages, controller_fmu, plant_fmu,
                                                                           tmp_path):
    # libcosim reads an SSD of an unpacked package by its path: baseline.ssd binds the
    # baseline's set (transition = 1) alone; the reference is the FMUs wired by hand
    n = 35_000
    with zipfile.ZipFile(packages / "paper.ssp") as z:
        z.extractall(tmp_path)
    got = _libcosim_from_ssp(tmp_path / "baseline.ssd", n)
    ref = run_two_fmus_libcosim(controller_fmu.path, plant_fmu.path, stop=n * 1e-4,
                                controller_params={"transition": 1, "computation_delay": True})
    method = run_two_fmus_libcosim(controller_fmu.path, plant_fmu.path, stop=n * 1e-4, computation_delay=True)
    for name in PLANT_OUTPUTS + ("mode", "theta_ctrl"):
        assert np.array_equal(got[name], ref[name][:n]), f"{name}: max deviation {np.max(np.abs(got[name] - ref[name][:n]))}"
    assert not np.array_equal(got["theta_ctrl"], method["theta_ctrl"][:n]), "the variant's set changes the run"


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


def test_the_paper_package_runs_in_ecos_with_each_parameter_set_by_name(packages, controller_fmu, plant_fmu,
                                                                         tmp_path):
    # ecos reads the components, connections and the parameter sets by their names; 3.2 s
    # of the paper scenario with the main set and the baseline set, each against the same
    # FMUs connected by hand in ecos with the same controller values
    ecospy = _load_ecospy()
    stop, h = 3.2, 1e-4
    runs = {}
    for set_name, cparams in (("method", {}), ("baseline", {"transition": 1})):
        # ecos reads only a package's SystemStructure.ssd: the variant's SSD takes its place
        path = packages / "paper.ssp"
        if set_name != "method":
            path = tmp_path / set_name
            with zipfile.ZipFile(packages / "paper.ssp") as z:
                z.extractall(path)
            shutil.copy(path / f"{set_name}.ssd", path / "SystemStructure.ssd")
        with ecospy.EcosSimulation(ssp_path=str(path), step_size=h) as sim:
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
    one whose variant `jacobi` (its SSD `jacobi.ssd`) sets computation_delay = false, one
    with it in the scenario's own values (the default SSD's set)."""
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
    # of ecos (the package's default set, `method`) equal those of `csifoc run paper` bit for bit at
    # every row of its trace (1 ms), and those of libcosim (the default set) to rounding
    # (libcosim keeps time in integer nanoseconds)
    out, trace = paper_run_and_jacobi_packages
    ecospy = _load_ecospy()
    with ecospy.EcosSimulation(ssp_path=str(out / "paper-jacobi-default.ssp"), step_size=1e-4) as sim:
        ec = ecos_rows(sim, "method", 5.0, 1e-4)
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


def _csifoc(*args, timeout=600):
    exe = REPO_ROOT / "target" / "release" / "csifoc"
    r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    return r


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_csifoc_runs_its_own_package_as_the_scenario_file(packages, scenario, tmp_path):
    # `csifoc run NAME.ssp`: the components, connections, step and parameter sets of the
    # package, each variant from its variant SSD, the output interval, [metrics] and the
    # events (speed-steps' steps, switched's ramp) from csifoc's annotation; every trace
    # byte for byte that of `csifoc run NAME`, and the same startup figures
    import json

    _csifoc("run", scenario, "--out", tmp_path / "toml", "--quiet", "--fmu-dir", fmu_dir())
    _csifoc("run", packages / f"{scenario}.ssp", "--out", tmp_path / "ssp", "--quiet")
    want, got = (tmp_path / "toml" / scenario, tmp_path / "ssp" / scenario)
    traces = sorted(p.name for p in want.glob("trace*.csv"))
    assert traces and traces == sorted(p.name for p in got.glob("trace*.csv")), traces
    for f in traces:
        assert (got / f).read_bytes() == (want / f).read_bytes(), f
    runs = [json.loads((d / "metrics.json").read_text())["runs"] for d in (want, got)]
    assert [r["name"] for r in runs[1]] == [r["name"] for r in runs[0]]
    for w, g in zip(*runs):
        assert g["metrics"] == w["metrics"] and g["timeline"] == w["timeline"] and g["steps"] == w["steps"], w["name"]


def test_a_package_for_jacobi_masters_gives_the_trajectory_of_csifoc_run_under_csifocs_jacobi_master(
        paper_run_and_jacobi_packages):
    # csifoc.simulate of the variant SSD `jacobi.ssd` (computation_delay = false) under
    # the Jacobi master: the plant outputs of `csifoc run paper` (Gauss–Seidel, delay on)
    # bit for bit, as ecos gives them
    import csifoc

    out, trace = paper_run_and_jacobi_packages
    run = csifoc.simulate(f"{out / 'paper-jacobi-variant.ssp'}#jacobi.ssd", algorithm="jacobi")
    for name, want in trace.items():
        got = run.trace[f"plant.{name}"][:len(want)]
        assert np.array_equal(got, want), f"{name}: max deviation {np.max(np.abs(got - want))}"
    gs = csifoc.simulate(f"{out / 'paper-jacobi-variant.ssp'}#jacobi.ssd")
    assert not np.array_equal(gs.trace["plant.speed"], run.trace["plant.speed"]), "Gauss–Seidel differs"


DEMO = REPO_ROOT / "tests" / "data" / "libcosim-demo" / "demo.ssp"


def test_libcosims_demo_package_runs_in_csifoc_as_in_libcosim(tmp_path):
    # two 20-sim FMUs, nine connections, an inline parameter set, a 100 us step and no
    # stop time: 2 s under csifoc's Jacobi master against libcosim's own SSP loader
    r = _csifoc("run", DEMO, "--stop-time", 2, "--algorithm", "jacobi", "--out", tmp_path)
    assert "not run: SystemStructure2.ssd" in r.stderr and "the namespace prefix `osp` is not declared" in r.stderr
    import csv

    with (tmp_path / "demo" / "trace.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2001
    theirs = _libcosim_outputs(DEMO, 20_000, types=("REAL",))
    assert len(theirs) == 9 and {f"{i}.{n}" for i, n in theirs} <= set(rows[0])
    worst = {}
    for (inst, name), values in theirs.items():
        name = f"{inst}.{name}"
        want = values[::10]
        ours = np.array([float(row[name]) for row in rows])
        span = np.ptp(want)
        assert span > 0, f"{name} does not move in 2 s"
        worst[name] = np.max(np.abs(ours - want)) / span
    # 4.7e-9 of range (CraneController.p_Crane.e[2], 25 Dec 2026; 2.5e-9 over the first
    # second): libcosim gives the FMUs times in integer nanoseconds. With the start values
    # set before fmi2SetupExperiment (csifoc's master before 25 Dec) the 20-sim FMU lost
    # mt0_init there and the runs differed by 1e-6 of range, Act_Limits[1] entirely
    assert max(worst.values()) <= 6e-9, f"deviation of range (achieved 4.7e-9): {worst}"
