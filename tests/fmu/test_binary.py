"""The shipped FMU as a file: a library that loads on glibc 2.17 (manylinux2014) and
newer, without debug info, the whole FMU at most 3 MB, with documentation/index.html
(FMI 2.0 §2.3) describing every variable and every event code."""

import re
import subprocess
import zipfile
from pathlib import Path

import pytest

LIBRARY = "binaries/linux64/GpDmp.so"


@pytest.fixture(scope="module")
def library(unzipped):
    return Path(unzipped) / LIBRARY


def test_no_glibc_symbol_version_above_2_17(library):
    table = subprocess.run(["objdump", "-T", str(library)], capture_output=True, text=True, check=True).stdout
    versions = {tuple(map(int, v.split("."))) for v in re.findall(r"GLIBC_(\d+(?:\.\d+)+)", table)}
    assert versions, "the library links glibc"
    assert max(versions) <= (2, 17), f"needs GLIBC_{'.'.join(map(str, max(versions)))}"


def test_debug_info_is_stripped_and_the_fmu_is_small(library, fmu_path):
    sections = subprocess.run(["objdump", "-h", str(library)], capture_output=True, text=True, check=True).stdout
    assert ".debug_" not in sections
    assert ".eh_frame" in sections, "unwind tables stay: panics are caught at the FMI boundary"
    size = Path(fmu_path).stat().st_size
    assert size <= 3 * 1024 * 1024, f"{size / 1e6:.1f} MB"


def test_documentation_describes_the_interface_and_the_events(fmu_path, model_description):
    with zipfile.ZipFile(fmu_path) as fmu:
        html = fmu.read("documentation/index.html").decode()
    assert html.lstrip().lower().startswith("<!doctype html>")
    for v in model_description.modelVariables:
        assert f"<td><code>{v.name}</code></td>" in html, v.name
    event = next(v for v in model_description.modelVariables if v.name == "event")
    for code, name in re.findall(r"(\d+) ([a-z_]+)", event.description):
        assert f"<td>{code}</td><td><code>{name}</code></td>" in html, name
    for topic in ("fmi2OK", "teach", "execute", "library", "n_samples"):
        assert topic in html
