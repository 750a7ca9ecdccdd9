"""The wheels that need no Rust (tools/wheel.sh, README "From Python").

``tools/test.sh`` builds ``target/wheels/csifoc-*.whl`` before the Python tests. These tests
install it with its ``study`` extra into a fresh venv, run it from a folder outside the
checkout with a PATH on which there is no ``cargo`` and without ``CSIFOC_FMU_DIR`` or
``CARGO_TARGET_DIR``, and compare what it gives with the checkout's package. The win_amd64
wheel cannot be run here (no Windows CPython can be installed on these machines): its
files, its tags and what its extension module imports and exports are checked instead.
"""

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import csifoc
from conftest import REPO_ROOT, fmu_dir

TIMEOUT = 900


def _wheel(platform: str = "manylinux_2_17_x86_64") -> Path:
    wheels = sorted((REPO_ROOT / "target" / "wheels").glob(f"csifoc-*-cp311-abi3-{platform}*.whl"))
    assert len(wheels) == 1, f"{wheels}: run `bash tools/wheel.sh` first (tools/test.sh does)"
    return wheels[0]


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """(python of a fresh venv with the wheel installed, its environment, a folder outside
    the checkout)."""
    root = tmp_path_factory.mktemp("wheel")
    venv = root / "venv"
    base = getattr(sys, "_base_executable", sys.executable)
    subprocess.run([base, "-m", "venv", str(venv)], check=True, timeout=TIMEOUT)
    py = venv / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("CSIFOC_FMU_DIR", "CARGO_TARGET_DIR", "VIRTUAL_ENV",
                                                              "PYTHONPATH", "CARGO", "RUSTUP_HOME")}
    env["PATH"] = f"{venv / 'bin'}:/usr/bin:/bin"
    assert shutil.which("cargo", path=env["PATH"]) is None, "cargo is on the fresh venv's PATH"
    r = subprocess.run([str(py), "-m", "pip", "install", "-q", f"{_wheel()}[study]"], env=env,
                       capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    work = root / "elsewhere"
    work.mkdir()
    return py, env, work


def _run(fresh, code: str) -> dict:
    py, env, work = fresh
    r = subprocess.run([str(py), "-c", code], env=env, cwd=work, capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.splitlines()[-1])


def test_the_wheel_is_abi3_manylinux2014_and_carries_the_fmus_of_every_platform():
    whl = _wheel()
    assert whl.name.startswith("csifoc-") and "-cp311-abi3-manylinux_2_17_x86_64" in whl.name, whl.name
    r = subprocess.run([str(Path(sys.executable).parent / "auditwheel"), "show", str(whl)],
                       capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert '"manylinux_2_17_x86_64"' in " ".join(r.stdout.split()), r.stdout
    with zipfile.ZipFile(whl) as z:
        names = z.namelist()
        for fmu in ("CsiFocController", "CsiPmsmPlant"):
            inside = z.read(f"csifoc/fmus/{fmu}.fmu")
            assert inside == (fmu_dir() / f"{fmu}.fmu").read_bytes(), f"{fmu}: not the checkout's archive"
            with zipfile.ZipFile(fmu_dir() / f"{fmu}.fmu") as a:
                platforms = sorted({n.split("/")[1] for n in a.namelist() if n.startswith("binaries/") and n.count("/") > 1})
            assert platforms == ["linux64", "win64"], f"{fmu}: {platforms} (build --platforms all first)"
    assert not [n for n in names if n.endswith(".so") and n != "csifoc/_native.abi3.so"], names


# what a Windows extension module may import besides python3.dll: the system's own DLLs
WINDOWS_SYSTEM_DLLS = {"kernel32.dll", "ntdll.dll", "advapi32.dll", "ws2_32.dll", "userenv.dll",
                       "bcryptprimitives.dll", "msvcrt.dll"}


def test_the_windows_wheel_is_abi3_win_amd64_imports_only_python3_dll_and_the_system_and_holds_what_linux_does():
    win, linux = _wheel("win_amd64"), _wheel()
    with zipfile.ZipFile(win) as w, zipfile.ZipFile(linux) as lx:
        wn, ln = set(w.namelist()), set(lx.namelist())
        # the same Python files and FMU archives, byte for byte; the extension module is the
        # Windows one
        shared = {n for n in ln if n.startswith("csifoc/") and not n.endswith(".so")}
        assert shared and shared <= wn, sorted(shared - wn)
        for n in shared:
            assert w.read(n) == lx.read(n), n
        assert "csifoc/_native.pyd" in wn and not [n for n in wn if n.endswith((".so", ".dll"))], sorted(wn)
        tags = [line for line in w.read(f"{win.name.split('-')[0]}-{win.name.split('-')[1]}.dist-info/WHEEL")
                .decode().splitlines() if line.startswith("Tag:")]
        assert tags == ["Tag: cp311-abi3-win_amd64"], tags
        pyd = w.read("csifoc/_native.pyd")
    path = Path(sys.prefix) / "_native_test.pyd"
    try:
        path.write_bytes(pyd)
        r = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(path)], capture_output=True, text=True,
                           timeout=TIMEOUT)
    finally:
        path.unlink(missing_ok=True)
    assert r.returncode == 0, r.stderr + " (tools/install-toolchains.sh installs binutils-mingw-w64-x86-64)"
    assert "file format pei-x86-64" in r.stdout
    dlls = {line.split("DLL Name:")[1].strip().lower() for line in r.stdout.splitlines() if "DLL Name:" in line}
    # abi3: the stable ABI's python3.dll, never a version's python3XY.dll
    assert "python3.dll" in dlls and not [d for d in dlls if d.startswith("python3") and d != "python3.dll"], dlls
    others = {d for d in dlls - {"python3.dll"} if not d.startswith("api-ms-win-")}
    assert others <= WINDOWS_SYSTEM_DLLS, f"imports beyond Windows itself: {sorted(others - WINDOWS_SYSTEM_DLLS)}"
    assert "PyInit__native" in r.stdout.split("[Ordinal/Name Pointer] Table")[-1], "the module's init is exported"


def test_simulate_runs_from_the_wheel_without_rust_and_gives_the_checkouts_metrics(fresh):
    got = _run(fresh, "import json, csifoc; r = csifoc.simulate('paper'); "
                      "print(json.dumps({'metrics': r.metrics, 'speed': list(r.trace['plant.speed'][-3:]), "
                      "'fmu': csifoc.fmu_path('CsiFocController'), 'scenarios': csifoc.scenarios()}))")
    want = csifoc.simulate("paper", fmu_dir=fmu_dir())
    assert got["metrics"] == want.metrics
    assert got["speed"] == list(want.trace["plant.speed"][-3:])
    assert "site-packages/csifoc/fmus/CsiFocController.fmu" in got["fmu"], got["fmu"]
    assert set(got["scenarios"]) == {p.stem for p in (REPO_ROOT / "scenarios").glob("*.toml")}


def test_a_40_run_study_from_the_wheel_writes_the_checkouts_runs_csv_byte_for_byte(fresh, tmp_path):
    py, env, work = fresh
    args = ["-m", "csifoc.study", "monte-carlo", "--runs", "40", "--workers", "2", "--quiet"]
    r = subprocess.run([str(py), *args, "--out", str(tmp_path / "wheel")], env=env, cwd=work,
                       capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, *args, "--out", str(tmp_path / "checkout"), "--fmu-dir", str(fmu_dir())],
                       capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    a = (tmp_path / "wheel" / "runs.csv").read_bytes()
    b = (tmp_path / "checkout" / "runs.csv").read_bytes()
    assert a == b and a.count(b"\n") == 41
