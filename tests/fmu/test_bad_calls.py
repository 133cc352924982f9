"""Bad calls and bad values through fmpy's low-level FMU2Slave: each gets fmi2Error
and a log line, never a crash, and the instance stays usable where it can. A command
the learner refuses completes its step (fmi2OK) with an event and a warning line."""

import math
import os

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from gpdmp_fmu import Q_HOME, Q_REACH, copy_fmu_dir, settle, teach

ERROR, WARNING = 3, 1


def refused(call, status=ERROR):
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == status
    return info.value


def test_wrong_call_order_is_an_error_with_a_log_line(make_slave):
    slave = make_slave().instantiate()
    refused(lambda: slave.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01))
    refused(lambda: slave.fmu.exitInitializationMode())
    assert any("fmi2DoStep: illegal call sequence" in m for m in slave.errors()), slave.log
    # Still usable: the normal sequence works afterwards.
    slave.initialize()
    slave.step()
    refused(lambda: slave.fmu.enterInitializationMode())
    refused(lambda: slave.set(n_samples=50))  # fixed parameter after initialisation
    refused(lambda: slave.fmu.setReal([slave.vr["uncertainty"]], [1.0]))  # an output
    refused(lambda: slave.fmu.getReal([10_000]))  # unknown value reference
    refused(lambda: slave.fmu.getInteger([slave.vr["u_trig"]]))  # wrong type
    refused(lambda: slave.fmu.doStep(currentCommunicationPoint=5.0, communicationStepSize=0.01))
    refused(lambda: slave.fmu.doStep(currentCommunicationPoint=slave.time, communicationStepSize=-1.0))
    refused(lambda: slave.fmu.cancelStep())
    slave.step()
    slave.fmu.terminate()
    refused(lambda: slave.fmu.doStep(currentCommunicationPoint=slave.time, communicationStepSize=0.01))
    assert len(slave.errors()) >= 10


def test_guid_mismatch_fails_instantiation_with_a_log_line(make_slave):
    slave = make_slave(guid="{00000000-0000-0000-0000-000000000000}")
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate()
    assert any("GUID" in m and "does not match" in m for m in slave.errors()), slave.log


def test_nan_and_absurd_inputs_are_refused_and_the_old_value_kept(make_slave):
    slave = make_slave().instantiate().initialize()
    x = slave.get("goal.x")
    refused(lambda: slave.set(goal__x=math.nan))
    refused(lambda: slave.set(goal__y=1e9))
    refused(lambda: slave.fmu.setReal([slave.vr["q_meas[3]"]], [math.inf]))
    refused(lambda: slave.set(u_trig=-1.0))
    refused(lambda: slave.set(policy=7))
    refused(lambda: slave.set(candidates__n=33))
    assert slave.get("goal.x") == x
    assert any("goal.x" in m and "nan" in m.lower() for m in slave.errors()), slave.log
    slave.step()
    assert math.isfinite(slave.get("uncertainty"))


def warnings(slave):
    return [m for s, c, m in slave.log if s == WARNING and c == "logStatusWarning"]


def test_zero_quaternion_goal_is_refused_and_the_arm_held(make_slave, arm):
    slave = make_slave().instantiate().initialize()
    slave.set_q(Q_HOME)
    slave.step()
    teach(slave, Q_HOME, Q_REACH)
    goal, _ = arm.forward(Q_REACH)
    slave.set(goal__x=goal[0], goal__y=goal[1], goal__z=goal[2])
    slave.set(goal__qw=0.0, goal__qx=0.0, goal__qy=0.0, goal__qz=0.0)
    slave.step()
    held = slave.q_ref()
    slave.set(execute=True)
    slave.step()
    assert slave.get("event") == 2 and slave.get("event_count") == 1
    assert any("quaternion" in m for m in warnings(slave)), slave.log
    assert not slave.get("executing")
    slave.step()
    np.testing.assert_array_equal(slave.q_ref(), held)


def test_out_of_reach_goal_is_refused_and_the_arm_held(make_slave, arm):
    slave = make_slave().instantiate().initialize(u_trig=10.0)  # confident everywhere
    slave.set_q(Q_HOME)
    slave.step()
    teach(slave, Q_HOME, Q_REACH)
    slave.set(goal__x=3.0, goal__y=0.0, goal__z=0.5)
    slave.step()
    held = slave.q_ref()
    slave.set(execute=True)
    slave.step()
    assert slave.get("event") == 1 and slave.get("event_count") == 1
    assert any("out of reach" in m for m in warnings(slave)), slave.log
    slave.step()
    np.testing.assert_array_equal(slave.q_ref(), held)
    assert not slave.get("executing")


