"""Shared fixtures of the Python test suite.

FMUs are looked up in ``<repo>/target/fmu/`` (the repository root is found relative to
this file), or in the directory named by the environment variable ``CSIFOC_FMU_DIR``.
A missing FMU makes the test that needs it FAIL (not skip): the FMUs are build
products and CI must build them first.
"""

import os
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parents[1]

if str(HERE) not in sys.path:  # reference_plant importable whatever the rootdir
    sys.path.insert(0, str(HERE))

BUILD_HINT = "run `cargo run --release -- build` first"


def fmu_dir() -> Path:
    env = os.environ.get("CSIFOC_FMU_DIR")
    return Path(env).resolve() if env else REPO_ROOT / "target" / "fmu"


class FmuFile:
    """Location of one FMU; ``.path`` fails the calling test when the file is missing.

    The check happens when a test reads ``.path`` (inside the test body), so a missing
    FMU is reported as a test failure rather than a setup error or a skip.
    """

    def __init__(self, name: str):
        self.name = name
        self.candidate = fmu_dir() / f"{name}.fmu"

    @property
    def path(self) -> str:
        if not self.candidate.is_file():
            pytest.fail(f"FMU {self.candidate} not found: {BUILD_HINT}", pytrace=False)
        return str(self.candidate)


@pytest.fixture(scope="session")
def plant_fmu() -> FmuFile:
    """The plant FMU ``CsiPmsmPlant.fmu``."""
    return FmuFile("CsiPmsmPlant")


@pytest.fixture(scope="session")
def controller_fmu() -> FmuFile:
    """The controller FMU ``CsiFocController.fmu``."""
    return FmuFile("CsiFocController")
