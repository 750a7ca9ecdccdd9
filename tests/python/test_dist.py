"""The release folder ``target/dist/`` of ``bash tools/dist.sh`` (the test command writes it
before the Python tests): every file it promises, checksums that verify, and a README for
the receiver that names the files that are there."""

import hashlib
import re
import zipfile

from conftest import REPO_ROOT

DIST = REPO_ROOT / "target" / "dist"
SCENARIOS = sorted(p.stem for p in (REPO_ROOT / "scenarios").glob("*.toml"))


def test_the_release_folder_holds_the_fmus_of_every_platform_the_ssps_and_the_wheel():
    files = sorted(str(p.relative_to(DIST)) for p in DIST.rglob("*") if p.is_file())
    wheels = [f for f in files if f.startswith("wheel/")]
    assert len(wheels) == 2 and wheels[0].endswith("-cp311-abi3-manylinux_2_17_x86_64.manylinux2014_x86_64.whl") \
        and wheels[1].endswith("-cp311-abi3-win_amd64.whl"), wheels
    want = sorted(["README.md", "SHA256SUMS", *wheels,
                   "fmu/CsiFocController.fmu", "fmu/CsiPmsmPlant.fmu",
                   "fmu/linux-aarch64/CsiFocController.fmu", "fmu/linux-aarch64/CsiPmsmPlant.fmu",
                   *[f"ssp/{s}.ssp" for s in SCENARIOS]])
    assert files == want
    for f, platforms in (("fmu/CsiPmsmPlant.fmu", {"linux64", "win64"}), ("fmu/linux-aarch64/CsiPmsmPlant.fmu", {"linux64"})):
        with zipfile.ZipFile(DIST / f) as z:
            got = {n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") > 1}
        assert got == platforms, (f, got)
    # the packages carry the release's FMUs
    with zipfile.ZipFile(DIST / "ssp" / "paper.ssp") as z:
        assert z.read("resources/CsiPmsmPlant.fmu") == (DIST / "fmu" / "CsiPmsmPlant.fmu").read_bytes()


def test_the_checksums_cover_every_file_and_verify():
    lines = (DIST / "SHA256SUMS").read_text().splitlines()
    listed = {}
    for line in lines:
        digest, name = line.split("  ", 1)
        listed[name] = digest
    files = {str(p.relative_to(DIST)) for p in DIST.rglob("*") if p.is_file() and p.name != "SHA256SUMS"}
    assert set(listed) == files
    for name, digest in listed.items():
        assert hashlib.sha256((DIST / name).read_bytes()).hexdigest() == digest, name


def test_the_receivers_readme_names_files_that_are_there():
    text = (DIST / "README.md").read_text()
    assert "@VERSION@" not in text
    for wheel in (DIST / "wheel").glob("*.whl"):
        assert wheel.name in text, f"an install command names {wheel.name}"
    for ref in set(re.findall(r"`((?:fmu|ssp|wheel)/[^`*<]+)`", text)):
        assert (DIST / ref).exists(), ref
    for tool in ("libcosim", "ecos", "fmpy", "OMSimulator", "oms.importFile", "Simulink", "Dymola"):
        assert tool in text, tool