def test_missing_resource_folder_fails_instantiation(make_slave, unzipped, tmp_path):
    broken = copy_fmu_dir(unzipped, tmp_path / "fmu")
    for f in (broken / "resources").iterdir():
        f.unlink()
    (broken / "resources").rmdir()
    slave = make_slave(unzip_dir=str(broken))
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate()
    assert any("resource folder" in m and "does not exist" in m for m in slave.errors()), slave.log


def test_missing_urdf_is_an_error_at_initialisation(make_slave, unzipped, tmp_path):
    broken = copy_fmu_dir(unzipped, tmp_path / "fmu")
    (broken / "resources" / "lwr.urdf").unlink()
    slave = make_slave(unzip_dir=str(broken)).instantiate()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    refused(slave.fmu.exitInitializationMode)
    assert any("lwr.urdf" in m for m in slave.errors()), slave.log
    # Reset lets the importer try again with another description.
    slave.fmu.reset()


def test_invalid_robot_description_is_an_error(make_slave, tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='base'/></robot>")
    slave = make_slave().instantiate()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.set(robot_description=str(bad))
    refused(slave.fmu.exitInitializationMode)
    assert any("bad.urdf" in m for m in slave.errors()), slave.log


def test_corrupt_library_is_an_error_and_left_untouched(make_slave, tmp_path):
    library = tmp_path / "library.json"
    library.write_bytes(b'{"format": "gpdmp-library", "version": 1, "n_samples": ')
    before = library.read_bytes()
    slave = make_slave().instantiate()
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.set(library_path=str(library))
    refused(slave.fmu.exitInitializationMode)
    assert any("library" in m for m in slave.errors()), slave.log
    refused(slave.step)  # the instance is in the error state
    slave.fmu.reset()
    assert library.read_bytes() == before


def test_library_is_saved_and_loaded_by_the_next_instance(make_slave, tmp_path):
    library = tmp_path / "skills" / "library.json"
    library.parent.mkdir()
    first = make_slave().instantiate().initialize(library_path=str(library))
    assert first.get("n_demos") == 0 and not library.exists()
    first.set_q(Q_HOME)
    first.step()
    teach(first, Q_HOME, Q_REACH)
    assert first.get("n_demos") == 1 and settle(first) and library.exists()
    second = make_slave(name="second").instantiate().initialize(library_path=str(library))
    assert second.get("n_demos") == 1
    assert second.get("uncertainty") == pytest.approx(first.get("uncertainty"), abs=1e-12)
    assert [f for f in os.listdir(library.parent)] == ["library.json"], "no temporary files left"


def test_rejected_demonstration_adds_nothing_with_a_warning(make_slave):
    slave = make_slave().instantiate().initialize()
    slave.set_q(Q_HOME)
    slave.set(teach=True)
    for _ in range(20):
        slave.step()  # the hand does not move
    slave.set(teach=False)
    slave.fmu.doStep(currentCommunicationPoint=slave.time, communicationStepSize=0.01)
    assert slave.get("n_demos") == 0
    assert any(s == 1 and "rejected" in m for s, _, m in slave.log), slave.log


def test_unsupported_functions_answer_error(make_slave):
    slave = make_slave().instantiate().initialize()
    refused(lambda: slave.fmu.getDirectionalDerivative([slave.vr["q_ref[1]"]], [slave.vr["goal.x"]], [1.0]))
    refused(lambda: slave.fmu.getRealOutputDerivatives([slave.vr["q_ref[1]"]], [1]))
    assert any("not supported" in m for m in slave.errors())


def test_logging_respects_the_categories(make_slave):
    slave = make_slave().instantiate()
    slave.fmu.setDebugLogging(True, ["logEvents"])
    slave.initialize()
    refused(lambda: slave.set(goal__x=math.nan))
    assert not slave.errors(), "logStatusError is off"
    slave.fmu.setDebugLogging(True, [])
    refused(lambda: slave.set(goal__x=math.nan))
    assert slave.errors()
