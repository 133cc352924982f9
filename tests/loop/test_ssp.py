"""GpDmpArmLoop.ssp: valid against the SSP 1.0 schemas, and the loop runs in libcosim
from it alone: the scenario of the fmpy master reaches the same hand position."""

import zipfile
from pathlib import Path

import numpy as np
import xmlschema

from cosim_ssp import SSP, CosimLoop
from two_fmus import scenario

SCHEMA = Path(__file__).resolve().parents[1] / "ssp" / "schema"


def test_the_ssp_holds_both_fmus_and_a_valid_system_structure(tmp_path):
    with zipfile.ZipFile(SSP) as z:
        assert sorted(z.namelist()) == [
            "SystemStructure.ssd",
            "resources/GpDmp.fmu",
            "resources/MujocoArm.fmu",
        ]
        ssd = z.read("SystemStructure.ssd")
    (tmp_path / "SystemStructure.ssd").write_bytes(ssd)
    schema = xmlschema.XMLSchema(
        [str(SCHEMA / "SystemStructureDescription.xsd"), str(SCHEMA / "SystemStructureParameterValues.xsd")]
    )
    schema.validate(str(tmp_path / "SystemStructure.ssd"))


def test_libcosim_runs_the_loop_from_the_ssp_as_the_fmpy_master_does(tmp_path):
    loop = CosimLoop(tmp_path / "cosim")
    goal, hand = loop.run()
    assert loop.gpdmp_integer("n_demos") == 1
    assert loop.executed
    error = np.linalg.norm(hand - goal)
    assert error < 1e-3, f"hand {hand} ends {error * 1e3:.3f} mm from the goal {goal}"
    assert not loop.contact, f"contact, largest force {loop.largest_force} N"
    fmpy_goal, fmpy_hand, fmpy_loop = scenario(tmp_path / "fmpy")
    fmpy_loop.free()
    assert np.linalg.norm(goal - fmpy_goal) < 1e-6
    assert np.linalg.norm(hand - fmpy_hand) < 1e-6
