"""The multi-platform FMUs as fmpy sees them: each validates with no problem and lists the
platforms it was built for (``build --platforms all``: linux64 and win64 in
``target/fmu/``, the aarch64 FMU in ``target/fmu/linux-aarch64/`` with its binary in
``binaries/linux64``)."""

import zipfile

import pytest
from fmpy import supported_platforms
from fmpy.validation import validate_fmu

from conftest import fmu_dir

MODELS = ["CsiPmsmPlant", "CsiFocController"]


def _fmu(*parts: str) -> str:
    path = fmu_dir().joinpath(*parts)
    if not path.is_file():
        pytest.fail(f"{path} not found: run `cargo run --release -- build --platforms all`", pytrace=False)
    return str(path)


@pytest.mark.parametrize("model", MODELS)
def test_multi_platform_fmu_validates_and_lists_linux64_and_win64(model):
    path = _fmu(f"{model}.fmu")
    assert validate_fmu(path) == []
    assert set(supported_platforms(path)) == {"linux64", "win64"}


@pytest.mark.parametrize("model", MODELS)
def test_aarch64_fmu_validates_and_carries_an_aarch64_binary_in_linux64(model):
    path = _fmu("linux-aarch64", f"{model}.fmu")
    assert validate_fmu(path) == []
    assert supported_platforms(path) == ["linux64"]
    with zipfile.ZipFile(path) as z:
        elf = z.read(f"binaries/linux64/{model}.so")
    assert elf[:4] == b"\x7fELF"
    assert int.from_bytes(elf[18:20], "little") == 183  # e_machine EM_AARCH64


@pytest.mark.parametrize("model", MODELS)
def test_documentation_page_lists_the_platforms_of_its_archive(model):
    with zipfile.ZipFile(_fmu(f"{model}.fmu")) as z:
        page = z.read("documentation/index.html").decode()
    assert "glibc ≥ 2.17" in page and "Windows 10" in page
    with zipfile.ZipFile(_fmu("linux-aarch64", f"{model}.fmu")) as z:
        page = z.read("documentation/index.html").decode()
    assert "<b>aarch64</b>" in page and "Windows 10" not in page
