"""Fixtures for the GpDmp.fmu tests; the helpers are in gpdmp_fmu.py."""

from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from gpdmp_fmu import FMU, Arm, Slave


@pytest.fixture(scope="session")
def fmu_path():
    assert FMU.exists(), (
        f"{FMU} is missing: build it with `cargo run --release -p gpdmp-packaging --bin package-fmu`"
    )
    return str(FMU)


@pytest.fixture(scope="session")
def model_description(fmu_path):
    return read_model_description(fmu_path)


@pytest.fixture(scope="session")
def vr(model_description):
    """Variable name -> value reference."""
    return {v.name: v.valueReference for v in model_description.modelVariables}


@pytest.fixture(scope="session")
def unzipped(fmu_path, tmp_path_factory):
    return extract(fmu_path, str(tmp_path_factory.mktemp("gpdmp_fmu")))


@pytest.fixture(scope="session")
def arm(unzipped):
    return Arm(Path(unzipped) / "resources" / "lwr.urdf")


@pytest.fixture
def make_slave(model_description, unzipped, vr):
    slaves = []

    def make(unzip_dir=None, **kwargs):
        slave = Slave(model_description, unzip_dir or unzipped, vr, **kwargs)
        slaves.append(slave)
        return slave

    yield make
    for slave in slaves:
        if slave.live:
            slave.free()
